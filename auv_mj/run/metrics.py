"""Performance metrics of one closed-loop run, in the sense of the paper's Tables 2 and 3.

Everything here is pure numpy, vectorised over whole arrays, and returns plain Python
values (``float``, ``int``, ``bool``, ``None``) so that the result goes straight into a
JSON summary. A quantity that cannot be computed (no samples, a non-finite value in a
diverged run, a settling time that never happens) is ``None``, never NaN or inf.

Definitions (Elhaki & Shojaei 2020, Section 4; docs/paper.md §8, P20-P22),
for each DOF ``i`` with tracking error ``e_i(t) = q_i(t) - q_d,i(t)`` over ``[t_0, T_f]``:

=========================  ===================================================================
key                        definition (units of the DOF: m or rad; times in s)
=========================  ===================================================================
``overshoot``              peak ``max_t |e_i(t)|`` (the paper's "Overshoot", MATLAB ``Peak``)
``peak_time``              first time at which ``|e_i|`` reaches its peak
``settling_time``          first sample time after which ``|e_i| <= 0.05`` for good (the
                           paper's "0.05 criteria", absolute); ``None`` = never settled
``settling_time_5pct``     the same with the band ``0.05 * overshoot``
``rms``                    true RMS ``sqrt((1/T) int e^2 dt)``, ``T = T_f - t_0``
``ise``                    ``int e^2 dt`` (trapezoid)
``rms_paper``              ``sqrt(2 ISE)``, the figure comparable with the paper's RMS column
``e_f``                    ``max |e_i|`` over the last ``final_window`` s (whole run if shorter)
``iae``, ``itae``          ``int |e| dt``, ``int t |e| dt`` (trapezoid)
``envelope_inside``        ``lower < e < upper`` (strict) at every sample
``envelope_first_violation``  first sample time with ``e`` outside, ``None`` if never
``envelope_min_margin``    ``min_t min(upper - e, e - lower) / ((upper - lower) / 2)``:
                           1 at the centre of the band, 0 on a bound, negative outside
=========================  ===================================================================

Per run, ``thrust_variation`` measures how hard the actuators work (a chattering measure):
the total variation of each actuator's *applied* output over the last third of the run,
per second (:func:`thrust_variation`).

A non-finite error sample (a diverged run) counts as outside every band and envelope,
and makes the peak, integrals and margin of its DOF ``None``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES, RunResult
from controllers.base import PerformanceSpec
from controllers.performance import envelope_bounds as _performance_envelope

#: Absolute settling band of the paper's "0.05 criteria" (m for x, y, z; rad for angles).
SETTLE_BAND = 0.05
#: Length of the final window of ``e_f`` (s).
FINAL_WINDOW = 5.0
#: Share of the run, at its end, over which the thrust's total variation is measured (the
#: start-up transient is left out; 20 s of a 60 s run).
EFFORT_WINDOW_SHARE = 1.0 / 3.0
#: Tolerance on the start of the final window, so ``t = T_f - 5`` is included despite
#: round-off in ``t = k dt`` (s).
_WINDOW_TOL = 1e-9


def _num(x: Any) -> float | None:
    """A plain ``float``, or ``None`` when ``x`` is None, NaN or infinite."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def envelope_bounds(spec: PerformanceSpec, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Prescribed envelope ``(-alpha eta(t), beta eta(t))`` of eq. (2) at times ``t``.

    Delegates to :func:`controllers.performance.envelope_bounds` (the same math the PPC
    controllers use), always returning 2-D arrays.

    Parameters
    ----------
    spec : PerformanceSpec
        ``eta0``, ``eta_inf`` (m or rad), ``rate`` (1/s), ``alpha``, ``beta`` (-), each (6,).
    t : ndarray (N,)
        Times, s.

    Returns
    -------
    lower, upper : ndarray (N, 6)
        ``-alpha eta(t)`` and ``beta eta(t)`` with
        ``eta(t) = (eta0 - eta_inf) exp(-rate t) + eta_inf``, in the units of the DOF.
    """
    lower, upper = _performance_envelope(spec, np.atleast_1d(np.asarray(t, dtype=float)))
    return lower, upper


def _settling_times(t: np.ndarray, abs_e: np.ndarray, band: np.ndarray) -> list[float | None]:
    """First sample time after which ``abs_e <= band`` for good, per column.

    ``t`` (N,), ``abs_e`` (N, m), ``band`` (m,) or scalar. ``None`` when the last sample
    is outside the band (never settled); ``t[0]`` when no sample is outside.
    """
    n = abs_e.shape[0]
    outside = ~(abs_e <= band)  # NaN counts as outside
    any_out = outside.any(axis=0)
    last_out = n - 1 - np.argmax(outside[::-1], axis=0)
    out: list[float | None] = []
    for j in range(abs_e.shape[1]):
        if not any_out[j]:
            out.append(float(t[0]))
        elif last_out[j] >= n - 1:
            out.append(None)
        else:
            out.append(float(t[last_out[j] + 1]))
    return out


def _trapz_cols(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Trapezoid integral of each column of ``y`` (N, m) over ``t`` (N,); zeros if N < 2."""
    if y.shape[0] < 2:
        return np.zeros(y.shape[1:])
    return np.trapezoid(y, t, axis=0)


def _empty_dof() -> dict[str, float | bool | None]:
    return {
        "overshoot": None, "peak_time": None, "settling_time": None,
        "settling_time_5pct": None, "rms": None, "ise": None, "rms_paper": None,
        "e_f": None, "iae": None, "itae": None, "envelope_inside": None,
        "envelope_first_violation": None, "envelope_min_margin": None,
    }


def dof_metrics(
    t: np.ndarray, e: np.ndarray, lower: np.ndarray, upper: np.ndarray, *,
    final_window: float = FINAL_WINDOW, settle_band: float = SETTLE_BAND,
) -> dict[str, dict[str, float | bool | None]]:
    """Per-DOF tracking metrics of one run (see the module docstring for definitions).

    Parameters
    ----------
    t : ndarray (N,)
        Sample times, s, increasing.
    e : ndarray (N, 6)
        Tracking error ``q - q_d``, m and rad.
    lower, upper : ndarray (N, 6)
        Envelope bounds on ``e`` at the same times, m and rad.
    final_window : float
        Length of the window of ``e_f``, s. A run shorter than it uses all its samples.
    settle_band : float
        Absolute band of ``settling_time``, m or rad.

    Returns
    -------
    dict
        ``{dof: {metric: value}}`` for ``dof`` in :data:`~auv_mj.run.results.DOF_NAMES`. Values
        are ``float``, ``bool`` or ``None``; ``None`` marks "never settled", "never violated"
        (``envelope_first_violation``) or a value that is not finite. With no samples every
        value is ``None``.
    """
    t = np.asarray(t, dtype=float)
    shape = (t.shape[0], len(DOF_NAMES))
    e = np.asarray(e, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    for name, arr in (("e", e), ("lower", lower), ("upper", upper)):
        if arr.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    n = shape[0]
    if n == 0:
        return {name: _empty_dof() for name in DOF_NAMES}

    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return _dof_metrics(t, e, lower, upper, final_window, settle_band)


def _dof_metrics(
    t: np.ndarray, e: np.ndarray, lower: np.ndarray, upper: np.ndarray,
    final_window: float, settle_band: float,
) -> dict[str, dict[str, float | bool | None]]:
    m = e.shape[1]
    abs_e = np.abs(e)
    finite = np.isfinite(abs_e)
    all_nan = ~finite.any(axis=0)
    # Peak: a non-finite sample is an unbounded error, so it wins the argmax.
    abs_for_peak = np.where(np.isnan(abs_e), np.inf, abs_e)
    i_peak = np.argmax(abs_for_peak, axis=0)
    peak = abs_for_peak[i_peak, np.arange(m)]
    peak_time = t[i_peak]

    settle = _settling_times(t, abs_e, settle_band)
    settle_5 = _settling_times(t, abs_e, 0.05 * peak)

    e2 = e * e
    ise = _trapz_cols(e2, t)
    duration = t[-1] - t[0]
    rms = np.sqrt(ise / duration) if duration > 0 else abs_e[0]
    rms_paper = np.sqrt(2.0 * ise)
    iae = _trapz_cols(abs_e, t)
    itae = _trapz_cols(t[:, None] * abs_e, t)

    in_final = t >= t[-1] - final_window - _WINDOW_TOL
    e_f = np.max(np.where(np.isnan(abs_e[in_final]), np.inf, abs_e[in_final]), axis=0)

    inside = (lower < e) & (e < upper)  # NaN anywhere -> outside
    all_inside = inside.all(axis=0)
    i_first = np.argmax(~inside, axis=0)
    margin = np.minimum(upper - e, e - lower) / (0.5 * (upper - lower))
    margin = np.where(np.isnan(margin), -np.inf, margin)
    min_margin = margin.min(axis=0)

    out: dict[str, dict[str, float | bool | None]] = {}
    for j, name in enumerate(DOF_NAMES):
        if all_nan[j]:
            out[name] = _empty_dof()
            out[name]["envelope_inside"] = False
            out[name]["envelope_first_violation"] = float(t[0])
            continue
        out[name] = {
            "overshoot": _num(peak[j]),
            "peak_time": _num(peak_time[j]),
            "settling_time": settle[j],
            "settling_time_5pct": settle_5[j],
            "rms": _num(rms[j]),
            "ise": _num(ise[j]),
            "rms_paper": _num(rms_paper[j]),
            "e_f": _num(e_f[j]),
            "iae": _num(iae[j]),
            "itae": _num(itae[j]),
            "envelope_inside": bool(all_inside[j]),
            "envelope_first_violation": None if all_inside[j] else float(t[i_first[j]]),
            "envelope_min_margin": _num(min_margin[j]),
        }
    return out


def saturation_fraction(
    tau_cmd: np.ndarray, u_min: np.ndarray, u_max: np.ndarray, *, gain: float = 1.0,
    actuated: np.ndarray | None = None, thrust_cmd: np.ndarray | None = None,
    f_min: np.ndarray | None = None, f_max: np.ndarray | None = None,
) -> dict[str, float | None]:
    """Fraction of steps at which the command lies outside the actuator limits.

    For six generalized actuators (the paper's vehicle, B = I) each channel is its own
    actuator. For a vehicle with placed thrusters, a DOF the layout cannot produce alone
    (``actuated`` False, e.g. the BlueROV2's pitch) has no bound to exceed: its value is
    ``None`` and it does not count in ``"any"``; and ``"any"`` is then judged on the
    thrusters themselves (``thrust_cmd``, the allocated thrust): a step counts when at least
    one thruster is at its limit, i.e. the allocation had to clip the commanded wrench.

    Parameters
    ----------
    tau_cmd : ndarray (N, 6)
        Commanded generalized thrust before saturation, N and N m.
    u_min, u_max : ndarray (6,) or scalar
        Limits ``B_m``, ``B_M`` of the applied thrust, N and N m.
    gain : float
        Actuator gain ``l``; the applied thrust is ``sat(l tau)``, so ``l tau`` is compared.
    actuated : ndarray (6,) of bool, optional
        The DOFs the layout produces alone (:attr:`ThrusterLayout.actuated`); default all.
    thrust_cmd : ndarray (N, n_thrusters), optional
        Thrust allocated to each thruster, N. Given with ``f_min``, ``f_max`` ((n,) limits,
        N), ``"any"`` is the fraction of steps with a thruster within
        :data:`THRUST_LIMIT_RTOL` of the thruster's range from a limit, or beyond it.

    Returns
    -------
    dict
        ``{actuator: fraction}`` for each name of :data:`~auv_mj.run.results.ACTUATOR_NAMES`
        plus ``"any"`` (fraction of steps with at least one actuator outside), each in
        [0, 1] or ``None`` (an un-actuated DOF); ``None`` for every key when there are no
        steps. A non-finite command counts as saturated.
    """
    tau = gain * np.asarray(tau_cmd, dtype=float).reshape(-1, len(ACTUATOR_NAMES))
    keys = (*ACTUATOR_NAMES, "any")
    if tau.shape[0] == 0:
        return dict.fromkeys(keys)
    lo = np.broadcast_to(np.asarray(u_min, dtype=float), (len(ACTUATOR_NAMES),))
    hi = np.broadcast_to(np.asarray(u_max, dtype=float), (len(ACTUATOR_NAMES),))
    sat = ~((tau >= lo) & (tau <= hi))
    frac = sat.mean(axis=0)
    act = (np.ones(len(ACTUATOR_NAMES), dtype=bool) if actuated is None
           else np.asarray(actuated, dtype=bool).reshape(len(ACTUATOR_NAMES)))
    out: dict[str, float | None] = {
        k: float(v) if a else None for k, v, a in zip(ACTUATOR_NAMES, frac, act, strict=True)}
    if thrust_cmd is not None and f_min is not None and f_max is not None:
        f = np.asarray(thrust_cmd, dtype=float)
        f = f.reshape(tau.shape[0], -1)
        lo_f, hi_f = np.asarray(f_min, dtype=float), np.asarray(f_max, dtype=float)
        tol = THRUST_LIMIT_RTOL * (hi_f - lo_f)
        inside = (f > lo_f + tol) & (f < hi_f - tol)  # NaN: not inside, so saturated
        out["any"] = float((~inside).any(axis=1).mean())
    else:
        out["any"] = float(sat[:, act].any(axis=1).mean())
    return out


#: A thruster this share of its range from a limit counts as at the limit (the allocator's
#: box-constrained solution lands on a bound only up to rounding).
THRUST_LIMIT_RTOL = 1e-9


def max_abs_command(tau_cmd: np.ndarray) -> dict[str, float | None]:
    """Largest ``|tau|`` commanded on each channel and overall.

    Parameters
    ----------
    tau_cmd : ndarray (N, 6)
        Commanded generalized thrust, N and N m.

    Returns
    -------
    dict
        ``{actuator: max |tau|}`` for each name of :data:`~auv_mj.run.results.ACTUATOR_NAMES`
        plus ``"overall"``, N or N m. ``None`` when there are no steps or the maximum is
        not finite (a diverged command).
    """
    tau = np.abs(np.asarray(tau_cmd, dtype=float).reshape(-1, len(ACTUATOR_NAMES)))
    keys = (*ACTUATOR_NAMES, "overall")
    if tau.shape[0] == 0:
        return dict.fromkeys(keys)
    tau = np.where(np.isnan(tau), np.inf, tau)
    col = tau.max(axis=0)
    out = {k: _num(v) for k, v in zip(ACTUATOR_NAMES, col, strict=True)}
    out["overall"] = _num(col.max())
    return out


def control_energy(t: np.ndarray, u: np.ndarray) -> float | None:
    """Control effort ``int ||u(t)||^2 dt`` (trapezoid).

    Parameters
    ----------
    t : ndarray (N,)
        Times, s.
    u : ndarray (N, 6)
        Applied generalized thrust, N and N m (mixed units: the sum is N^2 s + (N m)^2 s).

    Returns
    -------
    float or None
        The integral; 0 for fewer than two samples, ``None`` if not finite.
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    if t.shape[0] < 2:
        return 0.0
    return _num(np.trapezoid(np.sum(u * u, axis=-1), t))


def thrust_variation(t: np.ndarray, applied: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     *, window_share: float = EFFORT_WINDOW_SHARE) -> dict[str, Any]:
    """Total variation of each actuator's applied output per second, over the run's end.

    ``TV_i = (1 / T_w) sum_k |u_i[k+1] - u_i[k]|`` over the samples of the last
    ``window_share`` of the run (``T_w`` its length). A thruster that sweeps its whole range
    back and forth once a second has ``TV_i = 2 (hi_i - lo_i)`` N/s; a constant output has 0.

    Parameters
    ----------
    t : ndarray (N,)
        Sample times, s.
    applied : ndarray (N, n)
        Applied output of each of the ``n`` actuators: N for a thruster, N or N m for a
        generalized channel (the paper's vehicle).
    lo, hi : ndarray (n,)
        Each actuator's output limits (same units).
    window_share : float
        Share of the run, at its end, that is measured (default a third).

    Returns
    -------
    dict
        ``{"window_s": T_w, "per_actuator": [TV_i] (N/s), "mean": mean_i TV_i (N/s),
        "mean_normalised": mean_i TV_i / (hi_i - lo_i) (1/s: ranges swept per second)}``;
        the figures are ``None`` with fewer than two samples or a non-finite output.
    """
    t = np.asarray(t, dtype=float)
    none = {"window_s": None, "per_actuator": None, "mean": None, "mean_normalised": None}
    if t.shape[0] < 2:
        return none
    u = np.asarray(applied, dtype=float).reshape(t.shape[0], -1)
    start = t[-1] - window_share * (t[-1] - t[0])
    k0 = int(np.searchsorted(t, start - _WINDOW_TOL))
    k0 = min(k0, t.shape[0] - 2)
    span = float(t[-1] - t[k0])
    tv = np.abs(np.diff(u[k0:], axis=0)).sum(axis=0) / span
    if not np.all(np.isfinite(tv)):
        return {**none, "window_s": span}
    width = np.asarray(hi, dtype=float) - np.asarray(lo, dtype=float)
    width = np.broadcast_to(width, tv.shape)
    normalised = np.where(width > 0, tv / np.where(width > 0, width, 1.0), 0.0)
    return {"window_s": span, "per_actuator": [float(v) for v in tv], "mean": float(tv.mean()),
            "mean_normalised": float(normalised.mean())}


def run_metrics(
    result: RunResult, spec: PerformanceSpec | None, u_min: np.ndarray, u_max: np.ndarray,
    *, gain: float = 1.0, final_window: float = FINAL_WINDOW,
    settle_band: float = SETTLE_BAND, thrusters: Any = None,
) -> dict[str, Any]:
    """Summary entry of one run, ready for JSON.

    Only the ``n`` valid rows of ``result.arrays`` are used, so a diverged (short) run is
    handled; a run shorter than ``final_window`` takes ``e_f`` over all its samples (and
    ``"final_window_complete"`` is False).

    Parameters
    ----------
    result : RunResult
        The run.
    spec : PerformanceSpec or None
        Envelope the error is checked against; the bounds are recomputed from it at the
        logged times. ``None`` uses the bounds logged in ``result.arrays``.
    u_min, u_max : ndarray (6,)
        Actuator limits of the applied thrust, N and N m.
    gain : float
        Actuator gain ``l`` (see :func:`saturation_fraction`).
    final_window, settle_band
        As in :func:`dof_metrics`.
    thrusters : ThrusterLayout, optional
        The plant's layout (``plant.thrusters``). With placed thrusters (not B = I) the
        saturation is judged per thruster and un-actuated DOFs are left out
        (:func:`saturation_fraction`).

    Returns
    -------
    dict
        ``{"controller": label, "controller_name", "status", "reason", "steps",
        "wall_time_s", "steps_per_second", "realtime_factor", "time_final",
        "final_window_s", "final_window_complete", "metrics": {dof: {...}},
        "saturation_fraction", "max_abs_command", "control_energy", "thrust_variation",
        "measured_envelope", "stepping", "notes"}``, plain Python values only (no NaN).
        ``steps_per_second`` = steps / wall time of the loop and ``realtime_factor`` =
        simulated time / wall time (None when no time was measured); ``stepping`` is how
        the loop stepped (``"compiled"`` or ``"python: <reason>"``, :attr:`RunResult.stepping`).
    """
    a = result.arrays
    n = int(a.n)
    t = a.t[:n]
    e = a.error
    if spec is not None:
        lower, upper = envelope_bounds(spec, t)
    else:
        lower, upper = a.lower[:n], a.upper[:n]
    duration = float(t[-1] - t[0]) if n else 0.0
    entry = {
        "controller": result.label,
        "controller_name": result.controller,
        "status": result.status,
        "reason": result.reason,
        "steps": n,
        "wall_time_s": _num(result.wall_time_s),
        **loop_speed(n, float(t[1] - t[0]) if n > 1 else 0.0, result.wall_time_s),
        "time_final": _num(t[-1]) if n else None,
        "final_window_s": float(final_window),
        "final_window_complete": bool(duration >= final_window - _WINDOW_TOL),
        "metrics": dof_metrics(
            t, e, lower, upper, final_window=final_window, settle_band=settle_band,
        ),
        "saturation_fraction": _saturation(a, n, u_min, u_max, gain, thrusters),
        "max_abs_command": max_abs_command(a.tau_cmd[:n]),
        "control_energy": control_energy(t, a.u_applied[:n]),
        "thrust_variation": _thrust_variation(a, n, u_min, u_max, thrusters),
        "measured_envelope": measured_envelope_guard(t, a.telemetry.get("envelope_violated")),
        "stepping": result.stepping,
    }
    if result.events:  # (only runs with `events:`: the other entries are unchanged)
        entry["events"] = result.events
    if a.navigation:  # sensors.navigation: the estimation error (docs/navigation.md)
        from auv_mj.run.navigation import navigation_metrics

        entry["navigation"] = navigation_metrics(t, a.q[:n], {k: v[:n] for k, v in a.navigation.items()})
    entry["notes"] = run_notes(entry)
    return entry


def _thrust_variation(a, n: int, u_min, u_max, thrusters) -> dict[str, Any]:
    # per placed thruster (N) when the vehicle has them, else per generalized channel
    if thrusters is None or thrusters.identity:
        lo = np.broadcast_to(np.asarray(u_min, dtype=float), (len(ACTUATOR_NAMES),))
        hi = np.broadcast_to(np.asarray(u_max, dtype=float), (len(ACTUATOR_NAMES),))
        return thrust_variation(a.t[:n], a.u_applied[:n], lo, hi)
    return thrust_variation(a.t[:n], a.thrust_applied[:n], thrusters.f_min, thrusters.f_max)


def _saturation(a, n: int, u_min, u_max, gain: float, thrusters) -> dict[str, float | None]:
    if thrusters is None or thrusters.identity:
        return saturation_fraction(a.tau_cmd[:n], u_min, u_max, gain=gain)
    return saturation_fraction(a.tau_cmd[:n], u_min, u_max, gain=gain,
                               actuated=thrusters.actuated, thrust_cmd=a.thrust_cmd[:n],
                               f_min=thrusters.f_min, f_max=thrusters.f_max)


def loop_speed(steps: int, dt: float, wall_time_s: float) -> dict[str, float | None]:
    """``steps_per_second`` and ``realtime_factor`` (simulated s per wall s) of a run of
    ``steps`` steps of ``dt`` s that took ``wall_time_s`` s (None if that is not > 0)."""
    if not wall_time_s > 0:
        return {"steps_per_second": None, "realtime_factor": None}
    return {"steps_per_second": _num(steps / wall_time_s),
            "realtime_factor": _num(steps * dt / wall_time_s)}


def run_notes(entry: Mapping[str, Any]) -> list[str]:
    """Plain-language warnings about a run entry of :func:`run_metrics` (empty: none).

    Says which DOF's true error left the prescribed envelope (and when first), and when a
    controller's measured error did (its guard active), so an ``ok`` status is never
    mistaken for "inside the envelope".
    """
    notes = []
    metrics = entry.get("metrics") or {}
    out = [(d, m.get("envelope_first_violation")) for d, m in metrics.items()
           if m.get("envelope_inside") is False]
    if out:
        first = min((t for _, t in out if t is not None), default=None)
        when = f", first at t = {first:.3f} s" if first is not None else ""
        notes.append("true error left the prescribed envelope in "
                     + ", ".join(d for d, _ in out) + when)
    guard = entry.get("measured_envelope")
    if guard and guard.get("first_violation") is not None:
        notes.append(f"measured error left its envelope on {100 * guard['fraction']:.3g} % of "
                     f"steps (guard clipped it), first at t = {guard['first_violation']:.3f} s")
    return notes


def measured_envelope_guard(t: np.ndarray, flags: np.ndarray | None) -> dict[str, Any] | None:
    """How often a PPC controller's *measured* error left its envelope (its guard clipped it).

    ``flags`` is the controller's ``envelope_violated`` telemetry, (n, 6) of 0/1 per step;
    ``None`` (controller without the guard) gives ``None``. Returns ``{"fraction": share of
    steps with any DOF outside, "first_violation": time (s) or None, "per_dof": {dof:
    share}}``. This differs from ``envelope_inside`` of the metrics, which judges the
    *true* error.
    """
    if flags is None:
        return None
    f = np.asarray(flags)[: len(t)] > 0.5
    if f.ndim == 1:
        f = f[:, None]
    anyf = f.any(axis=1)
    first = int(np.argmax(anyf)) if anyf.any() else None
    return {
        "fraction": float(anyf.mean()) if len(anyf) else 0.0,
        "first_violation": float(t[first]) if first is not None else None,
        "per_dof": {d: float(f[:, i].mean()) for i, d in enumerate(DOF_NAMES[: f.shape[1]])},
    }


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and non-finite floats into plain JSON values.

    NaN and +-inf become ``None``; mappings keep their (string) keys; arrays become lists.
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _num(obj)
    return obj
