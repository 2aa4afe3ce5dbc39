"""The one door between the environments and the testbed.

Every import of the testbed's run, scenario, physics, compiled and study modules made by
:mod:`auv_mj.envs` is in this module, so that the environments follow the testbed's
layout by editing one file. What it provides:

* :func:`resolve_scenario`, :func:`scenario_source`, :func:`scenario_for_seed`: a scenario
  file (bundled name or path) read once, validated for one seed exactly as
  ``auv-mj run --seed S`` validates it (the user's overrides first, then the seed, then
  the draws of ``randomize:`` from that seed's streams);
* :class:`Episode`: one run of that scenario and seed, the prepared run of
  :func:`auv_mj.run.assembly.prepare` stepped one control period at a time from outside.
  It is :func:`auv_mj.run.loop.simulate` with the controller call cut out, for a
  controller stepped from Python (an agent's policy): the same reset, the
  same timed events applied at the same iterations (:mod:`auv_mj.run.events`), the same
  navigation estimate in place of the pose sensor (:mod:`auv_mj.run.navigation`), the
  same kernels (the plant combination's :func:`auv_mj.compiled.loop.loop_step`, or the
  plant's Python halves when the plant steps in Python), the same divergence tests and
  reasons, the same rows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj import bundled
from auv_mj.compiled import loop as _loop
from auv_mj.compiled.mujoco_c import f64_view as _f64_view
from auv_mj.compiled.plant import MJ, PV
from auv_mj.compiled.stepper import LoopKernels
from auv_mj.physics.vehicle import ENGINE_ERRORS
from auv_mj.run.assembly import make_task, prepare
from auv_mj.run.loop import state_reason
from auv_mj.run.metrics import envelope_bounds, run_metrics, to_jsonable
from auv_mj.run.navigation import navigation_of
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES, RunArrays, RunResult
from auv_mj.run.task import performance_spec
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import load_scenario, scenario_data, scenario_from_dict
from auv_mj.scenario.schema import ControllerSpec, Scenario
from auv_mj.studies.criteria import Criterion
from auv_mj.studies.sweep import worker_vehicles

__all__ = ["ACTUATOR_NAMES", "BAD_ENGINE", "BAD_MEASUREMENT", "BAD_STATE", "DOF_NAMES",
           "Episode", "MJ", "PV", "SCENARIOS_DIR", "Scenario", "ScenarioError", "f64_view",
           "load_scenario", "resolve_scenario", "scenario_for_seed", "scenario_source"]

#: The compiled loop's flags and the layouts of the kernels' vectors (``pv``, ``mix``)
#: the environment's kernel reads and writes (:mod:`auv_mj.envs._kernels`).
BAD_STATE, BAD_MEASUREMENT, BAD_ENGINE = _loop.BAD_STATE, _loop.BAD_MEASUREMENT, _loop.BAD_ENGINE
#: A float64 array at an address, inside compiled code (one argument fewer to unbox).
f64_view = _f64_view
#: The scenarios shipped with the package, found by name.
SCENARIOS_DIR = bundled.SCENARIOS_DIR
#: The controller entry :func:`prepare` is given: the environment never steps it (its
#: controller is the agent), but preparing a run builds and checks one.
_PLACEHOLDER = {"name": "openloop", "label": "environment"}


def resolve_scenario(scenario: str | Path) -> Path:
    """The scenario file of ``scenario``: a path, or the name of a shipped scenario
    (``bluerov2_heavy_helix``, ``league/50_bluerov2_station``, with or without ``.yaml``).

    Raises :class:`ScenarioError` (key ``scenario``) naming what was looked for."""
    if not isinstance(scenario, str | Path) or not str(scenario).strip():
        raise ScenarioError("<environment>", "scenario",
                            f"expected a scenario file or the name of a shipped scenario, "
                            f"got {scenario!r}")
    path = Path(scenario)
    if path.is_file():
        return path
    root = SCENARIOS_DIR.resolve()
    for candidate in (SCENARIOS_DIR / path, SCENARIOS_DIR / f"{path}.yaml"):
        if candidate.is_file() and root in candidate.resolve().parents:
            return candidate
    raise ScenarioError(str(scenario), "scenario",
                        f"no such scenario file, and no shipped scenario of that name in "
                        f"{SCENARIOS_DIR}")


def scenario_source(path: Path, overrides: Sequence[str]) -> dict[str, Any]:
    """The raw mapping of ``path`` with ``overrides`` applied (read once per environment).
    The ``controllers`` section is not used by an environment and may be left out."""
    if isinstance(overrides, str):
        raise ScenarioError(path, "overrides",
                            "expected a list of 'dotted.key=value' strings, got one string")
    data = scenario_data(path, list(overrides))
    if not data.get("controllers"):
        data["controllers"] = [dict(_PLACEHOLDER)]
    return data


def scenario_for_seed(data: dict[str, Any], path: Path, seed: int | None = None) -> Scenario:
    """The scenario of ``auv-mj run PATH --set ... --seed SEED`` (validated, drawn); the
    file's own seed when ``seed`` is None."""
    overrides = [] if seed is None else [f"simulation.seed={int(seed)}"]
    return scenario_from_dict(data, source=path, overrides=overrides, base_dir=path.parent)


def _engine_reason(t: float, exc: BaseException) -> str:
    """The run's reason when MuJoCo stops a step (auv_mj.run.loop)."""
    return f"MuJoCo stopped the run at t = {t:.4f} s: {' '.join(str(exc).split())[:300]}"


class Episode:
    """One run of ``scenario`` (one seed), stepped one control period at a time.

    After construction the plant is at the initial state, begun and measured, exactly as
    :func:`auv_mj.run.loop.simulate` leaves it before its first controller call. A
    control period is made by :meth:`advance_python` (the plant's Python halves), or by
    the environment's compiled step between :meth:`stop_at` points, with :meth:`seam`
    before and :meth:`after_block` after each of its calls.

    Attributes
    ----------
    k : physics steps done (the state reached is state ``k``, at ``t = k dt``).
    status, reason : ``"ok"``/``""`` until the run diverges (the run's reason then).
    arrays : the run's rows (:class:`RunArrays`, one more row than steps: the truth of
        the state reached by the last step is row ``n_steps``).
    q_meas : (6,) what the controller sees of the state reached: the measured pose, or
        the navigation estimate (a live view).
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        sim = scenario.simulation
        self.dt, self.n_steps, self.every = sim.dt, sim.n_steps, sim.control_every
        self.duration = self.n_steps * self.dt
        entry = ControllerSpec(**_PLACEHOLDER)
        run = prepare(scenario, entry, 0, reference_markers=False,
                      vehicles=worker_vehicles(scenario))
        plant = self.plant = run.plant
        self.q_d, self.dq_d, self.ddq_d = run.q_d, run.dq_d, run.ddq_d
        self.spec = performance_spec(scenario)
        self.events = events = run.events
        self.seams = frozenset(events.seams) if events is not None else frozenset()
        self.k = 0
        self.status, self.reason = "ok", ""
        self.flags = 0
        self.nav = None
        try:
            plant.reset(scenario.initial_pose, scenario.initial_velocity)
            if events is not None:
                events.start(plant)
            plant.begin_step()
            self.nav = navigation_of(scenario, plant)  # sensors.navigation: the estimate
            q_meas = (plant.pose_sensor if self.nav is None else self.nav).measure()
        except ENGINE_ERRORS as exc:  # MuJoCo cannot even begin: diverged at t = 0
            self._diverge(_engine_reason(0.0, exc))
            q_meas = np.array(scenario.initial_pose, dtype=float)
        self.task = make_task(scenario, plant, q_meas)
        n = self.n_steps
        th = plant.thrusters
        self.compiled = plant.kernels is not None and self.status == "ok"
        if self.compiled:
            arrays, table = RunArrays.allocate_table(
                n + 1, {}, with_nu_hat=False, n_thrusters=th.n,
                thrusters_in_table=plant.allocator is not None, with_current=plant.water is not None)
        else:
            arrays = RunArrays.allocate(n + 1, {}, with_nu_hat=False, n_thrusters=th.n,
                                        with_current=plant.water is not None)
            table = None
        self.arrays, self.table = arrays, table
        # the truth of state 0 and its test, as the loops make them before their first step
        nu_max = plant.truth(arrays.q[0], arrays.nu[0])
        x, y, z = arrays.q[0, :3]
        pb, vb = sim.bounds.position, sim.bounds.velocity
        if self.status == "ok" and not (abs(x) <= pb and abs(y) <= pb and abs(z) <= pb
                                        and nu_max <= vb):
            self._diverge(state_reason(0.0, arrays.q[0], arrays.nu[0], sim))
        if self.compiled:
            # with navigation the kernels extrapolate the estimate between its updates
            sensor_angles, noise = plant.pose_sensor.compiled_inputs(n if self.nav is None else 0)
            lk = self.loop = LoopKernels(plant.kernels, table, [], noise, sensor_angles,
                                         arrays.q[0, 3:6].copy(), plant.t, q_meas, pb, vb,
                                         self.every)
            if self.nav is not None:
                self.nav.load_kernel(lk.pv, PV)
            lk.nav = self.nav
            self.q_meas = lk.q_meas
            #: the arguments of the environment's kernel from the compiled loop, and
            #: the plant combination's loop_step (auv_mj.compiled.variants)
            self.kernel_args = (lk.mix, lk.warnings)
            self.loop_step = lk.entries.loop_step
            self.combination = lk.entries.key
        else:
            self.loop = None
            self.q_meas = np.array(q_meas)
            self._tau = np.zeros(6)
            self._n_warn = sum(w.number for w in plant.engine_warnings)
        self._finished = False

    # -- what an agent and an analysis may read ----------------------------------------
    @property
    def t(self) -> float:
        """Time of the state reached (s)."""
        return self.k * self.dt

    @property
    def done(self) -> bool:
        """The run is over: diverged, or every step made."""
        return self.status != "ok" or self.k >= self.n_steps

    @property
    def stops(self) -> bool:
        """Whether a control period may need more than one compiled call: the scenario has
        timed events or navigation (their Python parts run between the calls, as in the
        run's loop)."""
        return bool(self.seams) or self.nav is not None

    def applied_thrust(self) -> np.ndarray:
        """Each actuator's applied force in the last step (a live view; N, N m)."""
        return self.plant.applied_thrust()

    # -- stepping ------------------------------------------------------------------------
    def _diverge(self, reason: str) -> None:
        self.status, self.reason = "diverged", reason

    def seam(self, k: int) -> None:
        """What :func:`auv_mj.run.loop.simulate` does at the top of iteration ``k`` before
        the controller: the timed events due there (the agent has no wrench bounds to be
        told of: its action map stays the nominal one, as the ``policy`` controller's)."""
        if k in self.seams:
            self.events.apply(k, self.plant, None)

    def stop_at(self, k: int, k1: int) -> int:
        """Where a compiled call from step ``k`` must end inside the period ending at
        ``k1``: the next seam of the events, or the step after which the navigation
        samples or fuses."""
        end = k1
        if self.seams:
            end = self.events.next_seam(k, k1)
        if self.nav is not None:
            end = max(k + 1, min(end, self.nav.next_step()))
        return end

    def after_block(self, k: int, flags: int) -> int:
        """After a compiled call that reached step ``k`` with ``flags``: the navigation's
        update when it is due (as the loop's Python-controller path makes it); returns
        the flags."""
        nav = self.nav
        if nav is not None and not flags and k >= nav.next_step():
            if not nav.update_kernel(k, self.loop.pv, PV):
                flags |= BAD_MEASUREMENT
        return flags

    def flag_reason(self, flags: int) -> str:
        """The run's divergence reason of kernel ``flags`` at the state reached."""
        t = self.k * self.dt
        if flags & BAD_ENGINE:
            return self.plant.engine_warning_text(t)
        if flags & BAD_MEASUREMENT:
            return f"non-finite measured pose at t = {t:.4f} s"
        a = self.arrays
        return state_reason(t, a.q[self.k], a.nu[self.k], self.scenario.simulation)

    def settle(self, k: int, flags: int) -> None:
        """Record where a compiled control period stopped: ``k`` steps done, ``flags`` of
        the state reached (a bad state after the last step is not a divergence, as in the
        run)."""
        self.k = k
        self.flags = flags
        if flags & (BAD_ENGINE | BAD_MEASUREMENT) or (flags & BAD_STATE and k < self.n_steps):
            self._diverge(self.flag_reason(flags))

    def advance_python(self, tau: np.ndarray) -> None:
        """One control period with the command ``tau`` (6,) through the plant's Python
        halves: the body of :func:`auv_mj.run.loop.simulate`'s Python loop."""
        plant, a, sim = self.plant, self.arrays, self.scenario.simulation
        sensor = plant.pose_sensor if self.nav is None else self.nav
        placed = plant.allocator is not None
        applied, thrust_cmd = plant.applied_thrust(), plant.thrust_command
        warnings = plant.engine_warnings
        pb, vb = sim.bounds.position, sim.bounds.velocity
        self._tau[:] = tau
        k0 = self.k
        k1 = min(k0 + self.every, self.n_steps)
        with np.errstate(all="ignore"):
            for k in range(k0, k1):
                if k != k0:  # (the period's first seam came before the action)
                    self.seam(k)
                a.q_meas[k] = self.q_meas
                a.tau_cmd[k] = self._tau
                if a.current is not None:
                    a.current[k] = plant.water_velocity
                try:
                    plant.end_step(self._tau)
                except ENGINE_ERRORS as exc:
                    self._diverge(_engine_reason(k * self.dt, exc))
                    return
                if placed:
                    plant.applied_wrench(a.u_applied[k])
                else:
                    a.u_applied[k] = applied
                a.thrust_cmd[k] = thrust_cmd
                a.thrust_applied[k] = applied
                self.k = k + 1
                plant.begin_step()
                w = sum(x.number for x in warnings)
                if w != self._n_warn:
                    self._diverge(plant.engine_warning_text(self.t))
                    return
                q_meas = sensor.measure()
                if not math.isfinite(float(q_meas @ q_meas)):
                    self._diverge(f"non-finite measured pose at t = {self.t:.4f} s")
                    return
                self.q_meas[:] = q_meas
                q, nu = a.q[k + 1], a.nu[k + 1]
                nu_max = plant.truth(q, nu)
                if k + 1 < self.n_steps and not (
                        abs(q[0]) <= pb and abs(q[1]) <= pb and abs(q[2]) <= pb
                        and nu_max <= vb):
                    self._diverge(state_reason(self.t, q, nu, sim))
                    return

    # -- the run's outcome ---------------------------------------------------------------
    def finish(self) -> None:
        """Hand the compiled loop's state back to the plant, restore what the events
        changed, fill the navigation's rows (once), and complete the rows
        (:meth:`complete_rows`)."""
        if not self._finished:
            self._finished = True
            if self.loop is not None:
                self.loop.finish(self.plant)
            if self.events is not None:
                self.events.finish(self.plant)
            if self.nav is not None:
                a = self.arrays
                self.nav.finish(self.k)
                a.navigation = {"pose_estimate": a.q_meas, **self.nav.rows}
                a.samples = self.nav.samples()
        self.complete_rows()

    def complete_rows(self) -> None:
        """Complete rows ``[0, k)`` as :func:`simulate` does: ``n``, time, reference,
        envelope, and the per-actuator thrust of the paper's vehicle."""
        plant, a, n = self.plant, self.arrays, self.k
        if self.loop is not None and plant.allocator is None:
            np.multiply(a.tau_cmd[:n], plant.thrusters.gain, out=a.thrust_cmd[:n])
            a.thrust_applied[:n] = a.u_applied[:n]
        a.n = n
        t = np.arange(n) * self.dt
        a.t[:n] = t
        a.q_ref[:n] = self.q_d[:n]
        a.lower[:n], a.upper[:n] = envelope_bounds(self.spec, t)

    def summary(self, label: str = "environment") -> dict[str, Any]:
        """The run's summary entry (as ``auv-mj run`` writes it, JSON-ready) with the
        league's criterion of the task (``criterion``: cost, ``criterion_parts``)."""
        self.finish()
        p = self.plant
        a = self.arrays
        result = RunResult(label=label, controller="environment", arrays=a,
                           status=self.status, reason=self.reason,
                           events=list(self.events.applied) if self.events is not None else [])
        entry = run_metrics(result, self.spec, p.u_min, p.u_max, gain=p.gain,
                            thrusters=p.thrusters)
        if self.scenario.randomize is not None:
            entry["randomized"] = self.scenario.randomized
        crit = Criterion(tuple(float(v) for v in self.spec.eta_inf))
        entry["criterion"] = crit.value(entry)
        entry["criterion_parts"] = crit.parts(entry)
        return to_jsonable(entry)
