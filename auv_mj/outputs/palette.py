"""One colour per controller, shared by the Rerun recordings and the matplotlib figures.

A controller's colour is fixed by its position among the runs of one output (the order of
the scenario's controller entries, or of ``--controllers``): the first is blue, the second
red, and so on, in the recording and in every figure of ``auv-mj plot`` alike.
"""

from __future__ import annotations

#: RGB (0-255) of the i-th controller of an output (matplotlib's "tab10" order, cycled).
PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189),
    (255, 127, 14), (23, 190, 207), (227, 119, 194), (140, 86, 75),
)
#: What a person calls each colour of :data:`PALETTE` (used in the viewer's legend text).
COLOR_NAMES: tuple[str, ...] = (
    "blue", "red", "green", "purple", "orange", "cyan", "pink", "brown",
)
#: Neutral colours: the reference path, the envelope and the saturation limits.
REFERENCE_RGB: tuple[int, int, int] = (110, 110, 110)
BOUND_RGB: tuple[int, int, int] = (150, 150, 150)


def controller_rgb(index: int) -> tuple[int, int, int]:
    """RGB (0-255) of the ``index``-th controller of an output."""
    return PALETTE[index % len(PALETTE)]


def controller_color(index: int) -> tuple[float, float, float]:
    """The same colour as :func:`controller_rgb`, as matplotlib's (0-1) RGB."""
    r, g, b = controller_rgb(index)
    return (r / 255.0, g / 255.0, b / 255.0)


def controller_color_name(index: int) -> str:
    """A person's name for the ``index``-th controller's colour."""
    return COLOR_NAMES[index % len(COLOR_NAMES)]


def faint_rgb(rgb: tuple[int, int, int], amount: float = 0.55) -> tuple[int, int, int]:
    """``rgb`` blended towards white by ``amount`` (0 = unchanged, 1 = white)."""
    return tuple(int(round(c * (1.0 - amount) + 255 * amount)) for c in rgb)  # type: ignore[return-value]
