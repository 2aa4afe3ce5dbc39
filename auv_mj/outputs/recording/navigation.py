"""The navigation tab of a recording: truth, estimate and fixes of a run with ``sensors.navigation``.

A run whose scenario has ``sensors.navigation`` (issue 24, :mod:`auv_mj.run.navigation`)
ends with ``arrays.navigation`` (``pose_estimate``, ``pose_estimate_std``,
``velocity_estimate``, one row per step) and ``arrays.samples`` (each sensor's samples and
their times, ``sensor_<name>[_t]``). :func:`send_navigation` sends them when the run
finishes (the loop fills them then), at the run's recorded rows; :func:`navigation_tabs`
is the tab of each such run, planned before the run starts, so it is in the layout written
first. The entity paths are :mod:`auv_mj.outputs.recording.paths`'.

The tab ``navigation <root>``: for each pose DOF a panel of the truth, the estimate and the
fixes of the sensors that measure it (USBL x, y, z; depth z; AHRS phi, theta, psi), beside
a panel of the estimation error ``q_hat - q`` with the filter's +-1 sigma (the band a
consistent filter's error stays in about two thirds of the time); for u, v, w the true and
estimated body velocity over ground (what the DVL measures: :func:`velocity_over_ground`,
not ``nu``, which is the velocity through the water) with the DVL's samples. In 3-D, the
estimated path is drawn beside the travelled one and the USBL fixes as points.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from auv_mj.outputs.palette import BOUND_RGB, REFERENCE_RGB, faint_rgb
from auv_mj.outputs.recording import paths
from auv_mj.outputs.recording.columns import StaticStyles, scalars, sim_time
from auv_mj.outputs.recording.geometry import path_strip
from auv_mj.outputs.recording.paths import NU_NAMES
from auv_mj.run.results import DOF_NAMES

if TYPE_CHECKING:
    from auv_mj.outputs.recording.plan import RunPlan
    from auv_mj.run.results import RunArrays

DOF_UNITS: tuple[str, ...] = ("m", "m", "m", "rad", "rad", "rad")
NU_UNITS: tuple[str, ...] = ("m/s", "m/s", "m/s")
#: The sensors whose samples are drawn as fixes, and the pose DOFs (or, for the DVL, the
#: body velocities u, v, w) their columns measure.
FIX_DOFS: dict[str, tuple[str, ...]] = {
    "usbl": ("x", "y", "z"), "depth": ("z",), "ahrs": ("phi", "theta", "psi"),
    "dvl": ("u", "v", "w"),
}
#: Colours of each sensor's fixes (points), told apart from the controllers' lines.
FIX_RGB: dict[str, tuple[int, int, int]] = {
    "usbl": (230, 120, 0), "depth": (0, 150, 190), "ahrs": (150, 60, 190), "dvl": (40, 150, 40),
}
FIX_COLOR_NAMES: dict[str, str] = {
    "usbl": "orange", "depth": "teal", "ahrs": "violet", "dvl": "green"}
#: Width of the estimated path in 3-D (ui points; the travelled path is 2.5).
ESTIMATED_WIDTH = 1.5


def fixes_of(sensors: Sequence[str], dof: str) -> list[str]:
    """The sensors among ``sensors`` whose samples measure ``dof`` (a DOF or ``u v w``)."""
    return [s for s in FIX_DOFS if s in sensors and dof in FIX_DOFS[s]]


def _sample_rows(t: np.ndarray, rate_hz: float | None) -> np.ndarray:
    """Indices of the samples at times ``t`` kept at most at ``rate_hz`` (every sample when
    the sensor is slower, or ``rate_hz`` is None): every k-th with k = ceil(sensor / rate)."""
    if rate_hz is None or len(t) < 2:
        return np.arange(len(t))
    period = float(np.median(np.diff(t)))
    k = max(1, int(np.ceil(1.0 / (period * rate_hz) - 1e-9))) if period > 0 else 1
    return np.arange(0, len(t), k)


def log_styles(rec: rr.RecordingStream, root: str, color: np.ndarray,
               sensors: Sequence[str]) -> None:
    """Static styles of the navigation series of ``root`` (names and colours)."""
    c = np.asarray(color, dtype=np.uint8)
    truth = np.asarray(REFERENCE_RGB, dtype=np.uint8)
    grey = np.asarray(BOUND_RGB, dtype=np.uint8)
    lines, points = StaticStyles(rr.SeriesLines), StaticStyles(rr.SeriesPoints)
    for dof in DOF_NAMES:
        lines.add(paths.navigation_truth_estimate(root, dof),
                  names=[f"{root}: {dof} true", f"{root}: {dof}_hat"], colors=[truth, c],
                  widths=[2.5, 1.5])
        lines.add(paths.navigation_error(root, dof),
                  names=[f"{root}: {dof}_hat - {dof}", "-1 sigma", "+1 sigma"],
                  colors=[c, grey, grey], widths=[1.5, 1.0, 1.0])
    for nu in NU_NAMES[:3]:
        lines.add(paths.navigation_velocity(root, nu),
                  names=[f"{root}: {nu} true", f"{root}: {nu}_hat"], colors=[truth, c],
                  widths=[2.5, 1.5])
    for sensor in sensors:
        for dof in FIX_DOFS.get(sensor, ()):
            points.add(paths.navigation_fix(root, dof, sensor), names=f"{sensor} fix",
                       colors=np.asarray(FIX_RGB[sensor], dtype=np.uint8), marker_sizes=2.0)
    lines.send(rec)
    points.send(rec)


def velocity_over_ground(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The true body linear velocity over ground, ``R(Θ)ᵀ ṗ`` (N, 3; m/s, FRD), from the
    recorded pose ``q`` (N, 6; NED m, ZYX Euler rad) at times ``t`` (N,; s).

    This, not ``nu``, is what the DVL measures and the filter estimates: ``nu`` is MuJoCo's
    velocity through the water, and a scenario with the kinematic drift ``δ``
    (``q̇ = J(η) ν + δ``) moves the vehicle over ground by ``J(η)⁻¹ δ`` more. ``ṗ`` is the
    central difference of the recorded positions (second-order accurate; one-sided at the
    ends); without drift the result equals ``nu[:, :3]`` to that accuracy.
    """
    t, q = np.asarray(t, dtype=np.float64), np.asarray(q, dtype=np.float64)
    if len(t) < 2:
        return np.zeros((len(t), 3))
    p_dot = np.gradient(q[:, 0:3], t, axis=0)
    cf, sf = np.cos(q[:, 3]), np.sin(q[:, 3])
    ct, st = np.cos(q[:, 4]), np.sin(q[:, 4])
    cp, sp = np.cos(q[:, 5]), np.sin(q[:, 5])
    # rows of R (body to NED, Fossen's ZYX) are the columns of R^T: v_b = R^T p_dot
    r = np.empty((len(t), 3, 3))
    r[:, 0] = np.stack([cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st], axis=1)
    r[:, 1] = np.stack([sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf], axis=1)
    r[:, 2] = np.stack([-st, ct * sf, ct * cf], axis=1)
    return np.einsum("nij,ni->nj", r, p_dot)


def send_navigation(rec: rr.RecordingStream, root: str, arrays: RunArrays, rows: np.ndarray,
                    color: np.ndarray, rate_hz: float | None) -> None:
    """Send the run's navigation series at ``rows`` (the recorded rows of ``[0, n)``), its
    sensors' fixes (at most ``rate_hz`` of each), the estimated path and the USBL fixes in
    3-D. Nothing without ``arrays.navigation``."""
    nav = arrays.navigation
    if not nav or not len(rows):
        return
    sensors = [name for name in FIX_DOFS if f"sensor_{name}" in arrays.samples]
    log_styles(rec, root, color, sensors)
    T = sim_time(arrays.t[rows])
    q, est = arrays.q[rows], np.asarray(nav["pose_estimate"])[rows]
    std = np.asarray(nav["pose_estimate_std"])[rows]
    send = rec.send_columns
    for i, dof in enumerate(DOF_NAMES):
        send(paths.navigation_truth_estimate(root, dof), indexes=T,
             columns=[scalars(np.stack([q[:, i], est[:, i]], axis=1))])
        send(paths.navigation_error(root, dof), indexes=T,
             columns=[scalars(np.stack([est[:, i] - q[:, i], -std[:, i], std[:, i]], axis=1))])
    nu, nu_est = velocity_over_ground(arrays.t, arrays.q)[rows], np.asarray(nav["velocity_estimate"])[rows]
    for i, name in enumerate(NU_NAMES[:3]):
        send(paths.navigation_velocity(root, name), indexes=T,
             columns=[scalars(np.stack([nu[:, i], nu_est[:, i]], axis=1))])
    for sensor in sensors:
        t = np.asarray(arrays.samples[f"sensor_{sensor}_t"], dtype=np.float64)
        v = np.asarray(arrays.samples[f"sensor_{sensor}"], dtype=np.float64).reshape(len(t), -1)
        keep = _sample_rows(t, rate_hz)
        keep = keep[np.isfinite(t[keep])]
        if not len(keep):
            continue
        for j, dof in enumerate(FIX_DOFS[sensor]):
            ok = keep[np.isfinite(v[keep, j])]
            if len(ok):
                send(paths.navigation_fix(root, dof, sensor), indexes=sim_time(t[ok]),
                     columns=[scalars(v[ok, j])])
    n = int(rows[-1]) + 1
    est_xyz = np.asarray(nav["pose_estimate"])[:n, :3]
    faint = faint_rgb(tuple(int(x) for x in color), 0.35)
    rec.log(paths.estimated_path(root), rr.LineStrips3D(
        [path_strip(est_xyz)], colors=[faint], radii=rr.Radius.ui_points(ESTIMATED_WIDTH)),
        static=True)
    if "sensor_usbl" in arrays.samples:
        fix = np.asarray(arrays.samples["sensor_usbl"], dtype=np.float64).reshape(-1, 3)
        fix = fix[np.isfinite(fix).all(axis=1)]
        if len(fix):
            rec.log(paths.usbl_fixes(root), rr.Points3D(
                fix, colors=[FIX_RGB["usbl"]], radii=rr.Radius.ui_points(2.5)), static=True)


# -- the layout --------------------------------------------------------------------------------


def _view(name: str, origin: str, contents: list[str]) -> rrb.TimeSeriesView:
    # the colours are said in the titles and the legend panel: legends covered the data
    return rrb.TimeSeriesView(name=name, origin=origin, contents=contents,
                              plot_legend=rrb.PlotLegend(visible=False))


def navigation_tab(plan: RunPlan) -> rrb.Container:
    """The tab ``navigation <root>`` of one run with navigation sensors (``plan.navigation``);
    its panels' titles are the DOF and unit only: four panels side by side at 1600 px leave
    ~15 characters of title beside the panel's buttons; the tab names the run and the legend
    panel what the lines and dots are (:func:`legend_markdown`)."""
    r, sensors = plan.root, plan.navigation
    views = []
    for i, dof in enumerate(DOF_NAMES):
        u = DOF_UNITS[i]
        contents = [paths.navigation_truth_estimate(r, dof)]
        contents += [paths.navigation_fix(r, dof, s) for s in fixes_of(sensors, dof)]
        views.append(_view(f"{dof} [{u}]",
                           paths.navigation_pose(r, dof), contents))
        views.append(_view(f"{dof} error [{u}]",
                           paths.navigation_error_group(r, dof),
                           [paths.navigation_error(r, dof)]))
    for i, nu in enumerate(NU_NAMES[:3]):
        contents = [paths.navigation_velocity(r, nu)]
        contents += [paths.navigation_fix(r, nu, s) for s in fixes_of(sensors, nu)]
        views.append(_view(f"{nu} [{NU_UNITS[i]}]",
                           paths.navigation_velocity_group(r, nu), contents))
    return rrb.Grid(*views, grid_columns=4, name=f"navigation {r}")


def legend_markdown() -> str:
    """The legend panel's paragraph on the navigation tabs (their panels and colours)."""
    dots = ", ".join(f"{s.upper()} {FIX_COLOR_NAMES[s]}" for s in FIX_DOFS)
    return ("Navigation tabs (one per run): panel `x [m]` (every pose DOF, and u, v, w): thick "
            "dark grey = true, colour = the filter's estimate (`x_hat`), dots = the sensors' "
            f"fixes ({dots}); panel `x error [m]`: `x_hat - x` with the filter's +-1 sigma in "
            "grey. In 3-D the faint line is the estimated path, the orange dots the USBL fixes.")


def navigation_tabs(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """One ``navigation <root>`` tab per run with navigation sensors."""
    return [navigation_tab(p) for p in plans if p.navigation]
