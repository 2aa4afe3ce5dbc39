"""The run card: one line per run saying its verdict, from the run's summary entry.

The same card is the recording's ``/card`` text panel (filled as each run finishes) and
``run_card.md`` of ``auv-mj plot``. Every figure on it is read from the run's entry of
:func:`auv_mj.run.metrics.run_metrics` (what ``summary.json`` holds), never computed again,
so the card and the summary cannot disagree:

- status: ``status`` (and ``reason``);
- inside every envelope: ``yes`` when every DOF's ``envelope_inside`` is true, else the
  first exit, the smallest ``envelope_first_violation``, and the DOFs leaving then;
- saturation share: ``saturation_fraction["any"]`` (share of steps);
- max |tau_cmd|: ``max_abs_command["overall"]`` (N or N m, whichever channel it is);
- e_f: the largest ``e_f`` of the positions x, y, z (m) and of the angles (rad);
- stepping: ``stepping`` (``compiled`` or ``python: <reason>``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

POSITION_DOFS: tuple[str, ...] = ("x", "y", "z")
ANGLE_DOFS: tuple[str, ...] = ("phi", "theta", "psi")
#: The card's columns, in order.
COLUMNS: tuple[str, ...] = (
    "run", "status", "inside every envelope", "saturation share", "max abs tau_cmd [N, N m]",
    "e_f pos [m] / ang [rad]", "stepping",
)
#: Shown for a run planned but not finished yet.
PENDING = "running"


def _g(v: Any, digits: int = 3) -> str:
    return "-" if v is None else f"{float(v):.{digits}g}"


def envelope_verdict(entry: Mapping[str, Any]) -> str:
    """``yes``, or ``no: first exit at t = ... s in <dof>`` (the earliest DOFs to leave)."""
    metrics = entry.get("metrics") or {}
    if not metrics:
        return "-"
    out = {d: m.get("envelope_first_violation") for d, m in metrics.items()
           if m.get("envelope_inside") is not True}
    if not out:
        return "yes"
    times = [t for t in out.values() if t is not None]
    if not times:
        return "no: in " + ", ".join(out)
    first = min(times)
    dofs = [d for d, t in out.items() if t == first]
    return f"no: first exit at t = {first:.3f} s in {', '.join(dofs)}"


def _max_e_f(entry: Mapping[str, Any], dofs: Sequence[str]) -> float | None:
    metrics = entry.get("metrics") or {}
    values = [(metrics.get(d) or {}).get("e_f") for d in dofs]
    if not values or any(v is None for v in values):
        return None  # a diverged DOF has no e_f: no maximum either
    return max(float(v) for v in values)


def card_cells(entry: Mapping[str, Any]) -> list[str]:
    """The card's cells of one run entry (in :data:`COLUMNS` order)."""
    status = str(entry.get("status", ""))
    if entry.get("reason"):
        status += f" ({entry['reason']})"
    sat = (entry.get("saturation_fraction") or {}).get("any")
    tau = (entry.get("max_abs_command") or {}).get("overall")
    return [
        str(entry.get("controller", "")), status, envelope_verdict(entry),
        "-" if sat is None else f"{100.0 * float(sat):.3g} %",
        _g(tau, 4),
        f"{_g(_max_e_f(entry, POSITION_DOFS))} / {_g(_max_e_f(entry, ANGLE_DOFS))}",
        str(entry.get("stepping", "-")),
    ]


def run_card_markdown(entries: Sequence[Mapping[str, Any]],
                      pending: Sequence[str] = ()) -> str:
    """The card: a Markdown table, a line per entry, then a line per pending run's root."""
    head = "| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS) + "\n"
    rows = ["| " + " | ".join(c.replace("|", "/") for c in card_cells(e)) + " |"
            for e in entries]
    rows += ["| " + " | ".join([root, PENDING] + [""] * (len(COLUMNS) - 2)) + " |"
             for root in pending]
    return head + "\n".join(rows) + "\n"
