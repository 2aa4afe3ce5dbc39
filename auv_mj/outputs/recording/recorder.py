"""Rerun ``.rrd`` recordings of closed-loop runs, for offline inspection in the Rerun viewer.

One :class:`Recording` is one ``.rrd`` file: one ``rr.RecordingStream`` with an explicit
recording id (see :func:`make_recording_id`), saved to the file, with a blueprint (the
viewer layout) written first (from the runs' plans) and again near the end of the last run
(or at :meth:`Recording.close`).
The series are recorded at ``rrd_rate`` (default 100 Hz: every 10th step of a 1 ms run;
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

Entity tree
-----------

All time series are on the `sim_time` timeline (a duration, rounded to the nanosecond).
"Recorded rows" are every `stride`-th physics step `k` (`k % stride == 0`, with
`stride = round(1 / (rrd_rate dt))`, 10 at the default 100 Hz and dt = 1 ms; 1 for
`--rrd-rate full`) and the run's last step, at `t[k]`; their values are the `.npz`
arrays' at those rows, not averages. Events are detected on every step. "Static"
entities have no time. `<root>` is the run's root (the controller entry's label), `<dof>`
one of `x y z phi theta psi`, `<act>` one of `surge sway heave roll pitch yaw` and `<nu>`
one of `u v w p q r`.

- `/world`: ViewCoordinates `RIGHT_HAND_Z_DOWN` (static); the world frame is NED.
  - `/world/axes`: Arrows3D (static); the N, E, D axes at the origin, labelled.
  - `/world/<root>/auv`: Transform3D per recorded row; translation `q[:3]` (m), rotation
    from the ZYX Euler angles `q[3:6]` as a quaternion (x, y, z, w); non-finite rows are
    skipped.
    - `/world/<root>/auv/hull/<geom>`: Ellipsoids3D, Boxes3D, Capsules3D, Cylinders3D or
      Mesh3D (static): the MJCF visual geoms of the vehicle body (pos, quat), their colour
      tinted towards the controller's; the hull ellipsoid is labelled with `<root>`.
    - `/world/<root>/auv/thrust/force`: Arrows3D per recorded row; applied force
      `u_applied[:3]` in the body frame (FRD), from the `thrust` site; 1 m = the largest
      force limit.
    - `/world/<root>/auv/thrust/torque`: Arrows3D per recorded row; applied torque
      `u_applied[3:]` in the body frame; 1 m = the largest torque limit.
  - `/world/<root>/path/reference`: LineStrips3D (static, grey); the reference path
    (`reference_path` of `add_run`, else `q_ref[:n, :3]` at finish).
  - `/world/<root>/path/travelled`: LineStrips3D (static, at finish, the controller's
    colour); `q[:n, :3]`.
- `/legend`: TextDocument (static, Markdown); which colour is which controller.
- `/<root>/tracking/<dof>/`
  - `error`: Scalars per recorded row; tracking error `q - q_ref` (m, rad).
  - `upper`, `lower`: Scalars per recorded row; the prescribed envelope's bounds on the
    error (known in advance: sent once for the whole planned run when the run is added).
- `/<root>/normalised/<dof>/` (only for a controller that needs the envelope)
  - `ratio`: Scalars per recorded row; `e / eta(t)` with `eta = upper / beta` (-).
  - `upper`, `lower`: Scalars at the first and the last planned row; the constant bounds
    `beta` and `-alpha` of `e / eta`.
- `/<root>/thrust/<act>/`
  - `commanded_applied`: Scalars per recorded row, 2 wide: `[tau_cmd, u_applied]`, the
    commanded thrust (N, N m) before saturation and the thrust the actuators applied.
  - `saturated`: Scalars (drawn as points) at the recorded rows where the command was
    outside the limits at any step since the previous recorded row; the value is the
    limit it went past.
  - `limit_upper`, `limit_lower`: Scalars at the first and the last recorded row; the
    saturation limits `u_max`, `u_min` (constant; the two points draw a line).
- `/<root>/thrusters/<thruster>/` (only for a vehicle with placed thrusters, B != I;
  `<thruster>` is the actuator's name, e.g. `thruster1`)
  - `commanded_applied`: Scalars per recorded row, 2 wide: `[thrust_cmd,
    thrust_applied]`, the force the allocation demanded of that thruster and the force it
    applied (N, after saturation and lag).
  - `limit_upper`, `limit_lower`: Scalars at the first and the last recorded row; the
    thruster's limits (its `ctrlrange`, N).
- `/<root>/velocity/<nu>/` (only if the controller estimates the velocity, `nu_hat`)
  - `true_estimated`: Scalars per recorded row, 2 wide: `[nu, nu_hat]`, the true body
    velocity (m/s, rad/s) and the controller's estimate.
- `/<root>/water/current`: Scalars per recorded row, 3 wide (only for runs in moving
  water, see `auv_mj.physics.water`): the water velocity at the vehicle `[v_N, v_E, v_D]` (NED, m/s).
- `/world/<root>/water/current`: Arrows3D per recorded row (same runs): the water velocity
  at the vehicle, drawn from the vehicle's position in the world frame; 1 m per
  1/`WATER_ARROW_SCALE` m/s.
- `/<root>/telemetry/<key>`: Scalars per recorded row, one per controller telemetry
  array; an `(N, k, ...)` array is one k-wide entity with series named `<key>[i]`.
- `/<root>/events`: TextLog at the event's exact step time; saturation entered (WARN) or
  left (INFO) per actuator, envelope violated (ERROR) or re-entered (INFO) per DOF, run
  diverged or aborted with its reason (ERROR), run finished (INFO).

Every Scalars entity carries a static SeriesLines (or SeriesPoints) style (name
`<root>: ...`, the controller's colour; bounds and limits grey). Saturation means
`tau_cmd` outside `[u_min, u_max]`; an envelope violation means the error is not strictly
inside `(lower, upper)` (a non-finite error counts as outside, a NaN bound as no bound),
as in `auv_mj.run.metrics`.

Blueprint
---------

The layout (:mod:`auv_mj.outputs.recording.layout`) is written first in the file when the runs are
planned (``plans``), and again with the velocity panels ranged to the data: when less than
a block of the last run is left (its velocity span so far, padded as at the end), and once
more at :meth:`Recording.close` only if the last rows leave those ranges or the runs
changed (a run added without a plan). It holds a 3-D view, the colour legend and the
event log beside tabs of time-series panels (``e/eta``, error, thrust, velocity, telemetry
per run).
Runs in moving water get a ``water`` tab.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from auv_mj.outputs.background import WorkerThread
from auv_mj.outputs.palette import BOUND_RGB, PALETTE, REFERENCE_RGB, faint_rgb
from auv_mj.outputs.recording.layout import (
    NU_NAMES,
    VELOCITY_RANGE_MARGIN,
    RunPlan,
    build_blueprint,
    error_range_of,
    legend_markdown,
    steady_view_time,
)
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES, RunArrays

if TYPE_CHECKING:
    import mujoco

    from auv_mj.physics.thrusters import ThrusterLayout

__all__ = ["NU_NAMES", "PALETTE", "Recording", "RunPlan", "RunRecorder", "make_recording_id"]

#: Name of the time line every series is on (a duration).
TIMELINE = "sim_time"
#: Length of the water-velocity arrow per unit speed (m per m/s).
WATER_ARROW_SCALE = 5.0
#: Rows per ``send_columns`` block.
DEFAULT_BLOCK = 1000
#: Default rate of the recorded series (Hz); ``None`` records every physics step.
DEFAULT_RRD_RATE: float | None = 100.0
#: Most points drawn in one path strip (longer paths are decimated evenly).
MAX_PATH_POINTS = 20_000
#: Share of a controller's colour in its vehicle's hull colour (the rest is the MJCF's).
HULL_TINT = 0.75
_ROOT_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")


def entity_tree_markdown() -> str:
    """The entity tree of a recording as a Markdown table (the module docstring's section)."""
    doc = __doc__ or ""
    start = doc.index("Entity tree\n-----------\n")
    end = doc.index("Blueprint\n---------\n")
    return doc[start:end].strip() + "\n"


def make_recording_id(scenario: str, controller: str, seed: int) -> str:
    """Recording id of a run, ``<scenario>-<controller>-<seed>`` (``compare`` for comparisons)."""
    return f"{scenario}-{controller}-{seed}"


def euler_zyx_to_quat_xyzw(angles: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) of ZYX Euler angles ``(phi, theta, psi)``, rows of ``(N, 3)``.

    ``R = Rz(psi) Ry(theta) Rx(phi)`` (Fossen 2021, eq. 2.18); the quaternion is the
    product ``q_z(psi) q_y(theta) q_x(phi)``.
    """
    half = 0.5 * np.asarray(angles, dtype=np.float64)
    c, s = np.cos(half), np.sin(half)
    cf, ct, cp = c[..., 0], c[..., 1], c[..., 2]
    sf, st, sp = s[..., 0], s[..., 1], s[..., 2]
    out = np.empty((*half.shape[:-1], 4))
    out[..., 0] = sf * ct * cp - cf * st * sp
    out[..., 1] = cf * st * cp + sf * ct * sp
    out[..., 2] = cf * ct * sp - sf * st * cp
    out[..., 3] = cf * ct * cp + sf * st * sp
    return out


def _sim_time(t: np.ndarray) -> list[rr.TimeColumn]:
    """The ``sim_time`` index of rows at times ``t`` (s), rounded to the nanosecond."""
    ns = np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype("timedelta64[ns]")
    return [rr.TimeColumn(TIMELINE, duration=ns)]


class _Column:
    """A ready component column: what ``send_columns`` reads from an ``rr.ComponentColumn``.

    ``send_columns`` only calls ``component_descriptor()`` and ``as_arrow_array()``.
    """

    __slots__ = ("_array", "_descriptor")

    def __init__(self, descriptor: rr.ComponentDescriptor, array: pa.Array) -> None:
        self._descriptor, self._array = descriptor, array

    def component_descriptor(self) -> rr.ComponentDescriptor:
        return self._descriptor

    def as_arrow_array(self) -> pa.Array:
        return self._array


_OFFSETS: dict[tuple[int, int], pa.Array] = {}


def _offsets(rows: int, width: int) -> pa.Array:
    """Cached int32 list offsets of ``rows`` lists of ``width`` items."""
    key = (rows, width)
    if key not in _OFFSETS:
        if len(_OFFSETS) > 64:
            _OFFSETS.clear()
        _OFFSETS[key] = pa.array(np.arange(0, rows * width + 1, width, dtype=np.int32))
    return _OFFSETS[key]


# Columns are built straight from numpy (no archetype validation per block): ``Scalars.columns``
# and friends cost ~60 us per call, more than sending the column itself. Descriptors and
# datatypes are taken from the archetypes so they match what ``.columns()`` produces.
_SCALARS = rr.Scalars.descriptor_scalars()
_TRANSLATION = rr.Transform3D.descriptor_translation()
_QUATERNION = rr.Transform3D.descriptor_quaternion()
_ARROWS = rr.Arrows3D.descriptor_vectors()
_ITEM_TYPES: dict[str, pa.DataType] = {}


def _scalars(values: np.ndarray) -> _Column:
    """A Scalars column of ``(N,)`` or ``(N, k)`` float64 values: N rows of k scalars."""
    v = np.ascontiguousarray(values, dtype=np.float64)
    rows = v.shape[0]
    width = 1 if v.ndim == 1 else int(np.prod(v.shape[1:]))
    flat = pa.array(v.reshape(-1), type=pa.float64())
    return _Column(_SCALARS, pa.ListArray.from_arrays(_offsets(rows, width), flat))


def _vectors(descriptor: rr.ComponentDescriptor, values: np.ndarray) -> _Column:
    """A column of one fixed-size float32 vector per row, ``(N, d)`` (translations etc.)."""
    if descriptor.component not in _ITEM_TYPES:
        probe = {_TRANSLATION.component: lambda: rr.Transform3D.columns(translation=[[0, 0, 0]]),
                 _QUATERNION.component: lambda: rr.Transform3D.columns(quaternion=[[0, 0, 0, 1]]),
                 _ARROWS.component: lambda: rr.Arrows3D.columns(vectors=[[0, 0, 0]])}
        col = next(iter(probe[descriptor.component]()))
        _ITEM_TYPES[descriptor.component] = col.as_arrow_array().type.value_type
    item_type = _ITEM_TYPES[descriptor.component]
    v = np.ascontiguousarray(values, dtype=np.float32)
    flat = pa.array(v.reshape(-1), type=pa.float32())
    arr = pa.FixedSizeListArray.from_arrays(flat, type=item_type)
    return _Column(descriptor, pa.ListArray.from_arrays(_offsets(v.shape[0], 1), arr))


class _StaticStyles:
    """Static styles (SeriesLines, SeriesPoints) of many entities, sent in one go.

    ``rec.log(path, rr.SeriesLines(...), static=True)`` builds the archetype in Python
    (~0.25 ms each, ~60 per run); here each field is converted once for every entity
    (``Archetype.columns``), split per entity and sent as one static chunk per entity
    (``send_columns`` without an index): the same components in the file.
    """

    def __init__(self, archetype: type) -> None:
        self.archetype = archetype
        self.rows: list[tuple[str, dict[str, list]]] = []

    def add(self, path: str, **fields: Any) -> None:
        """One entity's style; each field a value or a list of values (one per series)."""
        self.rows.append((path, {k: list(v) if isinstance(v, list) else [v]
                                 for k, v in fields.items()}))

    def send(self, rec: rr.RecordingStream) -> None:
        groups: dict[tuple[str, ...], list[tuple[str, dict[str, list]]]] = {}
        for path, fields in self.rows:
            groups.setdefault(tuple(fields), []).append((path, fields))
        for keys, rows in groups.items():
            flat = {k: [v for _, f in rows for v in f[k]] for k in keys}
            if "colors" in flat:
                flat["colors"] = np.asarray(flat["colors"], dtype=np.uint8)
            columns = list(self.archetype.columns(**flat))
            parts = []
            for col in columns:
                key = next(k for k in keys if col.component_descriptor().component.endswith(
                    f":{k}"))
                part = col.partition([len(f[key]) for _, f in rows])
                parts.append((col.component_descriptor(), part.as_arrow_array()))
            for i, (path, _) in enumerate(rows):
                rec.send_columns(path, indexes=[], columns=[
                    _Column(desc, arr.slice(i, 1)) for desc, arr in parts])
        self.rows.clear()


def _rgba8(rgba: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(np.asarray(rgba) * 255.0), 0, 255).astype(np.uint8)


def _quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    return np.asarray(q, dtype=np.float64)[..., [1, 2, 3, 0]]


def _quat_to_mat(q_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = q_wxyz
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _path_strip(xyz: np.ndarray, *, all_finite: bool = False) -> np.ndarray:
    """Finite rows of an ``(N, 3)`` path, decimated to at most :data:`MAX_PATH_POINTS`.

    ``all_finite`` says the rows are known to be finite (the mask is skipped).
    """
    xyz = np.asarray(xyz)
    if not all_finite:
        xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
    if len(xyz) > MAX_PATH_POINTS:
        # evenly spaced rows; more rows than points, so the rounded indices are distinct
        idx = np.linspace(0, len(xyz) - 1, MAX_PATH_POINTS).round().astype(np.int64)
        xyz = xyz[idx]
    return np.asarray(xyz, dtype=np.float64)


def hull_archetypes(
    model: mujoco.MjModel, body: str = "auv", *, tint: Sequence[int] | None = None,
    label: str | None = None,
) -> dict[str, rr.AsComponents]:
    """Rerun archetypes of the visual geoms of ``body``, in the body frame, by geom name.

    Visual geoms are those in groups 0-2 (MuJoCo's visible defaults) with a non-zero alpha.
    Ellipsoid, sphere, box, capsule, cylinder and mesh geoms are drawn; others are skipped.
    ``tint`` (RGB 0-255) blends every geom's colour towards it (:data:`HULL_TINT`), so the
    vehicles of a comparison are told apart by their controller's colour; ``label`` is
    shown beside the first ellipsoid/sphere geom (the hull).
    """
    import mujoco

    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if body_id < 0:
        raise ValueError(f"no body named {body!r} in the model")
    G = mujoco.mjtGeom
    out: dict[str, rr.AsComponents] = {}
    labelled = label is None
    for g in np.flatnonzero(model.geom_bodyid == body_id):
        if model.geom_group[g] > 2 or model.geom_rgba[g, 3] <= 0:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or f"geom{g}"
        kind = int(model.geom_type[g])
        pos = model.geom_pos[g].copy()
        quat_wxyz = model.geom_quat[g].copy()
        quat = _quat_wxyz_to_xyzw(quat_wxyz)
        size = model.geom_size[g]
        rgba = model.geom_rgba[g].copy()
        if tint is not None:
            rgba[:3] = (1.0 - HULL_TINT) * rgba[:3] + HULL_TINT * np.asarray(tint[:3]) / 255.0
        color = _rgba8(rgba)
        if kind in (G.mjGEOM_ELLIPSOID, G.mjGEOM_SPHERE):
            half = size if kind == G.mjGEOM_ELLIPSOID else np.full(3, size[0])
            extra: dict[str, Any] = {}
            if not labelled:
                extra, labelled = {"labels": [label], "show_labels": True}, True
            out[name] = rr.Ellipsoids3D(
                half_sizes=[half], centers=[pos], quaternions=[quat], colors=[color],
                fill_mode="solid", **extra,
            )
        elif kind == G.mjGEOM_BOX:
            out[name] = rr.Boxes3D(
                half_sizes=[size], centers=[pos], quaternions=[quat], colors=[color],
                fill_mode="solid",
            )
        elif kind == G.mjGEOM_CAPSULE:
            # MuJoCo: centred on pos, axis = local z, half-length size[1]; Rerun: from the
            # translation along +z over `length`.
            axis = _quat_to_mat(quat_wxyz)[:, 2]
            out[name] = rr.Capsules3D(
                lengths=[2.0 * size[1]], radii=[size[0]], translations=[pos - size[1] * axis],
                quaternions=[quat], colors=[color],
            )
        elif kind == G.mjGEOM_CYLINDER:
            out[name] = rr.Cylinders3D(
                lengths=[2.0 * size[1]], radii=[size[0]], centers=[pos], quaternions=[quat],
                colors=[color], fill_mode="solid",
            )
        elif kind == G.mjGEOM_MESH:
            m = int(model.geom_dataid[g])
            v0, nv = model.mesh_vertadr[m], model.mesh_vertnum[m]
            f0, nf = model.mesh_faceadr[m], model.mesh_facenum[m]
            verts = model.mesh_vert[v0 : v0 + nv] @ _quat_to_mat(quat_wxyz).T + pos
            out[name] = rr.Mesh3D(
                vertex_positions=verts, triangle_indices=model.mesh_face[f0 : f0 + nf],
                albedo_factor=color,
            )
    return out


def record_stride(rate_hz: float | None, dt: float) -> int:
    """Physics steps between two recorded rows for a recording rate (Hz) and a step ``dt`` (s).

    ``round(1 / (rate dt))``, at least 1; ``rate_hz=None`` (``--rrd-rate full``) is 1: every
    step. A rate that does not divide ``1/dt`` is rounded to the nearest whole stride.
    """
    if rate_hz is None or not np.isfinite(dt) or dt <= 0:
        return 1
    return max(1, int(round(1.0 / (float(rate_hz) * float(dt)))))


def _finite_min_max(values: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(min, max) of each column's finite values of ``(N, k)`` values (NaN for a column
    with none); None when no value is finite."""
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2 or v.size == 0:
        return None
    lo, hi = v.min(axis=0), v.max(axis=0)
    if np.isfinite(lo).all() and np.isfinite(hi).all():
        return lo, hi  # the usual case: a NaN or an infinity would be a column's min or max
    finite = np.isfinite(v)
    if not finite.any():
        return None
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return (np.nanmin(np.where(finite, v, np.nan), axis=0),
                np.nanmax(np.where(finite, v, np.nan), axis=0))


def _padded_span(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(k, 2) [lo, hi] widened by :data:`VELOCITY_RANGE_MARGIN` of the span (>= 1e-3)."""
    pad = np.maximum(VELOCITY_RANGE_MARGIN * (hi - lo), 1e-3)
    return np.column_stack([lo - pad, hi + pad])


class RunRecorder:
    """Sends one run's :class:`RunArrays` to a recording under ``<root>``, block by block.

    Made by :meth:`Recording.add_run`. ``sent`` is the number of rows already sent (looked
    at); the series hold every :attr:`stride`-th of them (rows ``k`` with
    ``k % stride == 0``) and the run's last row, while the events are detected on every row.
    """

    #: Physics steps per block (the loop flushes every ``block`` steps).
    block: int = DEFAULT_BLOCK

    def __init__(
        self, rec: rr.RecordingStream, root: str, arrays: RunArrays, *, color: tuple[int, ...],
        u_min: np.ndarray, u_max: np.ndarray, thrust_origin: np.ndarray, stride: int = 1,
        normalised: tuple[np.ndarray, np.ndarray] | None = None,
        sender: WorkerThread | None = None,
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
        # a block is DEFAULT_BLOCK *recorded* rows: at 100 Hz of a 1 ms step, 10 s per block.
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
        self.velocity_range: np.ndarray | None = None  # (6, 2) true nu span, at finish
        # gathered block by block (on the worker thread, while the loop steps), so that
        # finish() need not scan the whole run: the true nu's finite min and max, and
        # whether every position sent so far is finite
        self._nu_min_max: tuple[np.ndarray, np.ndarray] | None = None
        self._path_finite = True
        # called (on the worker) once, after the first flush that leaves less than a block
        # of the run: the recording may send its final layout then (Recording._near_end)
        self._on_near_end: Any = None
        self.plan: RunPlan | None = None  # set by Recording.add_run

    @property
    def has_nu_hat(self) -> bool:
        return self.arrays.nu_hat is not None

    def _call(self, fn: Any, *args: Any) -> None:
        """``fn(*args)`` now, or on the recording's worker thread (after the calls handed
        over before it) when the recording sends in the background."""
        if self._sender is None:
            fn(*args)
        else:
            self._sender.submit(fn, *args)

    # -- static content ----------------------------------------------------------------------

    def _log_styles(self) -> None:
        """Static SeriesLines/SeriesPoints of every Scalars entity (names and colours)."""
        r = self.root
        c = self.color
        faint = np.asarray(faint_rgb(tuple(int(v) for v in c)), dtype=np.uint8)
        grey = np.asarray(BOUND_RGB, dtype=np.uint8)
        lines, points = _StaticStyles(rr.SeriesLines), _StaticStyles(rr.SeriesPoints)
        for dof in DOF_NAMES:
            p = f"/{r}/tracking/{dof}"
            lines.add(f"{p}/error", names=f"{r}: e_{dof}", colors=c, widths=2.0)
            lines.add(f"{p}/upper", names="envelope upper", colors=grey, widths=1.0)
            lines.add(f"{p}/lower", names="envelope lower", colors=grey, widths=1.0)
            if self.normalised is not None:
                p = f"/{r}/normalised/{dof}"
                lines.add(f"{p}/ratio", names=f"{r}: e_{dof}/eta_{dof}", colors=c, widths=2.0)
                lines.add(f"{p}/upper", names="beta", colors=grey, widths=1.0)
                lines.add(f"{p}/lower", names="-alpha", colors=grey, widths=1.0)
        for act in ACTUATOR_NAMES:
            p = f"/{r}/thrust/{act}"
            lines.add(f"{p}/commanded_applied", names=[f"{r}: commanded", f"{r}: applied"],
                      colors=[faint, c], widths=[1.0, 2.5])
            points.add(f"{p}/saturated", names=f"{r}: saturated", colors=c, markers="cross",
                       marker_sizes=3.0)
            lines.add(f"{p}/limit_upper", names="limit", colors=grey, widths=1.0)
            lines.add(f"{p}/limit_lower", names="limit", colors=grey, widths=1.0)
        if self.has_nu_hat:
            for nu in NU_NAMES:
                lines.add(f"/{r}/velocity/{nu}/true_estimated", names=[f"{r}: {nu}",
                          f"{r}: {nu}_hat"], colors=[c, faint], widths=[2.0, 1.0])
        if self.arrays.current is not None:
            lines.add(f"/{r}/water/current", names=[f"{r}: v_N", f"{r}: v_E", f"{r}: v_D"])
            self._rec.log(f"/world/{r}/water/current", rr.Arrows3D.from_fields(
                colors=[(0, 170, 200)], radii=0.02), static=True)
        for key in self._tel_keys:
            width = int(np.prod(self.arrays.telemetry[key].shape[1:], dtype=np.int64))
            if width <= 1:
                names: str | list[str] = f"{r}: {key}"
            else:
                idx = np.ndindex(*self.arrays.telemetry[key].shape[1:])
                names = [f"{r}: {key}[{','.join(map(str, i))}]" for i in idx]
            lines.add(f"/{r}/telemetry/{key}", names=names)
        lines.send(self._rec)
        points.send(self._rec)

    def _log_world_statics(self, model: mujoco.MjModel, body: str) -> None:
        w = f"/world/{self.root}"
        hull = hull_archetypes(model, body, tint=tuple(int(v) for v in self.color),
                               label=self.root)
        for name, arch in hull.items():
            self._rec.log(f"{w}/auv/hull/{name}", arch, static=True)
        self._rec.log(f"{w}/auv/thrust/force", rr.Arrows3D.from_fields(
            origins=[self._thrust_origin], colors=[(0, 90, 255)], radii=0.015), static=True)
        self._rec.log(f"{w}/auv/thrust/torque", rr.Arrows3D.from_fields(
            origins=[self._thrust_origin], colors=[(200, 0, 200)], radii=0.015), static=True)

    def log_reference_path(self, xyz: np.ndarray) -> None:
        """Log the reference path, ``(M, 3)`` NED positions (m), as a static strip."""
        self._call(self._log_reference_path, xyz)

    def _log_reference_path(self, xyz: np.ndarray) -> None:
        self._rec.log(f"/world/{self.root}/path/reference", rr.LineStrips3D(
            [_path_strip(xyz)], colors=[REFERENCE_RGB], radii=0.012), static=True)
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
        near_end, left = self._on_near_end, len(self.arrays.t) - self.sent
        if near_end is not None and 0 < left < self.block:
            self._on_near_end = None
            near_end(self)

    def velocity_span(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(min, max) of each true velocity component over the rows sent so far (finite
        values; NaN for a component with none), or None."""
        return self._nu_min_max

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
        mm = _finite_min_max(a.nu[s:e])
        if mm is not None:
            old = self._nu_min_max
            self._nu_min_max = mm if old is None else (np.fmin(old[0], mm[0]),
                                                       np.fmax(old[1], mm[1]))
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
        T = _sim_time(a.t[rows])
        e_rows = err[loc]
        # one transposed copy per block, so each DOF's column is contiguous
        err_c = e_rows.T.copy()
        # the envelope's rows already sent up front (see _send_planned_envelope) are skipped
        env = rows[rows >= self._envelope_sent]
        T_env = _sim_time(a.t[env]) if len(env) else None
        lo_c, up_c = a.lower[env].T.copy(), a.upper[env].T.copy()
        ratio_c = None
        if self.normalised is not None:
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio_c = (e_rows * self.normalised[1] / a.upper[rows]).T.copy()  # e/eta
        for i, dof in enumerate(DOF_NAMES):
            p = f"/{r}/tracking/{dof}"
            send(f"{p}/error", indexes=T, columns=[_scalars(err_c[i])])
            if T_env is not None:
                send(f"{p}/upper", indexes=T_env, columns=[_scalars(up_c[i])])
                send(f"{p}/lower", indexes=T_env, columns=[_scalars(lo_c[i])])
            if ratio_c is not None:
                send(f"/{r}/normalised/{dof}/ratio", indexes=T, columns=[_scalars(ratio_c[i])])
        # Pairs that share a panel go out as one 2-wide series: every send_columns call
        # costs ~80 us whatever its width, and these pairs were a third of them.
        pair = np.stack([a.tau_cmd[rows], a.u_applied[rows]], axis=0).transpose(2, 1, 0).copy()
        for i, act in enumerate(ACTUATOR_NAMES):
            send(f"/{r}/thrust/{act}/commanded_applied", indexes=T, columns=[_scalars(pair[i])])
        self._send_saturation(rows, loc, tau)
        if self._last_recorded < 0:
            self._send_limits(int(rows[0]))
        if a.nu_hat is not None:
            pair = np.stack([a.nu[rows], a.nu_hat[rows]], axis=0).transpose(2, 1, 0).copy()
            for i, name in enumerate(NU_NAMES):
                send(f"/{r}/velocity/{name}/true_estimated", indexes=T,
                     columns=[_scalars(pair[i])])
        for key in self._tel_keys:
            v = np.asarray(a.telemetry[key][rows], dtype=np.float64).reshape(len(rows), -1)
            send(f"/{r}/telemetry/{key}", indexes=T, columns=[_scalars(v)])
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
                self._rec.send_columns(f"/{self.root}/thrust/{act}/saturated",
                                       indexes=_sim_time(t[mark]), columns=[_scalars(value)])

    # -- placed thrusters (vehicles with B != I) ---------------------------------------------

    def add_thrusters(self, layout: ThrusterLayout) -> None:
        """Also record each thruster's demanded and applied force and its limits, under
        ``/<root>/thrusters/<name>`` (call right after :meth:`Recording.add_run`)."""
        self.thruster_names = tuple(layout.names)
        self._thrust_lo = np.asarray(layout.f_min, dtype=np.float64).copy()
        self._thrust_hi = np.asarray(layout.f_max, dtype=np.float64).copy()
        if self.plan is not None:  # the final layout gets a thrusters tab
            self.plan.thrusters = self.thruster_names
            self.plan.thruster_limits = (self._thrust_lo.copy(), self._thrust_hi.copy())
        self._call(self._log_thruster_styles)

    def _log_thruster_styles(self) -> None:
        c = self.color
        faint = np.asarray(faint_rgb(tuple(int(v) for v in c)), dtype=np.uint8)
        grey = np.asarray(BOUND_RGB, dtype=np.uint8)
        r, log = self.root, self._rec.log
        for name in self.thruster_names:
            p = f"/{r}/thrusters/{name}"
            log(f"{p}/commanded_applied", rr.SeriesLines(
                names=[f"{r}: {name} commanded", f"{r}: {name} applied"], colors=[faint, c],
                widths=[1.0, 2.5]), static=True)
            for side in ("upper", "lower"):
                log(f"{p}/limit_{side}", rr.SeriesLines(names="limit", colors=grey,
                                                        widths=1.0), static=True)
        self._rec.flush()  # the styles before the data

    def _send_thrusters(self, rows: np.ndarray, T: list[rr.TimeColumn]) -> None:
        a = self.arrays
        pair = np.stack([a.thrust_cmd[rows], a.thrust_applied[rows]], axis=0).transpose(2, 1, 0)
        pair = pair.copy()  # (N, rows, 2)
        for i, name in enumerate(self.thruster_names):
            self._rec.send_columns(f"/{self.root}/thrusters/{name}/commanded_applied", indexes=T,
                                   columns=[_scalars(pair[i])])
        if self._last_recorded < 0:
            self._send_thruster_limits(int(rows[0]))

    def _send_thruster_limits(self, k: int) -> None:
        T = _sim_time(self.arrays.t[k : k + 1])
        for i, name in enumerate(self.thruster_names):
            p = f"/{self.root}/thrusters/{name}"
            self._rec.send_columns(f"{p}/limit_upper", indexes=T,
                                   columns=[_scalars(self._thrust_hi[i : i + 1])])
            self._rec.send_columns(f"{p}/limit_lower", indexes=T,
                                   columns=[_scalars(self._thrust_lo[i : i + 1])])

    def _send_water(self, rows: np.ndarray, T: list[rr.TimeColumn]) -> None:
        """The water velocity at the vehicle: a 3-wide series and an arrow at the vehicle."""
        a = self.arrays
        cur, q = a.current[rows], a.q[rows, :3]
        self._rec.send_columns(f"/{self.root}/water/current", indexes=T, columns=[_scalars(cur)])
        ok = np.isfinite(q).all(axis=1) & np.isfinite(cur).all(axis=1)
        if ok.any():
            T_ok = T if ok.all() else _sim_time(a.t[rows][ok])
            self._rec.send_columns(f"/world/{self.root}/water/current", indexes=T_ok,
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
        T = _sim_time(a.t[rows])
        lo_c, up_c = a.lower[rows].T.copy(), a.upper[rows].T.copy()
        for i, dof in enumerate(DOF_NAMES):
            p = f"/{self.root}/tracking/{dof}"
            self._rec.send_columns(f"{p}/upper", indexes=T, columns=[_scalars(up_c[i])])
            self._rec.send_columns(f"{p}/lower", indexes=T, columns=[_scalars(lo_c[i])])
        self._envelope_sent = m
        if self.normalised is not None:
            self._send_normalised_bounds(a.t[[0, m - 1]])

    def _send_normalised_bounds(self, t: np.ndarray) -> None:
        """The constant bounds ``-alpha``, ``beta`` of ``e/eta`` at times ``t`` (a line)."""
        alpha, beta = self.normalised  # type: ignore[misc]
        T = _sim_time(t)
        for i, dof in enumerate(DOF_NAMES):
            p = f"/{self.root}/normalised/{dof}"
            self._rec.send_columns(f"{p}/upper", indexes=T,
                                   columns=[_scalars(np.full(len(t), beta[i]))])
            self._rec.send_columns(f"{p}/lower", indexes=T,
                                   columns=[_scalars(np.full(len(t), -alpha[i]))])

    def _send_limits(self, k: int) -> None:
        """The constant saturation limits at row ``k`` (sent at the start and at the end)."""
        T = _sim_time(self.arrays.t[k : k + 1])
        for i, act in enumerate(ACTUATOR_NAMES):
            p = f"/{self.root}/thrust/{act}"
            self._rec.send_columns(f"{p}/limit_upper", indexes=T,
                                   columns=[_scalars(self.u_max[i : i + 1])])
            self._rec.send_columns(f"{p}/limit_lower", indexes=T,
                                   columns=[_scalars(self.u_min[i : i + 1])])

    def _send_pose(self, rows: np.ndarray, T: list[rr.TimeColumn]) -> None:
        a = self.arrays
        q, u = a.q[rows], a.u_applied[rows]
        ok = np.all(np.isfinite(q), axis=1)
        if not ok.all():
            if not ok.any():
                return
            q, u, T = q[ok], u[ok], _sim_time(a.t[rows[ok]])
        u = np.nan_to_num(u, nan=0.0, posinf=0.0, neginf=0.0)
        w = f"/world/{self.root}/auv"
        self._rec.send_columns(w, indexes=T, columns=[
            _vectors(_TRANSLATION, q[:, :3]),
            _vectors(_QUATERNION, euler_zyx_to_quat_xyzw(q[:, 3:6])),
        ])
        self._rec.send_columns(f"{w}/thrust/force", indexes=T,
                               columns=[_vectors(_ARROWS, u[:, :3] * self._force_scale)])
        self._rec.send_columns(f"{w}/thrust/torque", indexes=T,
                               columns=[_vectors(_ARROWS, u[:, 3:6] * self._torque_scale)])

    def _send_events(
        self, s: int, e: int, err: np.ndarray, lower: np.ndarray, upper: np.ndarray,
        tau: np.ndarray,
    ) -> None:
        """Saturation and envelope transitions of rows ``[s, e)``, detected vectorised."""
        with np.errstate(invalid="ignore"):
            sat = (tau > self.u_max) | (tau < self.u_min)
            lo = np.where(np.isnan(lower), -np.inf, lower)
            hi = np.where(np.isnan(upper), np.inf, upper)
            viol = ~((err > lo) & (err < hi))
        rows: list[int] = []
        texts: list[str] = []
        levels: list[str] = []
        # Transitions against the previous row (the last row of the previous block).
        for state, prev, kind in ((sat, self._saturated, "sat"), (viol, self._violated, "env")):
            change = state != np.vstack([prev[None, :], state[:-1]])
            ks, js = np.nonzero(change)
            for k, j in zip(ks.tolist(), js.tolist(), strict=True):
                rows.append(k)
                entered = bool(state[k, j])
                if kind == "sat":
                    act, unit = ACTUATOR_NAMES[j], "N" if j < 3 else "N m"
                    if entered:
                        texts.append(f"{act} saturated: commanded {tau[k, j]:.4g} {unit} "
                                     f"outside [{self.u_min[j]:.4g}, {self.u_max[j]:.4g}]")
                        levels.append("WARN")
                    else:
                        texts.append(f"{act} left saturation")
                        levels.append("INFO")
                else:
                    dof = DOF_NAMES[j]
                    if entered:
                        texts.append(f"envelope violated: e_{dof} = {err[k, j]:.4g} outside "
                                     f"({lower[k, j]:.4g}, {upper[k, j]:.4g})")
                        levels.append("ERROR")
                    else:
                        texts.append(f"e_{dof} back inside the envelope")
                        levels.append("INFO")
            prev[:] = state[-1]
        if rows:
            order = np.argsort(np.asarray(rows), kind="stable")
            t = self.arrays.t[s:e][np.asarray(rows)[order]]
            self._send_text(t, [texts[i] for i in order], [levels[i] for i in order])

    def _send_text(self, t: np.ndarray, texts: list[str], levels: list[str]) -> None:
        self._rec.send_columns(f"/{self.root}/events", indexes=_sim_time(t),
                               columns=rr.TextLog.columns(text=texts, level=levels))

    # -- end of run --------------------------------------------------------------------------

    def finish(self, status: str, reason: str = "") -> None:
        """Flush the remaining rows, log the paths and the final events; idempotent.

        ``status`` is ``"ok"`` or ``"diverged"`` (then ``reason`` says why), or
        ``"aborted"`` when the recording is closed by an exception.
        """
        self._call(self._finish, status, reason, self.arrays.n)

    def _finish(self, status: str, reason: str, n_rows: int) -> None:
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
            # rows [0, n) are the blocks sent (n = sent): their span, gathered block by block
            mm = self._nu_min_max
            self.velocity_range = None if mm is None else _padded_span(*mm)
            t_end = float(a.t[n - 1]) if n > 0 and np.isfinite(a.t[n - 1]) else 0.0
            if n > 1:
                self._send_limits(n - 1)
                if self.thruster_names:
                    self._send_thruster_limits(n - 1)
            w = f"/world/{self.root}/path"
            if n > 1:
                self._rec.log(f"{w}/travelled", rr.LineStrips3D(
                    [_path_strip(a.q[:n, :3], all_finite=self._path_finite)],
                    colors=[self.color], radii=0.015), static=True)
                if not self.has_reference_path:
                    self._log_reference_path(a.q_ref[:n, :3])
            texts, levels = [], []
            if status != "ok":
                what = "diverged" if status == "diverged" else status
                texts.append(f"run {what}: {reason}" if reason else f"run {what}")
                levels.append("ERROR")
            texts.append(f"run finished: status {status}, {n} steps, t = {t_end:.6g} s")
            levels.append("INFO")
            self._send_text(np.full(len(texts), t_end), texts, levels)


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
        # the final layout sent before the end (_near_end): the runs' roots and thrusters it
        # was made for, and each run's velocity ranges in it
        self._early_layout: tuple[list[tuple[str, tuple[str, ...]]],
                                  dict[str, np.ndarray | None]] | None = None
        self._rec = rr.RecordingStream(application_id, recording_id=recording_id)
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
        self._rec.save(self.path, default_blueprint=layout)
        self._rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        self._log_axes()
        if legend is not None:
            self._log_legend(legend)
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
        self._rec.log("/world/axes", rr.Arrows3D(
            vectors=np.eye(3) * size, origins=np.zeros((3, 3)),
            colors=[(200, 60, 60), (60, 160, 60), (60, 90, 200)],
            labels=["N (x)", "E (y)", "D (z)"], show_labels=True, radii=0.01), static=True)

    def _log_legend(self, markdown: str) -> None:
        self._rec.log("/legend", rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN),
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
        """Add a run under ``/<root>`` and ``/world/<root>``; logs its static content.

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
        if not _ROOT_RE.match(root) or root in ("world", "legend"):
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
                          normalised=plan.normalised, sender=self._sender)
        run.plan = plan
        run._on_near_end = self._near_end
        run._call(self._log_run_statics, run, model, body, reference_path)
        self.runs.append(run)
        return run

    def _near_end(self, run: RunRecorder) -> None:
        """Send the final layout a little before the end, while the last steps still run.

        Called (on the worker, with background sends) when the rows left of ``run`` are
        fewer than a block: if every planned run is added and every other run finished, the
        layout is sent now, its velocity panels ranged to the data so far (padded as at the
        end). :meth:`close` sends it again only if the last rows leave those ranges or the
        runs changed; so after the last step there is no layout to build, in the usual case.
        """
        # the runs as the calls so far made them, not as the caller's thread has them by now:
        # the file does not depend on how far ahead that thread is
        runs = list(self._logged_runs)
        if len(runs) < len(self.plans) or any(not r.finished for r in runs if r is not run):
            return
        ranges = {r.root: r.velocity_range for r in runs if r is not run}
        span = run.velocity_span()
        ranges[run.root] = None if span is None else _padded_span(*span)
        self._rec.send_blueprint(self._layout(ranges, runs), make_active=True,
                                 make_default=True)
        self._early_layout = (self._layout_runs(runs), ranges)

    def _layout_runs(self, runs: Sequence[RunRecorder] | None = None,
                     ) -> list[tuple[str, tuple[str, ...]]]:
        """What the layout is made of besides the velocity ranges: roots and thrusters."""
        return [(p.root, tuple(p.thrusters)) for p in self._all_plans(runs)]

    def _early_layout_holds(self) -> bool:
        """The layout sent by :meth:`_near_end` is still right: the same runs, and every
        run's final velocity span inside its ranges there."""
        if self._early_layout is None:
            return False
        runs, ranges = self._early_layout
        if runs != self._layout_runs():
            return False
        for r in self.runs:
            span, sent = r.velocity_span(), ranges.get(r.root)
            if span is None or sent is None:
                if (span is None) != (sent is None):
                    return False
                continue
            lo, hi = span
            with np.errstate(invalid="ignore"):
                inside = (np.isnan(lo) | (sent[:, 0] <= lo)) & (np.isnan(hi) | (hi <= sent[:, 1]))
            if not inside.all():
                return False
        return True

    def _log_run_statics(self, run: RunRecorder, model: mujoco.MjModel, body: str,
                         reference_path: np.ndarray | None) -> None:
        self._logged_runs.append(run)
        run._log_styles()
        run._send_planned_envelope()
        run._log_world_statics(model, body)
        if reference_path is not None:
            run._log_reference_path(reference_path)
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
        """The viewer layout covering every run planned or added so far.

        See :mod:`auv_mj.outputs.recording.layout`; the velocity panels are ranged to the true velocity
        of the runs finished so far.
        """
        return self._layout({r.root: r.velocity_range for r in self.runs})

    def _layout(self, ranges: dict[str, np.ndarray | None],
                runs: Sequence[RunRecorder] | None = None) -> rrb.Blueprint:
        """The layout of the runs (default every run added), with these velocity ranges (by
        root; None: auto)."""
        plans = [p if ranges.get(p.root) is None else replace(p, velocity_range=ranges[p.root])
                 for p in self._all_plans(runs)]
        if not plans:
            plans = [RunPlan(root="run", index=0, u_min=-np.ones(6), u_max=np.ones(6))]
        return build_blueprint(plans)

    def close(self, reason: str = "") -> None:
        """Finish unfinished runs, send the final blueprint and disconnect (writes the footer).

        Idempotent. Runs not finished are finished with status ``"aborted"`` and
        ``reason``. The layout sent at the start is sent again, now with the velocity
        panels ranged to the data and any run added without a plan, unless the layout sent
        a little before the end (:meth:`_near_end`) still holds. The stream is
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
        """Finish the unfinished runs, then the legend and the final layout."""
        for run in self.runs:
            if not run.finished:
                try:
                    run._finish("aborted", reason or "recording closed before finish()",
                                run.arrays.n)
                except Exception:  # noqa: BLE001 -- keep closing the file
                    pass
        self._log_legend(legend_markdown(self._all_plans()))
        if not self._early_layout_holds():
            self._rec.send_blueprint(self.blueprint(), make_active=True, make_default=True)
