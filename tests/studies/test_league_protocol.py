"""The league's protocol: one criterion, equal tuning, randomised paired seeds, ties.

A tiny league of its own (the paper's vehicle, 8 s runs from a randomised offset start)
runs end to end: a tuned PID and an identical copy of it, two identical PIDs written in
the file, and an open loop.
Its outputs are checked against independent computations: the criterion rebuilt by hand
from each run's own figures, the comparisons against scipy.stats as the oracle, the
identical entrants in one group, the open loop separated from the PIDs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as st

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from auv_mj.run.metrics import thrust_variation
from auv_mj.studies.criteria import FAILURE_COST, Criterion

TASK = """\
name: tiny
description: the paper's vehicle from a randomised offset start
vehicle:
  model: elhaki2020
  actuators: {limits: [-80, 80], gain: 1.0}
  hydrodynamics: {mass_matrix: [25, 17.5, 30, 22.5, 22.5, 15]}
simulation: {duration: 8.0, dt: 0.002, control_period: 0.002, seed: 0}
initial:
  pose: [0.5, 0.5, 0.5, 0, 0, 0.2]
reference: {type: constant, pose: [0, 0, 0, 0, 0, 0]}
performance:
  eta0: [2, 2, 2, 1, 1, 1]
  eta_inf: [0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
  rate: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
  alpha: [1, 1, 1, 1, 1, 1]
  beta: [1, 1, 1, 1, 1, 1]
randomize:
  initial.pose.0: {offset: [-0.3, 0.3]}
  vehicle.hydrodynamics.mass_matrix.0: {scale: [0.85, 1.15]}
controllers:
  - name: pid
    label: pid_tuned
    params: {kp: [50, 40, 60, 50, 50, 35], ki: [1, 1, 1, 1, 1, 1], kd: [45, 25, 55, 40, 45, 25],
             o: 0.02, observer_init: measurement}
    tune: {space: ["params.kp=[0.5, 2, log, scale]"]}
  - name: pid
    label: pid_tuned_copy
    params: {kp: [50, 40, 60, 50, 50, 35], ki: [1, 1, 1, 1, 1, 1], kd: [45, 25, 55, 40, 45, 25],
             o: 0.02, observer_init: measurement}
    tune: {space: ["params.kp=[0.5, 2, log, scale]"]}
  - name: pid
    label: pid_a
    params: {kp: [50, 40, 60, 50, 50, 35], ki: [1, 1, 1, 1, 1, 1], kd: [45, 25, 55, 40, 45, 25],
             o: 0.02, observer_init: measurement}
  - name: pid
    label: pid_b
    params: {kp: [50, 40, 60, 50, 50, 35], ki: [1, 1, 1, 1, 1, 1], kd: [45, 25, 55, 40, 45, 25],
             o: 0.02, observer_init: measurement}
    information: "model: none (a copy of pid_a)"
  - name: openloop
"""
SEEDS = list(range(6))


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def tiny_league(tmp_path_factory) -> tuple[Path, Path, dict]:
    root = tmp_path_factory.mktemp("league")
    tasks = root / "tasks"
    tasks.mkdir()
    (tasks / "tiny.yaml").write_text(TASK)
    out = root / "out"
    rc = main(["league", str(tasks), "--seeds", "0:6", "--tune-seeds", "100", "--tune-trials",
               "2", "--jobs", "2", "--out", str(out), "--quiet"])
    assert rc == EXIT_OK
    return tasks, out, json.loads((out / "league.json").read_text())


def test_the_protocol_is_written_with_the_keys_tools_read(tiny_league):
    _, out, data = tiny_league
    p = data["protocol"]
    assert p["tuning_seeds"] == [100] and p["evaluation_seeds"] == SEEDS
    assert p["trials"] == 2 and p["horizon_s"] == 8.0 and p["alpha"] == 0.05
    assert p["primary"] == "cost" and "t-test" in p["test"]
    assert p["objective"]["criterion"] == "cost"
    assert set(p["randomize"]["tiny"]) == {"initial.pose.0", "vehicle.hydrodynamics.mass_matrix.0"}
    tuning, copy = data["tuning"]
    assert tuning["controller"] == "pid_tuned" and tuning["task"] == "tiny"
    # an identical entry under another label is the same entrant: one tuning, shared
    assert copy["controller"] == "pid_tuned_copy" and copy["same_as"] == "pid_tuned"
    assert copy["best_params"] == tuning["best_params"]
    assert tuning["trials"] == 2 and len(tuning["history"]) == 2
    assert tuning["best_value"] == min(tuning["history"]) == tuning["history"][-1]
    assert set(tuning["best_params"]) == {"kp_scale"}
    for row in data["tasks"][0]["table"]:
        assert row["rank_group"] and row["information"]
    assert {r["controller"] for r in data["ranking"]} == {"pid_tuned", "pid_tuned_copy", "pid_a",
                                                         "pid_b", "openloop"}
    for r in data["ranking"]:
        assert r["rank_group"] and r["information"]
    info = {r["controller"]: r["information"] for r in data["ranking"]}
    assert info["pid_b"] == "model: none (a copy of pid_a)" and info["openloop"] == "model: none"
    for name in ("league.md", "league.csv", "league.png", "league_pareto.png",
                 "league_tuning.png"):
        assert (out / name).stat().st_size > 100, name


def test_every_entrant_meets_the_same_randomised_instance_per_seed(tiny_league):
    _, _, data = tiny_league
    runs = data["tasks"][0]["runs"]
    assert len(runs) == 5 * len(SEEDS)
    by_seed: dict[int, list[dict]] = {}
    for r in runs:
        by_seed.setdefault(r["seed"], []).append(r["randomized"])
    for seed, draws in by_seed.items():
        assert all(d == draws[0] for d in draws), seed
    assert len({json.dumps(d[0], sort_keys=True) for d in by_seed.values()}) == len(SEEDS)
    x0 = [d[0]["initial.pose.0"] for d in by_seed.values()]
    assert all(0.2 <= x <= 0.8 for x in x0)  # 0.5 + [-0.3, 0.3)


def test_the_criterion_is_rebuilt_by_hand_from_each_run(tiny_league):
    _, _, data = tiny_league
    task = data["tasks"][0]
    eta_inf = 0.05
    for row in task["table"]:
        runs = sorted((r for r in task["runs"] if r["controller"] == row["controller"]),
                      key=lambda r: r["seed"])
        by_hand = []
        for r in runs:
            m = r["metrics"]
            accuracy = np.mean([m[d]["e_f"] / eta_inf for d in m])
            effort = r["thrust_variation"]["mean_normalised"]
            exits = np.mean([not m[d]["envelope_inside"] for d in m])
            by_hand.append(accuracy + 1.0 * effort + 1.0 * exits)
        np.testing.assert_allclose(row["criterion_by_seed"], by_hand, rtol=1e-12)
        mean = np.mean(by_hand)
        low, high = st.t.interval(0.95, len(by_hand) - 1, loc=mean, scale=st.sem(by_hand))
        assert row["criterion"]["mean"] == pytest.approx(mean, rel=1e-12)
        assert (row["criterion"]["low"], row["criterion"]["high"]) == pytest.approx(
            (low, high), rel=1e-9)


def test_comparisons_are_paired_t_tests_holm_corrected(tiny_league):
    _, _, data = tiny_league
    task = data["tasks"][0]
    logs = {r["controller"]: np.log10(r["criterion_by_seed"]) for r in task["table"]}
    comps = [c for c in data["comparisons"] if c["task"] == "tiny"]
    assert len(comps) == 10  # every pair of five entrants
    raw = []
    for c in comps:
        assert c["metric"] == "log10_cost"
        d = logs[c["a"]] - logs[c["b"]]
        assert c["mean_difference"] == pytest.approx(d.mean(), rel=1e-12, abs=1e-15)
        if np.all(d == d[0]):
            continue  # identical entrants: no spread, p = 1 by definition
        ref = st.ttest_rel(logs[c["a"]], logs[c["b"]])
        ci = ref.confidence_interval(0.95)
        assert c["p_value_raw"] == pytest.approx(ref.pvalue, rel=1e-9)
        assert (c["ci_low"], c["ci_high"]) == pytest.approx((ci.low, ci.high), rel=1e-9)
        raw.append((c["p_value_raw"], c["p_value"]))
    # Holm: the smallest raw p times the number of pairs
    m = len(comps)
    smallest = min(raw)
    assert smallest[1] == pytest.approx(min(1.0, m * smallest[0]), rel=1e-12)
    for c in comps:
        assert c["significant"] == (c["p_value"] < 0.05)


def test_identical_entrants_share_a_group_and_the_open_loop_is_separated(tiny_league):
    _, _, data = tiny_league
    rows = {r["controller"]: r for r in data["tasks"][0]["table"]}
    assert rows["pid_a"]["criterion_by_seed"] == rows["pid_b"]["criterion_by_seed"]
    assert rows["pid_a"]["rank_group"] == rows["pid_b"]["rank_group"]
    pair = next(c for c in data["comparisons"] if {c["a"], c["b"]} == {"pid_a", "pid_b"}
                and c["task"] == "tiny")
    assert pair["p_value"] == 1.0 and not pair["significant"]
    assert rows["pid_tuned"]["rank_group"] == rows["pid_tuned_copy"]["rank_group"]
    assert rows["openloop"]["rank_group"] == "5"  # clearly worse than every PID
    ranking = {r["controller"]: r for r in data["ranking"]}
    assert ranking["pid_a"]["rank_group"] == ranking["pid_b"]["rank_group"]
    assert ranking["pid_tuned"]["rank_group"] == ranking["pid_tuned_copy"]["rank_group"]
    assert ranking["openloop"]["place"] == 5


def test_a_rerun_reuses_the_tuning_and_resume_reuses_the_runs(tiny_league, capsys):
    tasks, out, data = tiny_league
    record = out / "tuning" / "tiny" / "pid_tuned.json"
    before = record.stat().st_mtime_ns
    rc, text, err = cli(capsys, "league", tasks, "--seeds", "0:6", "--tune-seeds", "100",
                        "--tune-trials", "2", "--jobs", "2", "--out", out, "--resume")
    assert rc == EXIT_OK, err
    assert "tuned pid_tuned on tiny (cached)" in text
    assert record.stat().st_mtime_ns == before
    again = json.loads((out / "league.json").read_text())
    assert again["tasks"][0]["table"] == data["tasks"][0]["table"]
    assert again["tuning"] == data["tuning"]


@pytest.mark.parametrize("flags, key", [
    (["--seeds", "0:3", "--tune-seeds", "2:4"], "--tune-seeds"),
    (["--tune-trials", "-1"], "--tune-trials"),
    (["--alpha", "1.5"], "--alpha"),
    (["--tune-seeds", "x"], "--tune-seeds"),
])
def test_bad_protocol_flags_exit_2_naming_the_flag(tmp_path, capsys, flags, key):
    (tmp_path / "t.yaml").write_text(TASK)
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "league", tmp_path, "--out", out, *flags)
    assert rc == EXIT_BAD_INPUT and key in err and "Traceback" not in err
    assert not out.exists()


def test_a_bad_search_space_is_named_before_anything_runs(tmp_path, capsys):
    (tmp_path / "t.yaml").write_text(TASK.replace('"params.kp=[0.5, 2, log, scale]"',
                                                  '"params.kp=[0.5, 2, log, scale]", '
                                                  '"params.o=[-1, 0.02]"'))
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "league", tmp_path, "--out", out, "--tune-trials", "2")
    assert rc == EXIT_BAD_INPUT and "controllers.0.tune.space" in err, err
    assert not out.exists()


# ----------------------------------------------------------------------------- the parts

def _entry(e_f: dict[str, float], tv: float, inside: dict[str, bool] | None = None,
           status: str = "ok", pitch_actuated: bool = True) -> dict:
    inside = inside or {}
    metrics = {d: {"e_f": v, "envelope_inside": inside.get(d, True)} for d, v in e_f.items()}
    sat = {"surge": 0.0, "sway": 0.0, "heave": 0.0, "roll": 0.0,
           "pitch": 0.0 if pitch_actuated else None, "yaw": 0.0, "any": 0.0}
    return {"status": status, "metrics": metrics, "saturation_fraction": sat,
            "thrust_variation": {"mean_normalised": tv}}


DOFS = ("x", "y", "z", "phi", "theta", "psi")


def test_the_cost_weighs_accuracy_effort_and_exits_as_documented():
    eta = (0.1, 0.1, 0.2, 0.05, 0.05, 0.05)
    c = Criterion(eta_inf=eta)
    e_f = dict(zip(DOFS, (0.1, 0.2, 0.2, 0.05, 0.1, 0.025), strict=True))
    entry = _entry(e_f, tv=0.5, inside={"theta": False})
    accuracy = (1 + 2 + 1 + 1 + 2 + 0.5) / 6
    assert c.value(entry) == pytest.approx(accuracy + 0.5 + 1 / 6, rel=1e-14)
    assert Criterion(eta_inf=eta, primary="accuracy").value(entry) == pytest.approx(accuracy)
    assert Criterion(eta_inf=eta, effort_weight=0).value(entry) == pytest.approx(accuracy + 1 / 6)
    # un-actuated pitch (the standard BlueROV2): left out of every term
    no_pitch = _entry(e_f, tv=0.5, inside={"theta": False}, pitch_actuated=False)
    assert c.value(no_pitch) == pytest.approx((1 + 2 + 1 + 1 + 0.5) / 5 + 0.5, rel=1e-14)
    assert c.value(_entry(e_f, 0.5, status="diverged")) == FAILURE_COST
    assert c.run_value(entry) == (pytest.approx(c.value(entry)), "outside_envelope")
    with pytest.raises(ValueError, match="criterion"):
        Criterion(eta_inf=eta, primary="speed")


def test_thrust_variation_is_the_sum_of_absolute_steps_per_second_over_the_last_third():
    rng = np.random.default_rng(3)
    t = np.arange(301) * 0.01  # 3 s
    u = rng.normal(size=(301, 2)).cumsum(axis=0)
    lo, hi = np.array([-10.0, -4.0]), np.array([10.0, 6.0])
    got = thrust_variation(t, u, lo, hi)
    start = 3.0 - 1.0  # the last third
    k0 = next(k for k in range(301) if t[k] >= start - 1e-9)
    by_hand = []
    for i in range(2):
        total = 0.0
        for k in range(k0, 300):
            total += abs(u[k + 1, i] - u[k, i])
        by_hand.append(total / (t[-1] - t[k0]))
    np.testing.assert_allclose(got["per_actuator"], by_hand, rtol=1e-12)
    assert got["window_s"] == pytest.approx(1.0)
    assert got["mean_normalised"] == pytest.approx((by_hand[0] / 20 + by_hand[1] / 10) / 2)
    # a thruster sweeping its range back and forth once a second: 2 ranges per second
    t2 = np.arange(3001) * 0.001
    sweep = 10 * np.abs(((t2 % 1.0) * 2) - 1) * 2 - 10  # triangle -10..10, period 1 s
    tv = thrust_variation(t2, sweep[:, None], np.array([-10.0]), np.array([10.0]))
    assert tv["mean_normalised"] == pytest.approx(2.0, rel=1e-3)
    assert thrust_variation(t[:1], u[:1], lo, hi)["mean"] is None
    bad = u.copy()
    bad[-1, 0] = math.nan
    assert thrust_variation(t, bad, lo, hi)["mean"] is None
