"""The league: every controller on every task of a directory, over seeds, with tables.

The end-to-end tests run CI-sized leagues of the shipped task files (as written, short
runs) and of a tiny task of their own (tuning, randomised seeds, identical entrants, an
open loop) and check the tables against numpy / scipy.stats over the runs they wrote.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from auv_mj.scenario.loader import load_scenario
from auv_mj.studies.league.judging import overall_ranking, run_scalars, task_table
from auv_mj.studies.league.tasks import seed_dependent

LEAGUE = Path(__file__).resolve().parents[2] / "scenarios" / "league"
NOMINAL, NOISE = "10_paper_nominal.yaml", "30_paper_noise.yaml"
LABELS = ["ppc_nn", "nppofc", "pid", "lcppc", "stsmc", "fbl", "fbl_mismatch30"]
#: The paper tasks also hold the paper's printed configuration, evaluated as written.
PAPER_LABELS = ["ppc_nn", "ppc_nn_paper", *LABELS[1:]]
#: The CI-sized league: 2 tasks x 1 seed x 0.2 s x these controllers (building a MuJoCo
#: vehicle costs about a second per run, so the full set would dominate the test time).
PICKED = ["ppc_nn", "lcppc", "stsmc", "fbl"]


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture()
def two_tasks(tmp_path) -> Path:
    d = tmp_path / "tasks"
    d.mkdir()
    for name in (NOMINAL, NOISE):
        shutil.copy(LEAGUE / name, d / name)
    return d


def test_every_league_task_lists_every_comparator_tuned_alike():
    for path in sorted(LEAGUE.glob("*.yaml")):
        sc = load_scenario(path)
        paper = sc.vehicle.model == "elhaki2020"
        learned = ["policy_cem"] if path.name == NOMINAL else []  # a trained policy, as written
        assert sc.controller_labels() == (PAPER_LABELS if paper else LABELS) + learned, path.name
        assert sc.simulation.duration == 60.0
        assert sc.randomize, path.name  # every task evaluates randomised instances
        spaces = {c.label: c.tune.space for c in sc.controllers if c.tune is not None}
        assert sorted(spaces) == sorted(LABELS), path.name  # all but the paper's printed one
        # the same observer for everyone: its constant searched over the same range, the
        # same initialisation
        assert {s[-1] for s in spaces.values()} == {"params.o=[0.001, 0.02, log]"}, path.name
        assert {c.params["observer_init"] for c in sc.controllers
                if c.tune is not None} == {"measurement"}, path.name
        assert all(c.information for c in sc.controllers), path.name


def test_seed_dependence_is_the_sensor_noise_a_random_current_or_randomize():
    assert seed_dependent(load_scenario(LEAGUE / NOISE, ["randomize=null"]))
    assert not seed_dependent(load_scenario(LEAGUE / NOMINAL, ["randomize=null"]))
    assert seed_dependent(load_scenario(LEAGUE / NOMINAL))
    assert not seed_dependent(load_scenario(LEAGUE / "60_paper_current.yaml",
                                            ["randomize=null"]))  # constant current
    assert seed_dependent(load_scenario(LEAGUE.parent / "bluerov2_current.yaml"))  # Gauss-Markov


def test_a_constant_current_task_gives_the_same_run_for_every_seed():
    """Why the current task runs once: two seeds, bit-identical figures (0.3 s, pid)."""
    from auv_mj.studies.sweep import SweepPoint, execute_run, plan_runs

    base = ["simulation.duration=0.3", "randomize=null"]
    entries = [execute_run(plan_runs(LEAGUE / "60_paper_current.yaml", base,
                                     [SweepPoint(0, seed)], [3])[0])["entry"] for seed in (0, 3)]
    assert entries[0]["metrics"] == entries[1]["metrics"]
    assert entries[0]["control_energy"] == entries[1]["control_energy"]


def test_a_short_two_task_league_regenerates_with_consistent_tables(two_tasks, tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "league", two_tasks, "--seeds", "0:2", "--duration", "0.2",
                     "--tune-trials", "0", "--controllers", ",".join(PICKED), "--jobs", "2",
                     "--out", out, "--quiet")
    assert rc == EXIT_OK, err
    data = json.loads((out / "league.json").read_text())
    tasks = {t["file"]: t for t in data["tasks"]}
    # both tasks are randomised, so both run every seed
    assert tasks[NOMINAL]["seeds"] == [0, 1] and tasks[NOISE]["seeds"] == [0, 1]
    assert len(tasks[NOMINAL]["runs"]) == 8 and len(tasks[NOISE]["runs"]) == 8
    assert {r["status"] for t in tasks.values() for r in t["runs"]} == {"ok"}
    # table = numpy over the runs' own per-DOF figures
    for label in PICKED:
        runs = [r for r in tasks[NOISE]["runs"] if r["controller"] == label]
        e_f_pos = [max(r["metrics"][d]["e_f"] for d in ("x", "y", "z")) for r in runs]
        iae_ang = [sum(r["metrics"][d]["iae"] for d in ("phi", "theta", "psi")) for r in runs]
        row = next(r for r in tasks[NOISE]["table"] if r["controller"] == label)
        assert len(e_f_pos) == 2 and e_f_pos[0] != e_f_pos[1]  # two randomised instances
        assert row["stats"]["e_f_pos"]["mean"] == pytest.approx(np.mean(e_f_pos), rel=1e-12)
        assert row["stats"]["e_f_pos"]["std"] == pytest.approx(np.std(e_f_pos, ddof=1),
                                                               rel=1e-12)
        assert row["stats"]["iae_ang"]["mean"] == pytest.approx(np.mean(iae_ang), rel=1e-12)
        assert row["runs"] == row["ok"] == 2
    # Markdown: the ranking and one table per task; CSV: one row per task x controller
    md = (out / "league.md").read_text()
    assert md.count("## Task `") == 2 and "## Overall ranking" in md
    rows = list(csv.DictReader((out / "league.csv").open()))
    assert len(rows) == 8 and {r["controller"] for r in rows} == set(PICKED)
    assert sorted(r["place"] for r in data["ranking"]) == list(range(1, 5))
    assert all(r["rank_group"] for r in data["ranking"])
    assert (out / "league.png").stat().st_size > 1000


@pytest.mark.parametrize("flags, key", [
    (["--seeds", "x"], "--seeds"),
    (["--controllers", "lqr"], "--controllers"),
    (["--set", "simulation.dt=fast"], "simulation.dt"),
    (["--jobs", "0"], "--jobs"),
])
def test_bad_league_input_is_reported_before_anything_runs(two_tasks, tmp_path, capsys, flags,
                                                           key):
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "league", two_tasks, "--duration", "0.1", "--out", out, *flags)
    assert rc == EXIT_BAD_INPUT
    assert key in err and "Traceback" not in err
    assert not out.exists()


def test_a_name_some_tasks_lack_selects_where_it_is_and_one_no_task_has_is_refused(tmp_path):
    from auv_mj.scenario.errors import ScenarioError
    from auv_mj.studies.league.tasks import plan_tasks

    d = tmp_path / "tasks"
    d.mkdir()
    for name in (NOMINAL, "40_bluerov2_heavy_helix.yaml"):
        shutil.copy(LEAGUE / name, d / name)
    base = ["simulation.duration=0.1"]
    planned = plan_tasks(d, [0], base, ["pid", "ppc_nn_paper"])  # the paper tasks only
    assert [task.labels for task, _ in planned] == [["ppc_nn_paper", "pid"], ["pid"]]
    assert [indices for _, indices in planned] == [[1, 3], [2]]  # in each file's order
    with pytest.raises(ScenarioError) as info:
        plan_tasks(d, [0], base, ["pid", "lqr", "ppc_nn_paper", "abc"])
    assert info.value.key == "--controllers"
    assert str(info.value).endswith("no task has a controller entry 'abc', 'lqr'")


def test_a_bad_task_file_is_named_and_nothing_is_written(two_tasks, tmp_path, capsys):
    text = (two_tasks / NOMINAL).read_text()
    assert "params: {k1: [1, 1, 1, 0.5, 0.5, 0.5]" in text
    (two_tasks / "20_bad.yaml").write_text(text.replace(
        "params: {k1: [1, 1, 1, 0.5, 0.5, 0.5]", "params: {k1: [1, 2]", 1))
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "league", two_tasks, "--jobs", "1", "--out", out)
    assert rc == EXIT_BAD_INPUT, err
    assert "20_bad.yaml" in err and "controllers.4.params.k1" in err
    assert not out.exists()
    rc, _, err = cli(capsys, "league", tmp_path / "nowhere", "--out", out)
    assert rc == EXIT_BAD_INPUT and not out.exists()


def _entry(label, status, e_f, energy=1.0):
    metrics = {d: {"e_f": e_f, "iae": 1.0, "envelope_inside": True}
               for d in ("x", "y", "z", "phi", "theta", "psi")}
    return {"controller": label, "status": status, "reason": "" if status == "ok" else "boom",
            "metrics": metrics, "control_energy": energy, "saturation_fraction": {"any": 0.5},
            "seed": 0}


def test_task_table_is_mean_std_and_interval_over_the_ok_runs():
    from scipy import stats as st

    runs = [_entry("a", "ok", v) for v in (0.1, 0.2, 0.6)] + [_entry("a", "diverged", 9.0)]
    row = task_table(runs, ["a"], ["a"])[0]
    assert (row["runs"], row["ok"]) == (4, 3)
    assert row["stats"]["e_f_pos"]["mean"] == pytest.approx(0.3)
    assert row["stats"]["e_f_pos"]["std"] == pytest.approx(np.std([0.1, 0.2, 0.6], ddof=1))
    low, high = st.t.interval(0.95, 2, loc=0.3, scale=st.sem([0.1, 0.2, 0.6]))
    assert row["stats"]["e_f_pos"]["low"] == pytest.approx(low, rel=1e-10)
    assert row["stats"]["e_f_pos"]["high"] == pytest.approx(high, rel=1e-10)
    wilson = st.binomtest(1, 4).proportion_ci(0.95, method="wilson")
    assert row["failed"]["share"] == 0.25
    assert (row["failed"]["low"], row["failed"]["high"]) == pytest.approx(
        (wilson.low, wilson.high), rel=1e-10)
    assert row["stats"]["iae_ang"]["mean"] == pytest.approx(3.0)
    assert [f["status"] for f in row["failures"]] == ["diverged"]


def test_ranking_puts_a_failed_controller_last_and_orders_by_final_error():
    runs = [_entry("a", "ok", 0.3), _entry("b", "ok", 0.1), _entry("c", "diverged", 0.01)]
    table = task_table(runs, ["a", "b", "c"], ["a", "b", "c"])
    assert [r["rank"] for r in table] == [2.0, 1.0, 3.0]
    assert table[2]["failures"][0]["reason"] == "boom"
    assert run_scalars(runs[0])["saturation"] == 50.0

    class Task:
        pass

    t1, t2 = Task(), Task()
    t1.table = table
    t2.table = task_table([_entry("a", "ok", 0.05), _entry("b", "ok", 0.2),
                           _entry("c", "ok", 0.1)], ["a", "b", "c"], ["a", "b", "c"])
    ranking, comparisons = overall_ranking([t1, t2])
    assert comparisons == []  # no criterion: the order of the final errors
    assert [r["controller"] for r in ranking] == ["a", "b", "c"]  # 1.5, 1.5 (energy tie), 2.5
    assert [r["tasks_ok"] for r in ranking] == [2, 2, 1]


# ------------------------------------------------------------- fbl's model of the BlueROV2s

MODELS = Path(__file__).resolve().parents[2] / "models"
BLUEROV2_TASKS = {"40_bluerov2_heavy_helix.yaml": "bluerov2_heavy/bluerov2_heavy.xml",
                  "50_bluerov2_station.yaml": "bluerov2/bluerov2.xml"}


def _numeric(root, name: str) -> np.ndarray | None:
    node = root.find(f"./custom/numeric[@name='{name}']")
    return None if node is None else np.array(node.get("data").split(), dtype=float)


def published_model(xml: Path) -> dict[str, np.ndarray]:
    """The nominal model fbl is told, rebuilt from the vehicle file's own numbers: the XML
    for mass, inertia, damping, added mass, volume and CB; MuJoCo itself (raw model, pure
    single-axis motion, mj_forward) as the oracle for its fluid model's axis drag and for
    the virtual masses it derives from the hull."""
    import xml.etree.ElementTree as ET

    import mujoco

    root = ET.parse(xml).getroot()
    inertial = root.find(".//body[@name='auv']/inertial")
    mass = float(inertial.get("mass"))
    inertia = np.array(inertial.get("diaginertia").split(), dtype=float)
    option = root.find("option")
    rho, g = float(option.get("density")), float(option.get("gravity").split()[2])
    model = mujoco.MjModel.from_xml_path(str(xml))
    added = _numeric(root, "added_mass")
    if added is None:  # MuJoCo's virtual masses and inertias of the fluid geom
        gid = int(np.flatnonzero(model.geom_fluid[:, 0] > 0)[0])
        added = model.geom_fluid[gid, 6:12] * model.opt.density
    drag = np.zeros(6)
    data = mujoco.MjData(model)
    for i in range(6):
        mujoco.mj_resetData(model, data)
        data.qvel[i] = 0.5
        mujoco.mj_forward(model, data)
        drag[i] = -data.qfrc_passive[i] / 0.25  # f = -d |v| v at v = 0.5
    custom_quadratic = _numeric(root, "quadratic_damping")
    if custom_quadratic is not None:
        drag += custom_quadratic
    cb = np.array(root.find(".//site[@name='cb']").get("pos").split(), dtype=float)
    righting = rho * g * float(_numeric(root, "displaced_volume")[0]) * -cb[2]  # B * BG
    return {"mass_matrix": np.concatenate([mass + added[:3], inertia + added[3:]]),
            "linear_damping": _numeric(root, "linear_damping"),
            "quadratic_damping": drag,
            "unmodeled": np.zeros(3),
            # fbl's g4 = -c1 sin(phi) cos(theta), g5 = -c2 sin(theta) (the paper's form): the
            # buoyancy righting moment -B BG [cos(theta) sin(phi), sin(theta)] is c = -B BG
            "restoring": np.array([-righting, -righting])}


@pytest.mark.parametrize("task, xml", sorted(BLUEROV2_TASKS.items()))
def test_fbl_is_told_the_published_model_of_the_bluerov2_vehicle(task, xml):
    truth = published_model(MODELS / xml)
    sc = load_scenario(LEAGUE / task)
    entries = {c.label: c.params for c in sc.controllers}
    for key, value in truth.items():
        np.testing.assert_allclose(entries["fbl"][key], value, rtol=1e-4, atol=1e-9,
                                   err_msg=f"{task}: fbl {key}")
        np.testing.assert_allclose(entries["fbl_mismatch30"][key], 0.7 * value, rtol=1e-4,
                                   atol=1e-9, err_msg=f"{task}: fbl_mismatch30 {key}")
    for key in ("kp", "kd", "o"):
        np.testing.assert_array_equal(entries["fbl_mismatch30"][key], entries["fbl"][key])


NEW_TASKS = ("40_bluerov2_heavy_helix.yaml", "50_bluerov2_station.yaml", "60_paper_current.yaml")


def test_every_new_task_runs_every_controller_to_ok(tmp_path, capsys):
    """The BlueROV2 and current tasks, every controller, 0.3 s each: all finish ``ok`` (the
    full 60 s league is `make league`; this is the CI-sized smoke run of the same files)."""
    d = tmp_path / "tasks"
    d.mkdir()
    for name in NEW_TASKS:
        shutil.copy(LEAGUE / name, d / name)
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "league", d, "--seeds", "0", "--duration", "0.3", "--jobs", "1",
                     "--tune-trials", "0", "--set", "randomize=null", "--out", out, "--quiet",
                     "--no-figure")
    data = json.loads((out / "league.json").read_text())
    runs = {t["file"]: [(r["controller"], r["status"]) for r in t["runs"]] for t in data["tasks"]}
    assert rc == EXIT_OK, (err, runs)
    assert sorted(runs) == sorted(NEW_TASKS)
    for name, got in runs.items():
        labels = PAPER_LABELS if "paper" in name else LABELS
        assert got == [(label, "ok") for label in labels], name


def test_an_unactuated_dof_is_left_out_of_the_ranked_figures():
    """The standard BlueROV2's pitch (saturation_fraction None): not in e_f ang / IAE ang."""
    entry = _entry("a", "ok", 0.01)
    entry["metrics"]["theta"] = {"e_f": 0.7, "iae": 20.0, "envelope_inside": True}
    entry["saturation_fraction"] = {"surge": 0.0, "sway": 0.0, "heave": 0.0, "roll": 0.1,
                                    "pitch": None, "yaw": 0.0, "any": 0.1}
    got = run_scalars(entry)
    assert got["e_f_ang"] == 0.01 and got["iae_ang"] == 2.0
    entry["saturation_fraction"]["pitch"] = 0.0  # actuated: counted
    assert run_scalars(entry)["e_f_ang"] == 0.7
    entry["saturation_fraction"] = {k: None for k in entry["saturation_fraction"]}  # no limits
    assert run_scalars(entry)["iae_ang"] == 22.0


def _row(label: str, criteria: list[float], rank: float) -> dict:
    return {"controller": label, "controller_name": label, "information": "model: none",
            "criterion_by_seed": criteria, "rank": rank, "runs": len(criteria),
            "ok": len(criteria), "inside_fraction": 1.0, "rank_group": None,
            "stats": {"energy": {"mean": 1.0}}}


def test_an_entrant_of_some_tasks_only_is_listed_but_not_placed():
    from scipy import stats as st

    # c enters the first task only, with the best criterion there: its mean is over another
    # task set than a's and b's, so it must not stand first; a and b are placed over both
    rng = np.random.default_rng(3)

    class Task:
        def __init__(self, rows):
            self.table = rows

    a1, a2 = list(0.1 + 0.01 * rng.random(8)), list(0.2 + 0.01 * rng.random(8))
    b1, b2 = list(0.5 + 0.01 * rng.random(8)), list(0.9 + 0.01 * rng.random(8))
    c1 = list(0.01 + 0.001 * rng.random(8))
    t1 = Task([_row("a", a1, 2.0), _row("b", b1, 3.0), _row("c", c1, 1.0)])
    t2 = Task([_row("a", a2, 1.0), _row("b", b2, 2.0)])
    ranking, comparisons = overall_ranking([t1, t2])
    by = {r["controller"]: r for r in ranking}
    assert [r["controller"] for r in ranking] == ["a", "b", "c"]
    assert (by["a"]["place"], by["b"]["place"], by["c"]["place"]) == (1, 2, None)
    assert by["c"]["partial"] and not by["a"]["partial"] and by["c"]["rank_group"] is None
    assert by["c"]["tasks"] == 1 and by["c"]["mean_log10_criterion"] == pytest.approx(
        float(np.mean(np.log10(c1))), rel=1e-12)
    assert all("c" not in (cmp["a"], cmp["b"]) for cmp in comparisons)
    # a and b: the paired t-test of log10 criteria over the 16 (task, seed) pairs (scipy)
    p = st.ttest_rel(np.log10(a1 + a2), np.log10(b1 + b2)).pvalue
    assert p < 0.05 and (by["a"]["rank_group"], by["b"]["rank_group"]) == ("1", "2")
    # without any complete entrant, everyone is placed over the pairs they share
    only, _ = overall_ranking([Task([_row("a", a1, 1.0)]), Task([_row("b", b2, 1.0)])])
    assert [r["place"] for r in only] == [1, 2] and not any(r["partial"] for r in only)
