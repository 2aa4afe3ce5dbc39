"""Sweeps at scale: fault isolation and resuming (process backend), Ray equivalence."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_OK, main
from auv_mj.studies.sweep import SweepPoint, plan_runs

TESTS = Path(__file__).resolve().parents[1]  # tests/, where the helper modules are
QUICK = TESTS.parent / "scenarios" / "quick_pid.yaml"


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture
def faulty(tmp_path, monkeypatch) -> Path:
    """Register ``faulty`` (tests/faulty_controllers.py) through a temporary entry point.

    The entry point is a ``dist-info`` directory on ``sys.path``; spawned workers inherit
    ``sys.path``, so they find it too. Returns a scenario file with a ``faulty`` and a
    ``pid`` entry.
    """
    from faulty_controllers import faulty_scenario, write_entry_point

    monkeypatch.syspath_prepend(str(TESTS))
    monkeypatch.syspath_prepend(str(write_entry_point(tmp_path / "site")))
    return faulty_scenario(QUICK, tmp_path / "faulty.yaml")


def test_failing_workers_are_recorded_and_the_others_finish(faulty, tmp_path, capsys):
    out = tmp_path / "sweep"
    rc, _, err = cli(capsys, "sweep", faulty, "--duration", "0.3", "--jobs", "2",
                     "--grid", "controllers.1.params.mode=[ok, raise, kill, hang]",
                     "--run-timeout", "8", "--out", out, "--quiet")
    assert rc == EXIT_DIVERGED, err
    summary = json.loads((out / "sweep.json").read_text())
    runs = {(r["controller"], r["overrides"][0].split("=")[1]): r for r in summary["runs"]}
    assert len(runs) == 8
    assert all(runs["pid", mode]["status"] == "ok" for mode in ("ok", "raise", "kill", "hang"))
    assert runs["faulty", "ok"]["status"] == "ok"
    raised, killed, hung = (runs["faulty", m] for m in ("raise", "kill", "hang"))
    assert raised["status"] == killed["status"] == hung["status"] == "failed"
    assert "RuntimeError: faulty controller raised" in raised["reason"]
    assert "killed by SIGKILL" in killed["reason"]
    assert "--run-timeout 8 s" in hung["reason"]
    assert summary["statistics"]["faulty"]["failed_runs"] == 3
    assert summary["statistics"]["pid"]["failed_runs"] == 0
    assert "## Failed runs (3)" in (out / "sweep.md").read_text()
    assert len(list((out / "runs").glob("*.json"))) == 8  # failed runs are recorded too


#: Runs of the interrupted sweep (2 controllers x 20 seeds): enough that the signal, sent
#: once two have finished, arrives while runs are left (with 6 the last four could finish
#: before it on a fast or briefly idle core, and the signal then hit the writing of the
#: finished sweep instead)
N_RESUME_RUNS = 40


def _sweep_cmd(out: Path) -> list[str]:
    return ["sweep", str(QUICK), "--duration", "0.5", "--seeds", f"0:{N_RESUME_RUNS // 2}",
            "--jobs", "1", "--out", str(out)]


def test_an_interrupted_sweep_resumes_without_running_a_finished_run_again(tmp_path, capsys):
    out = tmp_path / "resumed"
    # (a shell starting us in the background makes SIGINT ignored: the child restores it)
    proc = subprocess.Popen([sys.executable, "-m", "auv_mj.cli", *_sweep_cmd(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = out / "runs"
    deadline = time.monotonic() + 120
    while len(list(runs.glob("*.json"))) < 2 and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err
    # the runs finished are kept in sweep.json, marked interrupted (resume rewrites it)
    partial = json.loads((out / "sweep.json").read_text())
    assert partial["status"] == "interrupted" and partial["runs_not_done"]
    kept = {p.name: p.read_bytes() for p in runs.glob("*.json")}
    assert 2 <= len(kept) < N_RESUME_RUNS
    rc, stdout, err = cli(capsys, *_sweep_cmd(out), "--resume")
    assert rc == EXIT_OK, err
    assert (f"{len(kept)} of {N_RESUME_RUNS} runs were already finished, "
            f"{N_RESUME_RUNS - len(kept)} run now") in stdout
    assert {p.name: p.read_bytes() for p in runs.glob("*.json") if p.name in kept} == kept
    whole = tmp_path / "whole"
    rc, _, err = cli(capsys, *_sweep_cmd(whole), "--quiet")
    assert rc == EXIT_OK, err
    assert (out / "sweep.json").read_bytes() == (whole / "sweep.json").read_bytes()
    assert len(list(runs.glob("*.json"))) == N_RESUME_RUNS


def test_resume_needs_the_output_directory(capsys):
    rc, _, err = cli(capsys, "sweep", QUICK, "--duration", "0.1", "--resume")
    assert rc == EXIT_BAD_INPUT and "--resume" in err


def test_the_ray_backend_without_ray_is_refused(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    out = tmp_path / "sweep"
    rc, _, err = cli(capsys, "sweep", QUICK, "--duration", "0.1", "--backend", "ray",
                     "--out", out)
    assert rc == EXIT_BAD_INPUT
    assert "--backend" in err and "pip install 'auv-mj[ray]'" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("flags, key", [
    (["--address", "127.0.0.1:1"], "--address"),  # needs --backend ray
    (["--run-timeout", "0"], "--run-timeout"),
])
def test_bad_backend_flags_are_refused(tmp_path, capsys, flags, key):
    out = tmp_path / "sweep"
    rc, _, err = cli(capsys, "sweep", QUICK, "--duration", "0.1", "--out", out, *flags)
    assert rc == EXIT_BAD_INPUT and key in err and "Traceback" not in err
    assert not out.exists()


def test_a_run_key_changes_with_what_changes_the_result():
    points = [SweepPoint(0, 0), SweepPoint(1, 1), SweepPoint(2, 0, ("sensors.pose_noise_std=0.01",))]
    base = plan_runs(QUICK, [], points, [0, 1])
    keys = [job.key for job in base]
    assert len(set(keys)) == 6  # seeds, overrides and controllers all count
    assert keys == [job.key for job in plan_runs(QUICK, [], points, [0, 1])]  # stable
    assert keys != [job.key for job in plan_runs(QUICK, ["controllers.0.params.kd=3"], points,
                                                 [0, 1])]
    described = plan_runs(QUICK, ["description=another text"], points, [0, 1])
    assert [job.key for job in described] == keys  # free text changes no result
    # each job carries its scenario's content with its one entry, not the file's path
    assert all(len(job.scenario["controllers"]) == 1 for job in base)
    assert base[1].scenario["controllers"][0]["label"] == "openloop"
    assert base[0].scenario["vehicle"]["model"] == "elhaki2020"
