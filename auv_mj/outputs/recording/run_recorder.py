"""The per-run streamer of a recording: one run's :class:`RunArrays` sent block by block.

A :class:`RunRecorder` is made by :meth:`auv_mj.outputs.recording.file.Recording.add_run`.
The loop writes rows into the arrays and calls :meth:`RunRecorder.flush` every
~:attr:`RunRecorder.block` steps, which sends the new recorded rows with ``send_columns``
(never one ``rr.log`` per step), so a crash loses at most one block (1000 recorded rows);
:meth:`RunRecorder.finish` sends the rest, the paths and the last events. What goes where
is :mod:`auv_mj.outputs.recording.paths`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr

from auv_mj.outputs.background import WorkerThread, run_in_order
from auv_mj.outputs.palette import BOUND_RGB, REFERENCE_RGB, faint_rgb
from auv_mj.outputs.recording import events, navigation, paths, run_events
from auv_mj.outputs.recording.columns import (
    ARROWS,
    QUATERNION,
    TRANSLATION,
    StaticStyles,
    scalars,
    sim_time,
    vectors,
)
from auv_mj.outputs.recording.geometry import hull_archetypes, path_strip
from auv_mj.outputs.recording.layout import (
    RunPlan,
    startup_time,
    telemetry_colors,
    telemetry_groups,
)
from auv_mj.outputs.recording.paths import NU_NAMES
from auv_mj.outputs.recording.spans import (
    _clip_command,
    _finite_min_max,
    _widen,
    limits_drawn,
)
from auv_mj.physics.frames import euler_zyx_to_quat_xyzw
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES, RunArrays

if TYPE_CHECKING:
    import mujoco

    from auv_mj.physics.thrusters import ThrusterLayout

#: Recorded rows per ``send_columns`` block.
DEFAULT_BLOCK = 1000
#: Length of the water-velocity arrow per unit speed (m per m/s).
WATER_ARROW_SCALE = 5.0
#: Widths of the travelled and the reference path (ui points: the same on screen whatever
#: the path's size; the travelled path is wider, so it shows on the reference).
TRAVELLED_WIDTH = 2.5
REFERENCE_WIDTH = 1.5
#: Height of the first run's label above its vehicle, and the step between runs' labels,
#: as shares of the reference box's diagonal (labels of vehicles in one place stay apart).
TAG_HEIGHT = 0.06


class RunRecorder:
    """Sends one run's :class:`RunArrays` to a recording under ``<root>``, block by block.

    Made by :meth:`~auv_mj.outputs.recording.file.Recording.add_run`. ``sent`` is the number
    of rows already sent (looked at); the series hold every :attr:`stride`-th of them (rows ``k`` with
    ``k % stride == 0``) and the run's last row, while the events are detected on every row.
    The loop calls :meth:`flush`, :meth:`finish`, :meth:`add_thrusters` and reads
    :attr:`block` (:class:`auv_mj.run.recorder.RunRecorderLike`); with a ``sender`` (the
    recording's worker thread) each call hands its work over and returns.
    ``plan`` is the run's plan in the recording's layout.
    """

    #: Physics steps per block (the loop flushes every ``block`` steps).
    block: int = DEFAULT_BLOCK

    def __init__(
        self, rec: rr.RecordingStream, root: str, arrays: RunArrays, *, color: tuple[int, ...],
        u_min: np.ndarray, u_max: np.ndarray, thrust_origin: np.ndarray, stride: int = 1,
        normalised: tuple[np.ndarray, np.ndarray] | None = None,
        sender: WorkerThread | None = None, plan: RunPlan | None = None,
    ) -> None:
        self._rec = rec
        self._sender = sender
        self.root = root
        self.arrays = arrays
        self.color = np.asarray(color, dtype=np.uint8)
        self.u_min = np.broadcast_to(np.asarray(u_min, dtype=np.float64), (6,)).copy()
        self.u_max = np.broadcast_to(np.asarray(u_max, dtype=np.float64), (6,)).copy()
        self.stride = max(1, int(stride))
        # Each send_columns call is one chunk with ~2 kB of metadata whatever its rows, so
        # a block is DEFAULT_BLOCK *recorded* rows: at 20 Hz of a 1 ms step, 50 s per block.
        self.block = DEFAULT_BLOCK * self.stride
        # (alpha, beta) of the envelope controllers: their e/eta series (eta = upper / beta)
        self.normalised = None if normalised is None else (
            np.asarray(normalised[0], dtype=np.float64).reshape(6).copy(),
            np.asarray(normalised[1], dtype=np.float64).reshape(6).copy())
        self.sent = 0
        self.finished = False
        self.status = ""
        self.has_reference_path = False
        self._saturated = np.zeros(6, dtype=bool)
        self._violated = np.zeros(6, dtype=bool)
        lim = np.maximum(np.abs(self.u_min), np.abs(self.u_max))
        self._force_scale = 1.0 / max(float(np.max(lim[:3])), 1e-12)
        self._torque_scale = 1.0 / max(float(np.max(lim[3:])), 1e-12)
        self._thrust_origin = np.asarray(thrust_origin, dtype=np.float64)
        self._tel_keys = tuple(arrays.telemetry)
        self.thruster_names: tuple[str, ...] = ()
        self._thrust_lo = self._thrust_hi = np.zeros(0)
        self._envelope_sent = 0  # rows of the envelope bounds already sent
        self._last_recorded = -1  # last row sent as a series row
        # gathered block by block (on the worker thread, while the loop steps), so that
        # finish() need not scan the whole run: the finite min and max of the thrust
        # channels' and the thrusters' command and applied thrust (whether the limit lines
        # are drawn), each telemetry key's largest |value| after the start-up, and whether
        # every position sent so far is finite
        self._thrust_span: tuple[np.ndarray, np.ndarray] | None = None
        self._thruster_span: tuple[np.ndarray, np.ndarray] | None = None
        self._tel_steady_peak: dict[str, float] = {}
        self._path_finite = True
        self.plan = plan
        # the telemetry panels show t >= this (layout.startup_time); 0: no start-up left out
        self._startup = startup_time(plan.duration) if plan is not None else 0.0

    @property
    def has_nu_hat(self) -> bool:
        return self.arrays.nu_hat is not None

    def _call(self, fn: Callable[..., object], *args: Any) -> None:
        run_in_order(self._sender, fn, *args)

    # -- static content ----------------------------------------------------------------------

    def send_statics(self, model: mujoco.MjModel, body: str,
                     reference_path: np.ndarray | None) -> None:
        """Log the run's static content now (on the calling thread): the series' styles, the
        planned envelope, the hull and thrust arrows, the reference path if given."""
        self._log_styles()
        self._send_planned_envelope()
        self._log_world_statics(model, body)
        if reference_path is not None:
            self._log_reference_path(reference_path)

    def _log_styles(self) -> None:
        """Static SeriesLines/SeriesPoints of every Scalars entity (names and colours)."""
        r = self.root
        c = self.color
        faint = np.asarray(faint_rgb(tuple(int(v) for v in c)), dtype=np.uint8)
        grey = np.asarray(BOUND_RGB, dtype=np.uint8)
        lines, points = StaticStyles(rr.SeriesLines), StaticStyles(rr.SeriesPoints)
        for dof in DOF_NAMES:
            lines.add(paths.tracking_error(r, dof), names=f"{r}: e_{dof}", colors=c, widths=2.0)
            lines.add(paths.tracking_upper(r, dof), names="envelope upper", colors=grey,
                      widths=1.0)
            lines.add(paths.tracking_lower(r, dof), names="envelope lower", colors=grey,
                      widths=1.0)
            if self.normalised is not None:
                lines.add(paths.normalised_ratio(r, dof), names=f"{r}: e_{dof}/eta_{dof}",
                          colors=c, widths=2.0)
                lines.add(paths.normalised_upper(r, dof), names="beta", colors=grey, widths=1.0)
                lines.add(paths.normalised_lower(r, dof), names="-alpha", colors=grey,
                          widths=1.0)
        for act in ACTUATOR_NAMES:
            lines.add(paths.thrust_commanded_applied(r, act),
                      names=[f"{r}: commanded", f"{r}: applied"], colors=[faint, c],
                      widths=[1.0, 2.5])
            points.add(paths.thrust_saturated(r, act), names=f"{r}: saturated", colors=c,
                       markers="cross", marker_sizes=3.0)
            lines.add(paths.thrust_limit_upper(r, act), names="limit", colors=grey, widths=1.0)
            lines.add(paths.thrust_limit_lower(r, act), names="limit", colors=grey, widths=1.0)
        if self.has_nu_hat:
            for nu in NU_NAMES:
                lines.add(paths.velocity_true_estimated(r, nu), names=[f"{r}: {nu}",
                          f"{r}: {nu}_hat"], colors=[c, faint], widths=[2.0, 1.0])
        if self.arrays.current is not None:
            lines.add(paths.water_current(r), names=[f"{r}: v_N", f"{r}: v_E", f"{r}: v_D"])
            self._rec.log(paths.water_arrow(r), rr.Arrows3D.from_fields(
                colors=[(0, 170, 200)], radii=0.02), static=True)
        widths = {k: int(np.prod(self.arrays.telemetry[k].shape[1:], dtype=np.int64))
                  for k in self._tel_keys}
        tel_colors: dict[str, Any] = {}
        for keys in telemetry_groups(self._tel_keys).values():  # what the titles say
            tel_colors.update(telemetry_colors(keys, widths)[0])
        for key in self._tel_keys:
            if widths[key] <= 1:
                names: str | list[str] = f"{r}: {key}"
            else:
                idx = np.ndindex(*self.arrays.telemetry[key].shape[1:])
                names = [f"{r}: {key}[{','.join(map(str, i))}]" for i in idx]
            style: dict[str, Any] = {}
            if tel_colors.get(key) is not None:
                style["colors"] = [np.asarray(c, dtype=np.uint8) for c in tel_colors[key]]
            lines.add(paths.telemetry_series(r, key), names=names, **style)
        lines.send(self._rec)
        points.send(self._rec)

    def _log_world_statics(self, model: mujoco.MjModel, body: str) -> None:
        r = self.root
        hull = hull_archetypes(model, body, tint=tuple(int(v) for v in self.color), label=r)
        for name, arch in hull.items():
            self._rec.log(paths.hull_geom(r, name), arch, static=True)
        if self.plan is not None:  # the label, at a height of its own above the vehicle
            box = self.plan.reference_box
            size = float(np.linalg.norm(box[1] - box[0])) if box is not None else 1.0
            height = TAG_HEIGHT * max(size, 1.0) * (1 + self.plan.index)
            self._rec.log(paths.vehicle_tag(r), rr.Points3D(
                [[0.0, 0.0, -height]], colors=[self.color], labels=[r], show_labels=True,
                radii=rr.Radius.ui_points(4.0)), static=True)
        self._rec.log(paths.thrust_force(r), rr.Arrows3D.from_fields(
            origins=[self._thrust_origin], colors=[(0, 90, 255)], radii=0.015), static=True)
        self._rec.log(paths.thrust_torque(r), rr.Arrows3D.from_fields(
            origins=[self._thrust_origin], colors=[(200, 0, 200)], radii=0.015), static=True)

    def log_reference_path(self, xyz: np.ndarray) -> None:
        """Log the reference path, ``(M, 3)`` NED positions (m), as a static strip."""
        self._call(self._log_reference_path, xyz)

    def _log_reference_path(self, xyz: np.ndarray) -> None:
        self._rec.log(paths.reference_path(self.root), rr.LineStrips3D(
            [path_strip(xyz)], colors=[REFERENCE_RGB], radii=rr.Radius.ui_points(REFERENCE_WIDTH)),
            static=True)
        self.has_reference_path = True

    # -- per-block content -------------------------------------------------------------------

    def flush(self, n: int | None = None) -> None:
        """Send rows ``[sent, n)`` of the arrays (``n`` defaults to ``arrays.n``).

        Call with ``arrays.n`` whenever ``arrays.n - sent >= block`` and once at the end
        (:meth:`finish` does). Rows are sent in chunks of at most :attr:`block` rows.
        With a recording that sends in the background, the rows are sent on its worker
        thread and :attr:`sent` follows later; rows ``[0, n)`` must not change any more.
        """
        self._call(self._flush, self.arrays.n if n is None else int(n))

    def _flush(self, n: int) -> None:
        if self.finished:
            return
        n = min(n, len(self.arrays.t))
        while self.sent < n:
            end = min(self.sent + self.block, n)
            self._send(self.sent, end)
            self.sent = end

    def _recorded_rows(self, s: int, e: int) -> np.ndarray:
        """Rows of ``[s, e)`` that the series hold: the multiples of the stride."""
        first = s + (-s) % self.stride
        return np.arange(first, e, self.stride, dtype=np.int64)

    def _send(self, s: int, e: int) -> None:
        a = self.arrays
        err = a.q[s:e] - a.q_ref[s:e]
        # contiguous copies: the loop's columns are strided views of one row table, and
        # each is compared several times below (events, saturation marks)
        lower, upper, tau = (np.ascontiguousarray(c[s:e]) for c in (a.lower, a.upper,
                                                                      a.tau_cmd))
        rows = self._recorded_rows(s, e)
        if len(rows) and e == len(a.t) and rows[-1] != e - 1:
            # the arrays are full, so e - 1 is the run's last row: the series end on it
            # (what finish() would send on its own, here in the same chunks)
            rows = np.append(rows, e - 1)
        if len(rows):
            self._send_rows(rows, s, err, tau)
        self._send_events(s, e, err, lower, upper, tau)
        self._thrust_span = _widen(self._thrust_span, _finite_min_max(
            np.vstack([a.tau_cmd[s:e], a.u_applied[s:e]])))
        if self.thruster_names:
            self._thruster_span = _widen(self._thruster_span, _finite_min_max(
                np.vstack([a.thrust_cmd[s:e], a.thrust_applied[s:e]])))
        if self._tel_keys and self._startup > 0:
            k0 = max(s, int(np.searchsorted(a.t[s:e], self._startup)) + s)
            if k0 < e:
                for key in self._tel_keys:
                    v = a.telemetry[key][k0:e]
                    if not v.size:
                        continue
                    # max and -min: no |v| copy; a NaN or inf makes them non-finite
                    peak = max(float(v.max()), -float(v.min()))
                    if not math.isfinite(peak):
                        with np.errstate(invalid="ignore"):
                            f = np.abs(np.asarray(v, dtype=np.float64))
                            f = f[np.isfinite(f)]
                        peak = float(f.max()) if f.size else float("nan")
                    old = self._tel_steady_peak.get(key, float("nan"))
                    self._tel_steady_peak[key] = float(np.fmax(old, peak))
        if self._path_finite:  # a finite sum has finite terms; else (or overflow) look at each
            xyz = a.q[s:e, :3]
            self._path_finite = bool(np.isfinite(xyz.sum()) or np.isfinite(xyz).all())

    def _send_rows(self, rows: np.ndarray, s: int, err: np.ndarray, tau: np.ndarray) -> None:
        """The series at ``rows`` (global, increasing, within the block starting at ``s``).

        ``err`` and ``tau`` are the block's full-rate error and command (rows from ``s``),
        used to mark a recorded row saturated when any step since the previous recorded
        row was (so a saturation shorter than the stride still shows).
        """
        a, r, send = self.arrays, self.root, self._rec.send_columns
        loc = rows - s
        T = sim_time(a.t[rows])
        e_rows = err[loc]
        # one transposed copy per block, so each DOF's column is contiguous
        err_c = e_rows.T.copy()
        # the envelope's rows already sent up front (see _send_planned_envelope) are skipped
        env = rows[rows >= self._envelope_sent]
        T_env = sim_time(a.t[env]) if len(env) else None
        lo_c, up_c = a.lower[env].T.copy(), a.upper[env].T.copy()
        ratio_c = None
        if self.normalised is not None:
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio_c = (e_rows * self.normalised[1] / a.upper[rows]).T.copy()  # e/eta
        for i, dof in enumerate(DOF_NAMES):
            send(paths.tracking_error(r, dof), indexes=T, columns=[scalars(err_c[i])])
            if T_env is not None:
                send(paths.tracking_upper(r, dof), indexes=T_env, columns=[scalars(up_c[i])])
                send(paths.tracking_lower(r, dof), indexes=T_env, columns=[scalars(lo_c[i])])
            if ratio_c is not None:
                send(paths.normalised_ratio(r, dof), indexes=T, columns=[scalars(ratio_c[i])])
        # Pairs that share a panel go out as one 2-wide series: every send_columns call
        # costs ~80 us whatever its width, and these pairs were a third of them.
        pair = np.stack([_clip_command(a.tau_cmd[rows], self.u_min, self.u_max), a.u_applied[rows]],
                        axis=0).transpose(2, 1, 0).copy()
        for i, act in enumerate(ACTUATOR_NAMES):
            send(paths.thrust_commanded_applied(r, act), indexes=T, columns=[scalars(pair[i])])
        self._send_saturation(rows, loc, tau)
        if a.nu_hat is not None:
            pair = np.stack([a.nu[rows], a.nu_hat[rows]], axis=0).transpose(2, 1, 0).copy()
            for i, name in enumerate(NU_NAMES):
                send(paths.velocity_true_estimated(r, name), indexes=T,
                     columns=[scalars(pair[i])])
        for key in self._tel_keys:
            v = np.asarray(a.telemetry[key][rows], dtype=np.float64).reshape(len(rows), -1)
            send(paths.telemetry_series(r, key), indexes=T, columns=[scalars(v)])
        self._send_pose(rows, T)
        if a.current is not None:
            self._send_water(rows, T)
        if self.thruster_names:
            self._send_thrusters(rows, T)
        self._last_recorded = int(rows[-1])

    def _send_saturation(self, rows: np.ndarray, loc: np.ndarray, tau: np.ndarray) -> None:
        """Saturation marks at the recorded rows: the limit hit since the previous row."""
        with np.errstate(invalid="ignore"):
            hi, lo = tau > self.u_max, tau < self.u_min
        if not (hi.any() or lo.any()):
            return
        starts = np.empty_like(loc)
        starts[0] = max(int(loc[0]) - self.stride + 1, 0)
        starts[1:] = loc[:-1] + 1
        end = int(loc[-1]) + 1
        hi_w = np.logical_or.reduceat(hi[:end], starts, axis=0)
        lo_w = np.logical_or.reduceat(lo[:end], starts, axis=0)
        t = self.arrays.t[rows]
        for i, act in enumerate(ACTUATOR_NAMES):
            mark = hi_w[:, i] | lo_w[:, i]
            if mark.any():
                value = np.where(hi_w[mark, i], self.u_max[i], self.u_min[i])
                self._rec.send_columns(paths.thrust_saturated(self.root, act),
                                       indexes=sim_time(t[mark]), columns=[scalars(value)])

    # -- placed thrusters (vehicles with B != I) ---------------------------------------------

    def add_thrusters(self, layout: ThrusterLayout) -> None:
        """Also record each thruster's demanded and applied force and its limits, under
        ``/<root>/thrusters/<name>`` (call right after
        :meth:`~auv_mj.outputs.recording.file.Recording.add_run`)."""
        self.thruster_names = tuple(layout.names)
        self._thrust_lo = np.asarray(layout.f_min, dtype=np.float64).copy()
        self._thrust_hi = np.asarray(layout.f_max, dtype=np.float64).copy()
        if self.plan is not None:  # a layout made after this gets a thrusters tab
            self.plan.thrusters = self.thruster_names
            self.plan.thruster_limits = (self._thrust_lo.copy(), self._thrust_hi.copy())
        self._call(self._log_thruster_styles)

    def add_events(self, applied: list[dict]) -> None:
        """Log the run's timed events (``runs[*].events``, :mod:`auv_mj.run.events`): lines
        of the event log and a marker on every time-series panel
        (:mod:`auv_mj.outputs.recording.run_events`); call before :meth:`finish`."""
        self._call(run_events.send_run_events, self, list(applied))

    def _log_thruster_styles(self) -> None:
        c = self.color
        faint = np.asarray(faint_rgb(tuple(int(v) for v in c)), dtype=np.uint8)
        grey = np.asarray(BOUND_RGB, dtype=np.uint8)
        r, log = self.root, self._rec.log
        for name in self.thruster_names:
            log(paths.thruster_commanded_applied(r, name), rr.SeriesLines(
                names=[f"{r}: {name} commanded", f"{r}: {name} applied"], colors=[faint, c],
                widths=[1.0, 2.5]), static=True)
            for limit in (paths.thruster_limit_upper(r, name), paths.thruster_limit_lower(r, name)):
                log(limit, rr.SeriesLines(names="limit", colors=grey, widths=1.0), static=True)
        self._rec.flush()  # the styles before the data

    def _send_thrusters(self, rows: np.ndarray, T: list[rr.TimeColumn]) -> None:
        a = self.arrays
        pair = np.stack([_clip_command(a.thrust_cmd[rows], self._thrust_lo, self._thrust_hi),
                         a.thrust_applied[rows]], axis=0).transpose(2, 1, 0)
        pair = pair.copy()  # (N, rows, 2)
        for i, name in enumerate(self.thruster_names):
            self._rec.send_columns(paths.thruster_commanded_applied(self.root, name), indexes=T,
                                   columns=[scalars(pair[i])])

    def _send_water(self, rows: np.ndarray, T: list[rr.TimeColumn]) -> None:
        """The water velocity at the vehicle: a 3-wide series and an arrow at the vehicle."""
        a = self.arrays
        cur, q = a.current[rows], a.q[rows, :3]
        self._rec.send_columns(paths.water_current(self.root), indexes=T, columns=[scalars(cur)])
        ok = np.isfinite(q).all(axis=1) & np.isfinite(cur).all(axis=1)
        if ok.any():
            T_ok = T if ok.all() else sim_time(a.t[rows][ok])
            self._rec.send_columns(paths.water_arrow(self.root), indexes=T_ok,
                                   columns=rr.Arrows3D.columns(
                                       origins=q[ok], vectors=cur[ok] * WATER_ARROW_SCALE))

    def _send_planned_envelope(self) -> None:
        """Send the envelope bounds (and the e/eta bounds) of every planned row, up front.

        The envelope is a function of time known in advance (the loop fills it for the
        whole run before stepping), so it needs no per-block sends: that saves 12 of the
        ~55 per-block ``send_columns`` calls. Only the leading rows where ``t``, ``lower``
        and ``upper`` are all finite count as planned; later rows go out with the blocks.
        The planned rows are recorded at the stride, and the last planned row too.
        """
        a = self.arrays
        ok = np.isfinite(a.t) & np.isfinite(a.lower).all(axis=1) & np.isfinite(a.upper).all(axis=1)
        m = int(np.argmin(ok)) if not ok.all() else len(ok)
        if m == 0:
            return
        rows = self._recorded_rows(0, m)
        if rows[-1] != m - 1:
            rows = np.append(rows, m - 1)
        T = sim_time(a.t[rows])
        lo_c, up_c = a.lower[rows].T.copy(), a.upper[rows].T.copy()
        for i, dof in enumerate(DOF_NAMES):
            self._rec.send_columns(paths.tracking_upper(self.root, dof), indexes=T,
                                   columns=[scalars(up_c[i])])
            self._rec.send_columns(paths.tracking_lower(self.root, dof), indexes=T,
                                   columns=[scalars(lo_c[i])])
        self._envelope_sent = m
        if self.normalised is not None:
            self._send_normalised_bounds(a.t[[0, m - 1]])

    def _send_normalised_bounds(self, t: np.ndarray) -> None:
        """The constant bounds ``-alpha``, ``beta`` of ``e/eta`` at times ``t`` (a line)."""
        alpha, beta = self.normalised  # type: ignore[misc]
        T = sim_time(t)
        for i, dof in enumerate(DOF_NAMES):
            self._rec.send_columns(paths.normalised_upper(self.root, dof), indexes=T,
                                   columns=[scalars(np.full(len(t), beta[i]))])
            self._rec.send_columns(paths.normalised_lower(self.root, dof), indexes=T,
                                   columns=[scalars(np.full(len(t), -alpha[i]))])

    def _send_limit_lines(self, rows: np.ndarray) -> None:
        """The limit lines (at the times of ``rows``, the first and the last) of the thrust
        channels and the thrusters that came near them (:func:`limits_drawn`)."""
        T = sim_time(self.arrays.t[rows])
        send, k = self._rec.send_columns, len(rows)
        groups = [(self.u_min, self.u_max, self._thrust_span,
                   [(paths.thrust_limit_lower(self.root, a), paths.thrust_limit_upper(self.root, a))
                    for a in ACTUATOR_NAMES])]
        if self.thruster_names:
            groups.append((self._thrust_lo, self._thrust_hi, self._thruster_span,
                           [(paths.thruster_limit_lower(self.root, n),
                             paths.thruster_limit_upper(self.root, n))
                            for n in self.thruster_names]))
        for lo, hi, span, names in groups:
            draw_lo, draw_hi = limits_drawn(lo, hi, span)
            for i, (lower, upper) in enumerate(names):
                if draw_hi[i]:
                    send(upper, indexes=T, columns=[scalars(np.full(k, hi[i]))])
                if draw_lo[i]:
                    send(lower, indexes=T, columns=[scalars(np.full(k, lo[i]))])

    def _startup_peaks(self, n: int) -> tuple[list[float], list[str]]:
        """Events for the telemetry keys whose start-up peak (``t < startup``) the panels
        leave out: more than twice their largest ``|value|`` after it."""
        a = self.arrays
        k_s = min(int(np.searchsorted(a.t[:n], self._startup)), n)
        times, texts = [], []
        if k_s == 0 or k_s >= n:
            return times, texts
        for key in self._tel_keys:
            v = np.abs(np.asarray(a.telemetry[key][:k_s], dtype=np.float64)).reshape(k_s, -1)
            v = np.where(np.isfinite(v), v, -1.0).max(axis=1)
            j = int(np.argmax(v))
            peak, steady = float(v[j]), self._tel_steady_peak.get(key, float("nan"))
            if peak > 0 and np.isfinite(steady) and peak > 2.0 * steady:
                times.append(float(a.t[j]))
                texts.append(f"telemetry {key}: start-up peak |{key}| = {peak:.3g} at "
                             f"t = {a.t[j]:.3f} s, {peak / max(steady, 1e-300):.3g}x its largest "
                             f"after t = {self._startup:g} s (where the telemetry panels start)")
        return times, texts

    def _send_pose(self, rows: np.ndarray, T: list[rr.TimeColumn]) -> None:
        a = self.arrays
        q, u = a.q[rows], a.u_applied[rows]
        ok = np.all(np.isfinite(q), axis=1)
        if not ok.all():
            if not ok.any():
                return
            q, u, T = q[ok], u[ok], sim_time(a.t[rows[ok]])
        u = np.nan_to_num(u, nan=0.0, posinf=0.0, neginf=0.0)
        self._rec.send_columns(paths.vehicle(self.root), indexes=T, columns=[
            vectors(TRANSLATION, q[:, :3]),
            vectors(QUATERNION, euler_zyx_to_quat_xyzw(q[:, 3:6])),
        ])
        self._rec.send_columns(paths.thrust_force(self.root), indexes=T,
                               columns=[vectors(ARROWS, u[:, :3] * self._force_scale)])
        self._rec.send_columns(paths.thrust_torque(self.root), indexes=T,
                               columns=[vectors(ARROWS, u[:, 3:6] * self._torque_scale)])

    def _send_events(
        self, s: int, e: int, err: np.ndarray, lower: np.ndarray, upper: np.ndarray,
        tau: np.ndarray,
    ) -> None:
        """Saturation and envelope transitions of rows ``[s, e)`` (:func:`events.transitions`)."""
        rows, texts, levels = events.transitions(err, lower, upper, tau, self.u_min, self.u_max,
                                                 self._saturated, self._violated)
        if len(rows):
            self._send_text(self.arrays.t[s:e][rows], texts, levels)

    def _send_text(self, t: np.ndarray, texts: list[str], levels: list[str]) -> None:
        self._rec.send_columns(paths.events(self.root), indexes=sim_time(t),
                               columns=rr.TextLog.columns(text=texts, level=levels))

    # -- end of run --------------------------------------------------------------------------

    def finish(self, status: str, reason: str = "") -> None:
        """Flush the remaining rows, log the paths and the final events; idempotent.

        ``status`` is ``"ok"`` or ``"diverged"`` (then ``reason`` says why), or
        ``"aborted"`` when the recording is closed by an exception.
        """
        self._call(self.finish_now, status, reason, self.arrays.n)

    def finish_now(self, status: str, reason: str, n_rows: int) -> None:
        """:meth:`finish` on the calling thread, with the rows ``[0, n_rows)`` written."""
        if self.finished:
            return
        try:
            self._flush(n_rows)
            n = min(self.sent, len(self.arrays.t))
            if n > 0 and self._last_recorded != n - 1:  # the series end on the last row
                a, s0 = self.arrays, max(self._last_recorded + 1, 0)
                self._send_rows(np.array([n - 1]), s0, a.q[s0:n] - a.q_ref[s0:n],
                                a.tau_cmd[s0:n])
        finally:
            self.finished = True
            self.status = status
            a, n = self.arrays, min(self.sent, len(self.arrays.t))
            t_end = float(a.t[n - 1]) if n > 0 and np.isfinite(a.t[n - 1]) else 0.0
            if n > 1:
                # rows [0, n) are the blocks sent (n = sent): their spans, gathered per block
                self._send_limit_lines(np.array([0, n - 1]))
                self._rec.log(paths.travelled_path(self.root), rr.LineStrips3D(
                    [path_strip(a.q[:n, :3], all_finite=self._path_finite)],
                    colors=[self.color], radii=rr.Radius.ui_points(TRAVELLED_WIDTH)),
                    static=True)
                if a.navigation:  # sensors.navigation: the loop filled the estimate's rows
                    rows = self._recorded_rows(0, n)
                    rows = rows if rows[-1] == n - 1 else np.append(rows, n - 1)
                    dt = float(a.t[1] - a.t[0])
                    navigation.send_navigation(self._rec, self.root, a, rows, self.color,
                                               1.0 / (self.stride * dt) if dt > 0 else None)
                times, texts = self._startup_peaks(n)
                if texts:
                    self._send_text(np.asarray(times), texts, ["INFO"] * len(texts))
                if not self.has_reference_path:
                    self._log_reference_path(a.q_ref[:n, :3])
            texts, levels = events.end_of_run(status, reason, n, t_end)
            self._send_text(np.full(len(texts), t_end), texts, levels)
