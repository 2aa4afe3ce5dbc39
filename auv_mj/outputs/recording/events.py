"""The event log of a run: what its entries say, and when (``/<root>/events``).

Events are detected on every physics step (not only on the recorded rows), so their times
are exact whatever the recording rate. Saturation means ``tau_cmd`` outside
``[u_min, u_max]``; an envelope violation means the error is not strictly inside
``(lower, upper)`` (a non-finite error counts as outside, a NaN bound as no bound), as in
:mod:`auv_mj.run.metrics`.
"""

from __future__ import annotations

import numpy as np

from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES


def transitions(
    err: np.ndarray, lower: np.ndarray, upper: np.ndarray, tau: np.ndarray,
    u_min: np.ndarray, u_max: np.ndarray, saturated: np.ndarray, violated: np.ndarray,
) -> tuple[np.ndarray, list[str], list[str]]:
    """Saturation and envelope transitions of a block of rows, detected vectorised.

    Parameters
    ----------
    err, lower, upper : (n, 6) tracking error and envelope bounds of the block's rows (m, rad).
    tau : (n, 6) commanded thrust of the rows (N, N m).
    u_min, u_max : (6,) saturation limits (N, N m).
    saturated, violated : (6,) bool, each channel's state on the row before the block (the
        previous block's last row); updated in place to the block's last row.

    Returns
    -------
    (rows, texts, levels) : the rows of the block (0-based, in time order) where a channel
        entered or left saturation or the envelope, what the log says and its level
        (``WARN``, ``ERROR`` or ``INFO``).
    """
    with np.errstate(invalid="ignore"):
        sat = (tau > u_max) | (tau < u_min)
        lo = np.where(np.isnan(lower), -np.inf, lower)
        hi = np.where(np.isnan(upper), np.inf, upper)
        viol = ~((err > lo) & (err < hi))
    rows: list[int] = []
    texts: list[str] = []
    levels: list[str] = []
    # Transitions against the previous row (the last row of the previous block).
    for state, prev, kind in ((sat, saturated, "sat"), (viol, violated, "env")):
        change = state != np.vstack([prev[None, :], state[:-1]])
        ks, js = np.nonzero(change)
        for k, j in zip(ks.tolist(), js.tolist(), strict=True):
            rows.append(k)
            entered = bool(state[k, j])
            if kind == "sat":
                act, unit = ACTUATOR_NAMES[j], "N" if j < 3 else "N m"
                if entered:
                    texts.append(f"{act} saturated: commanded {tau[k, j]:.4g} {unit} "
                                 f"outside [{u_min[j]:.4g}, {u_max[j]:.4g}]")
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
    if not rows:
        return np.zeros(0, dtype=np.int64), [], []
    order = np.argsort(np.asarray(rows), kind="stable")
    return (np.asarray(rows)[order], [texts[i] for i in order], [levels[i] for i in order])


def end_of_run(status: str, reason: str, n: int, t_end: float) -> tuple[list[str], list[str]]:
    """(texts, levels) logged when a run ends: why it stopped (unless ``ok``), then a summary.

    ``status`` is ``"ok"``, ``"diverged"`` (``reason`` says why), ``"aborted"`` or
    ``"interrupted"``; ``n`` the rows recorded and ``t_end`` the last row's time (s).
    """
    texts, levels = [], []
    if status != "ok":
        what = "diverged" if status == "diverged" else status
        texts.append(f"run {what}: {reason}" if reason else f"run {what}")
        levels.append("ERROR")
    texts.append(f"run finished: status {status}, {n} steps, t = {t_end:.6g} s")
    levels.append("INFO")
    return texts, levels
