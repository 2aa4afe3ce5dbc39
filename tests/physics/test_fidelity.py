"""The fidelity contract (docs/physics.md): the MuJoCo plant matches an independent RK4 of eq. (1).

Both are driven open loop by the same sinusoidal thrust on all six axes (below saturation)
and the same δ(t), Δ(t) for 20 s. ``python bench/fidelity.py`` prints the same figures.
"""

from __future__ import annotations

import fossen_reference as ref
import numpy as np
import pytest

from auv_mj.compiled import accelerate
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, resolve_model

AMPLITUDE = np.array([40.0, 30.0, 40.0, 8.0, 10.0, 8.0])  # below the ±80 saturation
FREQUENCY = np.array([0.3, 0.4, 0.25, 0.5, 0.35, 0.45])
PHASE = np.arange(6) * 0.7
Q0 = np.array([1.0, -2.0, 3.0, 0.1, -0.1, 0.5])
NU0 = np.array([1.0, 0.5, -0.3, 0.2, -0.1, 0.3])
DURATION = 20.0
SAMPLE = 0.1


def thrust(t: float) -> np.ndarray:
    return AMPLITUDE * np.sin(FREQUENCY * t + PHASE)


def kinematic(t: float) -> np.ndarray:
    return 0.1 * np.sin(0.2 * t + np.pi / np.arange(1, 7))


def dynamic(t: float, nu: np.ndarray) -> np.ndarray:
    return 0.3 * np.sign(nu) + 0.3 * np.sin(0.1 * t) + 1.0 * np.sin(0.5 * t)


def reference_trajectory(h: float = 5e-4) -> np.ndarray:
    _, x = ref.integrate(np.concatenate([Q0, NU0]), DURATION, h, thrust, kinematic, dynamic,
                         record_every=round(SAMPLE / h))
    return x


def plant_errors(x_ref: np.ndarray, dt: float) -> dict[str, float]:
    """Max position (m), attitude (deg) and velocity errors of the plant against ``x_ref``."""
    plant = Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(td=1.0), dt=dt)
    accelerate(plant)
    plant.reset(Q0, NU0)
    q, nu = np.zeros(6), np.zeros(6)
    every = round(SAMPLE / dt)
    pos, att, vel = 0.0, 0.0, 0.0
    for k in range(round(DURATION / dt)):
        plant.step(thrust(k * dt))
        if (k + 1) % every == 0:
            plant.truth(q, nu)
            row = x_ref[(k + 1) // every]
            pos = max(pos, float(np.linalg.norm(q[:3] - row[:3])))
            att = max(att, float(np.degrees(np.abs(q[3:] - row[3:6]).max())))
            vel = max(vel, float(np.abs(nu - row[6:]).max()))
    return {"position_m": pos, "attitude_deg": att, "velocity": vel}


@pytest.fixture(scope="module")
def x_ref() -> np.ndarray:
    return reference_trajectory()


def test_reference_path_is_several_metres_long(x_ref):
    length = np.linalg.norm(np.diff(x_ref[:, :3], axis=0), axis=1).sum()
    assert length > 5.0


def test_plant_matches_independent_rk4_of_eq1_and_converges(x_ref):
    coarse = plant_errors(x_ref, 1e-3)
    fine = plant_errors(x_ref, 5e-4)
    assert coarse["position_m"] < 0.01
    assert coarse["attitude_deg"] < 0.5
    # first-order integrator: halving dt must shrink every error (by about half)
    for key in coarse:
        assert fine[key] < 0.75 * coarse[key], (key, coarse, fine)
