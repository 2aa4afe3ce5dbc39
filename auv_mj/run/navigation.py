"""Navigation in the closed loop: the scenario's navigation sensors sampled on the loop's
steps and fused by the estimator (:mod:`auv_mj.run.estimator`); the controller receives
its pose, one per control step, instead of the pose sensor's.

:class:`Navigation` stands in for :class:`~auv_mj.physics.sensors.PoseSensor` in the
Python loop (``measure()`` once per step). The compiled loop runs its twin
(:mod:`auv_mj.compiled.navigation`: the sensors and the estimator inside the kernel,
handed over through :meth:`Navigation.kernel_constants`, :meth:`Navigation.kernel_state`
and taken back by :meth:`Navigation.load_kernel_state`); when a part has no twin
(:meth:`Navigation.uncovered_term`), it is fed at the steps where something happens
instead (:meth:`Navigation.next_step`, :meth:`Navigation.update_kernel`). Between updates
the kernel extrapolates the last estimate with the formula of
:meth:`Navigation.extrapolate`.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from auv_mj.physics.frames import unwrap_near
from auv_mj.physics.navigation import NavSensor, Usbl, lever_arm, make_sensor
from auv_mj.run.estimator import Ekf, initial_state
from auv_mj.streams import RandomStreams

#: The row arrays of a run with navigation (one row per physics step), by their npz names.
ROW_ARRAYS = ("pose_estimate", "pose_estimate_std", "velocity_estimate")


class Navigation:
    """The navigation sensors and the estimator of one run.

    Parameters
    ----------
    model, data : the plant's MjModel and MjData.
    body_id : the vehicle's body.
    specs : sensor name -> its fields (``rate``, ``dropout``, noise), the sensors present.
    dt : the physics step (s); n_steps : the run's steps.
    streams : the run's random streams (``nav_<name>``, ``nav_dropout_<name>``, ``nav_init``).
    q0, nu0 : the true initial pose and body velocity (the launch fix's truth).
    drift : the kinematic disturbance's ``value`` (t -> δ), felt by the gyro and the DVL.
    """

    def __init__(self, model, data, body_id: int, specs: dict[str, dict], dt: float,
                 n_steps: int, streams: RandomStreams, q0: np.ndarray, nu0: np.ndarray,
                 drift=None) -> None:
        self.dt, self.n_steps = float(dt), int(n_steps)
        self.sensors: dict[str, NavSensor] = {}
        for name, params in specs.items():
            extra = {"q0": np.asarray(q0, float)} if name == "ahrs" else {}
            self.sensors[name] = make_sensor(name, model, data, dt, streams.stream(f"nav_{name}"),
                                             streams.stream(f"nav_dropout_{name}"),
                                             {**params, **extra}, body_id, drift)
        arms = {n: lever_arm(model, n, body_id) for n in ("imu", "dvl", "depth", "usbl")}
        noise = {"gyro_std": 0.0, "accel_std": 0.0, "gyro_bias_walk": 0.0}
        for params in specs.values():
            noise.update({k: v for k, v in params.items() if k not in ("rate", "dropout")})
        imu = specs.get("imu", {})
        usbl_std = specs["usbl"]["position_std"] if "usbl" in specs else 1.0
        depth_std = specs["depth"]["depth_std"] if "depth" in specs else usbl_std
        # the launch fix: known to the accuracy of the sensors that will measure it (docs)
        sigma = {
            "position": np.array([usbl_std, usbl_std, depth_std]),
            "attitude": np.asarray(specs["ahrs"]["attitude_std"] if "ahrs" in specs else [0.05] * 3,
                                   dtype=float),
            "velocity": np.full(3, specs["dvl"]["velocity_std"] if "dvl" in specs else 0.1),
            "bias": np.full(3, imu.get("gyro_bias_std", 0.0)),
        }
        self.ekf = Ekf(initial_state(np.asarray(q0, float), np.asarray(nu0, float), sigma,
                                     streams.stream("nav_init")),
                       np.asarray(model.opt.gravity, float), arms, noise)
        usbl = self.sensors.get("usbl")
        self._usbl: Usbl | None = usbl if isinstance(usbl, Usbl) else None
        latency = self._usbl.latency if self._usbl is not None else 0.0
        #: events kept for a late fix (time, order, name, z) and the state before each
        self._horizon = latency + 1.0 if latency > 0 else 0.0
        self._events: list[tuple[float, int, str, np.ndarray]] = []
        self._before: list = []
        self._order = 0
        self._calls = 0
        self._k0 = 0  # the step of the filter's last event
        self._q0 = np.zeros(6)
        self._qdot = np.zeros(6)
        self._prev = [float(q0[3]), float(q0[4]), float(q0[5])]
        self._std = np.zeros(6)
        self._nu = np.zeros(6)
        self._filled = 0
        self.rows = {name: np.full((self.n_steps, 6), np.nan) for name in ROW_ARRAYS[1:]}
        self.out = np.zeros(6)
        self._set_outputs(0)

    # -- when --------------------------------------------------------------------------
    def next_step(self) -> int:
        """The next step at which a sensor samples or a late fix arrives."""
        k = min(s.next_step for s in self.sensors.values())
        if self._usbl is not None and self._usbl.next_arrival is not None:
            k = min(k, self._usbl.next_arrival)
        return k

    # -- the work of a step ----------------------------------------------------------
    def update(self, k: int) -> bool:
        """Sample the sensors due at step ``k`` and fuse what arrives; True when anything
        was fused (the estimate then restarts from step ``k``)."""
        t = k * self.dt
        fresh: list[tuple[float, int, str, np.ndarray]] = []
        for name, s in self.sensors.items():
            if k >= s.next_step:
                z = s.sample(k)
                if z is not None and name != "usbl":
                    fresh.append((t, self._next_order(), name, z))
        late = False
        if self._usbl is not None:
            for tm, z in self._usbl.deliveries(k):
                if self._usbl.latency == 0:
                    fresh.append((tm, self._next_order(), "usbl", z))
                else:
                    self._late(tm, z)
                    late = True
        for ev in fresh:
            self._apply(ev)
        if not fresh and not late:
            return False
        self._commit(k)
        self._set_outputs(k)
        return True

    def _next_order(self) -> int:
        self._order += 1
        return self._order

    def _apply(self, ev) -> None:
        if self._horizon > 0:
            self._events.append(ev)
            self._before.append(self.ekf.x.copy())
            cut = bisect.bisect_left([e[0] for e in self._events], ev[0] - self._horizon)
            if cut:
                del self._events[:cut], self._before[:cut]
        self.ekf.apply(ev)

    def _late(self, tm: float, z: np.ndarray) -> None:
        """A USBL fix measured at ``tm``, arriving now: fused at ``tm``, the events since re-run."""
        times = [e[0] for e in self._events]
        i = bisect.bisect_right(times, tm)
        ev = (tm, self._next_order(), "usbl", z)
        if i == len(self._events):
            self._apply(ev)
        else:
            self.ekf.x = self._before[i].copy()
            later = self._events[i:]
            del self._events[i:], self._before[i:]
            for e in [ev, *later]:
                self._apply(e)

    def _commit(self, k: int) -> None:
        """Rows ``[filled, k)`` take the std and velocity held since the last update."""
        k = min(k, self.n_steps)
        if k > self._filled:
            self.rows["pose_estimate_std"][self._filled:k] = self._std
            self.rows["velocity_estimate"][self._filled:k] = self._nu
            self._filled = k

    def _set_outputs(self, k: int) -> None:
        pose, qdot, std, nu = self.ekf.outputs()
        prev = self._prev
        pose[3] = unwrap_near(pose[3], prev[0])
        pose[5] = unwrap_near(pose[5], prev[2])
        prev[0], prev[1], prev[2] = pose[3], pose[4], pose[5]
        # the extrapolation's origin: the filter's pose at its last event (a step time)
        self._k0 = round(self.ekf.x.t / self.dt)
        self._q0[:] = pose
        self._qdot[:] = qdot
        self._std[:] = std
        self._nu[:] = nu

    def extrapolate(self, k: int, out: np.ndarray) -> np.ndarray:
        """The pose handed over at step ``k``: ``q0 + ((k - k0) dt) qdot`` (what the compiled
        kernel computes between updates, :func:`auv_mj.compiled.loop._measure`)."""
        s = float(k - self._k0) * self.dt
        q0, qd = self._q0, self._qdot
        for i in range(6):
            out[i] = q0[i] + s * qd[i]
        return out

    # -- the Python loop ----------------------------------------------------------------
    def measure(self) -> np.ndarray:
        """The estimate for the next step (the stand-in of ``PoseSensor.measure``)."""
        k = self._calls
        self._calls += 1
        if self.n_steps > k >= self.next_step():  # (state N, after the last row: not sampled)
            self.update(k)
        return self.extrapolate(k, self.out)

    # -- the compiled loop --------------------------------------------------------------
    def load_kernel(self, pv: np.ndarray, slots) -> None:
        """Hand the estimate's origin to the kernels' vector ``pv`` (``slots``: the layout)."""
        pv[slots.NAV] = 1.0
        pv[slots.NAV_Q:slots.NAV_Q + 6] = self._q0
        pv[slots.NAV_QD:slots.NAV_QD + 6] = self._qdot
        pv[slots.NAV_K] = float(self._k0)

    def update_kernel(self, k: int, pv: np.ndarray, slots) -> bool:
        """At step ``k`` of the compiled loop (state k begun): update, hand the kernels the
        new origin and the pose of step ``k``; False when that pose is not finite."""
        self._calls = k + 1
        if self.update(k):
            self.load_kernel(pv, slots)
        q = self.extrapolate(k, pv[slots.QMEAS:slots.QMEAS + 6])
        return math.isfinite(float(q @ q))

    # -- the seam of the compiled twin (auv_mj.compiled.navigation) ----------------------
    def uncovered_term(self) -> str | None:
        """None when the kernels can sample the sensors and run the estimator themselves;
        else why not (the compiled loop then ends its blocks at every sample and runs
        :meth:`update` here, :meth:`update_kernel`)."""
        if type(self.ekf) is not Ekf:
            return f"the estimator is a {type(self.ekf).__name__}, which has no compiled twin"
        for s in self.sensors.values():
            reason = s.uncovered_term()
            if reason is not None:
                return reason
        return None

    def kernel_constants(self) -> dict:
        """``sensors`` (name -> sensor, in the order they are sampled and fused) and the
        estimator's ``gravity``, ``arms``, ``noise``."""
        return {"sensors": dict(self.sensors), "gravity": self.ekf.g, "arms": self.ekf.arms,
                "noise": self.ekf.noise, "horizon": self._horizon,
                "latency": self._usbl.latency if self._usbl is not None else 0.0}

    def kernel_state(self) -> dict:
        """The estimator's state ``ekf_state``, the held outputs ``prev`` (the last
        angles), ``std``, ``nu`` (after the update of state 0), the events kept for a late
        fix, ``history`` (``(time, sensor, sample, EkfState before it)`` each) and the USBL
        fixes on their way, ``pending`` (``(arrival step, time, position)`` each)."""
        history = [(e[0], e[2], np.asarray(e[3], float), b)
                   for e, b in zip(self._events, self._before, strict=True)]
        pending = self._usbl.kernel_state()["pending"] if self._usbl is not None else []
        return {"ekf_state": self.ekf.x, "prev": list(self._prev), "std": self._std.copy(),
                "nu": self._nu.copy(), "history": history, "pending": pending}

    def load_kernel_state(self, state: dict) -> None:
        """Take back what the kernels did: ``sensors`` (name -> the sensor's
        ``load_kernel_state``), ``ekf`` (the EkfState fields), ``prev``, ``std``, ``nu``, and
        ``rows`` (n, 12), the rows ``pose_estimate_std`` and ``velocity_estimate`` made.
        (The events kept for a late fix are not handed back: the run is over, and the
        history restarts empty.)"""
        for name, st in state["sensors"].items():
            self.sensors[name].load_kernel_state(st)
        x = self.ekf.x
        for key, value in state["ekf"].items():
            setattr(x, key, value)
        self._prev = [float(a) for a in state["prev"]]
        self._std[:], self._nu[:] = state["std"], state["nu"]
        rows = state["rows"]
        n = len(rows)
        self.rows["pose_estimate_std"][:n] = rows[:, 0:6]
        self.rows["velocity_estimate"][:n] = rows[:, 6:12]
        self._filled = max(self._filled, n)
        self._events, self._before = [], []

    # -- after the run ----------------------------------------------------------------
    def finish(self, n: int) -> None:
        """Fill the held rows up to ``n`` (the rows the run made)."""
        self._commit(n)

    def samples(self) -> dict[str, np.ndarray]:
        """Each sensor's samples and their times: ``sensor_<name>_t`` (M,), ``sensor_<name>``
        (M, width); the USBL's arrival times ``sensor_usbl_arrival_t``."""
        out = {}
        for name, s in self.sensors.items():
            t, v = s.samples()
            out[f"sensor_{name}_t"], out[f"sensor_{name}"] = t, v
        if self._usbl is not None:
            out["sensor_usbl_arrival_t"] = np.array(self._usbl.arrivals, dtype=float)
        return out


def navigation_of(scenario, plant) -> Navigation | None:
    """The scenario's navigation for ``plant`` (after its ``reset``), or None without
    ``sensors.navigation`` (the pose sensor then feeds the controller)."""
    nav = scenario.sensors.navigation
    if nav is None:
        return None
    specs = {name: getattr(nav, name).model_dump() for name in nav.present()}
    sim = scenario.simulation
    return Navigation(plant.model, plant.data, plant.vehicle.body_id, specs, sim.dt, sim.n_steps,
                      RandomStreams(sim.seed), scenario.initial_pose, scenario.initial_velocity,
                      kin.value if (kin := plant.environment.kinematic) is not None else None)


#: Estimation errors are summarised after this time (s): the filter's start-up is left out.
SETTLED_AFTER = 10.0


def navigation_metrics(t: np.ndarray, q: np.ndarray, rows: dict[str, np.ndarray]) -> dict:
    """The estimation error of a run: per DOF the RMS of ``pose_estimate - q`` (angles
    wrapped) after :data:`SETTLED_AFTER`, and the mean normalised estimation error squared
    ``mean((e / sigma)^2)`` (1 for a consistent filter), over the same rows."""
    from auv_mj.run.results import DOF_NAMES

    keep = t >= SETTLED_AFTER - 1e-9
    e = rows["pose_estimate"][keep] - q[keep]
    e[:, 3:] = (e[:, 3:] + math.pi) % (2 * math.pi) - math.pi
    std = rows["pose_estimate_std"][keep]
    if not len(e):
        return {"settled_after_s": SETTLED_AFTER, "rms_error": None, "nees": None}
    rms = np.sqrt(np.mean(e * e, axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        nees = np.mean((e / std) ** 2, axis=0)
    def clean(v):
        return {d: (float(x) if math.isfinite(x) else None) for d, x in zip(DOF_NAMES, v, strict=True)}
    return {"settled_after_s": SETTLED_AFTER, "rms_error": clean(rms), "nees": clean(nees)}
