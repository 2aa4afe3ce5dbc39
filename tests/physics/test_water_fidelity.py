"""Fidelity in moving water: the MuJoCo plant matches an independent RK4 of Fossen's
relative-velocity form (``fossen_reference.rhs_relative``), with a constant depth-sheared
current and with a time-varying one (Gauss-Markov speed and heading plus JONSWAP waves).

The same open-loop thrust, δ(t) and Δ(t) as ``test_fidelity.py``, and its tolerances. The
reference computes the water velocity, its rate and its gradient itself, from the field's
primitive parameters (current vector, profile table, Gauss-Markov samples, wave components).
"""

from __future__ import annotations

import math

import fossen_reference as ref
import numpy as np
import pytest
from test_fidelity import NU0, Q0, dynamic, kinematic, thrust

from auv_mj.compiled import accelerate
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, resolve_model
from auv_mj.physics.water import GaussMarkovProcess, TableProfile, WaterField, WaveComponents
from auv_mj.streams import RandomStreams

DURATION = 10.0
SAMPLE = 0.1
G = 9.81

# case A: constant current, 60 deg heading, 10 deg downward, sheared with depth
SPEED, HEADING, VERTICAL = 0.3, math.radians(60.0), math.radians(10.0)
DEPTHS, FACTORS = np.array([0.0, 2.0, 6.0]), np.array([1.0, 0.6, 0.3])
# case B: Gauss-Markov speed and heading (sampled every GM_STEP s) plus waves
GM_STEP = 0.1


def constant_field() -> WaterField:
    return WaterField(constant=(SPEED, HEADING, VERTICAL), profile=TableProfile(DEPTHS, FACTORS))


def varying_field(seed: int = 3) -> WaterField:
    s = RandomStreams(seed)
    speed = GaussMarkovProcess(0.3, 0.2, 0.08, 0.0, 0.6, GM_STEP, s.stream("current_speed"))
    heading = GaussMarkovProcess(1.0, 0.1, 0.15, None, None, GM_STEP, s.stream("current_direction"))
    waves = WaveComponents.from_jonswap(0.4, 5.0, 3.3, math.radians(30.0), 12, s.stream("sea_state"))
    return WaterField(speed=speed, direction=heading, vertical_angle=math.radians(-5.0),
                      waves=waves)


def reference_water_constant():
    c = SPEED * np.array([math.cos(VERTICAL) * math.cos(HEADING),
                          math.cos(VERTICAL) * math.sin(HEADING), math.sin(VERTICAL)])

    def fn(p, t):
        z = p[2]
        f = np.interp(z, DEPTHS, FACTORS)
        i = np.searchsorted(DEPTHS, z)
        slope = 0.0 if i == 0 or i == len(DEPTHS) else (
            (FACTORS[i] - FACTORS[i - 1]) / (DEPTHS[i] - DEPTHS[i - 1]))
        grad = np.zeros((3, 3))
        grad[:, 2] = c * slope
        return f * c, np.zeros(3), grad

    return fn


def reference_water_varying(field: WaterField):
    n = round(DURATION / GM_STEP) + 2
    V = field.speed.generate(n)
    B = field.direction.generate(n)
    alpha = math.radians(-5.0)
    wc = field.waves.components
    a, w, ph, beta = wc.amplitude, wc.frequency, wc.phase, wc.direction
    k = w**2 / G
    dirw = np.array([math.cos(beta), math.sin(beta)])

    def fn(p, t):
        j = min(int(t / GM_STEP + 1e-9), n - 2)
        s = t / GM_STEP - j
        v_, b_ = V[j] + s * (V[j + 1] - V[j]), B[j] + s * (B[j + 1] - B[j])
        vd, bd = (V[j + 1] - V[j]) / GM_STEP, (B[j + 1] - B[j]) / GM_STEP
        e = np.array([math.cos(alpha) * math.cos(b_), math.cos(alpha) * math.sin(b_), math.sin(alpha)])
        de = np.array([-math.cos(alpha) * math.sin(b_), math.cos(alpha) * math.cos(b_), 0.0])
        vel, acc = v_ * e, vd * e + v_ * bd * de
        # deep-water Airy waves (z down, depth d = z): u_h = sum a w e^{-kd} cos(theta),
        # w_down = -sum a w e^{-kd} sin(theta), theta = k xi - w t + phase
        d = max(p[2], 0.0)
        th = k * (p[0] * dirw[0] + p[1] * dirw[1]) - w * t + ph
        E = a * w * np.exp(-k * d)
        sn, cs = np.sin(th), np.cos(th)
        uh, wd = E @ cs, -(E @ sn)
        ut, wt = (E * w) @ sn, (E * w) @ cs
        ks, kc = (E * k) @ sn, (E * k) @ cs
        vel = vel + np.array([uh * dirw[0], uh * dirw[1], wd])
        acc = acc + np.array([ut * dirw[0], ut * dirw[1], wt])
        dz = 1.0 if p[2] > 0 else 0.0
        duh = np.array([-ks * dirw[0], -ks * dirw[1], -dz * kc])  # d u_h / d(x, y, z)
        dwd = np.array([-kc * dirw[0], -kc * dirw[1], dz * ks])
        grad = np.array([dirw[0] * duh, dirw[1] * duh, dwd])
        return vel, acc, grad

    return fn


def reference_trajectory(water_fn, h: float = 5e-3) -> np.ndarray:
    _, x = ref.integrate(np.concatenate([Q0, NU0]), DURATION, h, thrust, kinematic, dynamic,
                         record_every=round(SAMPLE / h), water_fn=water_fn)
    return x


def plant_errors(x_ref: np.ndarray, dt: float, field: WaterField) -> dict[str, float]:
    plant = Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(td=1.0), dt=dt,
                  water=field)
    accelerate(plant)
    plant.reset(Q0, NU0)
    q, nu = np.zeros(6), np.zeros(6)
    every = round(SAMPLE / dt)
    pos = att = vel = 0.0
    for k in range(round(DURATION / dt)):
        plant.step(thrust(k * dt))
        if (k + 1) % every == 0:
            plant.truth(q, nu)
            row = x_ref[(k + 1) // every]
            pos = max(pos, float(np.linalg.norm(q[:3] - row[:3])))
            att = max(att, float(np.degrees(np.abs(q[3:] - row[3:6]).max())))
            vel = max(vel, float(np.abs(nu - row[6:]).max()))
    return {"position_m": pos, "attitude_deg": att, "velocity": vel}


@pytest.mark.parametrize("case", ["constant", "varying"])
def test_plant_in_moving_water_matches_independent_rk4(case):
    if case == "constant":
        water_fn, make = reference_water_constant(), constant_field
    else:
        water_fn, make = reference_water_varying(varying_field()), varying_field
    x_ref = reference_trajectory(water_fn)
    # the water must matter: it carries the vehicle far more than the tolerance
    drift = sum(np.linalg.norm(water_fn(row[:3], i * SAMPLE)[0]) * SAMPLE
                for i, row in enumerate(x_ref))
    assert drift > 1.0
    coarse = plant_errors(x_ref, 1e-3, make())
    fine = plant_errors(x_ref, 5e-4, make())
    assert coarse["position_m"] < 0.01, coarse
    assert coarse["attitude_deg"] < 0.5, coarse
    for key in coarse:
        assert fine[key] < 0.75 * coarse[key], (key, coarse, fine)
