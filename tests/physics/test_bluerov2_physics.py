"""Physics acceptance of the BlueROV2 and BlueROV2 Heavy models, each against an independent
computation written here: Fossen's rigid-body + added-mass equations in numpy, the ellipsoid
virtual-mass integrals (Lamb/Tuckerman kappa) by ``scipy.integrate.quad``, MuJoCo's documented
ellipsoid drag law, closed-form terminal speeds and the small-angle pendulum period.

Frames: NED world, FRD body, origin at the CG (docs/vehicles.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from auv_mj.compiled import accelerate
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, VehicleError, VehicleOverrides, resolve_model

RHO = 1000.0  # kg/m^3, both files

# --- the published numbers, typed from the sources (not read from the model files) ---------
# BlueROV2: Wu (2018) mass, buoyancy W + 2 N, CB 0.02 m above the CG, linear damping;
# Blue Robotics hull box 0.457 x 0.338 x 0.254 m; MuJoCo's default fluidcoef.
ROV = {
    "name": "bluerov2", "g": 9.81, "mass": 11.5,
    "inertia": 11.5 / 12 * np.array([0.338**2 + 0.254**2, 0.457**2 + 0.254**2,
                                     0.457**2 + 0.338**2]),
    "semi_axes": np.array([0.457, 0.338, 0.254]) / 2, "fluidcoef": (0.5, 0.25, 1.5, 1.0, 1.0),
    "buoyancy": 11.5 * 9.81 + 2.0, "zb": -0.02,
    "linear": np.array([4.03, 6.22, 5.18, 0.07, 0.07, 0.07]), "quadratic": np.zeros(6),
}
# BlueROV2 Heavy: von Benzon et al. (2022) Table A1; fitted drag ellipsoid (C_blunt only).
HEAVY = {
    "name": "bluerov2_heavy", "g": 9.82, "mass": 13.5, "inertia": np.array([0.26, 0.23, 0.37]),
    "semi_axes": None, "fluidcoef": (0.5, 0.0, 0.0, 0.0, 0.0),
    "buoyancy": RHO * 9.82 * 0.0134, "zb": -0.01,
    "linear": np.array([13.7, 0, 33.0, 0, 0.8, 0]),
    "quadratic": np.array([141.0, 217, 190, 1.19, 0.47, 1.5]),
    "added_mass": np.array([6.36, 7.12, 18.68, 0.189, 0.135, 0.222]),
}


def heavy_semi_axes() -> np.ndarray:
    """Semi-axes for which the ellipsoid's pure-axis blunt drag equals (141, 217, 190)."""
    X, Y, Z = HEAVY["quadratic"][:3]
    ba, ca = X / Y, X / Z
    a = math.sqrt(X / (RHO * math.pi * 0.5 * ba * ca))
    return np.array([a, a * ba, a * ca])


HEAVY["semi_axes"] = heavy_semi_axes()


# --- independent formulas --------------------------------------------------------------
def kappa(r: np.ndarray) -> np.ndarray:
    """Lamb's ellipsoid integrals kappa_i = r1 r2 r3 int_0^inf dl / ((ri^2+l) sqrt(prod))."""
    out = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        f = lambda lam, i=i, j=j, k=k: r[0] * r[1] * r[2] / math.sqrt(  # noqa: E731
            (r[i] ** 2 + lam) ** 3 * (r[j] ** 2 + lam) * (r[k] ** 2 + lam))
        out.append(quad(f, 0, np.inf, epsabs=1e-13, epsrel=1e-12, limit=200)[0])
    return np.array(out)


def ellipsoid_added_mass(r: np.ndarray) -> np.ndarray:
    """(m_A x3, I_A x3): virtual masses rho V k/(2-k) and Tuckerman's virtual inertias."""
    vol = 4 / 3 * math.pi * r.prod()
    kp = kappa(r)
    ma = RHO * vol * kp / (2 - kp)
    ia = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        d = r[j] ** 2 - r[k] ** 2
        ia.append(RHO * vol / 5 * d**2 * (kp[k] - kp[j])
                  / (2 * d + (r[j] ** 2 + r[k] ** 2) * (kp[j] - kp[k])))
    return np.concatenate([ma, ia])


def projected_area(r: np.ndarray, u: np.ndarray) -> float:
    """Area of the ellipsoid projected on the plane normal to the unit vector u."""
    rx, ry, rz = r
    num = (ry * rz) ** 4 * u[0] ** 2 + (rz * rx) ** 4 * u[1] ** 2 + (rx * ry) ** 4 * u[2] ** 2
    den = (ry * rz) ** 2 * u[0] ** 2 + (rz * rx) ** 2 * u[1] ** 2 + (rx * ry) ** 2 * u[2] ** 2
    return math.pi * math.sqrt(num / den)


def ellipsoid_drag(r: np.ndarray, coef, v: np.ndarray) -> np.ndarray:
    """MuJoCo's documented quadratic drag, -rho [Cb A_proj + Cs (A_max - A_proj)] |v| v."""
    speed = float(np.linalg.norm(v))
    if speed == 0.0:
        return np.zeros(3)
    s = np.sort(r)
    a_max = math.pi * s[2] * s[1]
    a_proj = projected_area(r, v / speed)
    return -RHO * (coef[0] * a_proj + coef[1] * (a_max - a_proj)) * speed * v


def axis_drag(spec: dict) -> np.ndarray:
    """Pure-axis quadratic drag coefficients (N s^2/m^2) of the ellipsoid law."""
    return np.array([-ellipsoid_drag(spec["semi_axes"], spec["fluidcoef"], e)[i]
                     for i, e in enumerate(np.eye(3))])


def added_mass(spec: dict) -> np.ndarray:
    return spec["added_mass"] if "added_mass" in spec else ellipsoid_added_mass(spec["semi_axes"])


def skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    rz = np.array([[cp, -sp, 0], [sp, cp, 0], [0, 0, 1]])
    ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    rx = np.array([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    return rz @ ry @ rx


def angular_drag(r: np.ndarray, coef, w: np.ndarray) -> np.ndarray:
    """MuJoCo's angular drag, -rho w |[Ca I_D + Cs (I_max - I_D)] o w| (o: element-wise).

    The docs write the bracket "dotted" with w; the engine takes the norm of the weighted
    vector, which is what this reproduces.
    """
    i_d = np.array([8 * math.pi / 15 * r[i] * max(r[(i + 1) % 3], r[(i + 2) % 3]) ** 4
                    for i in range(3)])
    weights = coef[2] * i_d + coef[1] * (i_d.max() - i_d)
    return -RHO * w * float(np.linalg.norm(weights * w))


def fossen_acceleration(spec: dict, q: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """nu_dot of Fossen (2011) eq. 7.190 with diagonal M_A, CG at the origin, CB at (0,0,zb).

    (M_RB + M_A) nu_dot + C_RB(nu) nu + C_A(nu) nu + D(nu) nu + g(eta) = 0
    C_RB = [[0, -m S(v1)], [-m S(v1), -S(I v2)]]             (eq. 6.43 with r_g = 0)
    C_A  = [[0, -S(A11 v1)], [-S(A11 v1), -S(A22 v2)]]       (eq. 6.54)
    g(eta): eq. 4.6 with W at the CG and B at r_b.
    """
    m, inertia = spec["mass"], spec["inertia"]
    am = added_mass(spec)
    v1, v2 = nu[:3], nu[3:]
    M = np.diag(np.r_[m, m, m, inertia] + am)
    c_rb = np.block([[np.zeros((3, 3)), -m * skew(v1)], [-m * skew(v1), -skew(inertia * v2)]])
    c_a = np.block([[np.zeros((3, 3)), -skew(am[:3] * v1)],
                    [-skew(am[:3] * v1), -skew(am[3:] * v2)]])
    W, B, zb = m * spec["g"], spec["buoyancy"], spec["zb"]
    phi, th = q[3], q[4]
    g = np.array([(W - B) * math.sin(th), -(W - B) * math.cos(th) * math.sin(phi),
                  -(W - B) * math.cos(th) * math.cos(phi),
                  -zb * B * math.cos(th) * math.sin(phi), -zb * B * math.sin(th), 0.0])
    r, coef = spec["semi_axes"], spec["fluidcoef"]
    damping = spec["linear"] * nu + np.r_[  # MuJoCo's ellipsoid laws + Fossen's custom terms
        -ellipsoid_drag(r, coef, v1),
        -angular_drag(r, coef, v2) + spec["quadratic"][3:] * np.abs(v2) * v2]
    return np.linalg.solve(M, -(c_rb + c_a) @ nu - damping - g)


# --- plant helpers -------------------------------------------------------------------------
def make_plant(spec: dict, dt: float = 2e-3, **hydro) -> Plant:
    o = VehicleOverrides(hydrodynamics=hydro) if hydro else None
    plant = Plant(Vehicle(resolve_model(spec["name"]), o), dt=dt)
    accelerate(plant)  # its compiled twins, as a run's plant
    return plant


def trimmed(spec: dict) -> dict:
    """Override making B = W (the hull neither rises nor sinks)."""
    return {"displaced_volume": spec["mass"] / RHO}


def step_with_body_force(plant: Plant, f_body: np.ndarray) -> None:
    """One step with zero thrust and an extra body-frame force at the CG (N)."""
    plant.begin_step()
    R = plant.data.xmat[plant.vehicle.body_id].reshape(3, 3)
    plant.data.qfrc_applied[:3] += R @ f_body
    plant.end_step(np.zeros(plant.model.nu))


def state(plant: Plant) -> tuple[np.ndarray, np.ndarray]:
    q, nu = np.zeros(6), np.zeros(6)
    plant.truth(q, nu)
    return q, nu


SPECS = [ROV, HEAVY]
IDS = ["bluerov2", "heavy"]


# --- the model carries the published numbers -------------------------------------------------
def test_bluerov2_hull_added_mass_is_the_ellipsoid_formula():
    v = Vehicle(resolve_model("bluerov2"))
    expected = ellipsoid_added_mass(ROV["semi_axes"])
    assert np.allclose(v.added_mass, expected, rtol=1e-4)
    assert np.allclose(expected[:3], [5.886, 9.926, 16.912], atol=2e-3)  # the note's figures
    assert v.model.body_mass[v.body_id] == pytest.approx(ROV["mass"])
    assert np.allclose(v.model.body_inertia[v.body_id], ROV["inertia"], rtol=1e-4)
    assert v.buoyancy == pytest.approx(ROV["buoyancy"], rel=1e-8)


def test_heavy_drag_ellipsoid_fit_and_table_a1_added_mass():
    v = Vehicle(resolve_model("bluerov2_heavy"))
    g = v.hull_geom_id
    assert np.allclose(v.model.geom_size[g], HEAVY["semi_axes"], rtol=1e-5)
    # the model's own ellipsoid, through MuJoCo's documented drag law, gives Table A1's
    # quadratic surge, sway and heave damping
    fitted = {"semi_axes": v.model.geom_size[g].copy(), "fluidcoef": tuple(v.model.geom_fluid[g, 1:6])}
    assert np.allclose(axis_drag(fitted), [141, 217, 190], rtol=1e-5)
    assert np.allclose(v.model.geom_fluid[g, 1:6], HEAVY["fluidcoef"])
    assert np.allclose(v.model.geom_fluid[g, 6:12] * RHO, HEAVY["added_mass"], rtol=1e-12)
    assert np.allclose(v.coefficients.quadratic_damping, [0, 0, 0, 1.19, 0.47, 1.5])
    assert v.buoyancy == pytest.approx(131.588, rel=1e-9)


# --- Fossen's equations ---------------------------------------------------------------------
@pytest.mark.parametrize("spec", SPECS, ids=IDS)
def test_acceleration_equals_fossen_rigid_body_plus_added_mass(spec):
    """nu_dot of the plant (forward difference over 1e-7 s) against numpy Fossen.

    Everything the model carries, except the BlueROV2's Kutta lift and Magnus force (set to
    zero here; Fossen's model has no such terms): rigid body, added mass (acceleration and
    velocity terms), linear damping, MuJoCo's quadratic and angular drag, custom rotational
    drag (Heavy), weight at the CG and buoyancy at the CB.
    """
    rng = np.random.default_rng(12)
    plant = make_plant(spec, dt=1e-7)
    g = plant.vehicle.hull_geom_id
    plant.model.geom_fluid[g, 4:6] = 0.0
    for _ in range(8):
        q = np.r_[rng.uniform(-2, 2, 3), rng.uniform(-0.6, 0.6, 2), rng.uniform(-3, 3)]
        nu = np.r_[rng.uniform(-1, 1, 3), rng.uniform(-1.5, 1.5, 3)]
        plant.reset(q, nu)
        plant.step(np.zeros(plant.model.nu))
        _, nu1 = state(plant)
        acc = (nu1 - nu) / plant.dt
        expected = fossen_acceleration(spec, q, nu)
        assert np.allclose(acc, expected, rtol=1e-4, atol=2e-4 * np.abs(expected).max())


# --- buoyancy -------------------------------------------------------------------------------
def test_released_bluerov2_rises_at_the_terminal_heave_speed():
    plant = make_plant(ROV, dt=2e-3)
    zq = axis_drag(ROV)[2]  # heave: A_proj = A_max, the slender term vanishes
    zl = ROV["linear"][2]
    net = ROV["buoyancy"] - ROV["mass"] * ROV["g"]
    w_t = (-zl + math.sqrt(zl**2 + 4 * zq * net)) / (2 * zq)  # zl w + zq w^2 = B - W
    assert w_t == pytest.approx(0.1439, abs=5e-4)
    for _ in range(3500):  # 7 s, five linearised time constants
        plant.step(np.zeros(6))
    q, nu = state(plant)
    assert -nu[2] == pytest.approx(w_t, rel=0.02)
    assert np.allclose(q[3:], 0, atol=1e-9) and np.allclose(nu[[0, 1, 3, 4, 5]], 0, atol=1e-9)


@pytest.mark.parametrize("axis", [3, 4], ids=["roll", "pitch"])
def test_held_roll_or_pitch_offset_gives_the_righting_moment(axis):
    angle = 0.35
    plant = make_plant(ROV, dt=1e-6)
    q = np.zeros(6)
    q[axis] = angle
    plant.reset(q, np.zeros(6))
    plant.step(np.zeros(6))
    _, nu = state(plant)
    inertia = ROV["inertia"][axis - 3] + ellipsoid_added_mass(ROV["semi_axes"])[axis]
    moment = inertia * nu[axis] / plant.dt
    bg = -ROV["zb"]
    assert moment == pytest.approx(-ROV["buoyancy"] * bg * math.sin(angle), rel=0.01)


def zero_crossings(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    i = np.nonzero(np.sign(x[:-1]) != np.sign(x[1:]))[0]
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def test_trimmed_small_angle_roll_period():
    plant = make_plant(ROV, dt=2e-3, **trimmed(ROV))
    plant.reset(np.array([0, 0, 0, 0.03, 0, 0]), np.zeros(6))
    t, phi = [], []
    for k in range(3000):
        plant.step(np.zeros(6))
        q, _ = state(plant)
        t.append((k + 1) * plant.dt)
        phi.append(q[3])
    period = 2 * np.diff(zero_crossings(np.array(t), np.array(phi))).mean()
    b = ROV["mass"] * ROV["g"]
    kp = ellipsoid_added_mass(ROV["semi_axes"])[3]
    expected = 2 * math.pi * math.sqrt((ROV["inertia"][0] + kp) / (b * -ROV["zb"]))
    assert period == pytest.approx(expected, rel=0.02)
    assert abs(q[2]) < 1e-6  # trimmed: it does not rise


def test_rising_roll_period_is_shortened_by_the_munk_moment():
    """Rising at the terminal speed w_t, roll is stiffened by the Munk moment of the added mass:
    k = B BG + (Z_wdot - Y_vdot) w_t^2 (Fossen's -v x (M_A v) with v = R^T (0, 0, -w_t)).

    MuJoCo's default Magnus force (C_M rho V w x v) pushes the rolling hull sideways and undoes
    most of that stiffening (0.9 % instead of 3.8 %), so it is switched off for this check.
    """
    plant = make_plant(ROV, dt=2e-3)
    plant.model.geom_fluid[plant.vehicle.hull_geom_id, 5] = 0.0  # Magnus off
    zq, zl = axis_drag(ROV)[2], ROV["linear"][2]
    net = ROV["buoyancy"] - ROV["mass"] * ROV["g"]
    w_t = (-zl + math.sqrt(zl**2 + 4 * zq * net)) / (2 * zq)
    phi0 = 0.03
    plant.reset(np.array([0, 0, 0, phi0, 0, 0]),
                np.r_[rotation(phi0, 0, 0).T @ [0, 0, -w_t], 0, 0, 0])
    t, phi = [], []
    for k in range(3000):
        plant.step(np.zeros(6))
        t.append((k + 1) * plant.dt)
        phi.append(state(plant)[0][3])
    period = 2 * np.diff(zero_crossings(np.array(t), np.array(phi))).mean()
    am = ellipsoid_added_mass(ROV["semi_axes"])
    inertia = ROV["inertia"][0] + am[3]
    k_static = ROV["buoyancy"] * -ROV["zb"]
    static = 2 * math.pi * math.sqrt(inertia / k_static)
    munk = 2 * math.pi * math.sqrt(inertia / (k_static + (am[2] - am[1]) * w_t**2))
    assert period == pytest.approx(munk, rel=0.015)
    assert period < 0.975 * static


# --- added mass -----------------------------------------------------------------------------
@pytest.mark.parametrize("spec", SPECS, ids=IDS)
@pytest.mark.parametrize("yaw", [0.0, math.pi / 2], ids=["yaw0", "yaw90"])
def test_push_from_rest_accelerates_at_f_over_m_plus_added_mass(spec, yaw):
    plant = make_plant(spec, dt=1e-3, **trimmed(spec))
    am = added_mass(spec)
    for axis in range(3):
        plant.reset(np.array([0, 0, 0, 0, 0, yaw]), np.zeros(6))
        f = np.zeros(3)
        f[axis] = 40.0
        step_with_body_force(plant, f)
        _, nu = state(plant)
        assert nu[axis] / plant.dt == pytest.approx(40.0 / (spec["mass"] + am[axis]), rel=0.01)
        others = [i for i in range(6) if i != axis]
        assert np.allclose(nu[others], 0, atol=1e-6)  # the COM sits 1e-6 m off the origin


# --- drag ----------------------------------------------------------------------------------
@pytest.mark.parametrize("spec,axis", [(ROV, 0), (HEAVY, 1)], ids=["bluerov2-surge", "heavy-sway"])
def test_coasting_from_1_m_s_follows_the_documented_drag_law(spec, axis):
    plant = make_plant(spec, dt=2e-3, **trimmed(spec))
    nu0 = np.zeros(6)
    nu0[axis] = 1.0
    plant.reset(np.zeros(6), nu0)
    n = 2500  # 5 s
    speed = np.empty(n)
    for k in range(n):
        plant.step(np.zeros(plant.model.nu))
        speed[k] = state(plant)[1][axis]
    mass = spec["mass"] + added_mass(spec)[axis]
    e = np.eye(3)[axis]

    def rhs(_t, x):
        drag = ellipsoid_drag(spec["semi_axes"], spec["fluidcoef"], x[0] * e)[axis]
        return [(drag - spec["linear"][axis] * x[0]) / mass]

    t = plant.dt * np.arange(1, n + 1)
    ref = solve_ivp(rhs, (0, t[-1]), [1.0], t_eval=t, rtol=1e-10, atol=1e-12).y[0]
    assert np.max(np.abs(speed - ref) / ref) < 0.02
    assert ref[-1] < 0.3  # it did coast down


# --- top speed ------------------------------------------------------------------------------
# BlueROV2 thruster layout (Gazebo bluerov2_gz, FRD about the CG) and T200 limits at 14.8 V
ROV_POS = np.array([[0.14, 0.092, 0.011], [0.14, -0.092, 0.011], [-0.15, 0.092, 0.011],
                    [-0.15, -0.092, 0.011], [0, 0.109, -0.066], [0, -0.109, -0.066]])
S2 = 1 / math.sqrt(2)
ROV_DIR = np.array([[-S2, S2, 0], [-S2, -S2, 0], [S2, S2, 0], [S2, -S2, 0], [0, 0, 1], [0, 0, 1]])
T200 = (-36.7, 47.2)


def test_bluerov2_full_surge_through_the_thrusters_reaches_the_predicted_top_speed():
    from scipy.optimize import linprog

    B = np.vstack([ROV_DIR.T, np.cross(ROV_POS, ROV_DIR).T])  # tau = B f, body frame
    # the most surge the layout gives with no sway, heave, roll or yaw (pitch is unactuated)
    res = linprog(-B[0], A_eq=B[[1, 2, 3, 5]], b_eq=np.zeros(4), bounds=[T200] * 6)
    f, x_max = res.x, -res.fun
    assert x_max == pytest.approx(4 * S2 * (36.7 + 47.2) / 2, rel=1e-9)
    xl, xq = ROV["linear"][0], axis_drag(ROV)[0]
    u_pred = (-xl + math.sqrt(xl**2 + 4 * xq * x_max)) / (2 * xq)
    assert u_pred == pytest.approx(1.54, abs=0.01)

    plant = make_plant(ROV, dt=2e-3)
    for _ in range(2500):  # 5 s: thrust lag 0.029 s, speed time constant ~0.12 s, pitch ~2 s
        plant.step_thrust(f)  # thrusts straight into d.ctrl (plant.step allocates a wrench)
    q, nu = state(plant)
    assert np.allclose(plant.applied_thrust(), f, atol=1e-6)
    assert nu[0] == pytest.approx(u_pred, rel=0.02)
    # the thrust line 1.1 cm below the CG pitches the nose up; the net buoyancy's body-x
    # share (B - W) sin(theta) then adds to the thrust: with it the prediction is exact
    net = ROV["buoyancy"] - ROV["mass"] * ROV["g"]
    x_tot = x_max + net * math.sin(q[4])
    u_full = (-xl + math.sqrt(xl**2 + 4 * xq * x_tot)) / (2 * xq)
    assert 0.4 < q[4] < 0.7 and nu[0] == pytest.approx(u_full, rel=2e-3)


@pytest.mark.parametrize("axis,force,table4", [(0, 85.0, 0.72), (1, 85.0, 0.63), (2, 120.0, 0.71)],
                         ids=["surge", "sway", "heave"])
def test_heavy_steady_speed_reproduces_von_benzon_table_4(axis, force, table4):
    """The wrench is applied as a body force at the CG (the thruster route is the allocation's)."""
    plant = make_plant(HEAVY, dt=2e-3)
    f = np.zeros(3)
    f[axis] = force
    for _ in range(2000):  # 4 s
        step_with_body_force(plant, f)
    _, nu = state(plant)
    net_down = HEAVY["mass"] * HEAVY["g"] - HEAVY["buoyancy"]  # 0.98 N heavy in water
    push = force + (net_down if axis == 2 else 0.0)
    dl, dq = HEAVY["linear"][axis], HEAVY["quadratic"][axis]
    v_pred = (-dl + math.sqrt(dl**2 + 4 * dq * push)) / (2 * dq)
    assert nu[axis] == pytest.approx(v_pred, rel=0.01)
    assert nu[axis] == pytest.approx(table4, rel=0.03)


# --- malformed vehicle files ----------------------------------------------------------------
BASE = """<mujoco><option gravity="0 0 9.81" density="1000"/>
<custom>{custom}</custom>
<worldbody><body name="auv"><freejoint/>
<inertial pos="{ipos}" mass="10" diaginertia="1 1 1"/>
<geom name="hull" type="box" size="0.2 0.1 0.1" pos="{gpos}" fluidshape="ellipsoid"/>
{sites}<site name="nav"/></body></worldbody>
<actuator><general site="nav" gear="1 0 0 0 0 0" ctrlrange="-1 1"/></actuator>
<sensor><framepos name="nav_pos" objtype="site" objname="nav"/>
<framequat name="nav_quat" objtype="site" objname="nav"/></sensor></mujoco>"""
GOOD = {"custom": '<numeric name="linear_damping" data="1 1 1 1 1 1"/>'
                  '<numeric name="displaced_volume" data="0.01"/>',
        "ipos": "0 0 0", "gpos": "0 0 0", "sites": '<site name="cb" pos="0 0 -0.02"/>'}


@pytest.mark.parametrize("change,message", [
    ({}, None),
    ({"sites": ""}, "'cb'"),
    ({"gpos": "0.1 0 0"}, "fluid geom 'hull' must sit at the body origin"),
    ({"ipos": "0 0 0.05"}, "inertial pos"),
    ({"custom": '<numeric name="linear_damping" data="1 1 1"/>'}, "linear_damping.*6 values"),
    ({"custom": GOOD["custom"] + '<numeric name="added_mass" data="1 1 -1 0 0 0"/>'},
     "added_mass.*>= 0"),
    ({"custom": '<numeric name="linear_damping" data="1 1 1 1 1 1"/>'
                '<numeric name="displaced_volume" data="-0.01"/>'}, "displaced_volume.*> 0"),
], ids=["good", "no-cb", "geom-off-cg", "com-off-origin", "short-damping", "negative-added",
        "negative-volume"])
def test_malformed_fluid_vehicle_files_are_named(tmp_path, change, message):
    path = tmp_path / "v.xml"
    path.write_text(BASE.format(**{**GOOD, **change}))
    if message is None:
        v = Vehicle(path)
        assert v.buoyancy == pytest.approx(1000 * 9.81 * 0.01) and v.fluid_added_mass
        return
    with pytest.raises(VehicleError, match=message) as err:
        Vehicle(path)
    assert str(path) in str(err.value)


def test_mass_matrix_override_on_a_fluid_vehicle_is_refused():
    with pytest.raises(VehicleError, match="added_mass"):
        Vehicle(resolve_model("bluerov2"),
                VehicleOverrides(hydrodynamics={"mass_matrix": [1, 1, 1, 1, 1, 1]}))


def test_added_mass_override_replaces_the_virtual_masses():
    am = [1.0, 2, 3, 0.1, 0.2, 0.3]
    v = Vehicle(resolve_model("bluerov2"), VehicleOverrides(hydrodynamics={"added_mass": am}))
    assert np.allclose(v.model.geom_fluid[v.hull_geom_id, 6:12] * RHO, am)
    assert np.allclose(v.added_mass, am)


def test_scenario_hydrodynamics_keys_reach_a_fluid_vehicle(tmp_path):
    from auv_mj.run.assembly import vehicle_overrides
    from auv_mj.scenario.errors import ScenarioError
    from auv_mj.scenario.loader import load_scenario

    text = """name: trim
vehicle:
  model: bluerov2
  hydrodynamics: {displaced_volume: 0.0115, quadratic_damping: [0, 0, 0, 1, 1, 1]}
simulation: {duration: 1.0, dt: 0.001}
initial: {pose: [0, 0, 0, 0, 0, 0]}
reference: {type: constant, pose: [0, 0, 0, 0, 0, 0]}
controllers:
  - name: pid
"""
    path = tmp_path / "s.yaml"
    path.write_text(text)
    sc = load_scenario(path)
    v = Vehicle(sc.model_path, vehicle_overrides(sc))
    assert v.buoyancy == pytest.approx(RHO * 9.81 * 0.0115)
    assert np.allclose(v.coefficients.quadratic_damping, [0, 0, 0, 1, 1, 1])
    path.write_text(text.replace("0.0115", "-1"))
    with pytest.raises(ScenarioError, match="displaced_volume"):
        load_scenario(path)


def test_fluid_vehicle_terms_flag_the_terms_beyond_the_paper_vehicle():
    assert not make_plant({"name": "elhaki2020"}).hydro.fluid_vehicle_terms
    assert make_plant(ROV).hydro.fluid_vehicle_terms
    assert make_plant(HEAVY).hydro.fluid_vehicle_terms
