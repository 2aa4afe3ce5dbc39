"""Hostile input: every class of hole a fuzzer found in the bad-input contract stays closed.

The contract (README, "Exit status"): bad input exits 2 with one message naming the file,
the dotted key and what was expected, no traceback, and nothing written, neither in the
working directory nor at ``--out``; a bug exits 3; an interrupted command exits 130 and
marks what it wrote.

Every case runs in-process through :func:`auv_mj.cli.main` in an empty working directory
(fast); one case of each class also runs through the real console script in a subprocess.
Runs that are allowed to start last 50 ms of simulated time and write no recording.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from auv_mj import limits
from auv_mj.cli import EXIT_BAD_INPUT, EXIT_INTERNAL_ERROR, EXIT_INTERRUPTED, EXIT_OK, main

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
QUICK = SCENARIOS / "quick_pid.yaml"
NOMINAL = SCENARIOS / "paper_nominal.yaml"
VIRTUAL = SCENARIOS / "paper_nominal_virtual_reference.yaml"
MODEL = REPO / "models" / "elhaki2020" / "elhaki2020.xml"
SHORT = ["--duration", "0.05", "--no-rrd", "--quiet"]
LONG_LABEL = "a" * 300

BILLION_LAUGHS = "\n".join(
    ["lol0: &lol0 lol"]
    + [f"lol{i}: &lol{i} [{', '.join([f'*lol{i - 1}'] * 9)}]" for i in range(1, 10)]
    + ["name: *lol9"]) + "\n"


def model_variant(old: str, new: str) -> str:
    text = MODEL.read_text(encoding="utf-8")
    assert old in text
    return text.replace(old, new)


def quick_with(model: str | None = None, extra: str = "", drop_actuators: bool = False) -> str:
    """quick_pid.yaml's text with another model file (``{models}`` is replaced later)."""
    text = QUICK.read_text(encoding="utf-8")
    if model is not None:
        text = text.replace("model: elhaki2020", f"model: {{models}}/{model}.xml")
    if drop_actuators:
        text = text.replace("  actuators: {limits: [-80, 80], gain: 1.0}\n", "")
    return text + extra


MODELS = {
    "nan_custom": model_variant('data="30 30 30 30 20 20"', 'data="30 nan 30 30 20 20"'),
    "density0": model_variant('density="1000"', 'density="0"'),
    "no_ctrlrange": model_variant('<general ctrlrange="-80 80" gainprm="1"', '<general gainprm="1"'),
}


@dataclass
class Case:
    """One hostile invocation: ``args`` ({tmp} is the scenario directory), the expected exit
    status, and text the message must hold (the dotted key, first)."""

    args: list[str]
    status: int = EXIT_BAD_INPUT
    expect: tuple[str, ...] = ()
    files: dict[str, str] = field(default_factory=dict)  # scenario-directory files to write
    out_dir: list[str] = field(default_factory=list)  # directories to make inside --out first
    env: dict[str, str] = field(default_factory=dict)


CASES: dict[str, Case] = {
    # 1. validated, then crashed mid-run
    "angle_with_unit_overflows": Case(
        ["run", QUICK, *SHORT, "--set", "initial.pose.5=1e400deg"],
        expect=("initial.pose.5: expected a finite angle",)),
    "wave_phase_overflows": Case(
        ["run", QUICK, *SHORT, "--set", "disturbances.dynamic.waves.0.phase=-1e400deg"],
        expect=("disturbances.dynamic.waves.0.phase: expected a finite angle",)),
    "vehicle_reference_initial_overflows": Case(
        ["validate", VIRTUAL, "--set", "reference.initial.3=1e999deg"],
        expect=("reference.initial.3: expected a finite angle",)),
    "huge_disturbance_frequency": Case(
        ["run", QUICK, *SHORT, "--set", "disturbances.kinematic.frequency=1.0e+308"],
        expect=("disturbances.kinematic.frequency: expected an angular frequency", "Nyquist")),
    "huge_reference_frequency": Case(
        ["run", NOMINAL, *SHORT, "--set", "reference.omega=1e305"],
        expect=("reference.omega: expected an angular frequency",)),
    "label_world": Case(
        ["run", QUICK, *SHORT, "--set", "controllers.0.label=world"],
        expect=("controllers.0.label: label 'world' is reserved",)),
    "label_too_long": Case(
        ["run", QUICK, *SHORT, "--set", f"controllers.1.label={LONG_LABEL}"],
        expect=("controllers.1.label: expected a label of at most 64 characters",)),
    "directory_named_like_an_output": Case(
        ["run", QUICK, *SHORT], out_dir=["pid.npz"],
        expect=("--out: cannot write", "pid.npz")),
    # 2. corrupt output with exit 0
    "label_comparison_with_per_run_rrd": Case(
        ["compare", QUICK, "--duration", "0.05", "--quiet", "--per-run-rrd",
         "--set", "controllers.1.label=comparison"],
        expect=("controllers.1.label: label 'comparison' is reserved",)),
    # 3. writes outside the output folder
    "nul_byte_in_name": Case(
        ["run", "{tmp}/nul.yaml", *SHORT], files={"nul.yaml": quick_with(extra='name: "a\\0b"\n')},
        expect=("name: expected a scenario name without control characters",)),
    "name_too_long": Case(
        ["run", QUICK, *SHORT, "--set", f"name={'n' * 300}"],
        expect=("name: expected a scenario name of at most 100 characters",)),
    "empty_out": Case(["run", QUICK, *SHORT, "--out", ""],
                      expect=("--out", "expected a directory path, got an empty string")),
    "out_not_creatable_leaves_no_parents": Case(
        ["run", QUICK, *SHORT, "--out", f"runs/deeper/{'x' * 300}"],
        expect=("--out: cannot create the output directory",)),
    # 4. resource bounds
    "duration_1e308": Case(["run", QUICK, "--no-rrd", "--quiet", "--duration", "1e308"],
                           expect=("simulation.duration: expected at most 10,000,000 physics",)),
    "duration_1e9": Case(["validate", QUICK, "--set", "simulation.duration=1.0e+9"],
                         expect=("simulation.duration: expected at most",)),
    "dt_1e-200": Case(["validate", QUICK, "--set", "simulation.dt=1.0e-200",
                       "--set", "simulation.control_period=1.0e-200"],
                      expect=("simulation.duration: expected at most",)),
    "control_period_overflows_ratio": Case(
        ["validate", QUICK, "--set", "simulation.dt=1.0e-3",
         "--set", "simulation.control_period=1.0e+300"],
        expect=("simulation.control_period: expected at most",)),
    "huge_hidden_layer": Case(["run", NOMINAL, *SHORT, "--set", "controllers.0.params.Nh=1000000000000"],
                              expect=("controllers.0.params.Nh", "must be <= 1000")),
    "sweep_seed_range": Case(["sweep", QUICK, *SHORT, "--seeds", "0:100000000000000000000"],
                             expect=("--seeds: expected at most 100,000 seeds",)),
    "sweep_grid_product": Case(
        ["sweep", QUICK, *SHORT, "--seeds", "0:1000",
         "--grid", f"sensors.pose_noise_std=[{', '.join(['0'] * 1000)}]"],
        expect=("--grid: expected at most 100,000 points",)),
    "sweep_grid_key_twice": Case(
        ["sweep", QUICK, *SHORT, "--grid", "sensors.rate=[10]", "--grid", "sensors.rate=[20]"],
        expect=("--grid: expected each key once",)),
    "sweep_jobs": Case(["sweep", QUICK, *SHORT, "--jobs", "100000"],
                       expect=("--jobs: expected a count in 1..256",)),
    "memory_preflight": Case(
        ["run", QUICK, "--no-rrd", "--quiet", "--duration", "600"], env={limits.MEMORY_ENV: "64M"},
        expect=("simulation.duration: 600,000 steps x 2 runs would need", "of memory, but only",
                "64 MiB is available")),
    # 5. YAML attacks
    "nested_flow_lists": Case(["validate", "{tmp}/deep.yaml"],
                              files={"deep.yaml": "name: " + "[" * 3000 + "]" * 3000 + "\n"},
                              expect=("line 1: invalid YAML: nested deeper than 40 levels",)),
    "nested_block_lists": Case(["validate", "{tmp}/deep.yaml"],
                               files={"deep.yaml": "name:\n" + "".join(
                                   "  " * (i + 1) + "-\n" for i in range(600))},
                               expect=("invalid YAML: nested deeper than 40 levels",)),
    "recursive_alias_in_file": Case(
        ["run", "{tmp}/alias.yaml", *SHORT],
        files={"alias.yaml": quick_with().replace("  - name: pid\n",
                                                  "  - name: pid\n    params: &a {kp: *a}\n")},
        expect=("invalid YAML: alias *a refers to a node that contains it",)),
    "recursive_alias_in_set": Case(
        ["run", QUICK, *SHORT, "--set", "controllers.0.params=&a {kp: *a}"],
        expect=("--set: controllers.0.params: value is not valid YAML", "alias *a")),
    "billion_laughs": Case(["validate", "{tmp}/lol.yaml"], files={"lol.yaml": BILLION_LAUGHS},
                           expect=("invalid YAML: expands to more than 100000 nodes",)),
    "dev_zero": Case(["validate", "/dev/zero"], expect=("<file>: cannot read the file",
                                                       "expected a regular file")),
    "fifo": Case(["run", "{tmp}/fifo.yaml", *SHORT], files={"fifo.yaml": "<fifo>"},
                 expect=("<file>: cannot read the file", "expected a regular file")),
    "file_too_large": Case(["validate", "{tmp}/big.yaml"],
                           files={"big.yaml": "# " + "x" * limits.MAX_SCENARIO_BYTES + "\n"},
                           expect=("<file>: cannot read the file: expected at most 1048576",)),
    # 6. type holes
    "boolean_parameter": Case(["run", NOMINAL, *SHORT, "--set", "controllers.0.params.k3=off"],
                              expect=("controllers.0.params.k3", "the boolean False")),
    "parameter_named_self": Case(["run", QUICK, *SHORT, "--set", "controllers.0.params.self=1"],
                                 expect=("controllers.0.params.self", "not a parameter name")),
    "nan_in_model_coefficients": Case(
        ["run", "{tmp}/s.yaml", *SHORT], files={"s.yaml": quick_with("nan_custom")},
        expect=("vehicle.model", 'name="linear_damping"> must be finite')),
    "zero_density_model": Case(["run", "{tmp}/s.yaml", *SHORT],
                               files={"s.yaml": quick_with("density0")},
                               expect=("vehicle.model", "density must be > 0")),
    "actuators_without_ctrlrange": Case(
        ["run", "{tmp}/s.yaml", *SHORT],
        files={"s.yaml": quick_with("no_ctrlrange", drop_actuators=True).replace(
            "  model:", "  actuators: {gain: 2}\n  model:")},
        expect=("vehicle.model", "no ctrlrange")),
    # 7. the right key in the message
    "tiny_mass": Case(
        ["run", QUICK, *SHORT, "--set", "vehicle.hydrodynamics.mass_matrix=[25, 1e-30, 30, 22.5, 22.5, 15]"],
        expect=("vehicle.hydrodynamics.mass_matrix: ", "mjMINVAL")),
    "grid_error_names_grid": Case(["sweep", QUICK, *SHORT, "--grid", "controllers.7.params.kp=[1, 2]"],
                                  expect=("--grid: controllers.7: expected a list index",)),
    "infinite_pose_angle_is_not_the_controller": Case(
        ["compare", NOMINAL, *SHORT, "--set", "initial.pose.5=1e400deg"],
        expect=("initial.pose.5: expected a finite angle",)),
}

#: One case per class, also run through the real console script (class 8, a bug, cannot
#: be provoked from outside: it is tested in-process; class 9 has its own subprocess test).
#: Through the console script too (every case runs in process above): a scenario value, an
#: output that cannot be created, an environment variable and a special file. The exit
#: status and stderr of the real entry point are what these add; their cost is start-up.
SUBPROCESS_CASES = ["angle_with_unit_overflows", "out_not_creatable_leaves_no_parents",
                    "memory_preflight", "fifo"]


def _materialise(case: Case, tmp_path: Path) -> tuple[list[str], Path, Path]:
    """Write the case's files; return (argv, empty working directory, --out)."""
    scen = tmp_path / "scenarios"
    models = tmp_path / "models"
    cwd = tmp_path / "cwd"
    for d in (scen, models, cwd):
        d.mkdir(parents=True)
    for name, text in MODELS.items():
        (models / f"{name}.xml").write_text(text, encoding="utf-8")
    for name, text in case.files.items():
        if text == "<fifo>":
            os.mkfifo(scen / name)
        else:
            (scen / name).write_text(text.replace("{models}", str(models)), encoding="utf-8")
    out = tmp_path / "out"
    for d in case.out_dir:
        (out / d).mkdir(parents=True)
    args = [str(a).replace("{tmp}", str(scen)) for a in case.args]
    if "--out" not in args and case.args[0] != "validate":
        args += ["--out", str(out)]
    return args, cwd, out


def _written(cwd: Path, out: Path, case: Case) -> list[str]:
    found = [str(p) for p in cwd.rglob("*")]
    if out.exists():
        found += [str(p) for p in out.rglob("*") if p.relative_to(out).parts[0] not in case.out_dir]
    return found


def _check(case: Case, status: int, err: str, cwd: Path, out: Path) -> None:
    assert status == case.status, err
    assert "Traceback" not in err
    for text in case.expect:
        assert text in err, f"{text!r} not in {err!r}"
    if case.status == EXIT_BAD_INPUT:
        assert _written(cwd, out, case) == []
        assert not out.exists() or case.out_dir
        # one message (argparse's usage errors print the usage lines first)
        lines = [ln for ln in err.strip().splitlines() if not ln.startswith(("usage:", " "))]
        assert len(lines) == 1, err


@pytest.mark.parametrize("name", list(CASES))
def test_hostile_case_in_process(name, tmp_path, capsys, monkeypatch):
    case = CASES[name]
    args, cwd, out = _materialise(case, tmp_path)
    monkeypatch.chdir(cwd)
    for k, v in case.env.items():
        monkeypatch.setenv(k, v)
    try:
        status = main(args)
    except SystemExit as exc:  # argparse's usage errors
        status = int(exc.code)
    _, err = capsys.readouterr()
    _check(case, status, err, cwd, out)


def test_hostile_cases_through_the_console_script(tmp_path):
    """One case per class through ``auv-mj`` itself: exit status, no traceback, no files.

    The processes run concurrently (their cost is the interpreter's start-up)."""
    started = []
    for name in SUBPROCESS_CASES:
        case = CASES[name]
        args, cwd, out = _materialise(case, tmp_path / name)
        env = dict(os.environ, MUJOCO_GL="disable", **case.env)
        proc = subprocess.Popen([*_console_script(), *args], cwd=cwd, env=env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        started.append((case, proc, cwd, out))
    for case, proc, cwd, out in started:
        _, err = proc.communicate(timeout=300)
        _check(case, proc.returncode, err, cwd, out)


def _console_script() -> list[str]:
    exe = Path(sys.executable).parent / "auv-mj"
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "auv_mj.cli"]


# ------------------------------------------------------------------ accepted, not refused

def test_name_with_path_separators_names_a_folder_inside_runs(tmp_path, capsys, monkeypatch):
    cwd = tmp_path / "a" / "b"
    cwd.mkdir(parents=True)
    monkeypatch.chdir(cwd)
    assert main(["run", str(QUICK), *SHORT, "--set", "name=../../escaped"]) == EXIT_OK
    assert [p.name for p in tmp_path.iterdir()] == ["a"]
    assert [p.name for p in (tmp_path / "a").iterdir()] == ["b"]
    (folder,) = (cwd / "runs").iterdir()
    assert folder.name.startswith("escaped-")
    assert json.loads((folder / "summary.json").read_text())["scenario"] == "../../escaped"


def test_sensor_rate_below_one_sample_per_run_holds_one_sample(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(QUICK), *SHORT, "--out", str(out), "--controller", "pid",
                 "--set", "sensors.rate=1.0e-320", "--set", "sensors.pose_noise_std=0.01"]) == 0
    with np.load(out / "pid.npz") as z:
        noise = z["q_meas"] - z["q"]
    # one sample for the whole run: the measured-minus-true offset never changes
    assert np.ptp(noise[:, :3], axis=0).max() < 1e-9 and np.abs(noise).max() > 0


def test_frequency_at_nyquist_is_accepted_and_just_above_is_refused(capsys):
    nyq = np.pi / 1e-3
    assert main(["validate", str(QUICK), "--quiet",
                 "--set", f"disturbances.kinematic.frequency={nyq * (1 - 1e-12)!r}"]) == EXIT_OK
    assert main(["validate", str(QUICK), "--quiet",
                 "--set", f"disturbances.kinematic.frequency={nyq * 1.001!r}"]) == EXIT_BAD_INPUT
    assert "disturbances.kinematic.frequency" in capsys.readouterr().err


def test_memory_preflight_counts_with_python_ints_near_the_step_limit():
    from auv_mj.run.assembly import run_memory_bytes
    from auv_mj.scenario.loader import load_scenario

    sc = load_scenario(QUICK, ["simulation.duration=10000", "simulation.dt=0.001"])
    assert sc.simulation.n_steps == limits.MAX_STEPS
    need = run_memory_bytes(sc, runs=2)
    n = limits.MAX_STEPS
    tables = 2 * 8 * (n + 1) * 19
    per_run = 8 * n * (1 + 9 * 6) + 8 * n * 13  # arrays with nu_hat, and the scratch columns
    assert isinstance(need, int) and need == tables + 2 * per_run


# ------------------------------------------------------------------ internal errors, signals

def test_internal_error_exits_3_with_one_line_and_a_log(tmp_path, capsys, monkeypatch):
    import auv_mj.cli.run as cli

    def boom(*args, **kwargs):
        raise RuntimeError("simulated bug\nwith a second line")

    monkeypatch.setattr(cli, "simulate", boom)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    status = main(["run", str(QUICK), *SHORT, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert status == EXIT_INTERNAL_ERROR
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "RuntimeError: simulated bug with a second line" in err
    (log,) = tmp_path.glob("auv-mj-error-*.log")
    assert str(log) in err
    assert "Traceback" in log.read_text() and "simulated bug" in log.read_text()


def test_sigterm_is_an_interrupt_closes_the_recording_and_marks_the_outputs(tmp_path):
    out = tmp_path / "out"
    # the numpy path (AUV_MJ_NO_JIT): the compiled loop would finish the 30 s run within
    # the half second below, and the signal would come after the loop, or after main()
    env = dict(os.environ, MUJOCO_GL="disable", AUV_MJ_NO_JIT="1")
    proc = subprocess.Popen([*_console_script(), "run", str(QUICK), "--out", str(out),
                             "--duration", "30", "--controller", "pid", "--quiet"],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (out / "pid.rrd").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    # interrupted in the loop: the rows done; before it (logging the statics): not done
    assert [r["status"] for r in summary["runs"]] in ([], ["interrupted"])
    assert summary.get("runs_not_done", []) == ([] if summary["runs"] else ["pid"])
    from test_recording import _rerun_cli, assert_verifies

    if _rerun_cli() is not None:
        assert_verifies(_rerun_cli(), out / "pid.rrd")  # the footer is written


def test_interrupt_inside_the_loop_keeps_the_rows_done(tmp_path, capsys, monkeypatch):
    from controllers.pid import PIDController

    step = PIDController.step

    def interrupted_at_k_100(self, t, q_meas, ref):
        if t >= 0.1 - 1e-12:
            raise KeyboardInterrupt
        return step(self, t, q_meas, ref)

    monkeypatch.setattr(PIDController, "step", interrupted_at_k_100)
    # the compiled loop calls the compiled step, not step(): make it call this one
    monkeypatch.setattr(PIDController, "compiled_step", lambda self: None)
    out = tmp_path / "out"
    status = main(["compare", str(QUICK), "--out", str(out), "--duration", "0.5", "--quiet"])
    assert status == EXIT_INTERRUPTED
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["runs_not_done"] == ["openloop"]
    (run,) = summary["runs"]
    assert run["status"] == "interrupted" and run["steps"] == 100
    assert "interrupted at t = 0.1000 s" in run["reason"]
    with np.load(out / "pid.npz") as z:
        assert len(z["t"]) == 100 and np.isfinite(z["q"]).all()
    assert (out / "comparison.rrd").is_file() and not (out / "openloop.npz").exists()


def test_recursive_or_shared_mapping_given_to_the_python_api_is_refused():
    from auv_mj.scenario.errors import ScenarioError
    from auv_mj.scenario.loader import scenario_from_dict

    loop: dict = {}
    loop["a"] = loop
    level: list = ["lol"]
    for _ in range(12):  # 10^12 values once expanded, a few bytes shared
        level = [level] * 10
    for data in (loop, {"name": level}):
        with pytest.raises(ScenarioError) as info:
            scenario_from_dict(data)
        assert info.value.key == "<top level>"
