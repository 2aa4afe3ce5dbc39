"""What the Gymnasium and the dm_env environments share: one scenario, stepped one control
period at a time by an agent (:class:`TrackCore`).

The environment is a thin adapter over the testbed's own run: each episode is the run of
one seed of the scenario (:class:`auv_mj.envs._testbed.Episode`: the plant and reference
of :func:`auv_mj.run.assembly.prepare`, stepped by the compiled loop's own step), with the
controller call replaced by the agent's action. Seeding contract: the episode of seed
``s`` is ``auv-mj run SCENARIO --seed s`` (the same randomised instance, sensor noise,
current and waves, all drawn from the named streams of ``s``); the same seed and actions
give bit-identical episodes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj.envs import _kernels as _k
from auv_mj.envs import _testbed
from auv_mj.envs._kernels import env_step_for
from auv_mj.envs.action import ACTION_MODES, ActionMap, check_action
from auv_mj.envs.observation import build_observation, observation_bounds, observation_names
from auv_mj.envs.reward import RewardWeights, actuator_scales, reward_terms, reward_vector

ScenarioError = _testbed.ScenarioError


class TrackCore:
    """Episodes of one scenario for an agent.

    Parameters
    ----------
    scenario : a scenario file or the name of a shipped one (``bluerov2_heavy_helix``).
    overrides : ``dotted.key=value`` strings, as ``auv-mj run --set`` (e.g.
        ``"simulation.duration=5"``).
    action : ``"actuators"`` (default) or ``"wrench"`` (:mod:`auv_mj.envs.action`).
    reward : weights of the reward's terms (:class:`auv_mj.envs.reward.RewardWeights`, or a
        mapping of some of them); None: the league's criterion per step.

    Raises
    ------
    ScenarioError
        For a bad scenario (file and key), override, action mode or reward weight (key
        ``action`` / ``reward``): exit status 2 through the command line.
    """

    def __init__(self, scenario: str | Path, overrides: Sequence[str] | None = (),
                 action: str = "actuators",
                 reward: RewardWeights | Mapping[str, float] | None = None) -> None:
        self.path = _testbed.resolve_scenario(scenario)
        if overrides is None:
            overrides = ()
        self.overrides = tuple(overrides) if not isinstance(overrides, str) else overrides
        self.data = _testbed.scenario_source(self.path, self.overrides)
        if action not in ACTION_MODES:
            raise ScenarioError(self.path, "action",
                                f"expected one of {', '.join(map(repr, ACTION_MODES))}, "
                                f"got {action!r}")
        self.action_mode = action
        try:
            self.weights = RewardWeights.of(reward)
        except (TypeError, ValueError) as exc:
            raise ScenarioError(self.path, "reward", str(exc)) from None
        first = _testbed.scenario_for_seed(self.data, self.path)
        #: the seed written in the scenario (``simulation.seed``)
        self.scenario_seed = first.simulation.seed
        episode = _testbed.Episode(first)
        self._spare: _testbed.Episode | None = episode  # reused by a reset to its seed
        amap = ActionMap.for_task(action, episode.task)
        th = episode.plant.thrusters
        self.n_act = amap.n
        #: the vehicle's actuator names, or the wrench's channels (surge ... yaw)
        self.action_names = (list(th.names) if action == "actuators"
                             else list(_testbed.ACTUATOR_NAMES))
        self.observation_names = observation_names(self.action_names)
        self.obs_low, self.obs_high = observation_bounds(self.n_act)
        self.episode: _testbed.Episode | None = None
        self.seed: int | None = None
        self.n_obs = len(self.observation_names)
        self.obs = np.zeros(self.n_obs)
        #: the kernel's output: the observation, the reward terms and the reward, the true
        #: pose and body velocity of the state reached
        self.out = np.zeros(self.n_obs + _k.OUT_EXTRA)
        self._zero = np.zeros(self.n_act)
        self._shape = (self.n_act,)

    # -- episodes ------------------------------------------------------------------------
    def reset(self, seed: int) -> tuple[np.ndarray, dict[str, Any]]:
        """Start the episode of ``seed``: ``(observation, info)``."""
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ScenarioError(self.path, "seed", f"expected an integer >= 0, got {seed!r}")
        seed = int(seed)
        spare, self._spare = self._spare, None
        if spare is not None and seed == self.scenario_seed:
            ep = spare
        else:
            ep = _testbed.Episode(_testbed.scenario_for_seed(self.data, self.path, seed))
        self.episode, self.seed = ep, seed
        self.amap = ActionMap.for_task(self.action_mode, ep.task)
        if self.amap.n != self.n_act:  # pragma: no cover -- a seed cannot change the vehicle
            raise ScenarioError(self.path, "vehicle.model",
                                f"seed {seed} gives {self.amap.n} actuators, not {self.n_act}")
        th = ep.plant.thrusters
        width, scale = actuator_scales(th.f_min, th.f_max)
        ev = reward_vector(self.weights, ep.spec, ep.task.actuated, ep.duration)
        c = self.c = _k.constants(ev, self.amap.lo, self.amap.hi, self.amap.gain, width, scale,
                                  np.array(ep.applied_thrust(), dtype=float))
        o = int(c[_k.C_FPREV])
        nf = width.shape[0]
        # views of c for the Python path
        self._ev = c[_k.C_EV:_k.C_EV + ev.shape[0]]
        self._f_prev = c[o:o + nf]
        self._width = c[int(c[_k.C_WIDTH]):int(c[_k.C_WIDTH]) + nf]
        self._scale = c[int(c[_k.C_SCALE]):int(c[_k.C_SCALE]) + nf]
        self.every = ep.every
        if ep.compiled:
            mix, warnings = ep.kernel_args
            self._ix = _k.addresses(ep.table, ep.loop.noise, ep.q_d, ep.dq_d, self.amap.B, c,
                                    self.out)
            self._args = (mix, warnings, self._ix)
            self._step = env_step_for(ep.combination, ep.loop_step)
            self._keep = (ep.table, ep.loop.noise, ep.q_d, ep.dq_d, self.amap.B)  # ix's arrays
        else:
            self._args = None
        build_observation(ep.q_meas, ep.q_d[0], ep.dq_d[0], self._zero, self.obs)
        info = {"seed": seed, "t": 0.0, "q": ep.arrays.q[0].copy(), "nu": ep.arrays.nu[0].copy()}
        if ep.scenario.randomize is not None:
            info["randomized"] = ep.scenario.randomized
        return self.obs.copy(), info

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control period with ``action``: ``(obs, reward, terminated, truncated, info)``.

        Raises :class:`auv_mj.envs.action.ActionError` for an action outside the box, and
        RuntimeError before the first reset or after the episode ended."""
        ep = self.episode
        if ep is None:
            raise RuntimeError("step() before reset(): reset the environment first")
        if ep.status != "ok" or ep.k >= ep.n_steps:
            raise RuntimeError("step() after the episode ended: reset the environment first")
        a = action
        if (type(a) is not np.ndarray or a.dtype != np.float64 or a.shape != self._shape
                or not a.flags.c_contiguous):
            a = check_action(action, self.n_act)
        k0 = ep.k
        k1 = min(k0 + self.every, ep.n_steps)
        out = self.out
        n_obs = self.n_obs
        if k0 in ep.seams:  # (an event is applied only for an action in the box)
            check_action(a, self.n_act)
        if self._args is not None:
            ep.seam(k0)
            if ep.stops:
                k, flags, bad = self._step_in_parts(ep, k0, k1, a)
            else:
                k, flags, bad = self._step(*self._args, k0, k0, k1, True, a)
            if flags or bad >= 0:
                if bad >= 0:
                    check_action(a, self.n_act)  # raises, naming the component
                ep.settle(k, flags)
            else:
                ep.k = k
        else:
            check_action(a, self.n_act)
            ep.seam(k0)
            ep.advance_python(self.amap(a))
            k = ep.k
            build_observation(ep.q_meas, ep.q_d[k], ep.dq_d[k], a, out[:n_obs])
            f = np.array(ep.applied_thrust(), dtype=float)
            reward_terms(ep.arrays.q[k], ep.q_d[k], k * ep.dt, (k - k0) * ep.dt, self._ev, f,
                         self._f_prev, self._width, self._scale, out[n_obs:n_obs + 5])
            out[n_obs + 5:n_obs + 11] = ep.arrays.q[k]
            out[n_obs + 11:n_obs + 17] = ep.arrays.nu[k]
        buf = out.copy()  # one new buffer for the observation and the info's arrays
        obs = buf[:n_obs]
        m = n_obs + 5
        info: dict[str, Any] = {"t": k * ep.dt, "q": buf[m:m + 6], "nu": buf[m + 6:m + 12],
                                "terms": buf[n_obs:n_obs + 4]}
        if ep.status != "ok":
            np.nan_to_num(obs, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
            np.clip(obs, self.obs_low, self.obs_high, out=obs)
            info["status"], info["reason"] = ep.status, ep.reason
            info["summary"] = ep.summary()
            return obs, -self.weights.failure, True, False, info
        if k >= ep.n_steps:
            info["status"], info["reason"] = ep.status, ep.reason
            info["summary"] = ep.summary()
            return obs, float(buf[n_obs + 4]), False, True, info
        return obs, float(buf[n_obs + 4]), False, False, info

    def _step_in_parts(self, ep, k0: int, k1: int, a: np.ndarray) -> tuple[int, int, int]:
        """A control period of a scenario with timed events or navigation: compiled calls
        ending at the events' seams and the navigation's updates, whose Python parts run
        in between as in the run's loop; the last call (no steps) writes the outputs."""
        step, args = self._step, self._args
        k, flags = k0, 0
        while k < k1 and not flags:
            if k != k0:
                ep.seam(k)
            k, flags, bad = step(*args, k0, k, ep.stop_at(k, k1), False, a)
            if bad >= 0:
                return k, 0, bad
            flags = ep.after_block(k, flags)
        step(*args, k0, k, k, True, a)
        return k, flags, -1

    def truth(self) -> dict[str, Any]:
        """The true state of the episode now: ``t`` (s), ``q`` (6,) pose, ``nu`` (6,) body
        velocity, ``q_ref`` (6,) the reference (copies)."""
        ep = self.episode
        if ep is None:
            raise RuntimeError("truth() before reset()")
        k = ep.k
        return {"t": k * ep.dt, "q": ep.arrays.q[k].copy(), "nu": ep.arrays.nu[k].copy(),
                "q_ref": ep.q_d[k].copy()}

    def episode_arrays(self):
        """The rows of the episode so far (:class:`auv_mj.run.results.RunArrays`, the
        run's columns; ``n`` rows valid)."""
        ep = self.episode
        if ep is None:
            raise RuntimeError("episode_arrays() before reset()")
        ep.complete_rows()
        return ep.arrays
