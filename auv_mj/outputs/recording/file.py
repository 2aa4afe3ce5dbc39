"""One Rerun ``.rrd`` file of closed-loop runs, for offline inspection in the Rerun viewer.

What each entity holds is the entity tree of :mod:`auv_mj.outputs.recording.paths`. One
:class:`Recording` is one ``.rrd`` file: one ``rr.RecordingStream`` with an explicit
recording id (see :func:`make_recording_id`), saved to the file, with a blueprint (the
viewer layout) written first (from the runs' plans; see Blueprint below).
The series are recorded at ``rrd_rate`` (default 20 Hz: every 50th step of a 1 ms run;
``None`` = every step); the ``.npz`` files keep every step. A single run adds one
:class:`RunRecorder` under the root ``<root>`` (e.g. the controller's name); ``compare``
adds one per controller to the same recording, so their series overlay in the same panels
and their vehicles fly side by side in the same 3-D view.

Transport is columnar: the loop writes rows into :class:`~auv_mj.run.results.RunArrays` and
calls :meth:`RunRecorder.flush` every ~:attr:`RunRecorder.block` steps, which sends the new
recorded rows with ``send_columns`` (never one ``rr.log`` per step), so a crash loses at
most one block (1000 recorded rows). :meth:`Recording.close` (also on exceptions, via
``with``) finishes unfinished runs, sends the blueprint and disconnects, which writes the
file's footer.

Usage (the simulation loop)::

    with Recording(out / "run.rrd", make_recording_id("dive", "ppc_nn", 0)) as rec:
        run = rec.add_run("ppc_nn", arrays, model=model, u_min=lo, u_max=hi)
        for k in range(steps):
            ...                                   # write row k of arrays; arrays.n = k + 1
            if arrays.n - run.sent >= run.block:
                run.flush(arrays.n)
        run.finish("ok")        # or run.finish("diverged", "non-finite state at t=...")

Blueprint
---------

The layout (:mod:`auv_mj.outputs.recording.layout`) is written first in the file when the
runs are planned (``plans``), and it is the layout: nothing in it waits for the data, so a
tab the user picks while the file loads stays picked. Only when the runs changed (a run
added without a plan) is a layout sent again, at :meth:`Recording.close`, as the default
and not as the active one (the viewer's "reset to default" shows it; a file without a
first layout opens on it). It holds a 3-D view, the colour legend and the event log beside
the run card and tabs of time-series panels (``e/eta``, error, thrust, velocity,
telemetry per run). Runs in moving water get a ``water`` tab.

Run card
--------

``/card`` lists the planned runs as running; :meth:`Recording.run_card` fills a run's line
with its summary entry (:mod:`auv_mj.outputs.run_card`) once its metrics are known.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from auv_mj import limits
from auv_mj.outputs.background import WorkerThread, run_in_order
from auv_mj.outputs.recording import paths
from auv_mj.outputs.recording.layout import (
    RunPlan,
    build_blueprint,
    error_range_of,
    legend_markdown,
    steady_view_time,
)
from auv_mj.outputs.recording.run_recorder import RunRecorder
from auv_mj.outputs.run_card import run_card_markdown
from auv_mj.run.results import RunArrays

if TYPE_CHECKING:
    import mujoco

__all__ = ["DEFAULT_RRD_RATE", "Recording", "RunPlan", "RunRecorder", "make_recording_id",
           "record_stride"]

#: Default rate of the recorded series (Hz); ``None`` records every physics step.
DEFAULT_RRD_RATE: float | None = 20.0
_ROOT_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


def make_recording_id(scenario: str, controller: str, seed: int) -> str:
    """Recording id of a run, ``<scenario>-<controller>-<seed>`` (``compare`` for comparisons)."""
    return f"{scenario}-{controller}-{seed}"


def record_stride(rate_hz: float | None, dt: float) -> int:
    """Physics steps between two recorded rows for a recording rate (Hz) and a step ``dt`` (s).

    ``round(1 / (rate dt))``, at least 1; ``rate_hz=None`` (``--rrd-rate full``) is 1: every
    step. A rate that does not divide ``1/dt`` is rounded to the nearest whole stride.
    """
    if rate_hz is None or not np.isfinite(dt) or dt <= 0:
        return 1
    product = float(rate_hz) * float(dt)
    steps = 1.0 / product if product > 0 else math.inf  # 1e-310 Hz: 1 / product overflows
    if not steps <= limits.MAX_STEPS + 1:
        return limits.MAX_STEPS + 1  # fewer than one row per run: the first row only
    return max(1, int(round(steps)))


class Recording:
    """One ``.rrd`` file holding one or more runs; a context manager that always closes.

    Parameters
    ----------
    path : the ``.rrd`` file to write (its directory is created).
    recording_id : explicit recording id, e.g. :func:`make_recording_id` of (scenario,
        controller, seed); ``compare`` uses one id for all its controllers.
    application_id : the viewer's application id (blueprints are stored per application).
    rrd_rate : rate of the recorded series (Hz), default :data:`DEFAULT_RRD_RATE`; ``None``
        records every physics step. Events are detected on every step whatever the rate.
    plans : the runs that will be added (:func:`auv_mj.outputs.recording.layout.plan_of`), so the layout
        is written first in the file; runs added without a plan join the layout sent again
        at :meth:`close`.
    background : send on a worker thread of this recording: :meth:`add_run`,
        :meth:`RunRecorder.flush`, :meth:`RunRecorder.finish` and the rest hand their work
        over and return, in the order they were called, so the loop steps on while a block
        is encoded and sent; :meth:`close` waits for all of it. The file is the same as
        without. A failure of a handed-over call is raised by the next call, or by
        :meth:`close` (which still writes the footer). The rows handed over (``[0, n)`` of
        ``flush(n)``) must not change afterwards. The file itself is opened on the worker
        too, so an error opening it is raised by the next call.
    """

    def __init__(
        self, path: Path, recording_id: str, application_id: str = "auv_mj", *,
        rrd_rate: float | None = DEFAULT_RRD_RATE, plans: Sequence[RunPlan] = (),
        background: bool = False,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.recording_id = recording_id
        self.application_id = application_id
        if rrd_rate is not None and not (np.isfinite(rrd_rate) and rrd_rate > 0):
            raise ValueError(f"rrd_rate must be a positive number of Hz or None, got {rrd_rate}")
        self.rrd_rate = rrd_rate
        self.plans: list[RunPlan] = list(plans)
        self.runs: list[RunRecorder] = []
        self._closed = False
        self._sender = WorkerThread("auv-mj-rrd") if background else None
        #: True when Ctrl-C came while :meth:`close` waited for the background sends.
        self.interrupted = False
        # the runs whose static content is logged, in order: on the worker, what the calls
        # handed over so far have added (runs added meanwhile are not in it yet)
        self._logged_runs: list[RunRecorder] = []
        # the run card's entries (summary entries, by root), in the order they came
        self._card: dict[str, Mapping] = {}
        self._rec = rr.RecordingStream(application_id, recording_id=recording_id)
        # what the first layout is made of (a plan's thrusters may be added later)
        self._first_layout_runs = self._layout_runs() if self.plans else []
        # taken now: on the worker, runs added meanwhile must not change the first layout
        layout = build_blueprint(self.plans) if self.plans else None
        legend = legend_markdown(self.plans) if self.plans else None
        if self._sender is None:
            self._open(layout, legend)
        else:  # the file is opened while the first run is prepared and steps
            self._sender.submit(self._open, layout, legend)

    def _open(self, layout: rrb.Blueprint | None, legend: str | None) -> None:
        """Open the file: the first layout, the world frame, the axes and the legend."""
        # The layout goes first, so the viewer shows it while the rest of the file loads.
        if Path(self.path).is_symlink():  # a link planted in --out is replaced, never followed
            Path(self.path).unlink()
        self._rec.save(self.path, default_blueprint=layout)
        self._rec.log(paths.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        self._log_axes()
        if legend is not None:
            self._log_legend(legend)
        if self.plans:
            self._log_card()
        # rr.log goes through a batcher, send_columns does not: flush the static content
        # so it precedes the data in the file (styles and legend show while it loads)
        self._rec.flush()

    def __enter__(self) -> Recording:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close(reason=f"{exc_type.__name__}: {exc}" if exc_type is not None else "")

    def _log_axes(self) -> None:
        """NED axes at the world origin, labelled, sized to the reference path."""
        boxes = [p.reference_box for p in self.plans if p.reference_box is not None]
        size = 1.0
        if boxes:
            size = max(0.5, 0.5 * float(np.max(np.max([b[1] for b in boxes], axis=0)
                                               - np.min([b[0] for b in boxes], axis=0))))
        self._rec.log(paths.AXES, rr.Arrows3D(
            vectors=np.eye(3) * size, origins=np.zeros((3, 3)),
            colors=[(200, 60, 60), (60, 160, 60), (60, 90, 200)],
            labels=["N (x)", "E (y)", "D (z)"], show_labels=True, radii=0.01), static=True)

    def _log_legend(self, markdown: str) -> None:
        self._rec.log(paths.LEGEND, rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN),
                      static=True)

    def _all_plans(self, runs: Sequence[RunRecorder] | None = None) -> list[RunPlan]:
        """The planned runs, then the runs added without a plan (of ``runs``, default all
        added so far), in order."""
        planned = {p.root for p in self.plans}
        extra = [r.plan for r in (self.runs if runs is None else runs)
                 if r.root not in planned]
        return self.plans + extra

    def add_run(
        self, root: str, arrays: RunArrays, *, model: mujoco.MjModel, body: str = "auv",
        u_min: np.ndarray, u_max: np.ndarray, reference_path: np.ndarray | None = None,
        dt: float | None = None,
    ) -> RunRecorder:
        """Add a run under ``/<root>`` and ``/world/<root>`` (:mod:`~auv_mj.outputs.recording.paths`);
        logs its static content.

        ``u_min``, ``u_max`` : (6,) saturation limits of the thrust channels (N, N m).
        ``reference_path`` : (M, 3) NED positions of the reference path; if None, the
        path is taken from ``arrays.q_ref`` at :meth:`RunRecorder.finish`.
        ``dt`` : the physics step (s), for the recording rate; default ``t[1] - t[0]``.
        The run's plan (colour, e/eta series) is the one given for ``root`` at
        construction, else one made from these arguments (no e/eta series).
        """
        import mujoco

        if self._closed:
            raise RuntimeError(f"recording {self.path} is closed")
        if not _ROOT_RE.match(root) or root in paths.RESERVED_ROOTS:
            raise ValueError(f"bad run root {root!r}: use letters, digits, '_', '.', '-'")
        if any(r.root == root for r in self.runs):
            raise ValueError(f"run root {root!r} already in {self.path}")
        plan = next((p for p in self.plans if p.root == root), None)
        if plan is None:
            plan = self._unplanned(root, arrays, u_min, u_max, reference_path)
        if dt is None:
            t01 = arrays.t[:2]
            dt = float(t01[1] - t01[0]) if len(t01) == 2 and np.isfinite(t01).all() else 0.0
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "thrust")
        origin = model.site_pos[site].copy() if site >= 0 else np.zeros(3)
        run = RunRecorder(self._rec, root, arrays, color=plan.rgb, u_min=u_min, u_max=u_max,
                          thrust_origin=origin, stride=record_stride(self.rrd_rate, dt),
                          normalised=plan.normalised, sender=self._sender, plan=plan)
        run_in_order(self._sender, self._log_run_statics, run, model, body, reference_path)
        self.runs.append(run)
        return run

    def _layout_runs(self, runs: Sequence[RunRecorder] | None = None,
                     ) -> list[tuple[str, tuple[str, ...]]]:
        """What the layout is made of: the runs' roots and thrusters."""
        return [(p.root, tuple(p.thrusters)) for p in self._all_plans(runs)]

    def run_card(self, entry: Mapping) -> None:
        """Fill the run card's line of the run ``entry["controller"]`` with its summary
        entry (:func:`auv_mj.run.metrics.run_metrics`; see :mod:`auv_mj.outputs.run_card`)."""
        if self._closed:
            raise RuntimeError(f"recording {self.path} is closed")
        run_in_order(self._sender, self._set_card, dict(entry))

    def _set_card(self, entry: Mapping) -> None:
        self._card[str(entry.get("controller", ""))] = entry
        self._log_card()

    def card_markdown(self) -> str:
        """The run card as it is now: the entries given, then the planned runs without one."""
        roots = [p.root for p in self._all_plans()]
        entries = [self._card[r] for r in roots if r in self._card]
        entries += [e for r, e in self._card.items() if r not in roots]
        return run_card_markdown(entries, [r for r in roots if r not in self._card])

    def _log_card(self) -> None:
        self._rec.log(paths.RUN_CARD, rr.TextDocument(self.card_markdown(),
                                                      media_type=rr.MediaType.MARKDOWN),
                      static=True)

    def _log_run_statics(self, run: RunRecorder, model: mujoco.MjModel, body: str,
                         reference_path: np.ndarray | None) -> None:
        self._logged_runs.append(run)
        run.send_statics(model, body, reference_path)
        self._rec.flush()  # the styles before the data (see __init__)

    def _unplanned(self, root: str, arrays: RunArrays, u_min: np.ndarray, u_max: np.ndarray,
                   reference_path: np.ndarray | None) -> RunPlan:
        """A plan for a run added without one: colour by position, ranges from its arrays."""
        index = len(self.plans) + sum(1 for r in self.runs
                                      if r.root not in {p.root for p in self.plans})
        t = arrays.t
        error_range = None
        if len(t) and np.isfinite(t).any():
            k = int(np.searchsorted(t, steady_view_time(float(np.nanmax(t)))))
            k = min(k, len(t) - 1)
            if np.isfinite(arrays.lower[k]).all() and np.isfinite(arrays.upper[k]).all():
                error_range = error_range_of(arrays.lower[k], arrays.upper[k])
        box = None
        if reference_path is not None:
            ref = np.asarray(reference_path, dtype=np.float64)
            ref = ref[np.all(np.isfinite(ref), axis=1)]
            box = np.vstack([ref.min(axis=0), ref.max(axis=0)]) if len(ref) else None
        return RunPlan(root=root, index=index,
                       u_min=np.broadcast_to(np.asarray(u_min, dtype=np.float64), (6,)).copy(),
                       u_max=np.broadcast_to(np.asarray(u_max, dtype=np.float64), (6,)).copy(),
                       has_nu_hat=arrays.nu_hat is not None, telemetry=tuple(arrays.telemetry),
                       error_range=error_range, reference_box=box)

    def blueprint(self) -> rrb.Blueprint:
        """The viewer layout covering every run planned or added so far
        (:mod:`auv_mj.outputs.recording.layout`)."""
        plans = self._all_plans()
        if not plans:
            plans = [RunPlan(root="run", index=0, u_min=-np.ones(6), u_max=np.ones(6))]
        return build_blueprint(plans)

    def close(self, reason: str = "") -> None:
        """Finish unfinished runs, send the final blueprint and disconnect (writes the footer).

        Idempotent. Runs not finished are finished with status ``"aborted"`` and
        ``reason``. A layout is sent again only if runs were added without a plan, as the
        default, not the active one (the user's tab stays). The stream is
        disconnected even if any of this raises. With ``background``, this waits for every
        call handed over (through Ctrl-C too: then :attr:`interrupted` is set, and the file
        is complete) and raises the first failure among them.
        """
        if self._closed:
            return
        self._closed = True
        if self._sender is None:
            try:
                self._finish_contents(reason)
            finally:
                self._rec.disconnect()
            return
        sender = self._sender
        try:
            sender.submit(self._finish_contents, reason, check=False)
        finally:
            sender.submit(self._rec.disconnect, always=True, check=False)
            sender.close()
        self.interrupted = sender.interrupted
        sender.raise_error()

    def _finish_contents(self, reason: str) -> None:
        """Finish the unfinished runs, then the legend and (runs added without a plan) a
        default layout."""
        for run in self.runs:
            if not run.finished:
                try:
                    run.finish_now("aborted", reason or "recording closed before finish()",
                                   run.arrays.n)
                except Exception:  # noqa: BLE001 -- keep closing the file
                    pass
        self._log_legend(legend_markdown(self._all_plans()))
        if self._layout_runs() != self._first_layout_runs:
            self._log_card()
            # never make_active: the viewer would reset the user's tab to the first
            self._rec.send_blueprint(self.blueprint(), make_active=False, make_default=True)
