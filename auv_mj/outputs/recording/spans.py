"""Spans of a run's signals that the recorder gathers block by block, and what they decide:
which thrust limit lines a panel draws, and the command drawn clipped near the limits.
"""

from __future__ import annotations

import warnings

import numpy as np

from auv_mj.outputs.recording.layout import LIMIT_DRAW_SHARE


def _widen(old: tuple[np.ndarray, np.ndarray] | None,
           new: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The union of two (min, max) spans (NaN: a column with no finite value)."""
    if old is None or new is None:
        return old if new is None else new
    return np.fmin(old[0], new[0]), np.fmax(old[1], new[1])


#: The commanded thrust is drawn clipped to this many times the limits (a start-up command
#: of 1e5 N would range a panel of +-80 N applied thrust flat); the .npz keeps the value,
#: the saturation marks and the events say it went past the limit.
COMMAND_CLIP = 1.5


def _clip_command(cmd: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``cmd`` (rows, k) clipped to ``COMMAND_CLIP`` x the limits ``lo``, ``hi`` (k,) where
    they are finite and of the usual signs; NaN stays NaN."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    k = cmd.shape[1]
    c_lo, c_hi = np.full(k, -np.inf), np.full(k, np.inf)  # columns without limits: as they are
    m = min(k, len(lo), len(hi))
    c_lo[:m] = np.where(np.isfinite(lo[:m]) & (lo[:m] < 0), COMMAND_CLIP * lo[:m], -np.inf)
    c_hi[:m] = np.where(np.isfinite(hi[:m]) & (hi[:m] > 0), COMMAND_CLIP * hi[:m], np.inf)
    with np.errstate(invalid="ignore"):
        return np.clip(cmd, c_lo, c_hi)


def limits_drawn(lo: np.ndarray, hi: np.ndarray, span: tuple[np.ndarray, np.ndarray] | None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Which lower and upper limit lines a thrust panel draws: those the drawn thrust
    (``span``: per channel min and max of the command and the applied thrust) reaches
    :data:`~auv_mj.outputs.recording.layout.LIMIT_DRAW_SHARE` of (a positive upper limit;
    a negative lower one), or passes (any other limit)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    if span is None:
        return np.zeros(len(lo), dtype=bool), np.zeros(len(hi), dtype=bool)
    s_lo, s_hi = span
    reach_hi = np.where(hi > 0, LIMIT_DRAW_SHARE * hi, hi)
    reach_lo = np.where(lo < 0, LIMIT_DRAW_SHARE * lo, lo)
    with np.errstate(invalid="ignore"):
        return s_lo <= reach_lo, s_hi >= reach_hi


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
