"""The ctypes fallback of auv_mj.compiled.mujoco_c: compilation off at import (``AUV_MJ_NO_JIT=1``).

The kernels of auv_mj.compiled.loop are then plain Python, and they call MuJoCo's C functions
(``mj_step1``, ``mj_step2``, ``mj_factorM``, ``mju_quat2Mat``, ``mj_integratePos``) and view
MjData's memory (``f64_view``) through ctypes instead of numba. The switch is read when the
modules are imported, so the checks run in a fresh interpreter started with the variable set;
there, unsetting it afterwards lets the stepper build its kernels (as Python) for a plant.
The references are the code that never calls through those addresses: the plant's own
steps through the MuJoCo bindings, and the Python loop of auv_mj.run.loop.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]

SCRIPT = r'''
import json, os, sys, types
import numpy as np
from auv_mj.compiled import mujoco_c as _mujoco_c
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.scenario.loader import load_scenario
from auv_mj.run.loop import prepare, simulate
from auv_mj.compiled import accelerate
from auv_mj.compiled.stepper import PlantKernels
from auv_mj.physics.vehicle import Vehicle, resolve_model

out = {"numba_imported": "numba" in sys.modules,
       "plain_functions": all(isinstance(f, types.FunctionType) for f in (
           _mujoco_c.call_mj, _mujoco_c.call_mj_integrate_pos, _mujoco_c.f64_view))}

# f64_view: a view of the memory at an address, not a copy
a = np.arange(5.0)
view = _mujoco_c.f64_view(a.ctypes.data, 5)
view[2] = -7.0
out["view"] = a.tolist()

# the paper's plant (kinematic drift: mju_quat2Mat and mj_integratePos too), 300 steps of a
# varying command: kernels through ctypes against the plant's steps through the bindings
plants = [Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(), dt=1e-3)
          for _ in range(2)]
q0, nu0 = np.array([0.3, -0.2, 0.1, 0.05, -0.04, 0.2]), np.array([0.2, 0.1, -0.1, 0.05, 0.02, -0.1])
for p in plants:
    p.reset(q0, nu0)
out["stepping_while_set"] = [accelerate(p) for p in plants]
out["kernels_while_set"] = [p.kernels is not None for p in plants]
through_ctypes, bindings = plants
os.environ.pop("AUV_MJ_NO_JIT")
through_ctypes.use_kernels(PlantKernels)  # (built as admission would, the switch now off)
start = through_ctypes.data.qpos.copy()
for k in range(300):
    tau = 60.0 * np.sin(0.01 * k + np.arange(6))
    for p in plants:
        p.step(tau)
out["plant"] = {name: [getattr(p.data, name).tolist() for p in plants] for name in ("qpos", "qvel")}
out["plant_t"] = [p.t for p in plants]
out["moved"] = float(np.abs(through_ctypes.data.qpos - start).max())

# a whole run (noisy pid, 0.3 s): the compiled loop's Python code through ctypes against the
# Python loop (AUV_MJ_NO_JIT set again for it)
sc = load_scenario(sys.argv[1], ["simulation.duration=0.3", "sensors.pose_noise_std=0.01"])
runs = {}
for mode in ("loop", "kernels"):
    if mode == "loop":
        os.environ["AUV_MJ_NO_JIT"] = "1"
    else:
        os.environ.pop("AUV_MJ_NO_JIT")
    run = prepare(sc, sc.controllers[0], 0)
    result = simulate(sc, run)
    runs[mode] = {"kernels": run.plant.kernels is not None, "status": result.status,
                  "n": result.arrays.n,
                  "rows": {k: v.tolist() for k, v in result.arrays.trimmed().items()}}
out["runs"] = runs
print(json.dumps(out))
'''


def run_with_jit_off() -> dict:
    env = dict(os.environ, AUV_MJ_NO_JIT="1", MUJOCO_GL="disable")
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(REPO / "scenarios" / "quick_pid.yaml")],
                          env=env, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def test_with_compilation_off_at_import_the_kernels_call_mujoco_through_ctypes():
    out = run_with_jit_off()
    # the fallback is what runs: no numba, plain Python functions, and no kernels for a
    # plant while the variable is set
    assert not out["numba_imported"]
    assert out["plain_functions"]
    assert out["kernels_while_set"] == [False, False]
    assert out["stepping_while_set"] == ["python: AUV_MJ_NO_JIT is set"] * 2
    assert out["view"] == [0.0, 1.0, -7.0, 3.0, 4.0]
    # one plant step at a time: the same float operations as the bindings, to the last bit
    assert out["moved"] > 1e-3
    for name, (through_ctypes, bindings) in out["plant"].items():
        assert through_ctypes == bindings, name
    assert out["plant_t"][0] == out["plant_t"][1]
    # a whole run: the loop kernels (rows, measurement, the controller's step) through ctypes
    # give the Python loop's rows, to rounding (1e-12 of each array's largest value)
    loop, kernels = out["runs"]["loop"], out["runs"]["kernels"]
    assert (loop["kernels"], kernels["kernels"]) == (False, True)
    assert loop["status"] == kernels["status"] == "ok" and loop["n"] == kernels["n"] == 300
    assert loop["rows"].keys() == kernels["rows"].keys()
    for key, expected in loop["rows"].items():
        x, y = np.array(kernels["rows"][key]), np.array(expected)
        assert x.shape == y.shape, key
        scale = max(float(np.abs(y).max()), 1.0) if y.size else 1.0
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * scale, err_msg=key)
