"""The BlueROV2s in moving water: MuJoCo's fluid model (drag, lift, Kirchhoff terms) sees the
current through ``opt.wind``, the custom terms (linear and quadratic damping, the added-mass
frame term) take the relative velocity, so a thrustless vehicle drifts with the current."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_mj.compiled import accelerate
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, resolve_model
from auv_mj.physics.water import WaterField


@pytest.mark.parametrize("name", ["bluerov2", "bluerov2_heavy"])
def test_thrustless_bluerov2_drifts_with_the_current(name):
    speed, heading, dt = 0.3, math.radians(90), 2e-3
    plant = Plant(Vehicle(resolve_model(name)), dt=dt,
                  water=WaterField(constant=(speed, heading, 0.0)))
    accelerate(plant)
    plant.reset(np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]), np.zeros(6))
    for _ in range(round(30.0 / dt)):
        plant.step(np.zeros(plant.model.nu))
    v = plant.data.qvel[0:2]  # horizontal: buoyancy makes the vehicle rise or sink
    vc = speed * np.array([math.cos(heading), math.sin(heading)])
    assert np.linalg.norm(v - vc) < 0.01 * speed, (v, vc)
    # in still water the same vehicle stays put horizontally
    still = Plant(Vehicle(resolve_model(name)), dt=dt)
    accelerate(still)
    still.reset(np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]), np.zeros(6))
    for _ in range(round(2.0 / dt)):
        still.step(np.zeros(still.model.nu))
    assert np.abs(still.data.qvel[0:2]).max() < 1e-6
