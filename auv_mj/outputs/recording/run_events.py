"""A run's timed events (``events:``, :mod:`auv_mj.run.events`) in its recording.

Each applied event is a WARN line of the run's event log (``/<root>/events``) at the time
it was applied, and a marker on every time-series panel of the run: an ``event`` entity
under the panel (``/<root>/tracking/<dof>/event``, ...: ``paths.*_event``),
Scalars drawn as points at the event's time, on the panel's first series at that row (so
it sits on the curve), named after the event.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from auv_mj.outputs.palette import BOUND_RGB
from auv_mj.outputs.recording import paths
from auv_mj.outputs.recording.columns import scalars, sim_time
from auv_mj.outputs.recording.paths import NU_NAMES
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES


def event_text(event: dict) -> str:
    """The event log's line for one applied event (``runs[*].events`` entry)."""
    text = f"event: {event['what']}"
    if event.get("kind") == "thruster":
        text += " (known: reallocated" if event.get("known") else " (silent"
        if event.get("known"):
            un = event.get("unactuated") or []
            text += ", not actuated: " + ", ".join(un) if un else ", all six DOFs actuated"
        text += ")"
    return text


def panels(rec) -> list[tuple[str, np.ndarray]]:
    """``(marker path, (n,) values of the panel's first series)`` of every time-series
    panel of the run recorder ``rec``."""
    a, r, n = rec.arrays, rec.root, rec.arrays.n
    out = []
    err = a.q[:n] - a.q_ref[:n]
    for i, dof in enumerate(DOF_NAMES):
        out.append((paths.tracking_event(r, dof), err[:, i]))
        if rec.normalised is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                out.append((paths.normalised_event(r, dof),
                            err[:, i] * rec.normalised[1][i] / a.upper[:n, i]))
    for i, act in enumerate(ACTUATOR_NAMES):
        out.append((paths.thrust_event(r, act), a.tau_cmd[:n, i]))
    for j, name in enumerate(rec.thruster_names or ()):
        out.append((paths.thruster_event(r, name), a.thrust_cmd[:n, j]))
    if a.nu_hat is not None:
        for i, nu in enumerate(NU_NAMES):
            out.append((paths.velocity_event(r, nu), a.nu[:n, i]))
    if a.current is not None:
        out.append((paths.water_event(r), a.current[:n, 0]))
    return out


def send_run_events(rec, events: list[dict]) -> None:
    """Log ``events`` (applied, with ``applied_at`` and ``step``) into ``rec``'s recording:
    the event-log lines and a marker on every panel (rows past the run's end are skipped)."""
    n = rec.arrays.n
    shown = [e for e in events if int(e["step"]) < n]
    if not shown:
        return
    t = np.array([float(e["applied_at"]) for e in shown])
    rows = np.array([int(e["step"]) for e in shown])
    log, send = rec._rec.log, rec._rec.send_columns
    send(paths.events(rec.root), indexes=sim_time(t),
         columns=rr.TextLog.columns(text=[event_text(e) for e in shown],
                                    level=["WARN"] * len(shown)))
    grey = np.asarray(BOUND_RGB, dtype=np.uint8)
    for path, values in panels(rec):
        log(path, rr.SeriesPoints(names="event", colors=grey, markers="diamond",
                                  marker_sizes=6.0), static=True)
        v = np.nan_to_num(values[rows].astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0)
        send(path, indexes=sim_time(t), columns=[scalars(v)])
