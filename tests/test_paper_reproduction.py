"""The paper's claims of Section 4, checked on the MuJoCo plant over the full 60 s runs.

These are the slowest tests of the suite (~20 s): they run exactly what
``auv-mj compare scenarios/paper_nominal.yaml`` and ``scenarios/paper_td3.yaml`` run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from auv_mj.metrics import run_metrics
from auv_mj.scenario import load_scenario
from auv_mj.simulation import prepare, simulate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
POSITIONS, ANGLES = ("x", "y", "z"), ("phi", "theta", "psi")


def run_all(name: str, labels: tuple[str, ...]) -> dict[str, dict]:
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    tables = sc.reference_table()
    out = {}
    for i, entry in enumerate(sc.controllers):
        if entry.label not in labels:
            continue
        run = prepare(sc, entry, i, tables)
        result = simulate(sc, run)
        assert all(np.isfinite(v).all() for v in result.arrays.trimmed().values())
        out[entry.label] = run_metrics(result, sc.performance_spec(), run.plant.vehicle.u_min,
                                       run.plant.vehicle.u_max)
    return out


@pytest.fixture(scope="module")
def nominal() -> dict[str, dict]:
    return run_all("paper_nominal", ("ppc_nn", "nppofc"))


def test_nominal_ppc_nn_stays_inside_every_envelope_with_the_paper_accuracy(nominal):
    ppc = nominal["ppc_nn"]
    assert ppc["status"] == "ok" and ppc["steps"] == 60_000
    for dof, m in ppc["metrics"].items():
        assert m["envelope_inside"], dof
        assert m["e_f"] <= (0.03 if dof in POSITIONS else 0.01), (dof, m["e_f"])
    assert ppc["measured_envelope"]["first_violation"] is None  # the guard never acted


def test_nominal_ppc_nn_beats_nppofc_final_accuracy_on_every_dof(nominal):
    assert nominal["nppofc"]["status"] == "ok"
    for dof in POSITIONS + ANGLES:
        assert nominal["ppc_nn"]["metrics"][dof]["e_f"] < nominal["nppofc"]["metrics"][dof]["e_f"]


def test_nominal_matches_the_papers_peaks_and_settling_times(nominal):
    # Table 2: peak |e| (the paper's "overshoot") and settling times (0.05 criteria)
    m = nominal["ppc_nn"]["metrics"]
    assert m["x"]["overshoot"] == pytest.approx(9.0) and m["x"]["peak_time"] == 0.0
    assert m["theta"]["overshoot"] == pytest.approx(0.24, abs=0.03)
    assert m["psi"]["overshoot"] == pytest.approx(0.79, abs=0.03)
    for dof, paper in (("x", 31.0), ("y", 31.96), ("phi", 5.11), ("theta", 5.02)):
        assert m[dof]["settling_time"] == pytest.approx(paper, rel=0.1), dof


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
