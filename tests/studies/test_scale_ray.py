"""The Ray backend: the same sweep gives the same ``sweep.json`` as local processes.

One local Ray instance serves the whole module (its start-up costs seconds); the sweep's
backend uses an instance that is already initialised as it is. One test runs the command
line in a fresh process instead, where the backend starts (and stops) an instance itself,
its default.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from faulty_controllers import faulty_scenario, write_entry_point

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_OK, main

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'auv-mj[ray]')")

TESTS = Path(__file__).resolve().parents[1]  # tests/, where the helper modules are
QUICK = TESTS.parent / "scenarios" / "quick_pid.yaml"
SWEEP = ["--duration", "2", "--seeds", "0:2", "--grid", "sensors.pose_noise_std=[0, 0.02]",
         "--jobs", "2", "--quiet"]


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A directory registering the ``faulty`` test controller (see faulty_controllers.py)."""
    return write_entry_point(tmp_path_factory.mktemp("site"))


@pytest.fixture(scope="module")
def local_ray(tmp_path_factory, site):
    # Ray workers do not inherit the driver's sys.path: the test controller reaches them
    # through PYTHONPATH
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             logging_level=logging.WARNING, object_store_memory=100 * 2**20,
             _temp_dir=str(tmp_path_factory.mktemp("ray")),
             runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join([str(site), str(TESTS)])}})
    yield ray
    ray.shutdown()


def cli(capsys, *argv) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_ray_and_process_backends_give_the_same_sweep(local_ray, tmp_path, capsys):
    results = {}
    for backend in ("process", "ray"):
        out = tmp_path / backend
        rc, _, err = cli(capsys, "sweep", QUICK, *SWEEP, "--backend", backend, "--out", out)
        assert rc == EXIT_OK, err
        results[backend] = json.loads((out / "sweep.json").read_text())
        records = [json.loads(p.read_text()) for p in (out / "runs").glob("*.json")]
        assert len(records) == 8 and {r["backend"] for r in records} == {backend}
    process, on_ray = results["process"], results["ray"]
    assert len(process["runs"]) == 8
    assert [r["metrics"] for r in on_ray["runs"]] == [r["metrics"] for r in process["runs"]]
    assert on_ray == process  # statistics included, bit for bit


def test_an_unreachable_address_is_refused(local_ray, tmp_path, capsys):
    out = tmp_path / "sweep"
    rc, _, err = cli(capsys, "sweep", QUICK, "--duration", "0.1", "--backend", "ray",
                     "--address", "127.0.0.1:1", "--out", out)
    assert rc == EXIT_BAD_INPUT
    assert "--address" in err and "127.0.0.1:1" in err and "Traceback" not in err
    assert not out.exists()


def test_failing_ray_tasks_are_recorded_and_the_others_finish(local_ray, site, tmp_path,
                                                              monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(TESTS))
    monkeypatch.syspath_prepend(str(site))
    scenario = faulty_scenario(QUICK, tmp_path / "faulty.yaml")
    out = tmp_path / "sweep"
    rc, _, err = cli(capsys, "sweep", scenario, "--duration", "0.3", "--jobs", "2",
                     "--grid", "controllers.1.params.mode=[ok, raise, kill, hang]",
                     "--run-timeout", "20", "--backend", "ray", "--out", out, "--quiet")
    assert rc == EXIT_DIVERGED, err
    runs = {(r["controller"], r["overrides"][0].split("=")[1]): r
            for r in json.loads((out / "sweep.json").read_text())["runs"]}
    assert [runs["pid", m]["status"] for m in ("ok", "raise", "kill", "hang")] == ["ok"] * 4
    assert runs["faulty", "ok"]["status"] == "ok"
    assert "RuntimeError: faulty controller raised" in runs["faulty", "raise"]["reason"]
    assert "worker process died" in runs["faulty", "kill"]["reason"]
    assert "--run-timeout 20 s" in runs["faulty", "hang"]["reason"]


def test_tune_on_ray_tries_what_it_tries_on_processes(local_ray, tmp_path, capsys):
    results = []
    for backend in ("process", "ray"):
        out = tmp_path / f"tune-{backend}"
        rc, _, err = cli(capsys, "tune", QUICK, "--controller", "pid", "--duration", "0.2",
                         "--space", "params.kd=[1, 80, log]", "--trials", "2", "--jobs", "1",
                         "--backend", backend, "--out", out, "--quiet")
        assert rc == EXIT_OK, err
        results.append(json.loads((out / "tune.json").read_text()))
    assert results[0]["trials"] == results[1]["trials"]


def processes_mentioning(text: str) -> list[str]:
    """Command lines of the live processes that contain ``text`` (read from /proc)."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            args = cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # the process has exited meanwhile
            continue
        if text in args:
            found.append(args)
    return found


def test_sweep_on_ray_starts_and_stops_its_own_local_instance(tmp_path):
    """A fresh process with no Ray instance: ``sweep --backend ray`` starts a local one
    (``--jobs`` CPUs, in a temporary directory of its own), runs the sweep on it and shuts
    it down at the end: neither a Ray process nor the temporary directory outlives the
    command. (That the results equal those on local processes is the first test's; this
    one costs a Ray start-up, ~10 s, so it runs one worker and two runs.)"""
    if not Path("/proc/self/cmdline").exists():
        pytest.skip("needs /proc to look for the instance's processes")
    # Ray's unix sockets live under the instance's directory: keep TMPDIR short (108 bytes)
    tmp = Path(tempfile.mkdtemp(prefix="auvmj-test-"))
    out = tmp_path / "sweep"
    try:
        env = dict(os.environ, TMPDIR=str(tmp), MUJOCO_GL="disable", RAY_USAGE_STATS_ENABLED="0")
        env.pop("RAY_ADDRESS", None)  # no cluster to join
        log = tmp_path / "stderr.txt"
        with log.open("w") as stderr:
            proc = subprocess.Popen(
                [sys.executable, "-m", "auv_mj.cli", "sweep", str(QUICK), "--duration", "0.2",
                 "--seeds", "0:1", "--jobs", "1", "--quiet", "--backend", "ray", "--out",
                 str(out)], env=env, stdout=subprocess.DEVNULL, stderr=stderr)
            raylets = set()  # the instance's raylet, seen while the command runs
            deadline = time.monotonic() + 300
            while proc.poll() is None and time.monotonic() < deadline:
                raylets |= {a for a in processes_mentioning(str(tmp)) if "raylet" in a.split()[0]}
                time.sleep(0.1)
            if proc.poll() is None:
                proc.kill()
            proc.wait()
        err = log.read_text()
        assert proc.returncode == EXIT_OK, err
        assert "Traceback" not in err
        assert raylets, "no Ray instance was started in the command's temporary directory"
        deadline = time.monotonic() + 30
        while processes_mentioning(str(tmp)) and time.monotonic() < deadline:
            time.sleep(0.2)  # the instance's processes exit after ray.shutdown()
        assert not processes_mentioning(str(tmp)), "a Ray process of the sweep outlived it"
        assert list(tmp.iterdir()) == [], "the instance's temporary directory is left behind"
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    runs = json.loads((out / "sweep.json").read_text())["runs"]
    assert sorted((r["controller"], r["status"]) for r in runs) == [("openloop", "ok"), ("pid", "ok")]
    records = [json.loads(p.read_text()) for p in (out / "runs").glob("*.json")]
    assert len(records) == 2 and {r["backend"] for r in records} == {"ray"}
