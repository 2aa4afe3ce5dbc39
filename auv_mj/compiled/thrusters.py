"""Compiled (numba) thrust allocation: one call per control step.

:func:`allocate` mirrors, statement for statement, :meth:`auv_mj.physics.thrusters.Allocator.allocate`
and its ``_bvls`` (the numpy code stays the readable reference; the tests compare the two).
The pseudo-inverse of every free set is looked up in a table built once by the allocator
(``table[mask]``: rows = the free thrusters in increasing order, zero-padded).

An allocator calls it once it is handed it (:meth:`Allocator.use_kernel`, by
:func:`auv_mj.compiled.accelerate`), passing its own arrays; this module reads none of the
allocator's attributes. ``AUV_MJ_NO_JIT=1`` in the environment turns compilation off (the
allocator is then not handed the solver and runs its numpy code). Compiled code is cached
on disk (``cache=True``).
"""

from __future__ import annotations

import numpy as np

from controllers.jit import njit


@njit(cache=True)
def _step_to_bound(zk, xk, lo_k, hi_k):
    """Fraction in [0, 1] of the step from ``xk`` toward ``zk`` that stays within
    ``[lo_k, hi_k]`` (1 when ``zk`` is inside)."""
    t = np.inf
    if zk < lo_k:
        t = (lo_k - xk) / (zk - xk)
    elif zk > hi_k:
        t = (hi_k - xk) / (zk - xk)
    return min(max(t, 0.0), 1.0)


@njit(cache=True)
def allocate(A, pinv, table, lo, hi, w, tau, b, x, state, z, r, xtol, rtol, a_scale,
             max_iter):  # pragma: no cover - compiled
    """Thrust vector into ``x`` (N,) for ``tau`` (6,), warm-started from ``state``.

    Returns the number of bounded-least-squares iterations, 0 when the minimum-norm
    solution ``pinv @ (w * tau)`` was within the limits. ``b``, ``z``, ``r`` are work
    buffers; the other arguments are :class:`auv_mj.physics.thrusters.Allocator`'s.
    """
    n = x.shape[0]
    for i in range(6):
        b[i] = w[i] * tau[i]
    feasible = True
    for k in range(n):
        s = 0.0
        for i in range(6):
            s += pinv[k, i] * b[i]
        x[k] = s
        if not (s >= lo[k] and s <= hi[k]):
            feasible = False
    if feasible:
        for k in range(n):
            state[k] = 0
        return 0
    bmax = 0.0
    for i in range(6):
        bmax = max(bmax, abs(b[i]))
    wtol = rtol * a_scale * (1.0 + bmax)
    for k in range(n):
        if state[k] < 0:
            x[k] = lo[k]
        elif state[k] > 0:
            x[k] = hi[k]
        else:
            x[k] = min(max(0.0, lo[k]), hi[k])
    just_freed = -1
    it = 0
    while it < max_iter:
        it += 1
        mask = 0
        nf = 0
        for k in range(n):
            if state[k] == 0:
                mask |= 1 << k
                nf += 1
        for i in range(6):
            s = b[i]
            for k in range(n):
                if state[k] != 0:
                    s -= A[i, k] * x[k]
            r[i] = s
        ok = True
        j = 0
        for k in range(n):
            if state[k] == 0:
                s = 0.0
                for i in range(6):
                    s += table[mask, j, i] * r[i]
                z[j] = s
                if not (s >= lo[k] - xtol and s <= hi[k] + xtol):
                    ok = False
                j += 1
        if ok:
            j = 0
            for k in range(n):
                if state[k] == 0:
                    x[k] = min(max(z[j], lo[k]), hi[k])
                    j += 1
            for i in range(6):
                s = b[i]
                for k in range(n):
                    s -= A[i, k] * x[k]
                r[i] = s
            best, jbest = -np.inf, 0
            for k in range(n):
                g = 0.0
                for i in range(6):
                    g += A[i, k] * r[i]
                v = g if state[k] < 0 else (-g if state[k] > 0 else 0.0)
                if v > best:
                    best, jbest = v, k
            if best <= wtol:
                break
            state[jbest] = 0
            just_freed = jbest
            continue
        # step from the feasible x_F toward z until the first free variable hits a bound
        alpha, kmin = np.inf, -1
        j = 0
        for k in range(n):
            if state[k] == 0:
                zk, xk = z[j], x[k]
                t = _step_to_bound(zk, xk, lo[k], hi[k])
                if t < alpha:
                    alpha, kmin = t, k
                j += 1
        if alpha <= 0.0 and kmin == just_freed:
            state[just_freed] = -1 if x[just_freed] <= lo[just_freed] else 1
            break
        j = 0
        for k in range(n):
            if state[k] == 0:
                zk, xk = z[j], x[k]
                t = _step_to_bound(zk, xk, lo[k], hi[k])
                if t <= alpha + 1e-15:
                    if zk < lo[k]:
                        state[k] = -1
                        x[k] = lo[k]
                    else:
                        state[k] = 1
                        x[k] = hi[k]
                else:
                    x[k] = xk + alpha * (zk - xk)
                j += 1
        just_freed = -1
    for k in range(n):
        x[k] = min(max(x[k], lo[k]), hi[k])
    return it
