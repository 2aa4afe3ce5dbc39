"""The ``auv-mj`` command line: outputs, bad input, divergence, determinism, end to end.

Most tests call :func:`auv_mj.cli.main` in-process (fast); a few run the console script
as a subprocess to check the real exit status and that no traceback reaches stderr.
Every run is short (``--duration`` well under a second) and skips the Rerun recordings
unless they are the point of the test.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_OK, main

REPO = Path(__file__).resolve().parents[2]
QUICK = REPO / "scenarios" / "quick_pid.yaml"
NOMINAL = REPO / "scenarios" / "paper_nominal.yaml"

DOFS = {"x", "y", "z", "phi", "theta", "psi"}
DOF_METRICS = {
    "overshoot", "peak_time", "settling_time", "settling_time_5pct", "rms", "rms_paper",
    "ise", "e_f", "iae", "itae", "envelope_inside", "envelope_first_violation",
    "envelope_min_margin",
}
RUN_KEYS = {
    "controller", "status", "reason", "steps", "wall_time_s", "metrics",
    "saturation_fraction", "max_abs_command", "control_energy",
}
NPZ_ARRAYS = {"t", "q", "nu", "q_meas", "q_ref", "tau_cmd", "u_applied"}


# ----------------------------------------------------------------------------- helpers

def cli(capsys, *args: object) -> tuple[int, str, str]:
    """Run ``auv-mj ARGS`` in-process; return (exit status, stdout, stderr)."""
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return rc, out, err


def summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text(encoding="utf-8"))


def load_npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def quick_dict() -> dict:
    return yaml.safe_load(QUICK.read_text(encoding="utf-8"))


def write_yaml(tmp_path: Path, data: dict, name: str = "scenario.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def console_script() -> list[str]:
    exe = Path(sys.executable).parent / "auv-mj"
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("auv-mj")
    return [found] if found else [sys.executable, "-m", "auv_mj.cli"]


def run_subprocess(args: list[object], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL="disable")
    return subprocess.run([*console_script(), *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


# ----------------------------------------------------------------------------- outputs

@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> Path:
    """quick_pid (pid and openloop), 0.3 s, no recordings, run once for the module."""
    out = tmp_path_factory.mktemp("quick") / "out"
    assert main(["run", str(QUICK), "--out", str(out), "--no-rrd", "--duration", "0.3",
                 "--quiet"]) == EXIT_OK
    return out


def test_run_writes_summary_table_and_one_npz_per_controller(quick_run):
    names = {p.name for p in quick_run.iterdir()}
    assert {"summary.json", "table.md", "pid.npz", "openloop.npz"} <= names
    assert not any(n.endswith(".rrd") for n in names)  # --no-rrd
    assert not any(n.startswith(".") for n in names)  # no temporary files left behind


def test_summary_json_has_the_documented_schema(quick_run):
    s = summary(quick_run)
    assert s["scenario"] == "quick_pid"
    assert s["seed"] == 0
    assert [r["controller"] for r in s["runs"]] == ["pid", "openloop"]
    for r in s["runs"]:
        assert RUN_KEYS <= set(r), RUN_KEYS - set(r)
        assert r["status"] == "ok"
        assert r["reason"] == ""
        assert r["steps"] == 300
        assert r["wall_time_s"] >= 0
        assert set(r["metrics"]) == DOFS
        for dof, m in r["metrics"].items():
            assert DOF_METRICS <= set(m), (dof, DOF_METRICS - set(m))
            assert isinstance(m["envelope_inside"], bool)
        assert np.isfinite(r["control_energy"])


def test_summary_json_is_strict_json_without_nan(quick_run):
    text = (quick_run / "summary.json").read_text(encoding="utf-8")
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))


def test_table_md_shows_every_controller(quick_run):
    table = (quick_run / "table.md").read_text(encoding="utf-8")
    assert "pid" in table and "openloop" in table
    assert "| x_e |" in table


def test_npz_has_the_documented_arrays_and_nu_hat_only_for_estimating_controllers(quick_run):
    pid = load_npz(quick_run / "pid.npz")
    ol = load_npz(quick_run / "openloop.npz")
    assert NPZ_ARRAYS | {"nu_hat"} <= set(pid)
    assert NPZ_ARRAYS <= set(ol)
    assert "nu_hat" not in ol
    for arrays in (pid, ol):
        n = len(arrays["t"])
        assert n == 300
        for name in NPZ_ARRAYS:
            a = arrays[name]
            assert a.shape == ((n,) if name == "t" else (n, 6)), name
            assert np.isfinite(a).all(), name
        np.testing.assert_allclose(arrays["t"], np.arange(n) * 1e-3)
    np.testing.assert_array_equal(ol["tau_cmd"], 0.0)  # default openloop: no thrust


def test_npz_steps_match_summary_steps(quick_run):
    for r in summary(quick_run)["runs"]:
        assert len(load_npz(quick_run / f"{r['controller']}.npz")["t"]) == r["steps"]


def test_run_writes_one_rrd_per_controller_and_no_comparison(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--duration", "0.1", "--quiet")
    assert rc == EXIT_OK
    assert (out / "pid.rrd").stat().st_size > 0
    assert (out / "openloop.rrd").stat().st_size > 0
    assert not (out / "comparison.rrd").exists()


def test_compare_writes_one_comparison_rrd_and_per_run_only_when_asked(tmp_path, capsys):
    out = tmp_path / "cmp"
    rc, _, _ = cli(capsys, "compare", QUICK, "--out", out, "--duration", "0.1", "--quiet")
    assert rc == EXIT_OK
    assert (out / "comparison.rrd").stat().st_size > 0
    assert not (out / "pid.rrd").exists() and not (out / "openloop.rrd").exists()
    assert {"pid.npz", "openloop.npz", "summary.json", "table.md"} <= {
        p.name for p in out.iterdir()}

    out2 = tmp_path / "cmp_per_run"
    rc, _, _ = cli(capsys, "compare", QUICK, "--out", out2, "--duration", "0.1", "--quiet",
                   "--per-run-rrd")
    assert rc == EXIT_OK
    assert {"comparison.rrd", "pid.rrd", "openloop.rrd"} <= {p.name for p in out2.iterdir()}


def test_compare_no_rrd_writes_no_recording(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "compare", QUICK, "--out", out, "--duration", "0.1", "--quiet",
                   "--no-rrd", "--per-run-rrd")
    assert rc == EXIT_OK
    assert not list(out.glob("*.rrd"))


def test_compare_controllers_flag_selects_entries(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "compare", QUICK, "--out", out, "--no-rrd", "--duration", "0.1",
                   "--controllers", "pid", "--quiet")
    assert rc == EXIT_OK
    assert [r["controller"] for r in summary(out)["runs"]] == ["pid"]
    assert (out / "pid.npz").exists() and not (out / "openloop.npz").exists()


def test_compare_controllers_flag_keeps_the_given_order_and_ignores_blanks(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "compare", QUICK, "--out", out, "--no-rrd", "--duration", "0.05",
                   "--controllers", " openloop , pid ,", "--quiet")
    assert rc == EXIT_OK
    assert [r["controller"] for r in summary(out)["runs"]] == ["openloop", "pid"]


def test_run_controller_flag_writes_only_that_controllers_files(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--duration", "0.1",
                   "--controller", "openloop", "--quiet")
    assert rc == EXIT_OK
    names = {p.name for p in out.iterdir()}
    assert {"openloop.npz", "openloop.rrd"} <= names
    assert not any(n.startswith("pid") for n in names)
    assert [r["controller"] for r in summary(out)["runs"]] == ["openloop"]


def test_seed_and_duration_flags_take_effect(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--seed", "7",
                   "--duration", "0.25", "--controller", "pid", "--quiet")
    assert rc == EXIT_OK
    s = summary(out)
    assert s["seed"] == 7
    assert s["runs"][0]["steps"] == 250
    assert len(load_npz(out / "pid.npz")["t"]) == 250


def test_set_override_takes_effect(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "0.05",
                   "--controller", "openloop", "--quiet",
                   "--set", "controllers.1.params.offset=[5,0,0,0,0,0]")
    assert rc == EXIT_OK
    tau = load_npz(out / "openloop.npz")["tau_cmd"]
    np.testing.assert_array_equal(tau, np.tile([5.0, 0, 0, 0, 0, 0], (len(tau), 1)))


def test_quiet_prints_nothing_and_default_prints_the_report(tmp_path, capsys):
    rc, out, err = cli(capsys, "run", QUICK, "--out", tmp_path / "q", "--no-rrd",
                       "--duration", "0.05", "--quiet")
    assert rc == EXIT_OK and out == ""
    rc, out, _ = cli(capsys, "run", QUICK, "--out", tmp_path / "v", "--no-rrd",
                     "--duration", "0.05")
    assert rc == EXIT_OK
    assert "pid: ok" in out and "openloop: ok" in out
    assert str(tmp_path / "v") in out


def test_run_without_out_writes_under_runs_in_the_working_directory(tmp_path, capsys,
                                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _, _ = cli(capsys, "run", QUICK, "--no-rrd", "--duration", "0.05", "--quiet")
    assert rc == EXIT_OK
    dirs = list((tmp_path / "runs").iterdir())
    assert len(dirs) == 1 and dirs[0].name.startswith("quick_pid-")
    assert (dirs[0] / "summary.json").exists()


def test_paper_nominal_compare_runs_end_to_end_inside_the_envelope(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "compare", NOMINAL, "--out", out, "--duration", "0.5", "--quiet")
    assert rc == EXIT_OK
    assert (out / "comparison.rrd").exists()
    s = summary(out)
    assert s["scenario"] == "paper_nominal"
    runs = {r["controller"]: r for r in s["runs"]}
    assert set(runs) == {"ppc_nn", "nppofc"}
    for r in runs.values():
        assert r["status"] == "ok" and r["steps"] == 500
    assert all(m["envelope_inside"] is True for m in runs["ppc_nn"]["metrics"].values())
    for label in runs:
        assert "nu_hat" in load_npz(out / f"{label}.npz")  # both estimate the velocity


# ----------------------------------------------------------------------------- bad input

def assert_bad_input(capsys, tmp_path, *args, expect: tuple[str, ...]) -> str:
    """Exit 2, a one-line ``error:`` naming everything in ``expect``, nothing written."""
    out = tmp_path / "out"
    rc, stdout, err = cli(capsys, *args, "--out", out, "--no-rrd")
    assert rc == EXIT_BAD_INPUT, (rc, err)
    assert err.startswith("error: "), err
    for piece in expect:
        assert piece in err, (piece, err)
    assert not out.exists(), "the --out directory must not be created on bad input"
    assert stdout == ""
    return err


@pytest.mark.parametrize("command", ["run", "compare"])
def test_yaml_syntax_error_names_the_file_and_line(tmp_path, capsys, command):
    bad = tmp_path / "broken.yaml"
    bad.write_text("name: broken\nsimulation: {duration: 1.0, dt: 0.001\ninitial: [\n",
                   encoding="utf-8")
    assert_bad_input(capsys, tmp_path, command, bad,
                     expect=(str(bad), "line ", "invalid YAML"))


def test_missing_scenario_file_is_bad_input(tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    assert_bad_input(capsys, tmp_path, "run", missing, expect=(str(missing), "not found"))


def test_scenario_that_is_not_a_mapping_is_bad_input(tmp_path, capsys):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n", encoding="utf-8")
    assert_bad_input(capsys, tmp_path, "run", path, expect=(str(path), "mapping"))


@pytest.mark.parametrize(("edit", "key", "expected"), [
    (lambda d: d.update(bogus=1), "bogus", "unknown key"),
    (lambda d: d["simulation"].update(speed=2), "simulation.speed", "unknown key"),
    (lambda d: d["controllers"][0].update(gains=1), "controllers.0.gains", "unknown key"),
    (lambda d: d["simulation"].update(dt="fast"), "simulation.dt", "expected a number"),
    (lambda d: d["simulation"].update(seed="x"), "simulation.seed", "expected a number"),
    (lambda d: d["initial"].update(pose=[1, 2]), "initial.pose", "expected 6 values"),
    (lambda d: d["initial"].update(pose="here"), "initial.pose", "expected a list of 6"),
    (lambda d: d["vehicle"]["actuators"].update(limits=[80, -80]), "vehicle.actuators.limits",
     "lower < upper"),
    (lambda d: d["simulation"].update(dt=0), "simulation.dt", "greater than 0"),
    (lambda d: d["simulation"].update(duration=-1.0), "simulation.duration", "greater than 0"),
    (lambda d: d["simulation"].update(control_period=0), "simulation.control_period",
     "greater than 0"),
    (lambda d: d["simulation"].update(control_period=0.0015), "simulation.control_period",
     "integer multiple of dt"),
    (lambda d: d.pop("initial"), "initial", "required key is missing"),
    (lambda d: d["vehicle"].update(model="no_such_model.xml"), "vehicle.model", "not found"),
    (lambda d: d["controllers"][0].update(name="lqr"), "controllers.0.name",
     "unknown controller 'lqr'"),
    (lambda d: d["controllers"][0].update(params={"bogus": 1}), "controllers.0.params.bogus",
     "bogus"),
    (lambda d: d["controllers"][1].update(label="pid"), "controllers.1.label", "duplicate"),
], ids=["top-level-key", "nested-key", "controller-key", "dt-type", "seed-type",
        "pose-shape", "pose-type", "limits-order", "dt-zero", "duration-negative",
        "period-zero", "period-not-multiple", "missing-section", "missing-model",
        "unknown-controller", "unknown-param", "duplicate-label"])
def test_invalid_scenario_file_is_reported_with_file_key_and_expectation(
        tmp_path, capsys, edit, key, expected):
    data = quick_dict()
    edit(data)
    path = write_yaml(tmp_path, data)
    err = assert_bad_input(capsys, tmp_path, "run", path, expect=(expected,))
    # "<file>: <dotted key>: <what was expected>"
    assert f"{path}: {key}: " in err or f"{path.name}: {key}: " in err, err


@pytest.mark.parametrize(("override", "key", "expected"), [
    ("controllers.0.params.bogus=1", "controllers.0.params.bogus", "unknown parameter"),
    ("controllers.0.name=lqr", "controllers.0.name", "unknown controller"),
    ("simulation.dt=-0.001", "simulation.dt", "greater than 0"),
    ("simulation.bounds.position=0", "simulation.bounds.position", "greater than 0"),
    ("initial.pose=[1,2,3]", "initial.pose", "expected 6 values"),
    ("vehicle.model=missing_vehicle", "vehicle.model", "not found"),
    ("controllers.9.name=pid", "--set", "list index"),
    ("no_equals_sign", "--set", "dotted.key=value"),
])
def test_bad_set_override_is_bad_input(tmp_path, capsys, override, key, expected):
    assert_bad_input(capsys, tmp_path, "run", QUICK, "--set", override,
                     expect=(f": {key}: ", expected, "quick_pid.yaml"))


@pytest.mark.parametrize(("flag", "value", "key"), [
    ("--duration", "0", "simulation.duration"),
    ("--duration", "-2", "simulation.duration"),
    ("--seed", "-1", "simulation.seed"),
])
def test_bad_seed_or_duration_flag_is_bad_input(tmp_path, capsys, flag, value, key):
    assert_bad_input(capsys, tmp_path, "run", QUICK, flag, value, expect=(f": {key}: ",))


def test_unknown_controller_flag_is_bad_input_and_lists_the_entries(tmp_path, capsys):
    assert_bad_input(capsys, tmp_path, "run", QUICK, "--controller", "lqr",
                     expect=("--controller", "'lqr'", "pid", "openloop"))


def test_unknown_entry_in_controllers_flag_is_bad_input(tmp_path, capsys):
    assert_bad_input(capsys, tmp_path, "compare", QUICK, "--controllers", "pid,lqr",
                     expect=("--controllers", "'lqr'"))


def test_one_controller_selection_for_every_command():
    """run, compare, sweep, tune and the league pick entries alike: a label, else a registry
    name; in the order asked, each once; a name no entry has is bad input, named."""
    from auv_mj.scenario.errors import ScenarioError
    from auv_mj.scenario.loader import load_scenario
    from auv_mj.scenario.selection import match_controllers, select_controllers

    sc = load_scenario(QUICK)
    assert sc.controller_labels() == ["pid", "openloop"]
    assert select_controllers(sc, None, "--controllers") == [0, 1]
    assert select_controllers(sc, [], "--controllers") == [0, 1]
    assert select_controllers(sc, ["openloop", "pid", "openloop"], "--controllers") == [1, 0]
    assert match_controllers(sc, ["lqr", "pid", "x"]) == ([0], ["lqr", "x"])
    with pytest.raises(ScenarioError) as info:
        select_controllers(sc, ["pid", "lqr", "x"], "--controller")
    assert str(info.value) == (f"{QUICK}: --controller: no controller entry 'lqr' in this "
                               "scenario; expected one of: pid, openloop")


@pytest.mark.parametrize("command", ["run", "compare"])
def test_initial_error_outside_envelope_is_bad_input_for_ppc_nn(tmp_path, capsys, command):
    # e_x(0) = 30 - 1 = 29 is outside (-alpha eta0, beta eta0) = (-10, 15)
    err = assert_bad_input(
        capsys, tmp_path, command, NOMINAL, "--duration", "0.5",
        "--set", "initial.pose=[30,10,10,0,0,0.7]",
        expect=("paper_nominal.yaml", "controllers.0", "ppc_nn", "Assumption 4", "e_x(0) = 29",
                "(-10, 15)"))
    assert "e_y" not in err  # the first offending DOF is named


def test_initial_error_outside_envelope_is_accepted_for_controllers_without_assumption_4(
        tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "compare", NOMINAL, "--out", out, "--no-rrd", "--duration", "0.02",
                   "--controllers", "nppofc", "--set", "initial.pose=[30,10,10,0,0,0.7]",
                   "--quiet")
    assert rc == EXIT_OK


def test_validate_reports_bad_input_without_writing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, out, err = cli(capsys, "validate", NOMINAL, "--set", "initial.pose=[30,10,10,0,0,0.7]")
    assert rc == EXIT_BAD_INPUT
    assert "e_x(0) = 29" in err and out == ""
    rc, _, err = cli(capsys, "validate", QUICK, "--set", "controllers.0.params.bogus=1")
    assert rc == EXIT_BAD_INPUT and "controllers.0.params" in err
    assert list(tmp_path.iterdir()) == []


def test_output_directory_that_is_a_file_is_reported_without_traceback(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("not a directory", encoding="utf-8")
    rc = None
    try:
        rc = main(["run", str(QUICK), "--out", str(target), "--no-rrd", "--duration", "0.05",
                   "--quiet"])
    except OSError as exc:  # escaping exception = a traceback for the user
        pytest.fail(f"auv-mj run --out <existing file> raised {exc!r} instead of exit 2")
    _, err = capsys.readouterr()
    assert rc == EXIT_BAD_INPUT and ("--out" in err or str(target) in err), (rc, err)


def test_controller_label_that_is_not_a_file_name_is_bad_input(tmp_path, capsys):
    out = tmp_path / "out"
    try:
        rc, _, err = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "0.05",
                         "--set", "controllers.0.label=a/b", "--quiet")
    except OSError as exc:
        pytest.fail(f"a label with '/' crashed the run after creating --out: {exc!r}")
    assert rc == EXIT_BAD_INPUT and "controllers.0.label" in err
    assert not out.exists()


# ----------------------------------------------------------------------------- divergence

def assert_diverged_outputs(out: Path, label: str, n_steps: int,
                            status: str = "diverged") -> dict:
    s = summary(out)
    run = next(r for r in s["runs"] if r["controller"] == label)
    assert run["status"] == status
    assert run["reason"]
    assert 1 <= run["steps"] < n_steps
    arrays = load_npz(out / f"{label}.npz")
    for name, a in arrays.items():
        assert len(a) == run["steps"], name
        assert not np.isnan(a).any(), name
    assert (out / "table.md").exists()
    return run


def test_initial_state_beyond_the_divergence_bounds_is_bad_input(tmp_path, capsys):
    out = tmp_path / "out"
    # q(0) = [0.5, -0.5, 0.5]: |x| = 0.5 > 0.4
    rc, _, err = cli(capsys, "run", QUICK, "--out", out, "--duration", "0.2",
                     "--set", "simulation.bounds.position=0.4")
    assert rc == EXIT_BAD_INPUT
    assert "initial.pose" in err and "simulation.bounds.position" in err and "0.4" in err
    assert "Traceback" not in err
    assert not out.exists()


def test_openloop_with_large_constant_thrust_diverges_mid_run(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "compare", QUICK, "--out", out, "--duration", "1.0", "--quiet",
                   "--controllers", "openloop",
                   "--set", "controllers.1.params.offset=80",
                   "--set", "simulation.bounds.position=1.0")
    assert rc == EXIT_DIVERGED
    run = assert_diverged_outputs(out, "openloop", 1000)
    assert run["steps"] > 10
    assert "simulation.bounds.position" in run["reason"]
    t_end = run["steps"] * 1e-3  # the first state beyond the bound, not committed as a row
    assert f"t = {t_end:.4f} s" in run["reason"]
    assert (out / "comparison.rrd").stat().st_size > 0
    q = load_npz(out / "openloop.npz")["q"]
    assert np.abs(q[:, :3]).max() <= 1.0  # every committed row is inside the bounds


def test_velocity_beyond_bound_diverges(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "1.0",
                   "--quiet", "--controller", "openloop",
                   "--set", "controllers.1.params.offset=80",
                   "--set", "simulation.bounds.velocity=0.5")
    assert rc == EXIT_DIVERGED
    run = assert_diverged_outputs(out, "openloop", 1000)
    assert "simulation.bounds.velocity" in run["reason"]


def test_diverged_run_does_not_stop_the_other_runs(tmp_path, capsys):
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "1.0",
                   "--quiet", "--set", "controllers.1.params.offset=80",
                   "--set", "simulation.bounds.position=1.0")
    assert rc == EXIT_DIVERGED
    runs = {r["controller"]: r for r in summary(out)["runs"]}
    assert runs["pid"]["status"] == "ok" and runs["pid"]["steps"] == 1000
    assert runs["openloop"]["status"] == "diverged"


def test_non_finite_command_fails_the_run_and_writes_no_nan(tmp_path, capsys):
    # phase + frequency t overflows to inf at t = 0.06 s, so sin() gives a NaN command there
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "0.2",
                   "--quiet", "--controller", "openloop",
                   "--set", "controllers.1.params.amplitude=1",
                   "--set", "controllers.1.params.frequency=1.7e308",
                   "--set", "controllers.1.params.phase=1.7e308")
    assert rc == EXIT_DIVERGED
    run = summary(out)["runs"][0]
    assert run["status"] == "failed"  # the controller's command, not the plant
    assert run["reason"].startswith("controller 'openloop' (openloop) returned a non-finite "
                                    "command [nan, nan, nan, nan, nan, nan] from step() at "
                                    "t = 0.0600 s; expected 6 finite numbers"), run["reason"]
    assert_diverged_outputs(out, "openloop", 200, status="failed")


def test_huge_finite_command_is_saturated_not_called_divergence(tmp_path, capsys):
    # kp = 1e308 on errors of at most 0.71 m along any body axis (q(0) = [0.5, -0.5, 0.5,
    # 0, 0, 10 deg], q_d = 0) gives commands of up to 7e307, enormous but below the largest
    # double (1.8e308): MuJoCo saturates them to the limits and the run goes on.
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "0.1",
                   "--quiet", "--controller", "pid", "--set", "controllers.0.params.kp=1e308")
    assert rc == EXIT_OK
    run = summary(out)["runs"][0]
    assert (run["status"], run["reason"], run["steps"]) == ("ok", "", 100)
    arrays = load_npz(out / "pid.npz")
    assert all(np.isfinite(v).all() for v in arrays.values())
    assert np.abs(arrays["tau_cmd"]).max() > 1e307
    # the applied thrust is the command clipped to [-80, 80], row by row
    np.testing.assert_array_equal(arrays["u_applied"], np.clip(arrays["tau_cmd"], -80.0, 80.0))


def test_command_mujoco_refuses_is_not_silently_dropped(tmp_path, capsys):
    # Actuator limits of 1e12 let a 1e12 N command through the saturation; MuJoCo zeroes any
    # ctrl above 1e10 (its bad-ctrl warning) at the first step. The run must not end "ok"
    # with no thrust applied: it stops after that step, diverged, naming the warning.
    out = tmp_path / "out"
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "0.05",
                   "--quiet", "--controller", "openloop",
                   "--set", "vehicle.actuators.limits=[-1e12,1e12]",
                   "--set", "controllers.1.params.offset=[1e12,0,0,0,0,0]",
                   "--set", "simulation.bounds.position=1e10",
                   "--set", "simulation.bounds.velocity=1e10")
    assert rc == EXIT_DIVERGED
    run = assert_diverged_outputs(out, "openloop", 50)
    assert run["steps"] == 1
    assert run["reason"] == ("MuJoCo reported a non-finite or huge value (badctrl) and would "
                             "reset the state, at t = 0.0010 s")
    arrays = load_npz(out / "openloop.npz")
    assert arrays["tau_cmd"][0, 0] == 1e12 and not arrays["u_applied"].any()  # what MuJoCo did


@pytest.mark.parametrize("override, key", [
    ("simulation.bounds.velocity=1e300", "simulation.bounds.velocity"),
    ("simulation.bounds.position=1e11", "simulation.bounds.position"),
])
def test_bounds_beyond_what_mujoco_keeps_are_bad_input(tmp_path, capsys, override, key):
    # MuJoCo resets a state beyond 1e10 to the model's initial one: a bound above it would
    # let a run start from (or carry on past) a state MuJoCo silently replaced
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "0.05",
                     "--quiet", "--controller", "pid", "--set", override,
                     "--set", "initial.velocity=[1e12,0,0,0,0,0]")
    assert rc == EXIT_BAD_INPUT
    assert key in err and "10000000000" in err and "Traceback" not in err, err
    assert not out.exists()


def test_initial_velocity_beyond_the_bounds_is_bad_input_before_mujoco_sees_it(tmp_path,
                                                                               capsys):
    # |nu(0)| = 1e200 is far beyond simulation.bounds.velocity = 100 (and MuJoCo would reset
    # such a state to qpos0): the loader refuses it, so no run starts from a pose the
    # scenario never asked for, and nothing is written.
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "0.05",
                     "--quiet", "--controller", "pid",
                     "--set", "initial.velocity=[1e200,0,0,0,0,0]")
    assert rc == EXIT_BAD_INPUT
    assert ("initial.velocity: expected every |nu_i(0)| <= simulation.bounds.velocity = 100, "
            "got 1e+200") in err
    assert not out.exists()


# ----------------------------------------------------------------------------- determinism

NOISY = ("--set", "sensors.pose_noise_std=0.01")


def _noisy_run(capsys, out: Path, *extra: object) -> dict[str, dict[str, np.ndarray]]:
    rc, _, _ = cli(capsys, "run", QUICK, "--out", out, "--no-rrd", "--duration", "0.2",
                   "--quiet", *NOISY, *extra)
    assert rc == EXIT_OK
    return {label: load_npz(out / f"{label}.npz") for label in ("pid", "openloop")
            if (out / f"{label}.npz").exists()}


def assert_bit_identical(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert set(a) == set(b)
    for name in a:
        assert a[name].dtype == b[name].dtype, name
        assert a[name].tobytes() == b[name].tobytes(), name


def test_same_scenario_and_seed_give_bit_identical_arrays(tmp_path, capsys):
    first = _noisy_run(capsys, tmp_path / "a", "--seed", "3")
    second = _noisy_run(capsys, tmp_path / "b", "--seed", "3")
    for label in first:
        assert_bit_identical(first[label], second[label])
    # the noise is really there
    q, qm = first["pid"]["q"], first["pid"]["q_meas"]
    assert 0.005 < np.std(qm[:, 0] - q[:, 0]) < 0.02


def test_another_seed_gives_another_noise_realisation(tmp_path, capsys):
    a = _noisy_run(capsys, tmp_path / "a", "--seed", "1")
    b = _noisy_run(capsys, tmp_path / "b", "--seed", "2")
    for label in a:
        na = a[label]["q_meas"] - a[label]["q"]
        nb = b[label]["q_meas"] - b[label]["q"]
        assert not np.array_equal(na, nb), label
        # same statistics, different draws
        assert abs(np.std(na) - np.std(nb)) < 0.003
    np.testing.assert_array_equal(a["pid"]["q_ref"], b["pid"]["q_ref"])


def test_results_do_not_depend_on_selection_command_or_recording(tmp_path, capsys):
    full = _noisy_run(capsys, tmp_path / "full")
    alone = _noisy_run(capsys, tmp_path / "alone", "--controller", "openloop")
    assert_bit_identical(full["openloop"], alone["openloop"])

    out = tmp_path / "cmp"
    rc, _, _ = cli(capsys, "compare", QUICK, "--out", out, "--duration", "0.2", "--quiet",
                   *NOISY)  # with a comparison recording
    assert rc == EXIT_OK
    for label in ("pid", "openloop"):
        assert_bit_identical(full[label], load_npz(out / f"{label}.npz"))


# ----------------------------------------------------------------------------- validate, list

def test_validate_accepts_every_shipped_scenario_and_writes_nothing(tmp_path, capsys,
                                                                   monkeypatch):
    monkeypatch.chdir(tmp_path)
    for path in sorted((REPO / "scenarios").glob("*.yaml")):
        rc, out, err = cli(capsys, "validate", path)
        assert rc == EXIT_OK, err
        assert "ok" in out and path.stem in out
    assert list(tmp_path.iterdir()) == []


def test_validate_quiet_prints_nothing(capsys):
    rc, out, err = cli(capsys, "validate", QUICK, "--quiet")
    assert rc == EXIT_OK and out == "" and err == ""


def test_validate_applies_overrides(capsys):
    rc, out, _ = cli(capsys, "validate", QUICK, "--set", "simulation.duration=0.5")
    assert rc == EXIT_OK and "500 steps" in out


def test_list_shows_vehicles_controllers_and_scenarios(capsys):
    rc, out, _ = cli(capsys, "list")
    assert rc == EXIT_OK
    for section in ("vehicles:", "controllers:", "scenarios:"):
        assert section in out
    for name in ("elhaki2020", "pid", "openloop", "ppc_nn", "nppofc", "quick_pid",
                 "paper_nominal"):
        assert name in out


def test_missing_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    assert "usage" in capsys.readouterr().err


# ----------------------------------------------------------------------------- subprocess

def test_console_script_runs_a_short_scenario_end_to_end(tmp_path):
    out = tmp_path / "out"
    proc = run_subprocess(["run", QUICK, "--out", out, "--duration", "0.2", "--seed", "5"],
                          cwd=tmp_path)
    assert proc.returncode == EXIT_OK, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "pid: ok" in proc.stdout
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "table.md", "pid.npz", "openloop.npz", "pid.rrd",
            "openloop.rrd"} <= names
    s = summary(out)
    assert s["seed"] == 5 and [r["steps"] for r in s["runs"]] == [200, 200]


def test_console_script_bad_input_exits_2_without_traceback_or_output(tmp_path):
    out = tmp_path / "out"
    proc = run_subprocess(["compare", NOMINAL, "--out", out,
                           "--set", "initial.pose=[30,10,10,0,0,0.7]"], cwd=tmp_path)
    assert proc.returncode == EXIT_BAD_INPUT
    assert "Traceback" not in proc.stderr
    assert "e_x(0) = 29" in proc.stderr and "paper_nominal.yaml" in proc.stderr
    assert not out.exists()


def test_module_entry_point_validate_and_list(tmp_path):
    env = dict(os.environ, MUJOCO_GL="disable")
    proc = subprocess.run([sys.executable, "-m", "auv_mj.cli", "validate", str(QUICK)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == EXIT_OK and "quick_pid" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "auv_mj.cli", "list"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == EXIT_OK and "quick_pid" in proc.stdout


def test_parameter_checked_against_the_envelope_is_bad_input_before_anything_is_written(
        tmp_path, capsys):
    # wp must lie in (0, alpha + beta): only checkable once the controller sees the task
    out = tmp_path / "out"
    rc, _, err = cli(capsys, "compare", NOMINAL, "--out", out, "--duration", "0.1",
                     "--set", "controllers.0.params.wp=[30,30,30]")
    assert rc == EXIT_BAD_INPUT
    assert "controllers.0.params.wp" in err and "alpha + beta" in err
    assert "Traceback" not in err and not out.exists()
