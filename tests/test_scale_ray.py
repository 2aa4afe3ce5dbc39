"""The Ray backend: the same sweep gives the same ``sweep.json`` as local processes.

One local Ray instance serves the whole module (its start-up costs seconds); the sweep's
backend uses an instance that is already initialised as it is.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'auv-mj[ray]')")

QUICK = Path(__file__).resolve().parents[1] / "scenarios" / "quick_pid.yaml"
SWEEP = ["--duration", "2", "--seeds", "0:2", "--grid", "sensors.pose_noise_std=[0, 0.02]",
         "--jobs", "2", "--quiet"]


@pytest.fixture(scope="module")
def local_ray(tmp_path_factory):
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             logging_level=logging.WARNING, object_store_memory=100 * 2**20,
             _temp_dir=str(tmp_path_factory.mktemp("ray")))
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
