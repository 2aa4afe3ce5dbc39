"""Figures of a run with ``sensors.navigation`` (docs/navigation.md), drawn by ``auv-mj plot``
beside the run figures when the runs' npz files hold the estimate:

- ``navigation_error``: per DOF the estimation error ``pose_estimate - q`` with the
  filter's +-2 sigma band (``pose_estimate_std``) of the first run, and the error of each
  position and attitude fix (USBL, depth, AHRS samples against the truth at their time);
- ``navigation_path_3d``: the estimated path beside the true one (NED axes), with the
  USBL fixes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from auv_mj.outputs.recording.layout import DOF_UNITS

DOF_LABELS: tuple[str, ...] = ("x", "y", "z", r"\phi", r"\theta", r"\psi")


class Helpers:
    """The drawing helpers of :mod:`auv_mj.outputs.plots` (handed in: that module calls
    this one, so this one does not import it): ``grid``, ``legend``, ``thin``,
    ``thin_path`` and the column width ``width`` (in)."""

    def __init__(self, grid, legend, thin, thin_path, width: float) -> None:
        self.grid, self.legend, self.thin, self.thin_path = grid, legend, thin, thin_path
        self.width = width

#: Figures of a navigation run, by file stem.
NAVIGATION_FIGURES: tuple[str, ...] = ("navigation_error", "navigation_path_3d")


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _fix_errors(r) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """DOF -> (times, fix - truth) of the absolute fixes (USBL x, y; depth z; AHRS angles)."""
    a, t = r.arrays, r.t
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0

    def rows(ts):
        return np.clip(np.round(ts / dt).astype(int), 0, len(t) - 1)

    if "sensor_usbl_t" in a and len(a["sensor_usbl_t"]):
        k = rows(a["sensor_usbl_t"])
        for i in (0, 1):  # (the transponder's lever arm is left in: centimetres)
            out[i] = (a["sensor_usbl_t"], a["sensor_usbl"][:, i] - a["q"][k, i])
    if "sensor_ahrs_t" in a and len(a["sensor_ahrs_t"]):
        k = rows(a["sensor_ahrs_t"])
        for i in (3, 4, 5):
            out[i] = (a["sensor_ahrs_t"], _wrap(a["sensor_ahrs"][:, i - 3] - a["q"][k, i]))
    return out


def _error(runs: Sequence, h: Helpers) -> Figure:
    fig, axes = h.grid()
    handles, labels = [], []
    first = runs[0]
    fixes = _fix_errors(first)
    for i, ax in enumerate(axes.flat):
        if i in fixes:
            dots = ax.scatter(*fixes[i], s=1.5, color="0.6", lw=0, label="fixes")
            if i == 0:
                handles.append(dots)
                labels.append(f"fixes - truth ({first.label})")
        s = first.arrays["pose_estimate_std"][:, i]
        t, hi = h.thin(first.t, 2 * s)
        band = ax.fill_between(t, -hi, hi, color="0.85", lw=0)
        if i == 0:
            handles.append(band)
            labels.append(r"$\pm 2\sigma$ of the filter")
        for r in runs:
            e = r.arrays["pose_estimate"][:, i] - r.arrays["q"][:, i]
            if i >= 3:
                e = _wrap(e)
            (line,) = ax.plot(*h.thin(r.t, e), color=r.color, lw=0.6)
            if i == 0:
                handles.append(line)
                labels.append(f"estimate - truth ({r.label})")
        lim = 6 * float(np.nanmedian(s)) if np.isfinite(s).any() else None
        if lim and lim > 0:
            ax.set_ylim(-lim, lim)
        ax.set_ylabel(f"$\\hat{{{DOF_LABELS[i]}}} - {DOF_LABELS[i]}$ [{DOF_UNITS[i]}]")
    h.legend(fig, handles, labels)
    return fig


def _path(runs: Sequence, hp: Helpers) -> Figure:
    fig = Figure(figsize=(hp.width, 3.2), layout="constrained")
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    handles, labels = [], []
    for r in runs:
        (h,) = ax.plot(*hp.thin_path(r.arrays["q"][:, :3]).T, color=r.color, lw=0.8)
        handles.append(h)
        labels.append(f"true ({r.label})")
        (h,) = ax.plot(*hp.thin_path(r.arrays["pose_estimate"][:, :3]).T, color=r.color, lw=0.6,
                       ls=":")
        handles.append(h)
        labels.append(f"estimated ({r.label})")
    a = runs[0].arrays
    if "sensor_usbl" in a and len(a["sensor_usbl"]):
        h = ax.scatter(*a["sensor_usbl"].T, s=2, color="0.5", depthshade=False)
        handles.append(h)
        labels.append("USBL fixes")
    ax.set_xlabel("x north [m]", labelpad=-4)
    ax.set_ylabel("y east [m]", labelpad=-4)
    ax.set_zlabel("z down [m]", labelpad=-4)
    ax.tick_params(pad=-2)
    ax.invert_zaxis()
    ax.view_init(elev=22, azim=-125)
    hp.legend(fig, handles, labels)
    return fig


def navigation_figures(runs: Sequence, helpers: Helpers) -> dict[str, Figure]:
    """The navigation figures of ``runs`` (:class:`auv_mj.outputs.plots.RunData`; those
    that hold ``pose_estimate``), by stem; empty when none does."""
    nav = [r for r in runs if "pose_estimate" in r.arrays and "pose_estimate_std" in r.arrays]
    if not nav:
        return {}
    return {"navigation_error": _error(nav, helpers), "navigation_path_3d": _path(nav, helpers)}
