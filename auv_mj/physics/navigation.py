"""The navigation sensors of a real vehicle: IMU, AHRS, DVL, depth (pressure) and USBL.

MuJoCo gives each one's true signal at its site, with its lever arm (the MJCF sensors
``imu_gyro``, ``imu_accel``, ``ahrs_quat``, ``dvl_vel``, ``depth_pos``, ``usbl_pos`` of
every vehicle in ``models/``, docs/navigation.md); MuJoCo's ``noise`` attribute is inert,
so this module adds what a real sensor adds: a sample rate, white noise, a gyro bias
(constant part plus random walk), the USBL's latency and dropouts (random, and the
windows of :meth:`NavSensor.suspend`). Each sensor draws from its own named streams
(``nav_<name>`` for its noise, ``nav_dropout_<name>`` for its losses), so that changing
one sensor never changes another's realisation.

Sample times: sample ``j`` is taken at the first physics step ``k`` with
``k dt >= j / rate`` (the mean rate is ``rate`` exactly, for any ``dt``). Signals are read
after ``mj_step1`` of the state they describe (positions and velocities of that state);
the accelerometer is MuJoCo's acceleration-stage sensor, computed by the ``mj_step2`` of
the step before (one physics step, 1 ms, late).

The paper's kinematic drift δ (:mod:`auv_mj.physics.disturbances`: ``q_dot = J nu + δ``)
moves the pose without going through MuJoCo's velocities; a real vehicle's gyro and DVL
would feel that motion, so the gyro gets ``w_δ = T(Θ)^-1 δ_ang``, the accelerometer
``R^T dδ_lin/dt + w_δ x nu_lin`` (the plant keeps ``nu_lin`` in the body frame while δ
turns the body) and the DVL ``R^T δ_lin + (T^-1 δ_ang) x r_dvl`` added to MuJoCo's
signals (:func:`drift_rates`; the lever-arm terms of δ_ang in the accelerometer are left
out: below 1e-3 m/s^2 for the shipped scenarios).

Units and frames: gyro rad/s and accelerometer m/s^2 (specific force, gravity included)
in the FRD site frame (= body frame: the sites are unrotated); attitude ZYX Euler rad;
DVL the site's velocity over ground in the body frame, m/s; depth the site's NED ``z``, m;
USBL the site's NED position, m.
"""

from __future__ import annotations

import math
from collections import deque

import mujoco
import numpy as np

from auv_mj.physics.frames import quat_to_euler_zyx, unwrap_near
from auv_mj.physics.sensors import window_steps
from auv_mj.physics.twin import exact_type

#: MJCF sensor names read by each navigation sensor, and their MuJoCo types.
MJCF_SENSORS: dict[str, tuple[tuple[str, int], ...]] = {
    "imu": (("imu_gyro", mujoco.mjtSensor.mjSENS_GYRO),
            ("imu_accel", mujoco.mjtSensor.mjSENS_ACCELEROMETER)),
    "ahrs": (("ahrs_quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),),
    "dvl": (("dvl_vel", mujoco.mjtSensor.mjSENS_VELOCIMETER),),
    "depth": (("depth_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),),
    "usbl": (("usbl_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),),
}
#: The site each navigation sensor sits at.
SITES: dict[str, str] = {"imu": "imu", "ahrs": "imu", "dvl": "dvl", "depth": "depth",
                         "usbl": "usbl"}


def cross3(a, b) -> np.ndarray:
    """``a x b`` of two 3-vectors (numpy's ``cross`` costs ~20 times more on 3-vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


class NavigationModelError(ValueError):
    """The vehicle's MJCF lacks a navigation sensor or site."""


def sensor_addresses(model: mujoco.MjModel, name: str) -> list[int]:
    """The ``sensordata`` addresses of navigation sensor ``name``'s MJCF sensors."""
    out = []
    for sensor, kind in MJCF_SENSORS[name]:
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, sensor)
        if sid < 0 or model.sensor_type[sid] != kind:
            raise NavigationModelError(
                f"the vehicle has no MJCF sensor {sensor!r} ({mujoco.mjtSensor(kind).name}) for "
                f"sensors.navigation.{name} (docs/navigation.md)")
        out.append(int(model.sensor_adr[sid]))
    return out


def lever_arm(model: mujoco.MjModel, name: str, body_id: int) -> np.ndarray:
    """Position (3,) of sensor ``name``'s site in the body frame, m (FRD, from the origin)."""
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, SITES[name])
    if sid < 0 or model.site_bodyid[sid] != body_id:
        raise NavigationModelError(f"the vehicle has no site {SITES[name]!r} on its body")
    return np.array(model.site_pos[sid], dtype=float)


def drift_rates(delta: list[float], quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The body angular velocity ``T(Θ)^-1 δ_ang`` and body linear velocity ``R^T δ_lin`` of the
    kinematic drift ``delta`` (6,: world m/s, Euler rad/s) at attitude ``quat`` (w, x, y, z)."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    R = R.reshape(3, 3)
    sth = -R[2, 0]
    cth = math.sqrt(max(0.0, 1.0 - sth * sth))
    phi = math.atan2(R[2, 1], R[2, 2])
    cphi, sphi = math.cos(phi), math.sin(phi)
    dphi, dth, dpsi = delta[3], delta[4], delta[5]
    w = np.array([dphi - sth * dpsi, cphi * dth + cth * sphi * dpsi,
                  -sphi * dth + cth * cphi * dpsi])
    return w, R.T @ np.asarray(delta[0:3], dtype=float)


class NavSensor:
    """One navigation sensor: when it samples, what it adds, what it delivered.

    Parameters
    ----------
    sensordata : MjData's ``sensordata`` (read in place).
    addresses : its MJCF sensors' addresses in ``sensordata``.
    rate : samples per second (Hz).
    dt : the physics step (s).
    rng, drop_rng : generators of its noise and of its losses.
    dropout : probability that a sample is lost.
    """

    name = ""
    width = 0

    def __init__(self, sensordata: np.ndarray, addresses: list[int], rate: float, dt: float,
                 rng: np.random.Generator, drop_rng: np.random.Generator,
                 dropout: float = 0.0) -> None:
        self._data, self._adr = sensordata, addresses
        self.rate, self.dt, self.dropout = float(rate), float(dt), float(dropout)
        self._rng, self._drop = rng, drop_rng
        self._j = 0  # index of the next sample
        self.next_step = 0  # the physics step it is taken at
        self._windows: list[tuple[int, int]] = []  # dropout windows, steps [k0, k1)
        #: the kinematic drift (t -> δ (6,)) and the body quaternion it is felt at, or None
        self.drift = None
        self.quat: np.ndarray | None = None
        self.qvel: np.ndarray | None = None
        self.times: list[float] = []
        self.values: list[np.ndarray] = []

    def suspend(self, t_from: float, t_until: float) -> None:
        """No samples taken at times ``t_from <= t < t_until`` (s): a dropout window, as the
        steps ``[k0, k1)`` that begin at or after each time (:func:`window_steps`, the
        windows of the pose sensor and of the timed events)."""
        self._windows.append(window_steps(t_from, t_until, self.dt))

    def lost_at(self, k: int) -> bool:
        """Whether a sample at step ``k`` falls in a dropout window."""
        return any(a <= k < b for a, b in self._windows)

    def _advance(self) -> None:
        self._j += 1
        # the first step k with k dt >= j / rate (the small slack absorbs rounding of j / rate)
        self.next_step = math.ceil(self._j / (self.rate * self.dt) - 1e-9)

    def sample(self, k: int) -> np.ndarray | None:
        """The sample due at step ``k`` (call when ``k >= next_step``), or None when it is
        lost (dropout or a suspended window). The noise is drawn either way, so losses never
        shift the realisation of later samples."""
        t = k * self.dt
        self._advance()
        value = self._measure(t)
        lost = self._drop.random() < self.dropout if self.dropout > 0 else False
        if lost or self.lost_at(k):
            return None
        self.times.append(t)
        self.values.append(value)
        return value

    def _measure(self, t: float) -> np.ndarray:
        raise NotImplementedError

    # -- the seam of the compiled twin (auv_mj.compiled.navigation, auv_mj.physics.twin) --
    def kernel_constants(self) -> dict:
        """What the twin copies: ``width``, ``rate_dt`` (rate * dt), the MJCF sensors'
        ``addresses`` in ``sensordata``, ``dropout``, ``std`` (3,), ``drift`` (felt or not),
        and per kind ``arm`` (DVL), ``walk``, ``accel_std`` (IMU)."""
        std = np.broadcast_to(np.asarray(getattr(self, "std", getattr(self, "gyro_std", 0.0)),
                                         dtype=float), (3,)).copy()
        return {"width": self.width, "rate_dt": self.rate * self.dt,
                "addresses": list(self._adr), "dropout": self.dropout, "std": std,
                "drift": self.drift is not None, **self._kernel_extra()}

    def _kernel_extra(self) -> dict:
        return {}

    def kernel_state(self) -> dict:
        """The state the twin takes over: ``j`` (the next sample's index), ``next_step``."""
        return {"j": self._j, "next_step": self.next_step}

    def load_kernel_state(self, state: dict) -> None:
        """Take back a twin's state (:meth:`kernel_state`'s keys) and the samples it
        delivered meanwhile (``times`` (M,), ``values`` (M, width))."""
        self._j, self.next_step = int(state["j"]), int(state["next_step"])
        self.times.extend(float(t) for t in state["times"])
        self.values.extend(np.array(v) for v in state["values"])

    def uncovered_term(self) -> str | None:
        """None: the twin covers the sensor classes of this module exactly."""
        return exact_type(self, _CLASSES[self.name], f"the {self.name} sensor")

    def kernel_draws(self, n_steps: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """Everything random of the samples still to come before step ``n_steps``, drawn
        from this sensor's streams exactly as :meth:`sample` would draw it, sample by
        sample (the streams are advanced past them): ``(normals (M, n), uniforms (M,) or
        None without random dropouts, lost (M,) bool: inside a suspended window)``."""
        steps = []
        j, k = self._j, self.next_step
        while k < n_steps:
            steps.append(k)
            j += 1
            k = math.ceil(j / (self.rate * self.dt) - 1e-9)
        m = len(steps)
        normals = self._rng.standard_normal((m, self.draws_per_sample))
        uniforms = self._drop.random(m) if self.dropout > 0 else None
        return normals, uniforms, np.array([self.lost_at(k) for k in steps], dtype=bool)

    #: normal draws per sample (:meth:`_measure`)
    draws_per_sample = 3

    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """``(times (M,), values (M, width))`` of the samples delivered."""
        v = np.array(self.values, dtype=float).reshape(-1, self.width)
        return np.array(self.times, dtype=float), v


class Imu(NavSensor):
    """Gyro ``w + b + n_g`` and accelerometer ``f + n_a`` (6,): ``b(0) ~ N(0, bias_std^2)``,
    ``b`` walks by ``N(0, walk^2 (t_j - t_{j-1}))`` per sample; ``n_g ~ N(0, gyro_std^2)``,
    ``n_a ~ N(0, accel_std^2)`` white per sample, per axis."""

    name, width = "imu", 6

    def __init__(self, *args, gyro_std: float, gyro_bias_std: float, gyro_bias_walk: float,
                 accel_std: float, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.gyro_std, self.accel_std = float(gyro_std), float(accel_std)
        self.bias_walk = float(gyro_bias_walk)
        self.bias = self._rng.standard_normal(3) * float(gyro_bias_std)
        self._t_last = 0.0
        self.bias_log: list[np.ndarray] = []  # the true bias at each sample taken

    def _measure(self, t: float) -> np.ndarray:
        z = self._rng.standard_normal(9)
        self.bias = self.bias + z[0:3] * (self.bias_walk * math.sqrt(max(t - self._t_last, 0.0)))
        self._t_last = t
        d, g, a = self._data, self._adr[0], self._adr[1]
        out = np.empty(6)
        out[0:3] = d[g:g + 3] + self.bias + z[3:6] * self.gyro_std
        out[3:6] = d[a:a + 3] + z[6:9] * self.accel_std
        if self.drift is not None:
            w_d = drift_rates(self.drift(t), self.quat)[0]
            out[0:3] += w_d
            # the specific force of the drift: δ_lin's rate of change (central difference,
            # 1 ms) and the turn of the body velocity nu_lin, which δ_ang rotates with the body
            hi, lo = self.drift(t + 1e-3), self.drift(max(t - 1e-3, 0.0))
            acc = [(hi[i] - lo[i]) / (t + 1e-3 - max(t - 1e-3, 0.0)) for i in range(3)]
            out[3:6] += drift_rates(acc + [0.0, 0.0, 0.0], self.quat)[1]
            nu = drift_rates([*self.qvel[0:3], 0.0, 0.0, 0.0], self.quat)[1]
            out[3:6] += cross3(w_d, nu)
        self.bias_log.append(self.bias.copy())
        return out

    draws_per_sample = 9

    def _kernel_extra(self) -> dict:
        return {"walk": self.bias_walk, "accel_std": self.accel_std}

    def kernel_state(self) -> dict:
        """Also the gyro's ``bias`` (3,) and the time of its last sample ``t_last``."""
        return {**super().kernel_state(), "bias": self.bias.copy(), "t_last": self._t_last}

    def load_kernel_state(self, state: dict) -> None:
        super().load_kernel_state(state)
        self.bias, self._t_last = np.array(state["bias"], dtype=float), float(state["t_last"])
        self.bias_log.extend(np.array(b) for b in state["bias_log"])


class Ahrs(NavSensor):
    """Roll, pitch, heading of site ``imu`` (3,) ZYX, unwrapped, plus ``N(0, diag(std^2))``."""

    name, width = "ahrs", 3

    def __init__(self, *args, attitude_std, q0: np.ndarray | None = None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.std = np.asarray(attitude_std, dtype=float).reshape(3)
        self._prev = [0.0, 0.0, 0.0] if q0 is None else [float(x) for x in q0[3:6]]

    def _measure(self, t: float) -> np.ndarray:
        d, a = self._data, self._adr[0]
        phi, theta, psi = quat_to_euler_zyx(d[a], d[a + 1], d[a + 2], d[a + 3])
        phi, psi = unwrap_near(phi, self._prev[0]), unwrap_near(psi, self._prev[2])
        self._prev = [phi, theta, psi]
        return np.array([phi, theta, psi]) + self._rng.standard_normal(3) * self.std

    def kernel_state(self) -> dict:
        """Also the last angles ``prev`` (3,) of its unwrapping."""
        return {**super().kernel_state(), "prev": list(self._prev)}

    def load_kernel_state(self, state: dict) -> None:
        super().load_kernel_state(state)
        self._prev = [float(a) for a in state["prev"]]


class Dvl(NavSensor):
    """The DVL site's velocity over ground in the body frame (3,) plus ``N(0, std^2)`` per axis."""

    name, width = "dvl", 3

    def __init__(self, *args, velocity_std: float, arm: np.ndarray | None = None,
                 **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.std = float(velocity_std)
        self.arm = np.zeros(3) if arm is None else np.asarray(arm, dtype=float)

    def _measure(self, t: float) -> np.ndarray:
        a = self._adr[0]
        out = self._data[a:a + 3] + self._rng.standard_normal(3) * self.std
        if self.drift is not None:
            w, v = drift_rates(self.drift(t), self.quat)
            out += v + cross3(w, self.arm)
        return out

    def _kernel_extra(self) -> dict:
        return {"arm": self.arm.copy()}


class Depth(NavSensor):
    """The depth site's NED ``z`` (1,) plus ``N(0, std^2)``."""

    name, width = "depth", 1

    def __init__(self, *args, depth_std: float, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.std = float(depth_std)

    def _measure(self, t: float) -> np.ndarray:
        a = self._adr[0]
        return np.array([self._data[a + 2] + self._rng.standard_normal() * self.std])

    draws_per_sample = 1


class Usbl(NavSensor):
    """The transponder site's NED position (3,) plus ``N(0, std^2)`` per axis, measured at
    ``t`` and delivered ``latency`` later (:meth:`deliveries`)."""

    name, width = "usbl", 3

    def __init__(self, *args, position_std: float, latency: float, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.std, self.latency = float(position_std), float(latency)
        self._pending: deque[tuple[int, float, np.ndarray]] = deque()
        self.arrivals: list[float] = []

    def _measure(self, t: float) -> np.ndarray:
        a = self._adr[0]
        return self._data[a:a + 3] + self._rng.standard_normal(3) * self.std

    def sample(self, k: int) -> np.ndarray | None:
        value = super().sample(k)
        if value is not None:
            t = k * self.dt
            arrive = k if self.latency == 0 else math.ceil((t + self.latency) / self.dt - 1e-9)
            self._pending.append((arrive, t, value))
        return value

    @property
    def next_arrival(self) -> int | None:
        """The step the next pending fix arrives at (None: none pending)."""
        return self._pending[0][0] if self._pending else None

    def kernel_state(self) -> dict:
        """Also the fixes on their way: ``pending``, ``(arrival step, time, position)`` each."""
        return {**super().kernel_state(), "pending": [(a, t, v.copy()) for a, t, v in self._pending]}

    def load_kernel_state(self, state: dict) -> None:
        """Also the fixes' ``arrivals`` and those still ``pending``."""
        super().load_kernel_state(state)
        self.arrivals.extend(float(t) for t in state["arrivals"])
        self._pending = deque((int(a), float(t), np.array(v)) for a, t, v in state["pending"])

    def deliveries(self, k: int) -> list[tuple[float, np.ndarray]]:
        """The fixes arriving by step ``k``: ``(measurement time, position)`` each, in order."""
        out = []
        while self._pending and self._pending[0][0] <= k:
            _, t, v = self._pending.popleft()
            out.append((t, v))
            self.arrivals.append(k * self.dt)
        return out


_CLASSES = {"imu": Imu, "ahrs": Ahrs, "dvl": Dvl, "depth": Depth, "usbl": Usbl}


def make_sensor(name: str, model: mujoco.MjModel, data: mujoco.MjData, dt: float,
                rng: np.random.Generator, drop_rng: np.random.Generator,
                params: dict, body_id: int, drift=None) -> NavSensor:
    """Navigation sensor ``name`` (``imu``, ``ahrs``, ``dvl``, ``depth``, ``usbl``) of a vehicle
    (its free body ``body_id``) with the scenario's ``params`` (its fields: ``rate``,
    ``dropout`` and its noise); ``drift``: the kinematic disturbance's ``value`` (or None)."""
    p = dict(params)
    rate, dropout = p.pop("rate"), p.pop("dropout", 0.0)
    if name == "dvl":
        p["arm"] = lever_arm(model, name, body_id)
    s = _CLASSES[name](data.sensordata, sensor_addresses(model, name), rate, dt, rng,
                       drop_rng, dropout=dropout, **p)
    if drift is not None and name in ("imu", "dvl"):
        s.drift, s.quat, s.qvel = drift, data.qpos[3:7], data.qvel
    return s
