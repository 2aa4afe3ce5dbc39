"""Step rates: MuJoCo's own ``mj_step`` on the vehicle model vs the testbed's loop.

Usage: ``python bench/bench_loop.py [STEPS]`` from the repository root. Prints steps per
second for: bare ``mj_step`` (MuJoCo alone, same MJCF, fluid model on), the plant (split
step + custom hydrodynamics + disturbances), and the closed loop of
``scenarios/paper_nominal.yaml`` with each controller (no recording).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from auv_mj.environment import Environment
from auv_mj.plant import Plant
from auv_mj.scenario import load_scenario
from auv_mj.simulation import prepare, simulate
from auv_mj.vehicle import Vehicle, resolve_model

ROOT = Path(__file__).resolve().parents[1]


def rate(fn, steps: int) -> float:
    t0 = time.perf_counter()
    fn(steps)
    return steps / (time.perf_counter() - t0)


def bare_mujoco(steps: int) -> None:
    v = Vehicle(resolve_model("elhaki2020"))
    m, d = v.model, v.data
    d.qvel[:] = [0.5, 0.1, 0.0, 0.0, 0.0, 0.1]
    for _ in range(steps):
        mujoco.mj_step(m, d)


def plant_only(steps: int) -> None:
    p = Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(), dt=1e-3)
    tau = np.full(6, 10.0)
    for _ in range(steps):
        p.step(tau)


def closed_loop(label: str, steps: int) -> float:
    sc = load_scenario(ROOT / "scenarios/paper_nominal.yaml",
                       [f"simulation.duration={steps * 1e-3}",
                        "controllers=[{name: ppc_nn}, {name: nppofc}, {name: pid}, "
                        "{name: openloop}]"])
    i = sc.controller_labels().index(label)
    res = simulate(sc, prepare(sc, sc.controllers[i], i))
    return res.arrays.n / res.wall_time_s


def main() -> None:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 20_000
    base = rate(bare_mujoco, steps)
    print(f"{'bare mj_step (MuJoCo alone)':<40} {base:>10,.0f} steps/s")
    r = rate(plant_only, steps)
    print(f"{'plant (hydrodynamics + disturbances)':<40} {r:>10,.0f} steps/s  ({base / r:.1f}x slower)")
    for label in ("openloop", "pid", "nppofc", "ppc_nn"):
        r = closed_loop(label, steps)
        print(f"{'closed loop, ' + label:<40} {r:>10,.0f} steps/s  ({base / r:.1f}x slower)")


if __name__ == "__main__":
    main()
