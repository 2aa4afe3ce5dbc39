"""A controller that fails on purpose, for the fault-isolation tests of ``auv-mj sweep``.

Registered for a test only (a temporary ``auv_mj.controllers`` entry point on ``sys.path``,
see ``tests/studies/test_scale.py``), never installed. Its ``mode`` says how it fails once the
simulation has started (construction and reset, which the CLI does before any output,
always succeed): ``ok`` commands zero thrust, ``raise`` raises, ``kill`` kills its own
process with SIGKILL (as the kernel's OOM killer would), ``hang`` sleeps far longer than any
``--run-timeout`` of the tests.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from controllers.base import ParameterSpec, ReferenceSample, Task, parse_parameters

MODES = ("ok", "raise", "kill", "hang")
#: Simulated time after which the failure happens (s).
FAIL_AFTER = 0.05
#: How long ``hang`` sleeps (s).
HANG_S = 600.0

PARAMETERS = {"mode": ParameterSpec("ok", choices=MODES)}


class FaultyController:
    """Zero thrust, or a deliberate failure after :data:`FAIL_AFTER` seconds."""

    name: ClassVar[str] = "faulty"
    requires_envelope: ClassVar[bool] = False
    estimates_velocity: ClassVar[bool] = False

    def __init__(self, **params: Any):
        self.params = parse_parameters(self.name, PARAMETERS, params)
        self.mode = self.params["mode"]

    def reset(self, task: Task) -> None:
        """Nothing to prepare."""

    def telemetry(self) -> dict[str, np.ndarray]:
        return {}

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        if t >= FAIL_AFTER:
            if self.mode == "raise":
                raise RuntimeError(f"faulty controller raised at t = {t:.3f} s on purpose")
            if self.mode == "kill":
                os.kill(os.getpid(), signal.SIGKILL)
            if self.mode == "hang":
                time.sleep(HANG_S)
        return np.zeros(6)


def write_entry_point(site: Path) -> Path:
    """Make ``site`` a directory that registers ``faulty`` once it is on ``sys.path``.

    It holds a minimal ``dist-info`` whose ``auv_mj.controllers`` entry point names this
    module (which must be importable too: the tests put their own directory on the path).
    """
    dist = site / "auv_mj_faulty-0.dist-info"
    dist.mkdir(parents=True, exist_ok=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: auv-mj-faulty\nVersion: 0\n")
    (dist / "entry_points.txt").write_text(
        "[auv_mj.controllers]\nfaulty = faulty_controllers:FaultyController\n")
    return site


def faulty_scenario(quick: Path, path: Path) -> Path:
    """``quick`` (quick_pid.yaml) with its open-loop entry replaced by ``faulty``, at ``path``."""
    text = quick.read_text().replace("  - name: openloop", "  - name: faulty")
    path.write_text(text.replace("name: quick_pid", "name: faulty"))
    return path
