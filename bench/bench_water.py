"""Cost of the moving water in the plant: open-loop steps/s in still water, in a constant
current, and in a Gauss-Markov current with 50 JONSWAP wave components.

    python bench/bench_water.py [steps]
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from auv_mj.compiled import accelerate
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, resolve_model
from auv_mj.physics.water import GaussMarkovProcess, WaterField, WaveComponents
from auv_mj.streams import RandomStreams


def fields() -> dict[str, WaterField | None]:
    s = RandomStreams(0)
    return {
        "still water": None,
        "constant current": WaterField(constant=(0.3, math.radians(90), 0.0)),
        "Gauss-Markov + 50 waves": WaterField(
            speed=GaussMarkovProcess(0.3, 0.05, 0.02, 0.0, 0.6, 0.1, s.stream("current_speed")),
            waves=WaveComponents.from_jonswap(0.5, 6.0, 3.3, 0.0, 50, s.stream("sea_state"))),
    }


def main(steps: int = 20_000) -> None:
    tau = np.array([10.0, 5.0, 3.0, 0.5, 0.5, 0.5])
    for name, field in fields().items():
        plant = Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(), water=field)
        accelerate(plant)  # its compiled twins, as a run's plant
        plant.reset(np.array([0, 0, 5.0, 0, 0, 0]), np.zeros(6))
        t0 = time.perf_counter()
        for _ in range(steps):
            plant.step(tau)
        wall = time.perf_counter() - t0
        print(f"{name:>26}: {steps / wall:9.0f} steps/s  {1e6 * wall / steps:6.1f} us/step")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20_000)
