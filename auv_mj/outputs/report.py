"""JSON summaries and tables (Markdown, CSV) in the layout of the paper's Tables 2 and 3.

A *run entry* is the dict built by :func:`auv_mj.run.metrics.run_metrics`; a *summary* is
``{"scenario", "seed", "runs": [run entry, ...]}`` (:func:`summary_dict`). The paper's own
tables are kept as data (:data:`PAPER_TABLE_2`, :data:`PAPER_TABLE_3`) so that a run can
be printed beside them (:func:`paper_comparison_table`).

Tables show numbers to 4 significant digits; a never-settled settling time shows as
``inf`` and any other missing value as ``—``. The CSV keeps full precision.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auv_mj.outputs.atomic import atomic_write
from auv_mj.run.metrics import to_jsonable
from auv_mj.run.results import DOF_NAMES

#: Row labels of the paper's tables, by DOF.
ROW_LABELS: dict[str, str] = {
    "x": "x_e", "y": "y_e", "z": "z_e", "phi": "φ_e", "theta": "θ_e", "psi": "ψ_e",
}
#: Column headers of the paper's Tables 2 and 3 after "Tracking error", and their keys.
PAPER_COLUMNS: tuple[tuple[str, str], ...] = (
    ("Overshoot", "overshoot"),
    ("Peak time", "peak_time"),
    ("Settling time (0.05 criteria)", "settling_time"),
    ("RMS", "rms"),
    ("e_f", "e_f"),
)
#: Extra columns of our tables (not in the paper).
EXTRA_COLUMNS: tuple[tuple[str, str], ...] = (
    ("RMS paper-comparable √(2 ISE)", "rms_paper"),
    ("IAE", "iae"),
    ("Envelope inside", "envelope_inside"),
    ("Min margin", "envelope_min_margin"),
)
#: Per-DOF columns of :func:`csv_table`, in order.
CSV_METRICS: tuple[str, ...] = (
    "overshoot", "peak_time", "settling_time", "settling_time_5pct", "rms", "rms_paper",
    "ise", "e_f", "iae", "itae", "envelope_inside", "envelope_first_violation",
    "envelope_min_margin",
)
_SETTLING_KEYS = frozenset({"settling_time", "settling_time_5pct"})

#: Elhaki & Shojaei (2020), Table 2, the proposed controller (``ppc_nn``), as printed.
#: Settling time ``None`` = "inf". Units: m and rad, s. The "RMS" column is comparable with
#: our ``rms_paper`` (√(2 ISE)), not with the true RMS (docs/paper.md, P21).
PAPER_TABLE_2: dict[str, dict[str, float | None]] = {
    "x": {"overshoot": 9, "peak_time": 0, "settling_time": 31, "rms": 22.91, "e_f": 0.0243},
    "y": {"overshoot": 9, "peak_time": 0, "settling_time": 31.96, "rms": 24.42, "e_f": 0.0252},
    "z": {"overshoot": 12, "peak_time": 0, "settling_time": 24.75, "rms": 27.22, "e_f": 0.0045},
    "phi": {"overshoot": 0.13, "peak_time": 2.98, "settling_time": 5.11, "rms": 0.27,
            "e_f": 2.845e-4},
    "theta": {"overshoot": 0.24, "peak_time": 0.7, "settling_time": 5.02, "rms": 0.31,
              "e_f": 0.0024},
    "psi": {"overshoot": 0.79, "peak_time": 0.21, "settling_time": 12.45, "rms": 1.34,
            "e_f": 0.0063},
}
#: Elhaki & Shojaei (2020), Table 3, the NPPOFC comparator (``nppofc``), as printed.
PAPER_TABLE_3: dict[str, dict[str, float | None]] = {
    "x": {"overshoot": 9, "peak_time": 0, "settling_time": None, "rms": 17.09, "e_f": 0.2268},
    "y": {"overshoot": 9, "peak_time": 0, "settling_time": None, "rms": 16.79, "e_f": 0.2979},
    "z": {"overshoot": 12, "peak_time": 0, "settling_time": None, "rms": 28.81, "e_f": 0.0427},
    "phi": {"overshoot": 0.32, "peak_time": 3.68, "settling_time": None, "rms": 1.32,
            "e_f": 0.0434},
    "theta": {"overshoot": 0.41, "peak_time": 3.34, "settling_time": None, "rms": 0.90,
              "e_f": 0.0241},
    "psi": {"overshoot": 0.81, "peak_time": 0.49, "settling_time": None, "rms": 2.01,
            "e_f": 0.0847},
}
#: Which paper table belongs to which registered controller.
PAPER_TABLES: dict[str, dict[str, dict[str, float | None]]] = {
    "ppc_nn": PAPER_TABLE_2, "nppofc": PAPER_TABLE_3,
}


# ----------------------------------------------------------------------------- formatting

def format_value(value: Any, key: str = "") -> str:
    """A table cell: 4 significant digits, ``yes``/``no`` for bools, ``inf`` for a
    never-settled settling time (``key`` in ``settling_time*``), ``—`` for other ``None``."""
    if value is None:
        return "inf" if key in _SETTLING_KEYS else "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value:  # NaN should never reach here, but never print it silently
            return "nan"
        return f"{value:.4g}"
    return str(value)


def _md_row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = [_md_row(header), _md_row(["---"] * len(header))]
    lines += [_md_row(r) for r in rows]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- JSON

def summary_dict(scenario_name: str, seed: int | None, runs: Sequence[Mapping]) -> dict:
    """``{"scenario": name, "seed": seed, "runs": [run entry, ...]}`` as plain JSON values."""
    return {
        "scenario": scenario_name,
        "seed": None if seed is None else int(seed),
        "runs": [to_jsonable(r) for r in runs],
    }


def summary_json(summary: Mapping) -> str:
    """The summary as JSON text (indent 2). Raises ``ValueError`` if a NaN slipped through."""
    return json.dumps(to_jsonable(summary), indent=2, allow_nan=False, ensure_ascii=False) + "\n"


def write_summary(
    path: str | os.PathLike, scenario_name: str | Mapping,
    seed: int | None = None, runs: Sequence[Mapping] | None = None,
) -> Path:
    """Write the JSON summary atomically (temp file + rename) and return its path.

    Call either as ``write_summary(path, scenario_name, seed, runs)`` or with a ready
    summary, ``write_summary(path, summary_dict(...))``.
    """
    if isinstance(scenario_name, Mapping):
        summary = scenario_name
    else:
        summary = summary_dict(scenario_name, seed, runs or [])
    return atomic_write(path, summary_json(summary))


# ----------------------------------------------------------------------------- tables

def markdown_table(run_entry: Mapping) -> str:
    """One run in the layout of the paper's Tables 2 and 3, plus our extra columns.

    Rows ``x_e`` … ``ψ_e``; columns Overshoot, Peak time, Settling time (0.05 criteria),
    RMS (the true RMS), e_f, then √(2 ISE), IAE, envelope inside, min envelope margin.
    """
    cols = PAPER_COLUMNS + EXTRA_COLUMNS
    header = ["Tracking error", *(h for h, _ in cols)]
    metrics = run_entry.get("metrics", {})
    rows = []
    for dof in DOF_NAMES:
        m = metrics.get(dof, {})
        rows.append([ROW_LABELS[dof], *(format_value(m.get(k), k) for _, k in cols)])
    return _md_table(header, rows)


def _run_title(run: Mapping) -> str:
    label = run.get("controller", "?")
    name = run.get("controller_name")
    title = f"{label} ({name})" if name and name != label else str(label)
    status = run.get("status", "?")
    reason = run.get("reason") or ""
    return f"{title} — status: {status}" + (f" ({reason})" if reason else "")


def _run_facts(run: Mapping) -> str:
    sat = run.get("saturation_fraction") or {}
    mac = run.get("max_abs_command") or {}
    facts = [
        f"steps: {format_value(run.get('steps'))}",
        f"final time: {format_value(run.get('time_final'))} s",
        f"wall time: {format_value(run.get('wall_time_s'))} s",
        f"saturated (any actuator): {format_value(_pct(sat.get('any')))} % of steps",
        f"max |τ_cmd|: {format_value(mac.get('overall'))}",
        f"control energy ∫‖u‖²dt: {format_value(run.get('control_energy'))}",
    ]
    if run.get("final_window_complete") is False:
        facts.append("run shorter than the e_f window: e_f uses the whole run")
    facts.extend(run.get("notes") or [])
    return "; ".join(facts) + "."


def _pct(x: float | None) -> float | None:
    return None if x is None else 100.0 * x


def comparison_table(summary: Mapping, key: str = "e_f") -> str:
    """Side-by-side table of one metric: rows DOF, one column per run."""
    runs = summary.get("runs", [])
    header = ["Tracking error", *(str(r.get("controller", "?")) for r in runs)]
    rows = [
        [ROW_LABELS[dof], *(format_value(r.get("metrics", {}).get(dof, {}).get(key), key)
                            for r in runs)]
        for dof in DOF_NAMES
    ]
    return _md_table(header, rows)


def markdown_report(summary: Mapping) -> str:
    """Markdown report: one table per run, then e_f and settling-time comparisons."""
    parts = [f"# Scenario `{summary.get('scenario')}` (seed {summary.get('seed')})\n"]
    for run in summary.get("runs", []):
        parts.append(f"## {_run_title(run)}\n")
        parts.append(_run_facts(run) + "\n")
        parts.append(markdown_table(run))
    if summary.get("runs"):
        parts.append("## Final accuracy e_f (max |e| over the last 5 s), all runs\n")
        parts.append(comparison_table(summary, "e_f"))
        parts.append("## Settling time (0.05 criteria), all runs\n")
        parts.append(comparison_table(summary, "settling_time"))
    return "\n".join(parts)


def csv_table(summary: Mapping) -> str:
    """CSV with one row per run × DOF (full precision; empty cell = ``None``, except a
    never-settled settling time, written ``inf``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["scenario", "seed", "controller", "controller_name", "status", "dof",
                *CSV_METRICS, "overrides"])
    for run in summary.get("runs", []):
        metrics = run.get("metrics", {})
        for dof in DOF_NAMES:
            m = metrics.get(dof, {})
            cells = []
            for k in CSV_METRICS:
                v = m.get(k)
                if v is None:
                    cells.append("inf" if k in _SETTLING_KEYS else "")
                elif isinstance(v, bool):
                    cells.append("true" if v else "false")
                else:
                    cells.append(repr(v) if isinstance(v, float) else str(v))
            seed = run.get("seed", summary.get("seed"))  # a sweep's runs carry their own
            w.writerow([summary.get("scenario"), seed, run.get("controller"),
                        run.get("controller_name", ""), run.get("status"), dof, *cells,
                        ";".join(run.get("overrides", ()))])
    return buf.getvalue()


def write_table(path: str | os.PathLike, summary: Mapping) -> Path:
    """Write the tables atomically: CSV if ``path`` ends in ``.csv``, else Markdown."""
    path = Path(path)
    text = csv_table(summary) if path.suffix.lower() == ".csv" else markdown_report(summary)
    return atomic_write(path, text)


# ----------------------------------------------------------------------------- vs paper

def paper_table_for(controller_name: str | None) -> dict[str, dict[str, float | None]] | None:
    """The paper's table of a registered controller (``ppc_nn`` -> Table 2, ``nppofc`` ->
    Table 3), or ``None``."""
    return PAPER_TABLES.get(controller_name or "")


def paper_comparison_table(
    run_entry: Mapping, paper: Mapping[str, Mapping[str, float | None]] | None = None,
) -> str:
    """Our metrics of one run beside the paper's (Markdown).

    Parameters
    ----------
    run_entry : dict
        A run entry of :func:`auv_mj.run.metrics.run_metrics`.
    paper : dict, optional
        A paper table (:data:`PAPER_TABLE_2` or :data:`PAPER_TABLE_3`). Default: the table
        of ``run_entry["controller_name"]`` (then ``run_entry["controller"]``).

    Notes
    -----
    The paper's "RMS" column is set beside our ``rms_paper`` = √(2 ISE), the figure it
    matches (docs/paper.md, P21); our true RMS is shown as well.
    """
    if paper is None:
        paper = (paper_table_for(run_entry.get("controller_name"))
                 or paper_table_for(run_entry.get("controller")))
    if paper is None:
        raise ValueError(
            f"no paper table for controller {run_entry.get('controller_name')!r}; "
            "pass paper=PAPER_TABLE_2 or PAPER_TABLE_3"
        )
    header = [
        "Tracking error", "Overshoot (ours)", "Overshoot (paper)", "Peak time (ours)",
        "Peak time (paper)", "Settling time 0.05 (ours)", "Settling time 0.05 (paper)",
        "RMS true (ours)", "√(2 ISE) (ours)", "RMS (paper)", "e_f (ours)", "e_f (paper)",
    ]
    metrics = run_entry.get("metrics", {})
    rows = []
    for dof in DOF_NAMES:
        m, p = metrics.get(dof, {}), paper.get(dof, {})
        rows.append([
            ROW_LABELS[dof],
            format_value(m.get("overshoot")), format_value(p.get("overshoot")),
            format_value(m.get("peak_time")), format_value(p.get("peak_time")),
            format_value(m.get("settling_time"), "settling_time"),
            format_value(p.get("settling_time"), "settling_time"),
            format_value(m.get("rms")), format_value(m.get("rms_paper")),
            format_value(p.get("rms")),
            format_value(m.get("e_f")), format_value(p.get("e_f")),
        ])
    return _md_table(header, rows)
