"""The static 3-D geometry of a recording: the vehicle's hull from its MJCF, and path strips.

The hull is drawn from the MJCF's visual geoms of the vehicle body, in the body frame
(FRD); paths are NED positions (m). Rerun takes quaternions scalar last ``(x, y, z, w)``,
MuJoCo gives them scalar first (the conversions are :mod:`auv_mj.physics.frames`').
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr

from auv_mj.physics.frames import quat_to_matrix, quat_wxyz_to_xyzw

if TYPE_CHECKING:
    import mujoco

#: Most points drawn in one path strip (longer paths are decimated evenly).
MAX_PATH_POINTS = 5_000
#: Share of a controller's colour in its vehicle's hull colour (the rest is the MJCF's).
HULL_TINT = 0.75


def _rgba8(rgba: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(np.asarray(rgba) * 255.0), 0, 255).astype(np.uint8)


def path_strip(xyz: np.ndarray, *, all_finite: bool = False) -> np.ndarray:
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
        quat = quat_wxyz_to_xyzw(quat_wxyz)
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
            axis = quat_to_matrix(quat_wxyz)[:, 2]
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
            verts = model.mesh_vert[v0 : v0 + nv] @ quat_to_matrix(quat_wxyz).T + pos
            out[name] = rr.Mesh3D(
                vertex_positions=verts, triangle_indices=model.mesh_face[f0 : f0 + nf],
                albedo_factor=color,
            )
    return out
