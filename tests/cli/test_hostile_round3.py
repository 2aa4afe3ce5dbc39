"""Hostile input, round 3: the surfaces added after the first two fuzzes (tune, league,
plot, ``--resume``, the files a vehicle pulls in, moving water) keep the contract.

Each test reproduces one violation class of the third fuzz. Bad input exits 2 with one
message naming the file, key or flag, no traceback, nothing written; runs allowed to start
last 50 ms of simulated time and write no recording.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from auv_mj import limits
from auv_mj.cli import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_OK, main
from controllers.jit import enabled

REPO = Path(__file__).resolve().parents[2]
QUICK = REPO / "scenarios" / "quick_pid.yaml"
CURRENT = REPO / "scenarios" / "bluerov2_current.yaml"
MODEL = REPO / "models" / "elhaki2020" / "elhaki2020.xml"
SHORT = ["--duration", "0.05", "--no-rrd", "--quiet"]
#: The stepping path every output must name (``stepping``): compiled unless AUV_MJ_NO_JIT.
STEPPING = ["compiled"] if enabled() else ["python: AUV_MJ_NO_JIT is set"]


def refused(args: list, capsys, *expect: str, cwd: Path | None = None) -> str:
    """Run ``auv-mj args``: exit 2, one line naming ``expect``, no traceback; the message."""
    args = [str(a) for a in args]
    try:
        status = main(args)
    except SystemExit as exc:  # argparse's usage errors
        status = int(exc.code)
    err = capsys.readouterr().err
    assert status == EXIT_BAD_INPUT, err
    assert "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith(("usage:", " "))]
    assert len(lines) == 1, err
    for text in expect:
        assert text in err, f"{text!r} not in {err!r}"
    if cwd is not None:
        assert list(cwd.iterdir()) == []
    return err


@pytest.fixture
def cwd(tmp_path, monkeypatch) -> Path:
    """An empty working directory (nothing may appear in it)."""
    d = tmp_path / "cwd"
    d.mkdir()
    monkeypatch.chdir(d)
    return d


def scenario_with_model(tmp_path: Path, model_text: str) -> Path:
    """quick_pid.yaml with its vehicle replaced by ``model_text`` (in ``tmp_path/m``)."""
    folder = tmp_path / "m"
    folder.mkdir(exist_ok=True)
    (folder / "v.xml").write_text(model_text, encoding="utf-8")
    scen = folder / "s.yaml"
    scen.write_text(QUICK.read_text(encoding="utf-8").replace(
        "model: elhaki2020", f"model: {folder / 'v.xml'}"), encoding="utf-8")
    return scen


def model_with(old: str, new: str) -> str:
    text = MODEL.read_text(encoding="utf-8")
    assert old in text
    return text.replace(old, new, 1)


# ------------------------------------------------------------------ resources and hangs

def test_gauss_markov_step_too_fine_is_refused_before_sampling(cwd, tmp_path, capsys):
    out = tmp_path / "out"
    refused(["run", CURRENT, "--no-rrd", "--quiet", "--out", out,
             "--set", "disturbances.current.gauss_markov.step=1e-9"], capsys,
            "disturbances.current.gauss_markov.step: expected at most 10,000,000 samples",
            cwd=cwd)
    assert not out.exists()
    # within the count but not within memory: the memory preflight names the step too
    os.environ[limits.MEMORY_ENV] = "64M"
    try:
        refused(["validate", CURRENT, "--set", "disturbances.current.gauss_markov.step=1e-5",
                 "--set", "simulation.duration=60"], capsys,
                "disturbances.current.gauss_markov.step:", "Gauss-Markov samples",
                "64 MiB is available", cwd=cwd)
    finally:
        del os.environ[limits.MEMORY_ENV]


@pytest.mark.parametrize("value", ["0.06G", "2.5G", "1e9", "-1", "garbage"])
def test_malformed_memory_cap_is_an_error_naming_the_variable(value, cwd, capsys, monkeypatch):
    monkeypatch.setenv(limits.MEMORY_ENV, value)
    refused(["validate", QUICK], capsys, f"{limits.MEMORY_ENV}: expected a whole number of bytes",
            repr(value), cwd=cwd)


def test_address_space_limit_counts_what_the_process_has_mapped(tmp_path):
    """``ulimit -v 3500000``: a 3000 s single run (about 2.5 GB of arrays) fits the limit
    alone, not beside the 2 GB the process has mapped: refused, not a MemoryError."""
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (3_500_000 * 1024,) * 2);"
            "from auv_mj.cli import main; sys.exit(main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, "run", str(QUICK), "--controller", "pid",
                           "--duration", "3000", "--no-rrd", "--quiet", "--out",
                           str(tmp_path / "out")], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env=dict(os.environ, MUJOCO_GL="disable"))
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "simulation.duration:" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def _fifo_include(folder: Path) -> str:
    os.mkfifo(folder / "inc.xml")
    return model_with("<compiler", '<include file="inc.xml"/>\n  <compiler')


def _dev_zero_mesh(folder: Path) -> str:
    (folder / "zero.stl").symlink_to("/dev/zero")
    return model_with("<compiler", '<asset><mesh name="z" file="zero.stl"/></asset>\n  <compiler')


def _huge_mesh(folder: Path) -> str:
    with open(folder / "big.stl", "wb") as f:  # sparse: no disk used
        f.truncate(limits.MAX_MODEL_BYTES + 1)
    return model_with("<compiler", '<asset><mesh name="b" file="big.stl"/></asset>\n  <compiler')


def _huge_nested_include(folder: Path) -> str:
    (folder / "inc.xml").write_text('<mujoco><include file="big.xml"/></mujoco>')
    with open(folder / "big.xml", "wb") as f:
        f.truncate(limits.MAX_MODEL_BYTES + 1)
    return model_with("<compiler", '<include file="inc.xml"/>\n  <compiler')


@pytest.mark.parametrize("make, expect", [
    (_fifo_include, "not a regular file"), (_dev_zero_mesh, "not a regular file"),
    (_huge_mesh, f"expected at most {limits.MAX_MODEL_BYTES}"),
    (_huge_nested_include, f"expected at most {limits.MAX_MODEL_BYTES}")])
def test_files_the_model_names_are_checked_before_they_are_opened(make, expect, cwd, tmp_path,
                                                                  capsys):
    folder = tmp_path / "m"
    folder.mkdir()
    scen = scenario_with_model(tmp_path, make(folder))
    refused(["run", scen, *SHORT, "--out", tmp_path / "out"], capsys, "vehicle.model:", expect,
            cwd=cwd)
    assert not (tmp_path / "out").exists()


def test_model_with_a_regular_include_still_loads(cwd, tmp_path, capsys):
    folder = tmp_path / "m"
    folder.mkdir()
    (folder / "inc.xml").write_text('<mujoco><option timestep="0.001"/></mujoco>')
    scen = scenario_with_model(tmp_path, model_with("<compiler", '<include file="inc.xml"/>\n  <compiler'))
    assert main(["validate", str(scen), "--quiet"]) == EXIT_OK, capsys.readouterr().err


def test_non_finite_actuator_gear_names_the_actuator(cwd, tmp_path, capsys, caplog):
    scen = scenario_with_model(tmp_path, model_with('gear="0 0 1 0 0 0"', 'gear="0 0 nan 0 0 0"'))
    refused(["run", scen, *SHORT, "--out", tmp_path / "out"], capsys,
            "vehicle.model:", "actuator 'heave' has gear", "expected finite values", cwd=cwd)
    # refused before MuJoCo compiles it: no "XML contains a 'NaN'" warning line on stderr
    assert not [r for r in caplog.records if "NaN" in r.getMessage()]


def _league_dir(tmp_path: Path, second_label_name: str = "pid") -> Path:
    """Two short quick_pid tasks; the second's entry labelled ``c`` is ``second_label_name``."""
    d = tmp_path / "league"
    d.mkdir()
    text = QUICK.read_text(encoding="utf-8").replace("duration: 5.0", "duration: 0.05")
    text += "sensors: {pose_noise_std: 0.001}\n"  # seed-dependent: every seed is run
    (d / "10_a.yaml").write_text(text.replace("  - name: pid\n", "  - name: pid\n    label: c\n"))
    (d / "20_b.yaml").write_text(text.replace(
        "  - name: openloop\n", f"  - name: {second_label_name}\n    label: c\n").replace(
        "  - name: pid\n", "  - name: pid\n    label: p\n"))
    return d


def test_league_seed_count_and_jobs_have_the_sweep_limits(cwd, tmp_path, capsys):
    league = _league_dir(tmp_path)
    out = tmp_path / "out"
    refused(["league", league, "--seeds", "0:60000", "--tune-trials", "0", "--quiet", "--out", out],
            capsys, "--seeds: expected at most 100,000 runs (tasks x entrants x seeds) in a league",
            cwd=cwd)
    refused(["league", league, "--seeds", "0:2", "--tune-trials", "0", "--jobs", "100000",
             "--quiet", "--out", out], capsys, "--jobs: expected a count in 1..256", cwd=cwd)
    assert not out.exists()


def test_league_refuses_one_label_for_two_controllers(cwd, tmp_path, capsys):
    league = _league_dir(tmp_path, second_label_name="openloop")
    err = refused(["league", league, "--seeds", "0:1", "--tune-trials", "0", "--quiet",
                   "--out", tmp_path / "out"], capsys, "20_b.yaml: controllers.1.label:",
                  "label 'c' is controller 'openloop' here but 'pid' in", cwd=cwd)
    assert "10_a.yaml" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("flags, expect", [
    (["--jobs", "100000"], "--jobs: expected a count in 1..256"),
    (["--sampler-seed", "-1"], "--sampler-seed: expected a seed in 0..2**32 - 1"),
    (["--sampler-seed", str(2**70)], "--sampler-seed: expected a seed in 0..2**32 - 1"),
    (["--run-timeout", "inf"], "--run-timeout: expected a positive number of seconds"),
    (["--space", "params.kp=[1, 2, " + "[" * 3000 + "]" * 3000 + "]"],
     "--space: expected params.NAME=[LOW, HIGH]"),
])
def test_tune_flags_are_bounded(flags, expect, cwd, tmp_path, capsys):
    space = [] if any(f == "--space" for f in flags) else ["--space", "params.kp=[1, 50, log]"]
    err = refused(["tune", QUICK, "--controller", "pid", "--trials", "2", *space, *flags,
                   *SHORT[:2], "--quiet", "--out", tmp_path / "out"], capsys, expect, cwd=cwd)
    assert len(err) < 2000
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["inf", "nan", "-1"])
def test_sweep_run_timeout_must_be_a_finite_positive_time(value, cwd, tmp_path, capsys):
    refused(["sweep", QUICK, "--seeds", "0:1", "--run-timeout", value, *SHORT,
             "--out", tmp_path / "out"], capsys,
            "--run-timeout: expected a positive number of seconds", cwd=cwd)
    assert not (tmp_path / "out").exists()


def test_tune_space_alias_bomb_is_refused_in_a_short_message(cwd, tmp_path, capsys):
    bomb = "&a [" + ",".join(["x"] * 9) + "]"
    nodes = [bomb] + [f"&{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]"
                      for i in range(8)]
    value = "[1, 2, " + ", ".join(nodes) + "]"
    err = refused(["tune", QUICK, "--controller", "pid", "--trials", "2",
                   "--space", f"params.kp={value}", *SHORT, "--out", tmp_path / "out"], capsys,
                  "--space:", "expands to more than 100000 nodes", cwd=cwd)
    assert len(err) < 2000


def test_tune_space_reads_1e_minus_3_as_a_number(tmp_path):
    from auv_mj.scenario.search_space import parse_space

    (dim,) = parse_space(["params.kp=[1e-3, 10, log]"])
    assert (dim.low, dim.high, dim.log) == (0.001, 10.0, True)


@pytest.mark.parametrize("rate", [["--rrd-rate", "1e-310"], ["--rrd-rate", "5e-324"],
                                  ["--set", "recording.rrd_rate=5e-324"]])
def test_tiny_recording_rate_records_the_first_row_only(rate, cwd, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(QUICK), "--duration", "0.05", "--quiet", "--controller", "pid",
                 *rate, "--out", str(out)]) == EXIT_OK, capsys.readouterr().err
    assert (out / "pid.rrd").is_file()


def test_messages_name_the_right_key(cwd, capsys):
    refused(["validate", CURRENT, "--set", "disturbances.current.profile={depths: [], factors: []}"],
            capsys, "disturbances.current.profile.depths: expected at least one depth", cwd=cwd)
    refused(["validate", QUICK, "--set", "vehicle.hydrodynamics.added_mass=[1, 1, 1, 1, 1, 1]"],
            capsys, "vehicle.hydrodynamics.added_mass:", cwd=cwd)
    refused(["validate", REPO / "scenarios" / "bluerov2_helix.yaml",
             "--set", "vehicle.actuators.limits=[1, 2]"], capsys, "vehicle.actuators.limits:",
            cwd=cwd)


# ------------------------------------------------------------------ --resume trusts nothing

def _sweep(out: Path, *extra: str) -> int:
    return main(["sweep", str(QUICK), "--seeds", "0:2", "--jobs", "1", *SHORT, "--out", str(out),
                 *extra])


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> tuple[Path, Path]:
    """One short sweep (2 seeds x 2 controllers) whose ``sweep.md`` was a planted link to
    ``victim``: (the sweep's folder, victim)."""
    base = tmp_path_factory.mktemp("swept")
    victim = base / "victim"
    victim.write_text("precious")
    out = base / "s"
    out.mkdir()
    (out / "sweep.md").symlink_to(victim)
    assert _sweep(out) == EXIT_OK
    return out, victim


def test_resume_redoes_foreign_malformed_and_special_records(swept, cwd, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs").mkdir()
    for p in (swept[0] / "runs").iterdir():
        (out / "runs" / p.name).write_bytes(p.read_bytes())
    first = json.loads((swept[0] / "sweep.json").read_text())
    records = {}
    for p in (out / "runs").iterdir():
        rec = json.loads(p.read_text())
        records[(rec["controller"], rec["seed"])] = p
    assert len(records) == 4
    # openloop seed 1's record copied over pid seed 0's; a malformed one; a FIFO; /dev/zero
    records[("pid", 0)].write_text(records[("openloop", 1)].read_text())
    records[("pid", 1)].write_text('{"entry": {}}')
    records[("openloop", 0)].unlink()
    os.mkfifo(records[("openloop", 0)])
    records[("openloop", 1)].unlink()
    records[("openloop", 1)].symlink_to("/dev/zero")
    assert _sweep(out, "--resume") == EXIT_OK, capsys.readouterr().err
    again = json.loads((out / "sweep.json").read_text())
    assert [(r["controller"], r["seed"]) for r in again["runs"]] == [
        (r["controller"], r["seed"]) for r in first["runs"]]
    assert again["runs"] == first["runs"]  # every run redone, bit for bit
    for p in records.values():
        assert p.is_file() and not p.is_symlink()  # rewritten as regular files


# ------------------------------------------------------------------ writes where they must not

def test_sweep_json_names_the_stepping_path(swept):
    data = json.loads((swept[0] / "sweep.json").read_text())
    assert data["stepping"] == STEPPING
    assert {r["stepping"] for r in data["runs"]} == set(STEPPING)


def test_links_planted_in_out_are_replaced_never_followed(swept, cwd, tmp_path, capsys):
    victim = tmp_path / "victim"
    victim.write_text("precious")
    out = tmp_path / "out"
    out.mkdir()
    (out / "pid.rrd").symlink_to(victim)
    (out / "figures").mkdir()
    (out / "figures" / "thrust.png").symlink_to(victim)
    assert main(["run", str(QUICK), "--duration", "0.05", "--quiet", "--controller", "pid",
                 "--out", str(out)]) == EXIT_OK, capsys.readouterr().err
    assert main(["plot", str(out), "--quiet"]) == EXIT_OK, capsys.readouterr().err
    assert victim.read_text() == "precious" and swept[1].read_text() == "precious"
    for p in (out / "pid.rrd", out / "figures" / "thrust.png", swept[0] / "sweep.md"):
        assert p.is_file() and not p.is_symlink(), p


@pytest.mark.parametrize("layout, command", [
    ("league.json/", "league"), ("tune.json/", "tune"), ("quick_pid-tuned.yaml/", "tune"),
    ("runs", "sweep"), ("<out is under a file>", "sweep"), ("<out is under a file>", "league")])
def test_output_layout_is_checked_before_the_runs(layout, command, cwd, tmp_path, capsys):
    out = tmp_path / "out"
    if layout == "<out is under a file>":
        (tmp_path / "afile").write_text("x")
        out = tmp_path / "afile" / "out"
    elif layout.endswith("/"):
        (out / layout).mkdir(parents=True)
    else:
        out.mkdir()
        (out / layout).write_text("x")
    before = sorted(p.name for p in out.rglob("*")) if out.is_dir() else None
    args = {"league": ["league", _league_dir(tmp_path), "--seeds", "0:1", "--tune-trials", "0",
                       "--jobs", "1", "--quiet"],
            "tune": ["tune", QUICK, "--controller", "pid", "--space", "params.kp=[1, 50]",
                     "--trials", "1", "--jobs", "1", *SHORT],
            "sweep": ["sweep", QUICK, "--seeds", "0:1", "--jobs", "1", *SHORT]}[command]
    refused([*args, "--out", out], capsys, "--out:", cwd=cwd)
    if before is not None:
        assert sorted(p.name for p in out.rglob("*")) == before


# ------------------------------------------------------------------ plot reads only RUN_DIR

@pytest.fixture(scope="module")
def one_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plot") / "run"
    assert main(["run", str(QUICK), "--duration", "0.05", "--quiet", "--no-rrd",
                 "--controller", "pid", "--out", str(out)]) == EXIT_OK
    return out


def _copy_run(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for p in src.iterdir():
        if p.is_file():
            (dst / p.name).write_bytes(p.read_bytes())
    return dst


def _npz(path: Path, **arrays) -> None:
    np.savez(path, **arrays)


def _edit(case: str, run: Path, tmp_path: Path) -> None:
    summary = json.loads((run / "summary.json").read_text())
    npz = run / "pid.npz"
    with np.load(npz) as z:
        arrays = {k: z[k] for k in z.files}
    if case == "label_outside":
        secret = tmp_path / "elsewhere"
        secret.mkdir()
        (secret / "secret.npz").write_bytes(npz.read_bytes())
        summary["runs"][0]["controller"] = "../elsewhere/secret"
    elif case == "label_absolute":
        summary["runs"][0]["controller"] = str(tmp_path / "elsewhere" / "secret")
    elif case == "link_outside":
        target = tmp_path / "outside.npz"
        target.write_bytes(npz.read_bytes())
        npz.unlink()
        npz.symlink_to(target)
    elif case == "runs_not_entries":
        summary["runs"] = [1]
    elif case == "truncated":
        npz.write_bytes(npz.read_bytes()[:200])
    elif case == "corrupt_member":
        data = bytearray(npz.read_bytes())
        data[300:340] = b"\xff" * 40
        npz.write_bytes(bytes(data))
    elif case == "zero_rows":
        _npz(npz, **{k: v[:0] for k, v in arrays.items()})
    elif case == "wrong_shape":
        _npz(npz, **{**arrays, "q": arrays["q"][:, :3]})
    elif case == "bomb":  # 3 GB of zeros in a few MB: refused from its header
        import zipfile

        header = {"descr": "<f8", "fortran_order": False, "shape": (62_500_000, 6)}
        with zipfile.ZipFile(npz, "w", zipfile.ZIP_DEFLATED) as zf:
            for k, v in arrays.items():
                with zf.open(f"{k}.npy", "w", force_zip64=True) as f:
                    if k == "q":
                        np.lib.format.write_array_header_1_0(f, header)
                        chunk = bytes(1 << 20)
                        for _ in range(5):  # enough to show the header is believed
                            f.write(chunk)
                    else:
                        np.lib.format.write_array(f, v)
    elif case == "bad_performance":
        summary["performance"] = {"eta0": "wide"}
    (run / "summary.json").write_text(json.dumps(summary))


PLOT_CASES = {"label_outside": "expected a label", "label_absolute": "expected a label",
              "link_outside": "expected a file inside", "runs_not_entries": "runs.0: expected",
              "truncated": "cannot read it as an auv-mj npz file",
              "corrupt_member": "cannot read it as an auv-mj npz file",
              "zero_rows": "expected a time series of at least 2 rows",
              "wrong_shape": "q: expected shape", "bomb": "expected at most 10,000,001 rows",
              "bad_performance": "performance: expected"}


@pytest.mark.parametrize("case", list(PLOT_CASES))
def test_plot_refuses_what_it_cannot_read(case, one_run, cwd, tmp_path, capsys):
    run = _copy_run(one_run, tmp_path / "run")
    _edit(case, run, tmp_path)
    before = sorted(p.name for p in run.iterdir())
    refused(["plot", run, "--quiet"], capsys, PLOT_CASES[case], cwd=cwd)
    assert sorted(p.name for p in run.iterdir()) == before  # no figures/ folder


def test_plot_of_a_sweep_with_string_metrics_skips_them(swept, cwd, tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    data = json.loads((swept[0] / "sweep.json").read_text())
    data["runs"][0]["metrics"]["x"]["e_f"] = "big"
    data["runs"][1]["metrics"] = "none"
    (out / "sweep.json").write_text(json.dumps(data))
    assert main(["plot", str(out), "--quiet"]) == EXIT_OK, capsys.readouterr().err
    assert (out / "figures" / "sweep_e_f.png").is_file()


# ------------------------------------------------------------------ interrupts keep finished work

def test_interrupted_sweep_writes_the_runs_finished_marked_interrupted(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "auv_mj.cli", "sweep", str(QUICK),
                             "--seeds", "0:300", "--jobs", "1", *SHORT, "--out", str(out)],
                            cwd=tmp_path, env=dict(os.environ, MUJOCO_GL="disable"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (
            not (out / "runs").is_dir() or len(list((out / "runs").iterdir())) < 3):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["status"] == "interrupted"
    assert len(summary["runs"]) >= 2 and summary["runs_not_done"]  # the third may be mid-store
    assert len(summary["runs"]) + len(summary["runs_not_done"]) == 600
    assert "Interrupted" in (out / "sweep.md").read_text()


# ------------------------------------------------------------------ a controller that raises

HOSTILE_CONTROLLER = '''
import numpy as np
from controllers.base import ParameterSpec, parse_parameters

PARAMETERS = {"mode": ParameterSpec("step", choices=("step", "reset", "telemetry", "shape",
                                                    "nan"))}


class HostileController:
    name = "hostile"
    requires_envelope = False
    estimates_velocity = False

    def __init__(self, **params):
        self.mode = parse_parameters(self.name, PARAMETERS, params)["mode"]

    def reset(self, task):
        if self.mode == "reset":
            raise ValueError("no task for me")

    def telemetry(self):
        if self.mode == "telemetry":
            return self.missing_attribute
        return {}

    def step(self, t, q_meas, ref):
        if self.mode == "step":
            return self.gains @ q_meas  # AttributeError at t = 0
        if self.mode == "shape":
            return np.zeros(3)
        if self.mode == "nan" and t > 0.02:
            return np.array([np.nan, 0, 0, 0, np.inf, 0])
        return np.zeros(6)
'''


@pytest.fixture
def hostile_controller(tmp_path, monkeypatch) -> Path:
    """A third-party controller ``hostile`` registered through the entry point."""
    site = tmp_path / "site"
    dist = site / "auv_mj_hostile-0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: auv-mj-hostile\nVersion: 0\n")
    (dist / "entry_points.txt").write_text(
        "[auv_mj.controllers]\nhostile = hostile_controllers:HostileController\n")
    (site / "hostile_controllers.py").write_text(HOSTILE_CONTROLLER)
    monkeypatch.syspath_prepend(str(site))
    return site / "hostile_controllers.py"


@pytest.mark.parametrize("mode, expect", [
    ("step", ("raised in step() at t = 0.0000 s: AttributeError", "hostile_controllers.py:")),
    ("reset", ("raised in reset() at t = 0.0000 s: ValueError: no task for me",
               "hostile_controllers.py:")),
    ("telemetry", ("raised in telemetry(): AttributeError", "hostile_controllers.py:")),
    ("shape", ("returned an array of shape (3,) from step() at t = 0.0000 s",
               "expected 6 finite numbers")),
    ("nan", ("returned a non-finite command [nan, 0, 0, 0, inf, 0] from step() at "
             "t = 0.0300 s", "expected 6 finite numbers"))])
def test_a_controller_that_raises_fails_only_its_own_run(mode, expect, hostile_controller,
                                                          cwd, tmp_path, capsys):
    scen = tmp_path / "s.yaml"
    scen.write_text(QUICK.read_text().replace(
        "  - name: openloop\n", f"  - name: hostile\n    params: {{mode: {mode}}}\n"))
    out = tmp_path / "out"
    status = main(["compare", str(scen), "--duration", "0.05", "--quiet", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == EXIT_DIVERGED, err
    assert "internal error" not in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    runs = {r["controller"]: r for r in summary["runs"]}
    assert runs["pid"]["status"] == "ok" and runs["hostile"]["status"] == "failed"
    reason = runs["hostile"]["reason"]
    assert reason.startswith("controller 'hostile' (hostile) ")
    for text in expect:
        assert text in reason, reason
    assert (out / "pid.npz").is_file() and (out / "comparison.rrd").is_file()


def test_a_run_the_engine_stops_is_diverged_with_its_outputs(cwd, tmp_path, capsys):
    """Floor contact and a 4 KiB arena: MuJoCo's mju_error (FatalError) when the run begins
    is that run's divergence (exit 1, everything written), not an internal error."""
    text = model_with('<compiler angle="radian" autolimits="true"/>',
                      '<compiler angle="radian" autolimits="true"/>\n  <size memory="4K"/>')
    text = text.replace('<light name="sun"', '<geom name="floor" type="plane" size="5 5 0.1" '
                        'pos="0 0 0.6" zaxis="0 0 -1"/>\n    <light name="sun"', 1)
    text = text.replace('<freejoint name="auv"/>', '<freejoint name="auv"/>\n' + "".join(
        f'      <geom type="sphere" size="0.3" pos="{x} 0 0" mass="0"/>\n' for x in (0, 0.5, -0.5)))
    scen = scenario_with_model(tmp_path, text)
    out = tmp_path / "out"
    status = main(["compare", str(scen), "--duration", "0.05", "--quiet", "--no-rrd",
                   "--out", str(out)])
    err = capsys.readouterr().err
    assert status == EXIT_DIVERGED, err
    assert "internal error" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert {r["status"] for r in summary["runs"]} == {"diverged"}
    assert all(r["reason"].startswith("MuJoCo stopped the run at t = 0.0000 s: mj_stackAlloc")
               for r in summary["runs"])
    assert (out / "table.md").is_file()


def test_an_engine_error_mid_run_keeps_the_rows_up_to_it(cwd, tmp_path, capsys):
    """The same arena, the floor 1 cm below the spheres and the open loop pushing down: the
    run begins, touches the floor at about 76 ms and MuJoCo stops it there; the run is
    diverged at that time, with every row before it (and no NaN)."""
    text = model_with('<compiler angle="radian" autolimits="true"/>',
                      '<compiler angle="radian" autolimits="true"/>\n  <size memory="4K"/>')
    text = text.replace('<light name="sun"', '<geom name="floor" type="plane" size="5 5 0.1" '
                        'pos="0 0 0.81" zaxis="0 0 -1"/>\n    <light name="sun"', 1)
    text = text.replace('<freejoint name="auv"/>', '<freejoint name="auv"/>\n' + "".join(
        f'      <geom type="sphere" size="0.3" pos="{x} 0 0" mass="0"/>\n' for x in (0, 0.5, -0.5)))
    scen = scenario_with_model(tmp_path, text)
    out = tmp_path / "out"
    status = main(["run", str(scen), "--duration", "0.2", "--quiet", "--no-rrd", "--out", str(out),
                   "--controller", "openloop",
                   "--set", "controllers.1.params.offset=[0, 0, 80, 0, 0, 0]"])
    err = capsys.readouterr().err
    assert status == EXIT_DIVERGED, err
    assert "internal error" not in err and "Traceback" not in err
    (run,) = json.loads((out / "summary.json").read_text())["runs"]
    assert run["status"] == "diverged"
    prefix = "MuJoCo stopped the run at t = "
    assert run["reason"].startswith(prefix) and "mj_stackAlloc" in run["reason"], run["reason"]
    t_stop = float(run["reason"][len(prefix):].split(" s:")[0])
    assert 0.02 < t_stop < 0.2  # mid-run, not when the run begins
    assert run["steps"] == round(t_stop / 1e-3)  # every row before the failing step
    with np.load(out / "openloop.npz") as npz:
        assert len(npz["t"]) == run["steps"] and np.isfinite(npz["q"]).all()
        assert npz["t"][-1] < t_stop
    assert (out / "table.md").is_file()


def test_interrupted_tune_keeps_its_trials(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "auv_mj.cli", "tune", str(QUICK),
                             "--controller", "pid", "--space", "params.kp=[1, 50, log]",
                             "--trials", "500", "--jobs", "1", *SHORT, "--out", str(out)],
                            cwd=tmp_path, env=dict(os.environ, MUJOCO_GL="disable"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (
            not (out / "runs").is_dir() or len(list((out / "runs").iterdir())) < 3):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)  # Ctrl-C (the sweep and league tests send SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "--resume" in err
    summary = json.loads((out / "tune.json").read_text())
    assert summary["status"] == "interrupted" and summary["trials_planned"] == 500
    assert len(summary["trials"]) >= 2 and summary["best_value"] is not None
    assert summary["stepping"] == STEPPING


def test_resumed_tune_goes_on_trial_for_trial(cwd, tmp_path, capsys):
    """One trial, then a second with --resume: the trials of one uninterrupted run of two
    (the sampler is deterministic for its seed and history; the first trial's runs are
    reused, not run again)."""
    tune = ["tune", str(QUICK), "--controller", "pid", "--space", "params.kp=[1, 50, log]",
            "--jobs", "1", *SHORT]
    victim = tmp_path / "victim"
    victim.write_text("precious")
    (tmp_path / "whole").mkdir()
    (tmp_path / "whole" / "quick_pid-tuned.yaml").symlink_to(victim)  # replaced, not followed
    assert main([*tune, "--trials", "2", "--out", str(tmp_path / "whole")]) == EXIT_OK
    assert victim.read_text() == "precious"
    assert not (tmp_path / "whole" / "quick_pid-tuned.yaml").is_symlink()
    assert main([*tune, "--trials", "1", "--out", str(tmp_path / "parts")]) == EXIT_OK
    runs_before = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "parts" / "runs").iterdir()}
    assert main([*tune, "--trials", "2", "--resume", "--out", str(tmp_path / "parts")]) == EXIT_OK
    whole = json.loads((tmp_path / "whole" / "tune.json").read_text())
    parts = json.loads((tmp_path / "parts" / "tune.json").read_text())
    assert len(whole["trials"]) == 2 and parts["trials"] == whole["trials"]
    assert parts["best"] == whole["best"]
    assert whole["stepping"] == parts["stepping"] == STEPPING
    assert {r["stepping"] for t in whole["trials"] for r in t["runs"]} == set(STEPPING)
    for name, stamp in runs_before.items():  # reused, not run again
        assert (tmp_path / "parts" / "runs" / name).stat().st_mtime_ns == stamp


def test_interrupted_league_marks_the_tasks_finished(tmp_path):
    """Two tasks: the first (one seed) finishes, the second (300 seeds) is interrupted:
    league.json holds the first, marked interrupted, and names the second as not done."""
    d = tmp_path / "league"
    d.mkdir()
    text = QUICK.read_text(encoding="utf-8").replace("duration: 5.0", "duration: 0.05")
    (d / "10_a.yaml").write_text(text.replace("name: quick_pid", "name: first"))
    (d / "20_b.yaml").write_text(text.replace("name: quick_pid", "name: second")
                                 + "sensors: {pose_noise_std: 0.001}\n")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "auv_mj.cli", "league", str(d), "--seeds",
                             "0:300", "--tune-trials", "0", "--jobs", "1", "--quiet",
                             "--out", str(out)], cwd=tmp_path,
                            env=dict(os.environ, MUJOCO_GL="disable"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (out / "league.json").exists():
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    league = json.loads((out / "league.json").read_text())
    assert league["status"] == "interrupted" and league["tasks_not_done"] == ["second"]
    assert [t["name"] for t in league["tasks"]] == ["first"]
    assert league["stepping"] == STEPPING
