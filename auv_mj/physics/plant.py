"""The plant the runner drives: one vehicle in MuJoCo with its hydrodynamics and disturbances.

One physics step of period ``dt`` (docs/physics.md, "One physics step") is split in two so
that the pose sensors are read on the current state and the command can depend on them:

1. :meth:`Plant.begin_step` - ``mj_step1`` (positions, velocities, sensors, mass matrix),
   added mass into ``d.M`` + ``mj_factorM``, custom terms and Δ into ``d.qfrc_applied``;
2. the caller reads :attr:`Plant.pose_sensor` / :meth:`Plant.truth` and chooses ``tau``;
3. :meth:`Plant.end_step` - ``d.ctrl = tau`` (MuJoCo saturates it to ``ctrlrange``),
   ``mj_step2`` (actuation, acceleration, semi-implicit Euler), then the kinematic drift δ.
   A vehicle with placed thrusters (:mod:`auv_mj.physics.thrusters`, B != I) gets the thrust vector
   ``f`` the allocator finds for ``tau`` instead (``d.ctrl = f / gain``); the paper's vehicle
   (six generalized actuators, B = I) keeps ``d.ctrl = tau`` unchanged.

:meth:`Plant.step` does all three for open-loop use. No control logic lives here.

This is the readable reference, plain numpy and MuJoCo's bindings. A run steps through its
compiled twin instead when whoever assembles it asks for one
(:func:`auv_mj.compiled.accelerate`, which hands the plant a builder through
:meth:`Plant.use_kernels`); the twin reads the plant's constants and state through public
methods only (:meth:`Plant.kernel_constants`, :meth:`Plant.kernel_state`,
:meth:`Plant.load_kernel_state`; :mod:`auv_mj.physics.twin`), and :attr:`Plant.stepping`
says which of the two steps the plant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import mujoco
import numpy as np

from auv_mj.physics.disturbances import Environment
from auv_mj.physics.frames import euler_zyx_to_quat, quat_to_euler_zyx, unwrap_near
from auv_mj.physics.hydrodynamics import Hydrodynamics, add_world_force_at
from auv_mj.physics.sensors import PoseSensor
from auv_mj.physics.thrusters import Allocator, ThrusterLayout
from auv_mj.physics.twin import exact_type
from auv_mj.physics.vehicle import Vehicle
from auv_mj.physics.water import WaterField, displaced_volume
from auv_mj.streams import RandomStreams
from controllers import ordered

#: MuJoCo's warnings that mean the engine refused the state or command (bad qpos, qvel,
#: qacc, ctrl), in that order: a run stops on them (its compiled twin counts them too).
FATAL_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                  mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL)
#: :attr:`Plant.stepping` of a plant no one asked to accelerate.
NOT_ACCELERATED = "no compiled twin was asked for (auv_mj.compiled.accelerate)"


class PlantTwin(Protocol):
    """A compiled twin of the stepping methods (:class:`auv_mj.compiled.stepper.PlantKernels`):
    the same step at plant time ``t`` (s), the plant advancing ``t`` itself."""

    def begin_step(self, t: float) -> None: ...

    def end_step(self, tau: np.ndarray, t: float) -> None: ...

    def step(self, tau: np.ndarray, t: float) -> None: ...


#: Builds a plant's twin after each :meth:`Plant.reset`: the twin, or why there is none.
KernelBuilder = Callable[["Plant"], "PlantTwin | str"]


class Plant:
    """A vehicle, its hydrodynamics and its environment, stepped at a fixed ``dt``.

    Parameters
    ----------
    vehicle : Vehicle
        The compiled vehicle (its MjModel timestep is set to ``dt``).
    environment : Environment
        Disturbances δ and Δ (None entries: absent).
    dt : float
        Physics step, s.
    noise_std : (6,) pose noise standard deviations (m, rad); zeros by default.
    streams : RandomStreams
        Source of the sensor noise stream (``"pose_noise"``).
    noise_hold_steps : a noise sample is held for this many measurements.
    allocation_weights : (6,) per-DOF weights of the thrust allocation (thruster vehicles
        only; ones by default), see :class:`auv_mj.physics.thrusters.Allocator`.
    water : WaterField or None
        The moving water (currents, waves); None (the default) skips all water work, so the
        plant is then exactly the still-water one. See :mod:`auv_mj.physics.water` for the
        relative-velocity form it switches on.

    Attributes
    ----------
    thrusters : ThrusterLayout
        The actuators as thrusters (B, limits, lags, actuated DOFs, wrench bounds).
    allocator : Allocator or None
        None for B = I (the command goes to ``d.ctrl`` as it is).
    thrust_command : (N,) the per-actuator force demanded in the last step (N; before
        MuJoCo's saturation and lag): ``gain * ctrl``.
    kernels : PlantTwin or None
        The compiled twin stepping this plant (:meth:`use_kernels`); None: the Python
        code here.
    """

    def __init__(self, vehicle: Vehicle, environment: Environment | None = None,
                 dt: float = 1e-3, noise_std: np.ndarray | None = None,
                 streams: RandomStreams | None = None, noise_hold_steps: int = 1,
                 allocation_weights: np.ndarray | None = None,
                 water: WaterField | None = None) -> None:
        self.vehicle = vehicle
        self.model, self.data = vehicle.model, vehicle.data
        self.model.opt.timestep = float(dt)
        self.dt = float(dt)
        self.environment = environment or Environment()
        self.hydro = Hydrodynamics(vehicle)
        self._noise_std = np.zeros(6) if noise_std is None else np.asarray(noise_std, float)
        self._streams = streams or RandomStreams(0)
        self._hold = noise_hold_steps
        self._dq = np.zeros(6)
        self._mat = np.zeros(9)
        self._bid = vehicle.body_id
        self._truth_prev = [0.0, 0.0, 0.0]
        self.t = 0.0
        self.thrusters = ThrusterLayout.from_model(self.model, self._bid)
        self.allocator: Allocator | None = None
        if not self.thrusters.identity:
            th = self.thrusters
            self.allocator = Allocator(th.B, th.f_min, th.f_max, allocation_weights)
        self._inv_gain = 1.0 / self.thrusters.gain
        self._last_tau: list[float] = []
        self.thrust_command = np.zeros(self.model.nu)
        self.water = water
        #: water velocity at the vehicle used by the last :meth:`begin_step` (NED, m/s)
        self.water_velocity = np.zeros(3)
        if water is not None:
            self._init_water()
        self.kernels: PlantTwin | None = None
        self._build_kernels: KernelBuilder | None = None
        self._python_reason = NOT_ACCELERATED
        self.pose_sensor: PoseSensor
        self.reset(np.zeros(6), np.zeros(6))

    # -- state -----------------------------------------------------------------------
    def reset(self, q0: np.ndarray, nu0: np.ndarray, t0: float = 0.0) -> None:
        """Put the vehicle at pose ``q0`` (NED, m and rad) with body velocity ``nu0``."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        q0 = np.asarray(q0, dtype=float)
        nu0 = np.asarray(nu0, dtype=float)
        d.qpos[0:3] = q0[:3]
        d.qpos[3:7] = euler_zyx_to_quat(q0[3], q0[4], q0[5])
        mujoco.mj_kinematics(m, d)
        R = d.xmat[self._bid].reshape(3, 3)
        d.qvel[0:3] = R @ nu0[:3]
        d.qvel[3:6] = nu0[3:]
        mujoco.mj_forward(m, d)
        self._last_tau = []
        self.thrust_command.fill(0.0)
        self.t = float(t0)
        self._truth_prev = [float(q0[3]), float(q0[4]), float(q0[5])]
        self.pose_sensor = PoseSensor(
            d.sensordata, self.vehicle.pos_sensor_adr, self.vehicle.quat_sensor_adr,
            self._noise_std, self._streams.stream("pose_noise"), self._hold, q0)
        self.pose_sensor.dt = self.dt
        self.kernels = None
        if self._build_kernels is not None:  # the twin reads the state just set
            self._attach(self._build_kernels(self))

    # -- the seam with the compiled twin (auv_mj.physics.twin) -----------------------------
    def use_kernels(self, build: KernelBuilder | None) -> str:
        """Step through the twin ``build(plant)`` returns, built now and after every
        :meth:`reset` (it copies the constants and the state of the moment), or through
        the Python code when it returns a reason (a str) instead; None: the Python code
        from now on. Returns :attr:`stepping`."""
        self._build_kernels = build
        self.kernels = None
        self._python_reason = NOT_ACCELERATED
        if build is not None:
            self._attach(build(self))
        return self.stepping

    def _attach(self, made: PlantTwin | str) -> None:
        if isinstance(made, str):
            self.kernels, self._python_reason = None, made
        else:
            self.kernels = made

    @property
    def stepping(self) -> str:
        """How this plant steps: ``"compiled"`` (its twin, :attr:`kernels`) or
        ``"python: <why>"`` (the code of this class)."""
        return "compiled" if self.kernels is not None else f"python: {self._python_reason}"

    def uncovered_term(self) -> str | None:
        """Why the compiled twin cannot stand in for this plant's own code, or None (the
        twin then asks its parts: hydrodynamics, environment, allocation, water)."""
        return exact_type(self, Plant, "the plant")

    def kernel_constants(self) -> dict:
        """The plant's own constants for its twin: ``dt`` (s), ``inverse_gain`` (N,) of
        the actuators (``d.ctrl = f / gain``) and, in moving water, the Froude-Krylov
        ``volume_rho`` (rho V, kg; 0: none) and its point ``cb`` (3,) (m, body)."""
        out = {"dt": self.dt, "inverse_gain": self._inv_gain}
        if self.water is not None:
            out.update(volume_rho=self._volume_rho, cb=tuple(self._cb))
        return out

    def kernel_state(self) -> dict:
        """The state a twin takes over: the time ``t`` (s), the unwrapping state of the
        true angles ``truth_angles`` (3,) and the last allocated command ``last_tau``
        (6 floats, or empty: the next command is allocated whatever it is). The live
        buffers ``thrust_command`` and ``water_velocity`` are public attributes."""
        return {"t": self.t, "truth_angles": tuple(self._truth_prev),
                "last_tau": tuple(self._last_tau)}

    def load_kernel_state(self, t: float | None = None, truth_angles=None,
                          last_tau=None) -> None:
        """Take back what a twin changed while it stepped (see :meth:`kernel_state`; None
        keeps a value), so that this code can go on stepping from there."""
        if t is not None:
            self.t = float(t)
        if truth_angles is not None:
            self._truth_prev = [float(a) for a in truth_angles]
        if last_tau is not None:
            self._last_tau = [float(a) for a in last_tau]

    def truth(self, q_out: np.ndarray, nu_out: np.ndarray) -> float:
        """Write the true pose (angles unwrapped) and body velocity into the given (6,) arrays.

        Returns ``max_i |nu_i|`` (NaN if any is NaN), for a cheap divergence test.
        """
        d = self.data
        x, y, z, qw, qx, qy, qz = d.qpos.tolist()
        phi, theta, psi = quat_to_euler_zyx(qw, qx, qy, qz)
        prev = self._truth_prev
        phi = unwrap_near(phi, prev[0])
        psi = unwrap_near(psi, prev[2])
        prev[0], prev[1], prev[2] = phi, theta, psi
        q_out[0], q_out[1], q_out[2], q_out[3], q_out[4], q_out[5] = x, y, z, phi, theta, psi
        # from qpos, not d.xmat: after mj_step2 xmat still holds the pre-step orientation
        mujoco.mju_quat2Mat(self._mat, d.qpos[3:7])
        nu = self._nu(self._mat.tolist())
        nu_out[:] = nu
        u, v, w, p, q, r = nu
        return max(abs(u), abs(v), abs(w), abs(p), abs(q), abs(r), u - u)  # u - u: NaN stays
    @property
    def engine_warnings(self) -> tuple:
        """MuJoCo's live warning counters that mean the engine refused the state or command
        (bad qpos, qvel, qacc, ctrl), in that order; MuJoCo resets the state on bad qacc."""
        w = self.data.warning
        return tuple(w[i] for i in FATAL_WARNINGS)

    def engine_warning_text(self, t: float) -> str:
        """A divergence reason naming the MuJoCo warnings raised so far."""
        names = [i.name.removeprefix("mjWARN_").lower() for i in FATAL_WARNINGS
                 if self.data.warning[i].number > 0]
        return (f"MuJoCo reported a non-finite or huge value ({', '.join(names)}) and would "
                f"reset the state, at t = {t:.4f} s")

    def applied_thrust(self) -> np.ndarray:
        """Force each actuator applied in the last step (N,), N (N m for the paper's
        generalized torques), after MuJoCo's saturation and lag; a live view."""
        return self.data.actuator_force

    def applied_wrench(self, out: np.ndarray) -> None:
        """Write the body wrench the actuators applied in the last step, ``B f_applied``
        (6,), N and N m, body frame, into ``out``."""
        if self.allocator is None:
            out[:] = self.data.actuator_force
        else:
            # summed over the thrusters in order, as the compiled loop does (same bits)
            ordered.matvec(self.thrusters.B, self.data.actuator_force, out)

    @property
    def u_min(self) -> np.ndarray:
        """(6,) lower per-DOF bound of the applied wrench (N, N m): the actuator limits for
        B = I, else the layout's wrench bounds (:func:`auv_mj.physics.thrusters.wrench_bounds`)."""
        return self.vehicle.u_min if self.allocator is None else self.thrusters.wrench_min

    @property
    def u_max(self) -> np.ndarray:
        """(6,) upper per-DOF bound of the applied wrench (N, N m), see :attr:`u_min`."""
        return self.vehicle.u_max if self.allocator is None else self.thrusters.wrench_max

    @property
    def gain(self) -> float:
        """Gain ``l`` between a controller's ``tau`` and the applied wrench (1 with thrusters,
        whose actuator gains the allocator divides out)."""
        return self.vehicle.gain if self.allocator is None else 1.0

    # -- stepping --------------------------------------------------------------------
    def _nu(self, R: list[float]) -> list[float]:
        vx, vy, vz, p, q, r = self.data.qvel.tolist()
        return [R[0] * vx + R[3] * vy + R[6] * vz, R[1] * vx + R[4] * vy + R[7] * vz,
                R[2] * vx + R[5] * vy + R[8] * vz, p, q, r]

    def begin_step(self) -> None:
        """First half of a step: dynamics quantities of the current state and custom forces."""
        if self.kernels is not None:
            self.kernels.begin_step(self.t)
            return
        m, d = self.model, self.data
        if self.water is not None:
            self._sample_water()  # opt.wind must be set before mj_step1 (fluid forces)
        mujoco.mj_step1(m, d)
        R = d.xmat[self._bid].tolist()
        self.hydro.inject_added_mass(d, R)
        mujoco.mj_factorM(m, d)
        nu = self._nu(R)
        if self.water is None:
            f = self.hydro.body_wrench(nu, R)
        else:
            f = self._water_wrench(nu, R)
        dyn = self.environment.dynamic
        if dyn is not None:
            for i, x in enumerate(dyn.value(self.t, nu)):
                f[i] += x
        d.qfrc_applied[:] = [R[0] * f[0] + R[1] * f[1] + R[2] * f[2],
                             R[3] * f[0] + R[4] * f[1] + R[5] * f[2],
                             R[6] * f[0] + R[7] * f[1] + R[8] * f[2], f[3], f[4], f[5]]

    # -- moving water (auv_mj.physics.water: equations and derivation) -------------------------
    # (compiled twins: auv_mj.compiled.plant.plant_water and plant_begin with the water block
    # of auv_mj.compiled.water; keep them in step)
    def _init_water(self) -> None:
        m = self.model
        self._volume_rho = displaced_volume(m) * m.opt.density
        cb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cb")
        self._cb = [float(x) for x in m.site_pos[cb]] if cb >= 0 else [0.0, 0.0, 0.0]
        self._a_path = [0.0, 0.0, 0.0]
        self._a_fluid = [0.0, 0.0, 0.0]

    def _sample_water(self) -> None:
        """The field at the vehicle's origin now; ``opt.wind`` for MuJoCo's fluid model."""
        d = self.data
        x, y, z = d.qpos[0:3].tolist()
        vx, vy, vz = d.qvel[0:3].tolist()
        kin = self.environment.kinematic
        if kin is not None:  # the drift δ moves the vehicle through the water too
            dx, dy, dz = kin.value(self.t)[:3]
            vx, vy, vz = vx + dx, vy + dy, vz + dz
        v, _, self._a_path, self._a_fluid = self.water.sample([x, y, z], [vx, vy, vz], self.t)
        self.water_velocity[:] = v
        self.model.opt.wind[:] = v

    def _water_wrench(self, nu: list[float], R: list[float]) -> list[float]:
        """Custom terms at ``nu_r = nu - [R^T v_c; 0]`` plus the water-acceleration terms."""
        wx, wy, wz = self.water_velocity.tolist()
        nu_r = [nu[0] - (R[0] * wx + R[3] * wy + R[6] * wz),
                nu[1] - (R[1] * wx + R[4] * wy + R[7] * wz),
                nu[2] - (R[2] * wx + R[5] * wy + R[8] * wz), nu[3], nu[4], nu[5]]
        f = self.hydro.body_wrench(nu_r, R)  # -D nu_r + H(nu_r) - g + M_A (w x v_r)
        ax, ay, az = self._a_path
        a0, a1, a2 = self.hydro.ma
        f[0] += a0 * (R[0] * ax + R[3] * ay + R[6] * az)  # + M_A R^T a_path
        f[1] += a1 * (R[1] * ax + R[4] * ay + R[7] * az)
        f[2] += a2 * (R[2] * ax + R[5] * ay + R[8] * az)
        rv = self._volume_rho
        if rv > 0.0:  # Froude-Krylov rho V a_fluid at the centre of buoyancy
            add_world_force_at(R, self._a_fluid, self._cb, f, scale=rv)
        return f

    def end_step(self, tau: np.ndarray) -> None:
        """Second half: apply the body wrench command ``tau`` (6,), integrate, apply δ.

        With placed thrusters ``tau`` is allocated (:class:`~auv_mj.physics.thrusters.Allocator`).
        """
        if self.kernels is not None:
            self.kernels.end_step(tau, self.t)
            self.t += self.dt
            return
        m, d = self.model, self.data
        if self.allocator is None:
            d.ctrl[:] = tau
            np.multiply(d.ctrl, self.thrusters.gain, out=self.thrust_command)
        else:
            self._command_thrusters(tau)
        mujoco.mj_step2(m, d)
        kin = self.environment.kinematic
        if kin is not None:
            self._drift(kin.value(self.t))
        self.t += self.dt

    def end_step_thrust(self, ctrl: np.ndarray) -> None:
        """Second half with the actuator commands ``ctrl`` (N,) written straight into
        ``d.ctrl``, bypassing the allocation (open-loop tests of the thrusters themselves)."""
        d = self.data
        d.ctrl[:] = ctrl
        np.multiply(d.ctrl, self.thrusters.gain, out=self.thrust_command)
        self._last_tau = []  # the next end_step allocates again
        mujoco.mj_step2(self.model, d)
        kin = self.environment.kinematic
        if kin is not None:
            self._drift(kin.value(self.t))
        self.t += self.dt

    def _command_thrusters(self, tau: np.ndarray) -> None:
        # a held command is allocated once, not every physics step
        t = np.asarray(tau, dtype=float).tolist()
        if t == self._last_tau:
            return
        self._last_tau = t
        f = self.allocator.allocate(tau)
        self.thrust_command[:] = f
        np.multiply(f, self._inv_gain, out=self.data.ctrl)

    def refresh_allocation(self) -> None:
        """Allocate the held command again now (the allocator was reconfigured, a thruster
        fault it was told of): ``d.ctrl`` and :attr:`thrust_command` from the new
        allocation, before the next step. Nothing to do without placed thrusters or before
        the first command. (Its compiled twin: :func:`auv_mj.compiled.vehicle.refresh_command`.)"""
        if self.allocator is None or not self._last_tau:
            return
        tau = np.array(self._last_tau)
        self._last_tau = []
        self._command_thrusters(tau)

    def step(self, tau: np.ndarray) -> None:
        """One whole step with the body wrench command ``tau`` (open loop)."""
        kernels = self.kernels
        if kernels is not None:  # one compiled call (auv_mj.compiled.plant.plant_step)
            kernels.step(tau, self.t)
            self.t += self.dt
            return
        self.begin_step()
        self.end_step(tau)

    def step_thrust(self, ctrl: np.ndarray) -> None:
        """One whole step with the actuator commands ``ctrl`` (N,), no allocation."""
        self.begin_step()
        self.end_step_thrust(ctrl)

    def _drift(self, delta: list[float]) -> None:
        # δ changes the pose but not ν. After mj_step2, xmat still holds the pre-step pose:
        # refresh it, keep ν_lin in the body frame, integrate δ, then re-express ν_lin.
        m, d = self.model, self.data
        mat = self._mat
        mujoco.mju_quat2Mat(mat, d.qpos[3:7])  # the post-step pose (d.xmat is stale)
        R = mat.tolist()
        nu = self._nu(R)
        sth = -R[6]
        cth = math.sqrt(max(0.0, 1.0 - sth * sth))
        phi = math.atan2(R[7], R[8])
        cphi, sphi = math.cos(phi), math.sin(phi)
        dphi, dth, dpsi = delta[3], delta[4], delta[5]
        dq = self._dq
        dq[0], dq[1], dq[2] = delta[0], delta[1], delta[2]
        # body angular velocity of the Euler-rate drift: T(Θ)⁻¹ δ_ang
        dq[3] = dphi - sth * dpsi
        dq[4] = cphi * dth + cth * sphi * dpsi
        dq[5] = -sphi * dth + cth * cphi * dpsi
        mujoco.mj_integratePos(m, d.qpos, dq, self.dt)
        mujoco.mju_quat2Mat(mat, d.qpos[3:7])
        R = mat.tolist()
        u, v, w = nu[0], nu[1], nu[2]
        d.qvel[0:3] = [R[0] * u + R[1] * v + R[2] * w, R[3] * u + R[4] * v + R[5] * w,
                       R[6] * u + R[7] * v + R[8] * w]
