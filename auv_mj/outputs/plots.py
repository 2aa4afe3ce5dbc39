"""Paper-style figures of an ``auv-mj`` output directory (matplotlib, Agg: no display).

``auv-mj plot RUN_DIR`` reads what a user has, never re-running anything:

- a ``run`` or ``compare`` output (``summary.json`` and one ``<label>.npz`` per run) gives
  :data:`RUN_FIGURES`: the tracking error per DOF with its prescribed envelope (the layout
  of the paper's Figs. 3-8, one panel per DOF), the same zoomed on the steady state, the
  normalised error ``e/eta`` against ``-alpha`` and ``beta``, commanded vs applied thrust
  with the limits, true vs estimated velocity, and the 3-D path against the reference;
  and the run card (``run_card.md``: a line per run with its verdict, as in the recording);
- a ``sweep`` output (``sweep.json``) gives :data:`SWEEP_FIGURES`: box plots of ``e_f``
  and IAE per controller and DOF across the runs (seeds x grid points).

Every controller is overlaid in its colour (:mod:`auv_mj.outputs.palette`, the same as in the
recording), with one legend per figure; axes carry units. Figures are one paper column
wide (8.5 cm) with 7 pt text. Long series are thinned for drawing by keeping each
bucket's minimum and maximum, so peaks survive.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

from auv_mj.outputs import plot_inputs
from auv_mj.outputs.atomic import atomic_path, atomic_write
from auv_mj.outputs.navigation_plots import Helpers, navigation_figures
from auv_mj.outputs.palette import BOUND_RGB, REFERENCE_RGB, controller_color
from auv_mj.outputs.plot_inputs import PlotError
from auv_mj.outputs.recording.layout import (
    DOF_UNITS,
    ERROR_RANGE_MARGIN,
    NU_UNITS,
    THRUST_RANGE_FACTOR,
    THRUST_SYMBOLS,
    THRUST_UNITS,
    VELOCITY_RANGE_MARGIN,
    steady_view_time,
)
from auv_mj.outputs.run_card import run_card_markdown
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES

#: Figures of a run or compare output, by file stem.
RUN_FIGURES: tuple[str, ...] = (
    "tracking_error", "tracking_error_steady", "normalised_error", "thrust", "velocity",
    "path_3d",
)
#: The run card of a run or compare output (:mod:`auv_mj.outputs.run_card`), beside the figures.
RUN_CARD_FILE = "run_card.md"
#: Figures of a sweep output, by file stem.
SWEEP_FIGURES: tuple[str, ...] = ("sweep_e_f", "sweep_iae")
FORMATS: tuple[str, ...] = ("png", "svg", "pdf")
#: One paper column (8.5 cm), in inches.
COLUMN_WIDTH_IN = 8.5 / 2.54
PNG_DPI = 200
#: Most points drawn per line (min-max thinning beyond).
MAX_DRAWN_POINTS = 4000
DOF_LABELS: tuple[str, ...] = ("x", "y", "z", r"\phi", r"\theta", r"\psi")
NU_LABELS: tuple[str, ...] = ("u", "v", "w", "p", "q", "r")
_STYLE = {
    "font.size": 7, "axes.titlesize": 7, "axes.labelsize": 7, "xtick.labelsize": 6,
    "ytick.labelsize": 6, "legend.fontsize": 6, "lines.linewidth": 0.8,
    "axes.linewidth": 0.5, "xtick.major.width": 0.5, "ytick.major.width": 0.5,
    "grid.linewidth": 0.3, "svg.fonttype": "none", "pdf.fonttype": 42,
}


def _rgb01(rgb: tuple[int, int, int]) -> tuple[float, float, float]:
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0)


BOUND = _rgb01(BOUND_RGB)
REFERENCE = _rgb01(REFERENCE_RGB)


# -- reading outputs -------------------------------------------------------------------------


@dataclass
class RunData:
    """One run of a run/compare output: its summary entry and its npz arrays."""

    label: str
    index: int
    entry: dict[str, Any]
    arrays: dict[str, np.ndarray]

    @property
    def color(self) -> tuple[float, float, float]:
        return controller_color(self.index)

    @property
    def t(self) -> np.ndarray:
        return self.arrays["t"]

    @property
    def error(self) -> np.ndarray:
        return self.arrays["q"] - self.arrays["q_ref"]


def load_runs(run_dir: Path) -> tuple[dict[str, Any], list[RunData]]:
    """``summary.json`` and every run's npz arrays, in the summary's (colour) order; every
    file inside ``run_dir`` and checked before it is read (:mod:`auv_mj.outputs.plot_inputs`)."""
    summary = plot_inputs.read_json(run_dir, "summary.json")
    runs = []
    for i, entry in enumerate(summary["runs"]):
        label = entry["controller"]
        plot_inputs.check_limits(run_dir / "summary.json", i, entry)
        arrays = plot_inputs.load_npz(plot_inputs.run_file(run_dir, label, i))
        runs.append(RunData(str(label), i, entry, arrays))
    if not runs:
        raise PlotError(f"{run_dir / 'summary.json'}: no runs to plot")
    if "performance" in summary:
        plot_inputs.check_performance(run_dir / "summary.json", summary["performance"])
    return summary, runs


# -- drawing helpers -------------------------------------------------------------------------


def thin(t: np.ndarray, y: np.ndarray, max_points: int = MAX_DRAWN_POINTS
         ) -> tuple[np.ndarray, np.ndarray]:
    """At most ~``max_points`` of ``(t, y)``: each bucket's first, minimum and maximum."""
    n = len(t)
    if n <= max_points:
        return t, y
    size = math.ceil(n / (max_points // 2))
    starts = np.arange(0, n, size)
    yy = np.where(np.isfinite(y), y, np.nan)
    keep = [starts]
    with np.errstate(invalid="ignore"):
        pad = (-n) % size
        blocks = np.concatenate([yy, np.full(pad, np.nan)]).reshape(-1, size)
        ok = ~np.all(np.isnan(blocks), axis=1)
        lo = np.where(ok, np.nanargmin(np.where(np.isnan(blocks), np.inf, blocks), axis=1), 0)
        hi = np.where(ok, np.nanargmax(np.where(np.isnan(blocks), -np.inf, blocks), axis=1), 0)
    keep += [np.minimum(starts + lo, n - 1), np.minimum(starts + hi, n - 1), np.array([n - 1])]
    idx = np.unique(np.concatenate(keep))
    return t[idx], y[idx]


def _grid(rows: int = 3, cols: int = 2, height_in: float = 3.9) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(COLUMN_WIDTH_IN, height_in), layout="constrained")
    axes = np.asarray(fig.subplots(rows, cols, sharex=True, squeeze=False))
    for ax in axes.flat:
        ax.grid(True, alpha=0.5)
        ax.set_xlabel("t [s]", labelpad=1)
    return fig, axes


def _legend(fig: Figure, handles: Sequence[Any], labels: Sequence[str]) -> None:
    fig.legend(handles, labels, loc="outside upper center", ncol=min(len(labels), 3),
               frameon=False, handlelength=1.8, columnspacing=1.0)


def _finite_span(values: Iterable[np.ndarray]) -> tuple[float, float] | None:
    v = np.concatenate([np.ravel(a) for a in values])
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = float(v.min()), float(v.max())
    pad = max(VELOCITY_RANGE_MARGIN * (hi - lo), 1e-3)
    return lo - pad, hi + pad


def _eta(performance: Mapping[str, Sequence[float]], t: np.ndarray) -> np.ndarray:
    """eta(t) of eq. (2), (N, 6)."""
    eta0, eta_inf = np.asarray(performance["eta0"]), np.asarray(performance["eta_inf"])
    rate = np.asarray(performance["rate"])
    return (eta0 - eta_inf) * np.exp(-rate * t[:, None]) + eta_inf


# -- run / compare figures -------------------------------------------------------------------


def _tracking(runs: Sequence[RunData], steady: bool) -> Figure:
    fig, axes = _grid()
    first = runs[0]
    t_end = max(float(r.t[-1]) for r in runs if len(r.t))
    t_view = steady_view_time(t_end)
    handles, labels = [], []
    for i, ax in enumerate(axes.flat):
        for r in runs:
            (h,) = ax.plot(*thin(r.t, r.error[:, i]), color=r.color, label=r.label)
            if i == 0:
                handles.append(h)
                labels.append(r.label)
        if "envelope_upper" in first.arrays:
            # the envelope is the scenario's, the same for every run: drawn once
            for key in ("envelope_upper", "envelope_lower"):
                (h,) = ax.plot(*thin(first.t, first.arrays[key][:, i]), color=BOUND, ls="--",
                               lw=0.7, label="envelope")
            if i == 0:
                handles.append(h)
                labels.append(r"envelope $-\alpha\eta$, $\beta\eta$")
        ax.set_ylabel(f"$e_{{{DOF_LABELS[i]}}}$ [{DOF_UNITS[i]}]")
        if steady and "envelope_upper" in first.arrays:
            k = min(int(np.searchsorted(first.t, t_view)), len(first.t) - 1)
            lo = ERROR_RANGE_MARGIN * float(first.arrays["envelope_lower"][k, i])
            hi = ERROR_RANGE_MARGIN * float(first.arrays["envelope_upper"][k, i])
            if np.isfinite(lo) and np.isfinite(hi) and hi > lo:
                ax.set_ylim(lo, hi)
            ax.set_xlim(t_view, t_end)
    _legend(fig, handles, labels)
    return fig


def _normalised(runs: Sequence[RunData], performance: Mapping[str, Sequence[float]]
                ) -> Figure:
    fig, axes = _grid()
    alpha, beta = np.asarray(performance["alpha"]), np.asarray(performance["beta"])
    t_end = max(float(r.t[-1]) for r in runs if len(r.t))
    handles, labels = [], []
    for i, ax in enumerate(axes.flat):
        for r in runs:
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio = r.error[:, i] / _eta(performance, r.t)[:, i]
            (h,) = ax.plot(*thin(r.t, ratio), color=r.color, label=r.label)
            if i == 0:
                handles.append(h)
                labels.append(r.label)
        for value in (beta[i], -alpha[i]):
            (h,) = ax.plot([0.0, t_end], [value, value], color=BOUND, ls="--", lw=0.7)
        if i == 0:
            handles.append(h)
            labels.append(r"bounds $-\alpha$, $\beta$")
        ax.set_ylim(-ERROR_RANGE_MARGIN * alpha[i], ERROR_RANGE_MARGIN * beta[i])
        ax.set_ylabel(f"$e_{{{DOF_LABELS[i]}}}/\\eta_{{{DOF_LABELS[i]}}}$ [-]")
    _legend(fig, handles, labels)
    return fig


def _thrust(runs: Sequence[RunData]) -> Figure:
    fig, axes = _grid()
    limits = runs[0].entry.get("limits") or {}
    u_min, u_max = limits.get("u_min"), limits.get("u_max")
    t_end = max(float(r.t[-1]) for r in runs if len(r.t))
    handles, labels = [], []
    for i, ax in enumerate(axes.flat):
        for r in runs:
            (hc,) = ax.plot(*thin(r.t, r.arrays["tau_cmd"][:, i]), color=r.color, lw=0.5,
                            ls=":", alpha=0.9)
            (ha,) = ax.plot(*thin(r.t, r.arrays["u_applied"][:, i]), color=r.color, lw=0.9)
            if i == 0:
                handles += [ha, hc]
                labels += [f"{r.label} applied", f"{r.label} commanded"]
        if u_min is not None and u_max is not None:
            for value in (u_max[i], u_min[i]):
                (h,) = ax.plot([0.0, t_end], [value, value], color="black", ls="--", lw=0.6)
            if i == 0:
                handles.append(h)
                labels.append("limits")
            if u_max[i] > u_min[i]:  # a DOF no thruster acts along has limits 0, 0
                ax.set_ylim(THRUST_RANGE_FACTOR * u_min[i], THRUST_RANGE_FACTOR * u_max[i])
        ax.set_ylabel(f"{ACTUATOR_NAMES[i]} ${THRUST_SYMBOLS[i]}$ [{THRUST_UNITS[i]}]")
    _legend(fig, handles, labels)
    return fig


def _velocity(runs: Sequence[RunData]) -> Figure:
    fig, axes = _grid()
    handles, labels = [], []
    for i, ax in enumerate(axes.flat):
        for r in runs:
            (h,) = ax.plot(*thin(r.t, r.arrays["nu"][:, i]), color=r.color, lw=0.9)
            if i == 0:
                handles.append(h)
                labels.append(f"{r.label} true")
            if "nu_hat" in r.arrays:
                (h,) = ax.plot(*thin(r.t, r.arrays["nu_hat"][:, i]), color=r.color, lw=0.5,
                               ls="--")
                if i == 0:
                    handles.append(h)
                    labels.append(f"{r.label} estimate")
        span = _finite_span(r.arrays["nu"][:, i] for r in runs)
        if span is not None:
            ax.set_ylim(*span)  # the estimate's observer peaking would flatten the rest
        ax.set_ylabel(f"${NU_LABELS[i]}$ [{NU_UNITS[i]}]")
    _legend(fig, handles, labels)
    return fig


def _path_3d(runs: Sequence[RunData]) -> Figure:
    """The whole run (top) and the reference path's neighbourhood (bottom), NED axes."""
    fig = Figure(figsize=(COLUMN_WIDTH_IN, 5.2), layout="constrained")
    ref = thin_path(runs[0].arrays["q_ref"][:, :3])
    handles, labels = [], []
    lo = ref.min(axis=0) if len(ref) else np.zeros(3)
    hi = ref.max(axis=0) if len(ref) else np.zeros(3)
    pad = 0.3 * max(float(np.max(hi - lo)), 0.5)
    lo, hi = lo - pad, hi + pad
    for row in range(2):
        ax = fig.add_subplot(2, 1, row + 1, projection="3d")
        (h,) = ax.plot(*ref.T, color=REFERENCE, ls="--", lw=1.0)
        if row == 0:
            handles.append(h)
            labels.append("reference")
        for r in runs:
            xyz = thin_path(r.arrays["q"][:, :3])
            if row == 1:  # 3-D axes do not clip: hide what is outside the zoomed box
                xyz = np.where(np.all((xyz >= lo) & (xyz <= hi), axis=1)[:, None], xyz, np.nan)
            (h,) = ax.plot(*xyz.T, color=r.color, lw=0.8)
            if len(xyz) and np.isfinite(xyz[0]).all():
                ax.scatter(*xyz[:1].T, color=r.color, s=6, depthshade=False)
            if row == 0:
                handles.append(h)
                labels.append(r.label)
        if row == 1 and len(ref):
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_zlim(lo[2], hi[2])
            ax.set_title("around the reference", pad=0)
        else:
            ax.set_title("whole run (dots: start)", pad=0)
        ax.set_xlabel("x north [m]", labelpad=-4)
        ax.set_ylabel("y east [m]", labelpad=-4)
        ax.set_zlabel("z down [m]", labelpad=-4)
        ax.tick_params(pad=-2)
        ax.invert_zaxis()  # NED: down is down
        ax.view_init(elev=22, azim=-125)
    _legend(fig, handles, labels)
    return fig


def thin_path(xyz: np.ndarray, max_points: int = MAX_DRAWN_POINTS) -> np.ndarray:
    """Finite rows of an (N, 3) path, evenly thinned to at most ``max_points``."""
    xyz = np.asarray(xyz, dtype=np.float64)
    xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
    if len(xyz) > max_points:
        xyz = xyz[np.unique(np.linspace(0, len(xyz) - 1, max_points).round().astype(int))]
    return xyz


def run_figures(run_dir: Path) -> dict[str, Figure]:
    """Every figure of a run/compare output, by file stem (see :data:`RUN_FIGURES`)."""
    summary, runs = load_runs(run_dir)
    figs = {
        "tracking_error": _tracking(runs, steady=False),
        "tracking_error_steady": _tracking(runs, steady=True),
    }
    if "performance" in summary:
        figs["normalised_error"] = _normalised(runs, summary["performance"])
    figs["thrust"] = _thrust(runs)
    figs["velocity"] = _velocity(runs)
    times = event_times(runs)
    if times:  # the scenario's timed events, on every time-series panel
        for fig in figs.values():
            mark_events(fig, times)
    figs["path_3d"] = _path_3d(runs)
    # runs with sensors.navigation (docs/navigation.md), drawn with this module's helpers
    figs.update(navigation_figures(runs, Helpers(_grid, _legend, thin, thin_path, COLUMN_WIDTH_IN)))
    return figs


def event_times(runs: Sequence[RunData]) -> list[float]:
    """The times (s) the runs' timed events were applied at (``runs[*].events``), sorted."""
    return sorted({float(e["applied_at"]) for r in runs for e in r.entry.get("events", ())})


def mark_events(fig: Figure, times: Sequence[float]) -> None:
    """A dotted vertical line at each of ``times`` (s) on every panel of ``fig`` (those whose
    time axis shows it), the view left as it was."""
    for ax in fig.axes:
        lo, hi = ax.get_xlim()
        for t in times:
            if lo <= t <= hi:
                ax.axvline(t, color=BOUND, ls=":", lw=0.9, zorder=0.5)
        ax.set_xlim(lo, hi)


# -- sweep figures ---------------------------------------------------------------------------

_SWEEP_METRICS = {"sweep_e_f": ("e_f", "e_{{f,{dof}}}", "{unit}"),
                  "sweep_iae": ("iae", "\\mathrm{{IAE}}_{{{dof}}}", "{unit} s")}


def sweep_figures(run_dir: Path) -> dict[str, Figure]:
    """Box plots of ``e_f`` and IAE per controller and DOF across the sweep's runs."""
    data = plot_inputs.read_json(run_dir, "sweep.json")
    labels: list[str] = []
    for r in data["runs"]:
        if r.get("controller") not in labels:
            labels.append(r.get("controller"))
    if not labels:
        raise PlotError(f"{run_dir / 'sweep.json'}: no runs to plot")
    figs = {}
    for stem, (key, symbol, unit) in _SWEEP_METRICS.items():
        fig = Figure(figsize=(COLUMN_WIDTH_IN, 3.9), layout="constrained")
        axes = np.asarray(fig.subplots(3, 2, squeeze=False))
        for i, ax in enumerate(axes.flat):
            dof = DOF_NAMES[i]
            values = []
            for label in labels:
                v = [plot_inputs.metric_value(r, dof, key) for r in data["runs"]
                     if r.get("controller") == label]
                values.append(np.array([x for x in v if x is not None], dtype=float))
            box = ax.boxplot([v if v.size else [np.nan] for v in values], patch_artist=True,
                             widths=0.6, flierprops={"markersize": 2},
                             medianprops={"color": "black", "linewidth": 0.8, "gid": "median"})
            for j, patch in enumerate(box["boxes"]):
                patch.set_facecolor(controller_color(j))
                patch.set_alpha(0.8)
            ax.set_xticks(range(1, len(labels) + 1), labels, rotation=20)
            positive = np.concatenate([v for v in values if v.size] or [np.ones(1)])
            if positive.size and positive.min() > 0 and positive.max() / positive.min() > 100:
                ax.set_yscale("log")
            ax.set_ylabel(f"${symbol.format(dof=DOF_LABELS[i])}$ "
                          f"[{unit.format(unit=DOF_UNITS[i])}]")
            ax.grid(True, axis="y", alpha=0.5)
        n = len(data["runs"]) // max(len(labels), 1)
        fig.suptitle(f"{data.get('scenario', '')}: {key} over {n} runs per controller")
        figs[stem] = fig
    return figs


# -- entry point -----------------------------------------------------------------------------


def parse_formats(text: str) -> list[str]:
    """``"png,svg"`` -> ``["png", "svg"]``; raises ValueError naming a bad format."""
    formats = [f.strip().lower().lstrip(".") for f in text.split(",") if f.strip()]
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ValueError(f"expected a comma-separated list of {', '.join(FORMATS)}, got {text!r}")
    return list(dict.fromkeys(formats))


def plot_output(run_dir: str | Path, out_dir: str | Path | None = None,
                formats: Sequence[str] = ("png",)) -> list[Path]:
    """Write the figures of a run/compare or sweep output; returns the files written.

    ``out_dir`` defaults to ``<run_dir>/figures``. Raises :class:`PlotError` when
    ``run_dir`` holds neither ``summary.json`` (with its npz files) nor ``sweep.json``.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise PlotError(f"{run_dir}: expected an auv-mj output directory")
    with mpl.rc_context(_STYLE):
        if (run_dir / "summary.json").is_file():
            figs = run_figures(run_dir)
        elif (run_dir / "sweep.json").is_file():
            figs = sweep_figures(run_dir)
        else:
            raise PlotError(f"{run_dir}: expected summary.json (an auv-mj run or compare "
                            f"output) or sweep.json (a sweep output)")
        out = Path(out_dir) if out_dir is not None else run_dir / "figures"
        if out_dir is None and out.is_symlink():  # the default folder stays inside RUN_DIR
            plot_inputs.inside(run_dir, out)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise PlotError(f"{out}: cannot create the output directory ({exc.strerror})"
                            ) from None
        written = []
        if (run_dir / "summary.json").is_file():  # the run card, as in the recording
            card = out / RUN_CARD_FILE
            atomic_write(card, run_card_markdown(
                plot_inputs.read_json(run_dir, "summary.json").get("runs") or []))
            written.append(card)
        for stem, fig in figs.items():
            for fmt in formats:
                path = out / f"{stem}.{fmt}"
                with atomic_path(path, suffix=f".{fmt}") as tmp:  # replaces a link, never follows it
                    fig.savefig(tmp, format=fmt, dpi=PNG_DPI if fmt == "png" else None,
                                metadata=_metadata(fmt))
                written.append(path)
                # the layout is solved once: later formats reuse it (half the drawing time)
                fig.set_layout_engine("none")
    return written


def _metadata(fmt: str) -> dict[str, Any] | None:
    # no creation dates: the same output gives the same files
    if fmt == "png":
        return {"Software": None}
    if fmt == "svg":
        return {"Date": None}
    if fmt == "pdf":
        return {"CreationDate": None}
    return None
