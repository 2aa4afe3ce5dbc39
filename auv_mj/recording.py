"""Rerun ``.rrd`` recordings of closed-loop runs, for offline inspection in the Rerun viewer.

One :class:`Recording` is one ``.rrd`` file: one ``rr.RecordingStream`` with an explicit
recording id (see :func:`make_recording_id`), saved to the file, with a blueprint (the
viewer layout) embedded on :meth:`Recording.close`. A single run adds one
:class:`RunRecorder` under the root ``<root>`` (e.g. the controller's name); ``compare``
adds one per controller to the same recording, so their series overlay in the same panels
and their vehicles fly side by side in the same 3-D view.

Transport is columnar: the loop writes rows into :class:`~auv_mj.results.RunArrays` and
calls :meth:`RunRecorder.flush` every ~:attr:`RunRecorder.block` steps, which sends the new
rows with ``send_columns`` (never one ``rr.log`` per step), so a crash loses at most one
block. :meth:`Recording.close` (also on exceptions, via ``with``) finishes unfinished runs,
sends the blueprint and disconnects, which writes the file's footer.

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

All time series are on the `sim_time` timeline (a duration, rounded to the nanosecond),
one row per physics step `k` at `t[k]`; "static" entities have no time. `<root>` is
the run's root (the controller's name), `<dof>` one of `x y z phi theta psi`, `<act>`
one of `surge sway heave roll pitch yaw` and `<nu>` one of `u v w p q r`.

- `/world`: ViewCoordinates `RIGHT_HAND_Z_DOWN` (static); the world frame is NED.
  - `/world/<root>/auv`: Transform3D per step; translation `q[:3]` (m), rotation from the
    ZYX Euler angles `q[3:6]` as a quaternion (x, y, z, w); non-finite rows are skipped.
    - `/world/<root>/auv/hull/<geom>`: Ellipsoids3D, Boxes3D, Capsules3D, Cylinders3D or
      Mesh3D (static): the MJCF visual geoms of the vehicle body (pos, quat, rgba).
    - `/world/<root>/auv/thrust/force`: Arrows3D per step; applied force `u_applied[:3]`
      in the body frame (FRD), from the `thrust` site; 1 m = the largest force limit.
    - `/world/<root>/auv/thrust/torque`: Arrows3D per step; applied torque
      `u_applied[3:]` in the body frame; 1 m = the largest torque limit.
  - `/world/<root>/path/reference`: LineStrips3D (static); the reference path
    (`reference_path` of `add_run`, else `q_ref[:n, :3]` at finish).
  - `/world/<root>/path/travelled`: LineStrips3D (static, at finish); `q[:n, :3]`.
- `/<root>/tracking/<dof>/`
  - `error`: Scalars per step; tracking error `q - q_ref` (m, rad).
  - `upper`, `lower`: Scalars per step; the prescribed envelope's bounds on the error
    (known in advance: sent once for the whole planned run when the run is added).
- `/<root>/thrust/<act>/`
  - `commanded_applied`: Scalars per step, 2 wide: `[tau_cmd, u_applied]`, the commanded
    thrust (N, N m) before saturation and the thrust the actuators applied.
  - `limit_upper`, `limit_lower`: Scalars at the first and the last step of the run;
    the saturation limits `u_max`, `u_min` (constant; the two points draw a line).
- `/<root>/thrusters/<thruster>/` (only for a vehicle with placed thrusters, B != I;
  `<thruster>` is the actuator's name, e.g. `thruster1`)
  - `commanded_applied`: Scalars per step, 2 wide: `[thrust_cmd, thrust_applied]`, the
    force the allocation demanded of that thruster and the force it applied (N, after
    saturation and lag).
  - `limit_upper`, `limit_lower`: Scalars at the first and the last step; the thruster's
    limits (its `ctrlrange`, N).
- `/<root>/velocity/<nu>/` (only if the controller estimates the velocity, `nu_hat`)
  - `true_estimated`: Scalars per step, 2 wide: `[nu, nu_hat]`, the true body velocity
    (m/s, rad/s) and the controller's estimate.
- `/<root>/telemetry/<key>`: Scalars per step, one per controller telemetry array; an
  `(N, k, ...)` array is one k-wide entity with series named `<key>[i]`.
- `/<root>/events`: TextLog at the event's time; saturation entered (WARN) or left (INFO)
  per actuator, envelope violated (ERROR) or re-entered (INFO) per DOF, run diverged or
  aborted with its reason (ERROR), run finished (INFO).

Every Scalars entity carries a static SeriesLines style (name `<root>: ...`, one colour
per root). Saturation means `tau_cmd` outside `[u_min, u_max]`; an envelope violation
means the error is not strictly inside `(lower, upper)` (a non-finite error counts as
outside, a NaN bound as no bound), as in `auv_mj.metrics`.

Blueprint
---------

A 3-D view of ``/world`` (every run's vehicle and paths) above the events log, beside tabs:
``tracking`` (one panel per DOF, origin ``/<first root>/tracking/<dof>``, contents every
root's ``tracking/<dof>/**``), ``thrust`` (one panel per actuator, every root),
``velocity`` (one panel per velocity component, if any run has ``nu_hat``) and
``telemetry`` (one panel per root).
"""

from __future__ import annotations

import re
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from auv_mj.results import ACTUATOR_NAMES, DOF_NAMES, RunArrays

if TYPE_CHECKING:
    import mujoco

    from auv_mj.thrusters import ThrusterLayout

#: Name of the time line every series is on (a duration).
TIMELINE = "sim_time"
#: Names of the body-velocity components, in the order of ``nu``.
NU_NAMES: tuple[str, ...] = ("u", "v", "w", "p", "q", "r")
#: Rows per ``send_columns`` block.
DEFAULT_BLOCK = 1000
#: Most points drawn in one path strip (longer paths are decimated evenly).
MAX_PATH_POINTS = 20_000
#: One colour per run root, in the order the runs are added (RGB, 0-255).
PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189),
    (255, 127, 14), (23, 190, 207), (227, 119, 194), (140, 86, 75),
)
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


def _path_strip(xyz: np.ndarray) -> np.ndarray:
    """Finite rows of an ``(N, 3)`` path, decimated to at most :data:`MAX_PATH_POINTS`."""
    xyz = np.asarray(xyz, dtype=np.float64)
    xyz = xyz[np.all(np.isfinite(xyz), axis=1)]
    if len(xyz) > MAX_PATH_POINTS:
        idx = np.unique(np.linspace(0, len(xyz) - 1, MAX_PATH_POINTS).round().astype(np.int64))
        xyz = xyz[idx]
    return xyz


def hull_archetypes(model: mujoco.MjModel, body: str = "auv") -> dict[str, rr.AsComponents]:
    """Rerun archetypes of the visual geoms of ``body``, in the body frame, by geom name.

    Visual geoms are those in groups 0-2 (MuJoCo's visible defaults) with a non-zero alpha.
    Ellipsoid, sphere, box, capsule, cylinder and mesh geoms are drawn; others are skipped.
    """
    import mujoco

    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if body_id < 0:
        raise ValueError(f"no body named {body!r} in the model")
    G = mujoco.mjtGeom
    out: dict[str, rr.AsComponents] = {}
    for g in np.flatnonzero(model.geom_bodyid == body_id):
        if model.geom_group[g] > 2 or model.geom_rgba[g, 3] <= 0:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or f"geom{g}"
        kind = int(model.geom_type[g])
        pos = model.geom_pos[g].copy()
        quat_wxyz = model.geom_quat[g].copy()
        quat = _quat_wxyz_to_xyzw(quat_wxyz)
        size = model.geom_size[g]
        color = _rgba8(model.geom_rgba[g])
        if kind in (G.mjGEOM_ELLIPSOID, G.mjGEOM_SPHERE):
            half = size if kind == G.mjGEOM_ELLIPSOID else np.full(3, size[0])
            out[name] = rr.Ellipsoids3D(
                half_sizes=[half], centers=[pos], quaternions=[quat], colors=[color],
                fill_mode="solid",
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


class RunRecorder:
    """Sends one run's :class:`RunArrays` to a recording under ``<root>``, block by block.

    Made by :meth:`Recording.add_run`. ``sent`` is the number of rows already sent.
    """

    block: int = DEFAULT_BLOCK

    def __init__(
        self, rec: rr.RecordingStream, root: str, arrays: RunArrays, *, color: tuple[int, ...],
        u_min: np.ndarray, u_max: np.ndarray, thrust_origin: np.ndarray,
    ) -> None:
        self._rec = rec
        self.root = root
        self.arrays = arrays
        self.color = np.asarray(color, dtype=np.uint8)
        self.u_min = np.broadcast_to(np.asarray(u_min, dtype=np.float64), (6,)).copy()
        self.u_max = np.broadcast_to(np.asarray(u_max, dtype=np.float64), (6,)).copy()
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

    @property
    def has_nu_hat(self) -> bool:
        return self.arrays.nu_hat is not None

    # -- static content ----------------------------------------------------------------------

    def _log_styles(self) -> None:
        """Static SeriesLines of every Scalars entity (names and colours)."""
        r, log = self.root, self._rec.log
        c = self.color
        faint = (c.astype(np.float64) * 0.45 + 255 * 0.55).astype(np.uint8)
        grey = np.array([128, 128, 128], dtype=np.uint8)
        for dof in DOF_NAMES:
            p = f"/{r}/tracking/{dof}"
            log(f"{p}/error", rr.SeriesLines(names=f"{r}: e_{dof}", colors=c, widths=2.0),
                static=True)
            log(f"{p}/upper", rr.SeriesLines(names=f"{r}: upper", colors=faint, widths=1.0),
                static=True)
            log(f"{p}/lower", rr.SeriesLines(names=f"{r}: lower", colors=faint, widths=1.0),
                static=True)
        for act in ACTUATOR_NAMES:
            p = f"/{r}/thrust/{act}"
            log(f"{p}/commanded_applied", rr.SeriesLines(
                names=[f"{r}: commanded", f"{r}: applied"], colors=[faint, c],
                widths=[1.0, 2.0]), static=True)
            log(f"{p}/limit_upper", rr.SeriesLines(names=f"{r}: limit", colors=grey,
                                                   widths=1.0), static=True)
            log(f"{p}/limit_lower", rr.SeriesLines(names=f"{r}: limit", colors=grey,
                                                   widths=1.0), static=True)
        if self.has_nu_hat:
            for nu in NU_NAMES:
                p = f"/{r}/velocity/{nu}"
                log(f"{p}/true_estimated", rr.SeriesLines(
                    names=[f"{r}: {nu}", f"{r}: {nu}_hat"], colors=[c, faint],
                    widths=[2.0, 1.0]), static=True)
        for key in self._tel_keys:
            width = int(np.prod(self.arrays.telemetry[key].shape[1:], dtype=np.int64))
            if width <= 1:
                names: str | list[str] = f"{r}: {key}"
            else:
                idx = np.ndindex(*self.arrays.telemetry[key].shape[1:])
                names = [f"{r}: {key}[{','.join(map(str, i))}]" for i in idx]
            log(f"/{r}/telemetry/{key}", rr.SeriesLines(names=names), static=True)

    def _log_world_statics(self, model: mujoco.MjModel, body: str) -> None:
        w = f"/world/{self.root}"
        for name, arch in hull_archetypes(model, body).items():
            self._rec.log(f"{w}/auv/hull/{name}", arch, static=True)
        self._rec.log(f"{w}/auv/thrust/force", rr.Arrows3D.from_fields(
            origins=[self._thrust_origin], colors=[(0, 90, 255)], radii=0.015), static=True)
        self._rec.log(f"{w}/auv/thrust/torque", rr.Arrows3D.from_fields(
            origins=[self._thrust_origin], colors=[(200, 0, 200)], radii=0.015), static=True)

    def log_reference_path(self, xyz: np.ndarray) -> None:
        """Log the reference path, ``(M, 3)`` NED positions (m), as a static strip."""
        self._rec.log(f"/world/{self.root}/path/reference", rr.LineStrips3D(
            [_path_strip(xyz)], colors=[(90, 90, 90)], radii=0.01), static=True)
        self.has_reference_path = True

    # -- per-block content -------------------------------------------------------------------

    def flush(self, n: int | None = None) -> None:
        """Send rows ``[sent, n)`` of the arrays (``n`` defaults to ``arrays.n``).

        Call with ``arrays.n`` whenever ``arrays.n - sent >= block`` and once at the end
        (:meth:`finish` does). Rows are sent in chunks of at most :attr:`block` rows.
        """
        if self.finished:
            return
        cap = len(self.arrays.t)
        n = min(self.arrays.n if n is None else int(n), cap)
        while self.sent < n:
            end = min(self.sent + self.block, n)
            self._send(self.sent, end)
            self.sent = end

    def _send(self, s: int, e: int) -> None:
        a, r, send = self.arrays, self.root, self._rec.send_columns
        T = _sim_time(a.t[s:e])
        err = a.q[s:e] - a.q_ref[s:e]
        lower, upper = a.lower[s:e], a.upper[s:e]
        # one transposed copy per block, so each DOF's column is contiguous
        err_c, lo_c, up_c = err.T.copy(), lower.T.copy(), upper.T.copy()
        # the envelope's rows already sent up front (see _send_planned_envelope) are skipped
        m = min(max(self._envelope_sent - s, 0), e - s)
        T_env = T if m == 0 else _sim_time(a.t[s + m:e])
        for i, dof in enumerate(DOF_NAMES):
            p = f"/{r}/tracking/{dof}"
            send(f"{p}/error", indexes=T, columns=[_scalars(err_c[i])])
            if m < e - s:
                send(f"{p}/upper", indexes=T_env, columns=[_scalars(up_c[i, m:])])
                send(f"{p}/lower", indexes=T_env, columns=[_scalars(lo_c[i, m:])])
        # Pairs that share a panel go out as one 2-wide series: every send_columns call
        # costs ~80 us whatever its width, and these pairs were a third of them.
        tau = a.tau_cmd[s:e]
        pair = np.stack([tau, a.u_applied[s:e]], axis=0).transpose(2, 1, 0).copy()  # (6, n, 2)
        for i, act in enumerate(ACTUATOR_NAMES):
            send(f"/{r}/thrust/{act}/commanded_applied", indexes=T, columns=[_scalars(pair[i])])
        if s == 0:
            self._send_limits(0)
        if a.nu_hat is not None:
            pair = np.stack([a.nu[s:e], a.nu_hat[s:e]], axis=0).transpose(2, 1, 0).copy()
            for i, name in enumerate(NU_NAMES):
                send(f"/{r}/velocity/{name}/true_estimated", indexes=T,
                     columns=[_scalars(pair[i])])
        for key in self._tel_keys:
            v = np.asarray(a.telemetry[key][s:e], dtype=np.float64).reshape(e - s, -1)
            send(f"/{r}/telemetry/{key}", indexes=T, columns=[_scalars(v)])
        self._send_pose(s, e, T)
        self._send_events(s, e, err, lower, upper, tau)
        if self.thruster_names:
            self._send_thrusters(s, e, T)

    # -- placed thrusters (vehicles with B != I) ---------------------------------------------

    def add_thrusters(self, layout: ThrusterLayout) -> None:
        """Also record each thruster's demanded and applied force and its limits, under
        ``/<root>/thrusters/<name>`` (call right after :meth:`Recording.add_run`)."""
        self.thruster_names = tuple(layout.names)
        self._thrust_lo = np.asarray(layout.f_min, dtype=np.float64).copy()
        self._thrust_hi = np.asarray(layout.f_max, dtype=np.float64).copy()
        c = self.color
        faint = (c.astype(np.float64) * 0.45 + 255 * 0.55).astype(np.uint8)
        grey = np.array([128, 128, 128], dtype=np.uint8)
        r, log = self.root, self._rec.log
        for name in self.thruster_names:
            p = f"/{r}/thrusters/{name}"
            log(f"{p}/commanded_applied", rr.SeriesLines(
                names=[f"{r}: {name} commanded", f"{r}: {name} applied"], colors=[faint, c],
                widths=[1.0, 2.0]), static=True)
            for side in ("upper", "lower"):
                log(f"{p}/limit_{side}", rr.SeriesLines(names=f"{r}: {name} limit", colors=grey,
                                                        widths=1.0), static=True)

    def _send_thrusters(self, s: int, e: int, T: list[rr.TimeColumn]) -> None:
        a = self.arrays
        pair = np.stack([a.thrust_cmd[s:e], a.thrust_applied[s:e]], axis=0).transpose(2, 1, 0)
        pair = pair.copy()  # (N, rows, 2)
        for i, name in enumerate(self.thruster_names):
            self._rec.send_columns(f"/{self.root}/thrusters/{name}/commanded_applied", indexes=T,
                                   columns=[_scalars(pair[i])])
        if s == 0:
            self._send_thruster_limits(0)

    def _send_thruster_limits(self, k: int) -> None:
        T = _sim_time(self.arrays.t[k : k + 1])
        for i, name in enumerate(self.thruster_names):
            p = f"/{self.root}/thrusters/{name}"
            self._rec.send_columns(f"{p}/limit_upper", indexes=T,
                                   columns=[_scalars(self._thrust_hi[i : i + 1])])
            self._rec.send_columns(f"{p}/limit_lower", indexes=T,
                                   columns=[_scalars(self._thrust_lo[i : i + 1])])

    def _send_planned_envelope(self) -> None:
        """Send the envelope bounds of every planned row at once, before the run.

        The envelope is a function of time known in advance (the loop fills it for the
        whole run before stepping), so it needs no per-block sends: that saves 12 of the
        ~55 per-block ``send_columns`` calls. Only the leading rows where ``t``, ``lower``
        and ``upper`` are all finite count as planned; later rows go out with the blocks.
        """
        a = self.arrays
        ok = np.isfinite(a.t) & np.isfinite(a.lower).all(axis=1) & np.isfinite(a.upper).all(axis=1)
        m = int(np.argmin(ok)) if not ok.all() else len(ok)
        if m == 0:
            return
        T = _sim_time(a.t[:m])
        lo_c, up_c = a.lower[:m].T.copy(), a.upper[:m].T.copy()
        for i, dof in enumerate(DOF_NAMES):
            p = f"/{self.root}/tracking/{dof}"
            self._rec.send_columns(f"{p}/upper", indexes=T, columns=[_scalars(up_c[i])])
            self._rec.send_columns(f"{p}/lower", indexes=T, columns=[_scalars(lo_c[i])])
        self._envelope_sent = m

    def _send_limits(self, k: int) -> None:
        """The constant saturation limits at row ``k`` (sent at the start and at the end)."""
        T = _sim_time(self.arrays.t[k : k + 1])
        for i, act in enumerate(ACTUATOR_NAMES):
            p = f"/{self.root}/thrust/{act}"
            self._rec.send_columns(f"{p}/limit_upper", indexes=T,
                                   columns=[_scalars(self.u_max[i : i + 1])])
            self._rec.send_columns(f"{p}/limit_lower", indexes=T,
                                   columns=[_scalars(self.u_min[i : i + 1])])

    def _send_pose(self, s: int, e: int, T: list[rr.TimeColumn]) -> None:
        a = self.arrays
        q, u = a.q[s:e], a.u_applied[s:e]
        ok = np.all(np.isfinite(q), axis=1)
        if not ok.all():
            if not ok.any():
                return
            q, u, T = q[ok], u[ok], _sim_time(a.t[s:e][ok])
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
        if self.finished:
            return
        try:
            self.flush(self.arrays.n)
        finally:
            self.finished = True
            self.status = status
            a, n = self.arrays, min(self.sent, len(self.arrays.t))
            t_end = float(a.t[n - 1]) if n > 0 and np.isfinite(a.t[n - 1]) else 0.0
            if n > 1:
                self._send_limits(n - 1)
                if self.thruster_names:
                    self._send_thruster_limits(n - 1)
            w = f"/world/{self.root}/path"
            if n > 1:
                self._rec.log(f"{w}/travelled", rr.LineStrips3D(
                    [_path_strip(a.q[:n, :3])], colors=[self.color], radii=0.015), static=True)
                if not self.has_reference_path:
                    self.log_reference_path(a.q_ref[:n, :3])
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
    """

    def __init__(self, path: Path, recording_id: str, application_id: str = "auv_mj") -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.recording_id = recording_id
        self.application_id = application_id
        self.runs: list[RunRecorder] = []
        self._closed = False
        self._rec = rr.RecordingStream(application_id, recording_id=recording_id)
        self._rec.save(self.path)
        self._rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)

    def __enter__(self) -> Recording:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close(reason=f"{exc_type.__name__}: {exc}" if exc_type is not None else "")

    def add_run(
        self, root: str, arrays: RunArrays, *, model: mujoco.MjModel, body: str = "auv",
        u_min: np.ndarray, u_max: np.ndarray, reference_path: np.ndarray | None = None,
    ) -> RunRecorder:
        """Add a run under ``/<root>`` and ``/world/<root>``; logs its static content.

        ``u_min``, ``u_max`` : (6,) saturation limits of the thrust channels (N, N m).
        ``reference_path`` : (M, 3) NED positions of the reference path; if None, the
        path is taken from ``arrays.q_ref`` at :meth:`RunRecorder.finish`.
        """
        import mujoco

        if self._closed:
            raise RuntimeError(f"recording {self.path} is closed")
        if not _ROOT_RE.match(root) or root == "world":
            raise ValueError(f"bad run root {root!r}: use letters, digits, '_', '.', '-'")
        if any(r.root == root for r in self.runs):
            raise ValueError(f"run root {root!r} already in {self.path}")
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "thrust")
        origin = model.site_pos[site].copy() if site >= 0 else np.zeros(3)
        run = RunRecorder(self._rec, root, arrays, color=PALETTE[len(self.runs) % len(PALETTE)],
                          u_min=u_min, u_max=u_max, thrust_origin=origin)
        run._log_styles()
        run._send_planned_envelope()
        run._log_world_statics(model, body)
        if reference_path is not None:
            run.log_reference_path(reference_path)
        self.runs.append(run)
        return run

    def blueprint(self) -> rrb.Blueprint:
        """The viewer layout covering every run added so far."""
        roots = [r.root for r in self.runs] or ["run"]
        first = roots[0]

        def every(sub: str) -> list[str]:
            return [f"/{r}/{sub}/**" for r in roots]

        tracking = rrb.Grid(*[
            rrb.TimeSeriesView(name=f"e_{dof}", origin=f"/{first}/tracking/{dof}",
                               contents=every(f"tracking/{dof}"))
            for dof in DOF_NAMES
        ], grid_columns=2, name="tracking")
        thrust = rrb.Grid(*[
            rrb.TimeSeriesView(name=f"thrust {act}", origin=f"/{first}/thrust/{act}",
                               contents=every(f"thrust/{act}"))
            for act in ACTUATOR_NAMES
        ], grid_columns=2, name="thrust")
        tabs: list[rrb.Container] = [tracking, thrust]
        tabs.extend(self._thruster_tabs())
        est = [r.root for r in self.runs if r.has_nu_hat]
        if est:
            tabs.append(rrb.Grid(*[
                rrb.TimeSeriesView(name=f"{nu} vs {nu}_hat", origin=f"/{est[0]}/velocity/{nu}",
                                   contents=[f"/{r}/velocity/{nu}/**" for r in est])
                for nu in NU_NAMES
            ], grid_columns=2, name="velocity"))
        tel = [r.root for r in self.runs if r._tel_keys]
        if tel:
            tabs.append(rrb.Vertical(*[
                rrb.TimeSeriesView(name=f"{r} telemetry", origin=f"/{r}/telemetry")
                for r in tel
            ], name="telemetry"))
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(
                    rrb.Spatial3DView(name="3D (NED)", origin="/world"),
                    rrb.TextLogView(name="events", origin="/", contents=every("events")),
                    row_shares=[3, 1],
                ),
                rrb.Tabs(*tabs, active_tab=0),
                column_shares=[2, 3],
            ),
            rrb.TimePanel(state="expanded"),
            collapse_panels=True,
        )

    def _thruster_tabs(self) -> list[rrb.Container]:
        """A ``thrusters`` tab (one panel per thruster) when a run has placed thrusters."""
        runs = [r for r in self.runs if r.thruster_names]
        if not runs:
            return []
        names = list(dict.fromkeys(n for r in runs for n in r.thruster_names))
        return [rrb.Grid(*[
            rrb.TimeSeriesView(name=name, origin=f"/{runs[0].root}/thrusters/{name}",
                               contents=[f"/{r.root}/thrusters/{name}/**" for r in runs])
            for name in names
        ], grid_columns=2, name="thrusters")]

    def close(self, reason: str = "") -> None:
        """Finish unfinished runs, send the blueprint and disconnect (writes the footer).

        Idempotent. Runs not finished are finished with status ``"aborted"`` and
        ``reason``. The stream is disconnected even if any of this raises.
        """
        if self._closed:
            return
        self._closed = True
        try:
            for run in self.runs:
                if not run.finished:
                    try:
                        run.finish("aborted", reason or "recording closed before finish()")
                    except Exception:  # noqa: BLE001 -- keep closing the file
                        pass
            self._rec.send_blueprint(self.blueprint(), make_active=True, make_default=True)
        finally:
            self._rec.disconnect()
