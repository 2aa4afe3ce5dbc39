"""The paper's claims of Section 4, checked on the MuJoCo plant over the full 60 s runs.

They run exactly what ``auv-mj compare scenarios/paper_nominal.yaml`` and
``scenarios/paper_td3.yaml`` run, and the fbl model-mismatch scenario: five 60 s runs.

The figures are checked against docs/paper.md, section 9, which this module parses: its
two side-by-side tables (ours and the paper's Tables 2 and 3), its tolerances and its list
of known deviations, each with the item of docs/paper.md that explains it. One place holds
them; the test fails when a figure of ours moves beyond its tolerance, when a figure of the
paper is missed and not listed, and when a listed deviation has gone away.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from auv_mj.outputs.report import PAPER_TABLES
from auv_mj.run.loop import prepare, simulate
from auv_mj.run.metrics import run_metrics
from auv_mj.run.task import performance_spec, reference_table
from auv_mj.scenario.loader import load_scenario

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
PAPER_MD = REPO / "docs" / "paper.md"
POSITIONS, ANGLES = ("x", "y", "z"), ("phi", "theta", "psi")
CONTROLLERS = {"ppc_nn": "2", "nppofc": "3"}  # controller -> the paper's table
DOF_LABELS = {"x_e": "x", "y_e": "y", "z_e": "z", "φ_e": "phi", "θ_e": "theta", "ψ_e": "psi"}
#: figure (docs/paper.md) -> (metric key, column of ours, column of the paper or None)
FIGURES = {
    "Overshoot": ("overshoot", "Overshoot (ours)", "Overshoot (paper)"),
    "Peak time": ("peak_time", "Peak time (ours)", "Peak time (paper)"),
    "Settling time 0.05": ("settling_time", "Settling time 0.05 (ours)", "Settling time 0.05 (paper)"),
    "√(2 ISE)": ("rms_paper", "√(2 ISE) (ours)", "RMS (paper)"),
    "RMS true": ("rms", "RMS true (ours)", None),
    "e_f": ("e_f", "e_f (ours)", "e_f (paper)"),
}


# -- docs/paper.md, section 9 ---------------------------------------------------------------

def markdown_tables(text: str) -> list[tuple[str, list[dict[str, str]]]]:
    """Every table of ``text``: (the last non-blank line before it, rows as {header: cell})."""
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and set(lines[i + 1]) <= set("|- "):
            caption = next((ln for ln in reversed(lines[:i]) if ln.strip()), "")
            header = [c.strip() for c in lines[i].strip().strip("|").split("|")]
            rows, i = [], i + 2
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
                assert len(cells) == len(header), lines[i]
                rows.append(dict(zip(header, cells, strict=True)))
                i += 1
            out.append((caption, rows))
        else:
            i += 1
    return out


def number(cell: str) -> float:
    """A figure of a table: ``inf`` is a run that never settles."""
    return math.inf if cell == "inf" else float(cell)


def tolerance(cell: str) -> tuple[float, float] | None:
    """``"0.1 s + 10 %"`` -> (0.1, 0.10): an absolute and a relative part; ``—`` -> None."""
    if cell == "—":
        return None
    absolute = sum(float(m) for m in re.findall(r"([\d.]+) s\b", cell))
    relative = sum(float(m) / 100 for m in re.findall(r"([\d.]+) %", cell))
    assert absolute or relative, cell
    return absolute, relative


def within(value: float, target: float, tol: tuple[float, float]) -> bool:
    if math.isinf(target):
        return math.isinf(value)
    return math.isfinite(value) and abs(value - target) <= tol[0] + tol[1] * abs(target)


def section_9() -> dict:
    """The tables of docs/paper.md, section 9: ``tables[controller][dof]`` (row cells),
    ``tolerances[figure]`` = (against the paper, against this page) and ``deviations``
    {(controller, dof, figure): row}."""
    text = PAPER_MD.read_text(encoding="utf-8")
    tables, tolerances, deviations = {}, {}, {}
    for caption, rows in markdown_tables(text[text.index("\n## 9. "):]):
        label = caption.split(" ", 1)[0].strip("`")
        if label in CONTROLLERS:
            assert f"paper: Table {CONTROLLERS[label]}" in caption, caption
            tables[label] = {DOF_LABELS[r["Tracking error"]]: r for r in rows}
        elif "Against the paper" in rows[0]:
            tolerances = {r["Figure"]: (tolerance(r["Against the paper"]),
                                        tolerance(r["Against this page"])) for r in rows}
        elif "Items" in rows[0]:
            for r in rows:
                key = (r["Controller"].strip("`"), DOF_LABELS[r["DOF"]], r["Figure"])
                assert key not in deviations, f"{key} listed twice"
                deviations[key] = r
    assert set(tables) == set(CONTROLLERS) and set(tolerances) == set(FIGURES)
    return {"tables": tables, "tolerances": tolerances, "deviations": deviations, "text": text}


DOC = section_9()


def test_every_listed_deviation_is_a_cell_of_the_tables_with_an_item_that_exists():
    items = set(re.findall(r"\*\*([PD]\d+)\.", DOC["text"]))
    assert {"P1", "P27", "D1", "D8"} <= items
    assert DOC["deviations"], "the list of known deviations is empty"
    for (controller, _, figure), row in DOC["deviations"].items():
        assert controller in CONTROLLERS and row["Table"] == CONTROLLERS[controller], row
        assert figure in FIGURES and FIGURES[figure][2] is not None, row  # the paper has it
        named = [i.strip() for i in row["Items"].split(",")]
        assert named and set(named) <= items, row
        assert row["Note"], row


def test_the_paper_columns_of_docs_paper_md_are_the_tables_the_reports_print():
    """Two transcriptions of the paper's Tables 2 and 3 (docs/paper.md and
    auv_mj.outputs.report.PAPER_TABLES, whose settling "inf" is None) agree figure by figure."""
    for controller, rows in DOC["tables"].items():
        printed = PAPER_TABLES[controller]
        for dof, row in rows.items():
            for figure, (key, _, column) in FIGURES.items():
                if column is None:
                    continue
                value = printed[dof]["rms" if key == "rms_paper" else key]
                expected = math.inf if value is None else value
                assert number(row[column]) == pytest.approx(expected, rel=1e-12), (controller, dof, figure)


def test_the_e_f_summary_of_section_7_is_the_e_f_of_section_9():
    text = DOC["text"]
    section_7 = text[text.index("\n## 7. "):text.index("\n## 8. ")]
    (_, rows), = [t for t in markdown_tables(section_7) if t[1] and "e_f" in t[1][0]]
    sources = {"`ppc_nn` (ours)": ("ppc_nn", "e_f (ours)"), "paper, Table 2": ("ppc_nn", "e_f (paper)"),
               "`nppofc` (ours)": ("nppofc", "e_f (ours)"), "paper, Table 3": ("nppofc", "e_f (paper)")}
    assert {r["e_f"] for r in rows} == set(sources)
    for r in rows:
        controller, column = sources[r["e_f"]]
        for label, dof in DOF_LABELS.items():  # section 7 heads its columns x ... ψ
            cell = r[label.removesuffix("_e")]
            digits = len(cell.lower().split("e")[0].replace(".", "").lstrip("0"))
            full = number(DOC["tables"][controller][dof][column])
            assert float(cell) == float(f"{full:.{digits}g}"), (r["e_f"], label, cell, full)


# -- the runs -------------------------------------------------------------------------------

def run_all(name: str, labels: tuple[str, ...]) -> dict[str, dict]:
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    tables = reference_table(sc)
    out = {}
    for i, entry in enumerate(sc.controllers):
        if entry.label not in labels:
            continue
        run = prepare(sc, entry, i, tables)
        result = simulate(sc, run)
        assert all(np.isfinite(v).all() for v in result.arrays.trimmed().values())
        out[entry.label] = run_metrics(result, performance_spec(sc), run.plant.vehicle.u_min,
                                       run.plant.vehicle.u_max)
    return out


@pytest.fixture(scope="module")
def nominal() -> dict[str, dict]:
    return run_all("paper_nominal", ("ppc_nn", "nppofc"))


def measured(nominal, controller: str, dof: str, key: str) -> float:
    value = nominal[controller]["metrics"][dof][key]
    return math.inf if value is None else float(value)


def test_nominal_ppc_nn_stays_inside_every_envelope_and_its_guard_never_acts(nominal):
    ppc = nominal["ppc_nn"]
    assert ppc["status"] == "ok" and ppc["steps"] == 60_000
    for dof, m in ppc["metrics"].items():
        assert m["envelope_inside"], dof
    assert ppc["measured_envelope"]["first_violation"] is None  # the guard never acted


def test_nominal_ppc_nn_beats_nppofc_final_accuracy_on_every_dof(nominal):
    assert nominal["nppofc"]["status"] == "ok"
    for dof in POSITIONS + ANGLES:
        assert nominal["ppc_nn"]["metrics"][dof]["e_f"] < nominal["nppofc"]["metrics"][dof]["e_f"]


def test_nominal_runs_reproduce_every_figure_of_ours_in_docs_paper_md(nominal):
    """Section 9's columns "(ours)", within the tolerances "against this page"."""
    moved = []
    for controller, rows in DOC["tables"].items():
        for dof, row in rows.items():
            for figure, (key, ours, _) in FIGURES.items():
                value, printed = measured(nominal, controller, dof, key), number(row[ours])
                if not within(value, printed, DOC["tolerances"][figure][1]):
                    moved.append(f"{controller} {dof} {figure}: measured {value:.4g}, "
                                 f"docs/paper.md prints {printed:.4g}")
    assert not moved, "\n".join(moved)


def test_nominal_runs_match_the_papers_tables_but_for_the_listed_deviations(nominal):
    """Every figure of Tables 2 and 3 (peaks, peak times, settling times, "RMS" against
    sqrt(2 ISE), e_f), within the tolerances "against the paper", unless docs/paper.md lists
    it as a known deviation; a listed one must still miss the paper."""
    new, gone = [], []
    for controller, rows in DOC["tables"].items():
        for dof, row in rows.items():
            for figure, (key, _, column) in FIGURES.items():
                if column is None:
                    continue
                value, paper = measured(nominal, controller, dof, key), number(row[column])
                matches = within(value, paper, DOC["tolerances"][figure][0])
                listed = (controller, dof, figure) in DOC["deviations"]
                if not matches and not listed:
                    new.append(f"{controller} {dof} {figure}: {value:.4g} against the paper's {paper:.4g}")
                if matches and listed:
                    gone.append(f"{controller} {dof} {figure}: {value:.4g} now matches {paper:.4g}")
    assert not new, "deviations not listed in docs/paper.md:\n" + "\n".join(new)
    assert not gone, "listed deviations that went away:\n" + "\n".join(gone)


def test_td3_leaves_ppc_nn_inside_every_envelope():
    ppc = run_all("paper_td3", ("ppc_nn",))["ppc_nn"]
    assert ppc["status"] == "ok"
    assert all(m["envelope_inside"] for m in ppc["metrics"].values())


@pytest.fixture(scope="module")
def fbl_runs() -> dict[str, dict]:
    """fbl told the exact model and told a model 30 % off, on the nominal task (60 s)."""
    return run_all("fbl_model_mismatch", ("fbl", "fbl_mismatch30"))


def test_fbl_with_the_exact_model_is_at_least_as_accurate_as_ppc_nn_on_every_dof(
        nominal, fbl_runs):
    """What knowing the model is worth: e_f of fbl <= e_f of ppc_nn, DOF by DOF."""
    exact = fbl_runs["fbl"]
    assert exact["status"] == "ok" and exact["steps"] == 60_000
    for dof in POSITIONS + ANGLES:
        assert exact["metrics"][dof]["e_f"] <= nominal["ppc_nn"]["metrics"][dof]["e_f"], dof


def test_fbl_final_error_grows_with_a_30_percent_model_mismatch(fbl_runs):
    """The worst position and the worst angle e_f both grow (x, z and every angle do; y
    alone ends a little lower: its last-5 s window meets the slow disturbance terms in
    another phase)."""
    exact, off = fbl_runs["fbl"], fbl_runs["fbl_mismatch30"]
    assert off["status"] == "ok"
    for group in (POSITIONS, ANGLES):
        worst = [max(run["metrics"][d]["e_f"] for d in group) for run in (exact, off)]
        assert worst[1] > worst[0], (group, worst)
