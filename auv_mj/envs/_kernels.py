"""The environments' step, compiled: one call per control period.

:func:`env_step` checks the action against the box, maps it onto the command with the
``policy`` controller's own map (:func:`controllers.policy.action_command`), holds that
command for the period's physics steps made by the compiled loop's own step
(the plant combination's :func:`auv_mj.compiled.loop.loop_step`, reached through
:mod:`auv_mj.envs._testbed`: the same rows, the same tests as ``auv-mj run``), then writes
the observation and the reward terms. A scenario with timed events or navigation makes a
period in several calls, ending where the run's loop runs their Python parts
(:meth:`auv_mj.envs._testbed.Episode.stop_at`), the last one writing the outputs. Under
``AUV_MJ_NO_JIT=1`` the plant has no kernels and the environments take the plant's Python
halves instead (:meth:`auv_mj.envs._testbed.Episode.advance_python`).

:func:`env_step` is compiled once per plant combination (:func:`env_step_for`), calling that
combination's ``loop_step``, as :mod:`auv_mj.compiled.variants` builds the loop's blocks: a
plant without moving water or a vehicle block compiles none of their kernels.

The per-episode constants and buffers are one float64 vector ``c`` (:func:`constants`):
a header of offsets, the reward vector (:func:`auv_mj.envs.reward.reward_vector`), the
action map's limits and gain, the actuators' normalisers, the previous applied forces and
the scratch of the map.
"""

from __future__ import annotations

import functools
import types

import numpy as np

from auv_mj.envs._testbed import MJ, PV, f64_view
from auv_mj.envs.reward import EP_SIZE, reward_terms
from controllers.jit import Deferred, njit
from controllers.policy import action_command

PV_TAU, PV_QMEAS, PV_DT = PV.TAU, PV.QMEAS, PV.DT
MJ_FORCE, MJ_SPAN, MJ_SPAN_N, MJ_PV, MJ_PV_N = MJ.FORCE, MJ.SPAN, MJ.SPAN_N, MJ.PV, MJ.PV_N

# header of ``c``: sizes, gain, then the offset of each part
C_N, C_NF, C_GAIN, C_LO, C_HI, C_WIDTH, C_SCALE, C_FPREV, C_F, C_TAU = range(10)
C_EV = 10  # the reward vector

# ``ix``: the addresses and sizes of the episode's arrays (:func:`addresses`)
(X_TABLE, X_ROWS, X_COLS, X_NOISE, X_NOISE_ROWS, X_QD, X_DQD, X_REF_ROWS, X_B, X_B_COLS,
 X_C, X_C_N, X_OUT, X_OUT_N) = range(14)
#: Layout of ``out``: the observation, the reward terms and reward (5), the true pose and
#: body velocity of the state reached (12).
OUT_EXTRA = 17


def constants(ev: np.ndarray, lo: np.ndarray, hi: np.ndarray, gain: float,
              width: np.ndarray, scale: np.ndarray, f_prev: np.ndarray) -> np.ndarray:
    """The vector ``c`` of one episode (module docstring)."""
    n, nf = lo.shape[0], width.shape[0]
    parts = [("lo", lo), ("hi", hi), ("width", width), ("scale", scale), ("f_prev", f_prev),
             ("f", np.zeros(n)), ("tau", np.zeros(6))]
    c = np.zeros(C_EV + EP_SIZE + sum(p.shape[0] for _, p in parts))
    c[C_N], c[C_NF], c[C_GAIN] = n, nf, gain
    c[C_EV:C_EV + EP_SIZE] = ev
    o = C_EV + EP_SIZE
    for slot, (_, p) in zip(range(C_LO, C_TAU + 1), parts, strict=True):
        c[slot] = o
        c[o:o + p.shape[0]] = p
        o += p.shape[0]
    return c


def addresses(table: np.ndarray, noise: np.ndarray, q_d: np.ndarray, dq_d: np.ndarray,
              B: np.ndarray, c: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The vector ``ix`` of :func:`env_step`; the arrays must outlive its use (the caller
    keeps them) and be C-contiguous float64."""
    for a in (table, noise, q_d, dq_d, B, c, out):
        if a.dtype != np.float64 or not a.flags.c_contiguous:
            raise ValueError("an array of the environment's step is not contiguous float64")
    if q_d.shape != dq_d.shape or q_d.shape[1] != 6 or noise.shape[1] != 6:
        raise ValueError("the reference tables or the noise table have the wrong shape")
    return np.array([table.ctypes.data, table.shape[0], table.shape[1], noise.ctypes.data,
                     noise.shape[0], q_d.ctypes.data, dq_d.ctypes.data, q_d.shape[0],
                     B.ctypes.data, B.shape[1] if B.shape[0] else 0, c.ctypes.data, c.shape[0],
                     out.ctypes.data, out.shape[0]], dtype=np.int64)


#: The plant combination's ``loop_step``: a global each copy of :func:`env_step` replaces
#: (:func:`env_step_for`; this module's own is never called).
loop_step = None


def env_step(mix, warnings, ix, k_start, k0, k_end, observe, action):
    """Steps ``k0 .. k_end - 1`` of the control period that began at step ``k_start``
    with the action ``action`` (n,) mapped onto the command (held since ``k_start``),
    stopping after the first step whose state the run would refuse; then, when
    ``observe``, into ``out`` (``ix``) the observation of the state reached, the reward
    terms of the period and the reward, and that state's true pose and body velocity.

    ``mix`` and ``warnings`` are the compiled loop's (:class:`auv_mj.compiled.stepper.
    LoopKernels`); every other array is reached through its address in ``ix``.

    Returns ``(k, flags, bad)``: the steps done, the flags of the state reached (0 when no
    step was made), and the index of the first action component outside ``[-1, 1]``
    (-1: none; then nothing was done)."""
    c = f64_view(ix[X_C], ix[X_C_N])
    n = int(c[C_N])
    for j in range(n):
        x = action[j]
        if not (-1.0 <= x <= 1.0):  # NaN too
            return k0, 0, j
    mj = f64_view(mix[MJ_SPAN], mix[MJ_SPAN_N])
    pv = f64_view(mix[MJ_PV], mix[MJ_PV_N])
    rows, cols = ix[X_ROWS], ix[X_COLS]
    table = f64_view(ix[X_TABLE], rows * cols).reshape((rows, cols))
    noise = f64_view(ix[X_NOISE], ix[X_NOISE_ROWS] * 6).reshape((ix[X_NOISE_ROWS], 6))
    n_ref = ix[X_REF_ROWS]
    q_d = f64_view(ix[X_QD], n_ref * 6).reshape((n_ref, 6))
    dq_d = f64_view(ix[X_DQD], n_ref * 6).reshape((n_ref, 6))
    nb = ix[X_B_COLS]
    B = f64_view(ix[X_B], 6 * nb).reshape((6 if nb else 0, nb))
    out = f64_view(ix[X_OUT], ix[X_OUT_N])
    o_lo, o_hi, o_f, o_tau = int(c[C_LO]), int(c[C_HI]), int(c[C_F]), int(c[C_TAU])
    tau = c[o_tau:o_tau + 6]
    if k0 == k_start:  # (the same action maps onto the same command in a later call)
        action_command(action, B, c[o_lo:o_lo + n], c[o_hi:o_hi + n], c[C_GAIN],
                       c[o_f:o_f + n], tau)
        for i in range(6):
            pv[PV_TAU + i] = tau[i]
    tel_src = np.zeros(0)
    tel_idx = np.zeros(0, dtype=np.int64)
    flags = 0
    k = k0
    while k < k_end:
        flags = loop_step(mj, mix, pv, table, k, noise, warnings, tel_src, tel_idx)
        k += 1
        if flags:
            break
    if not observe:
        return k, flags, -1
    for i in range(6):
        out[i] = pv[PV_QMEAS + i]
        out[6 + i] = q_d[k, i]
        out[12 + i] = dq_d[k, i]
    for j in range(n):
        out[18 + j] = action[j]
    nf = int(c[C_NF])
    o = mix[MJ_FORCE]
    f = mj[o:o + nf]  # MuJoCo's actuator_force: what each actuator applied in the last step
    dt = pv[PV_DT]
    o_w, o_s, o_p = int(c[C_WIDTH]), int(c[C_SCALE]), int(c[C_FPREV])
    m = 18 + n
    reward_terms(table[k, 0:6], q_d[k], k * dt, (k - k_start) * dt, c[C_EV:C_EV + EP_SIZE], f,
                 c[o_p:o_p + nf], c[o_w:o_w + nf], c[o_s:o_s + nf], out[m:m + 5])
    for i in range(12):
        out[m + 5 + i] = table[k, i]
    return k, flags, -1


@functools.cache
def env_step_for(combination: tuple[bool, bool], step):
    """:func:`env_step` calling ``step``, the ``loop_step`` of the plant combination
    ``combination`` (``(vehicle_terms, moving_water)``, :class:`auv_mj.compiled.variants.
    PlantEntries`), compiled (cached on disk under its own name) when compilation is on;
    the plain function, bound to ``step``, under ``AUV_MJ_NO_JIT=1``."""
    g = dict(env_step.__globals__)
    g["loop_step"] = step
    suffix = "_".join(n for n, on in zip(("vehicle", "water"), combination, strict=True) if on)
    name = f"env_step__{suffix or 'still'}"
    new = types.FunctionType(env_step.__code__, g, name, env_step.__defaults__)
    new.__qualname__, new.__module__, new.__doc__ = name, __name__, env_step.__doc__
    if not isinstance(step, Deferred):
        return new
    kernel = njit(cache=True)(new)
    return kernel.target
