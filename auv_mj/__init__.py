"""auv-mj: a MuJoCo-based testbed for controlling autonomous underwater vehicles.

Frames and units everywhere: NED world frame, FRD body frame (Fossen), SI units, pose
``q = [x, y, z, phi, theta, psi]`` (ZYX Euler, unwrapped), body velocity
``nu = [u, v, w, p, q, r]``.

The curated API (the layers behind it: docs/guide.md, "The layer map")::

    load_scenario(path, overrides)      YAML -> a validated Scenario
    prepare(scenario, entry, index)     the physics and controller of one run
    simulate(scenario, run)             the closed loop -> RunResult
    run_metrics(result, ...)            the summary entry of a run (Tables 2 and 3)
    Plant, Vehicle, Environment, resolve_model, accelerate   the plant on its own

The names are imported on first use, so ``import auv_mj`` stays cheap (no numba, no MuJoCo).
"""

import importlib as _importlib
import os as _os

# Headless by default: dm_control probes a display at import time otherwise (and warns).
_os.environ.setdefault("MUJOCO_GL", "disable")

__version__ = "0.1.0"

#: public name -> the module that defines it
_API = {
    "load_scenario": "auv_mj.scenario.loader",
    "Scenario": "auv_mj.scenario.schema",
    "ScenarioError": "auv_mj.scenario.errors",
    "prepare": "auv_mj.run.assembly",
    "PreparedRun": "auv_mj.run.assembly",
    "simulate": "auv_mj.run.loop",
    "RunResult": "auv_mj.run.results",
    "run_metrics": "auv_mj.run.metrics",
    "Plant": "auv_mj.physics.plant",
    "Vehicle": "auv_mj.physics.vehicle",
    "resolve_model": "auv_mj.physics.vehicle",
    "Environment": "auv_mj.physics.disturbances",
    "accelerate": "auv_mj.compiled.admission",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'auv_mj' has no attribute {name!r}")
    value = getattr(_importlib.import_module(module), name)
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
