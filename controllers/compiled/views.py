"""A slot of a controller's flat state seen from a kernel, and the steps every law shares
(the 6x6 products, the measured pose with its Jacobians and velocity estimate).

A kernel gets the whole state as the flat float64 array ``x`` of a
:class:`~controllers.state.FlatState` and ``ix``, the offsets of its slots in the order of
the kernel's slot list (:meth:`~controllers.state.FlatState.index`); ``slot`` below is a
position in that list, always taken from :func:`controllers.state.positions`.
"""

from __future__ import annotations

from controllers.jit import njit
from controllers.kinematics import fill_jacobians


# one signature each: the laws take their views with literal sizes (6, (6, 6)), which numba
# would otherwise compile as specialisations of their own (~0.3 s each of a first run)
@njit("float64[::1](float64[::1], int64[::1], int64, int64)", cache=True)
def vector(x, ix, slot, n):
    """The (n,) view of slot number ``slot``."""
    o = ix[slot]
    return x[o:o + n]


@njit("float64[:, ::1](float64[::1], int64[::1], int64, int64, int64)", cache=True)
def matrix(x, ix, slot, rows, cols):
    """The (rows, cols) view of slot number ``slot``."""
    o = ix[slot]
    return x[o:o + rows * cols].reshape((rows, cols))


@njit(cache=True)
def matvec(A, b, out):
    """out = A b for a 6x6 ``A`` (rows summed left to right)."""
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += A[i, j] * b[j]
        out[i] = acc


@njit(cache=True)
def vecmat(b, A, out):
    """out = b^T A = A^T b for a 6x6 ``A``."""
    for j in range(6):
        acc = 0.0
        for i in range(6):
            acc += b[i] * A[i, j]
        out[j] = acc


@njit(cache=True)
def take_pose(q_meas, q, J, J_inv, rate, nu_hat):
    """Every law's first step: ``q <- q_meas``, ``J(q)`` and ``J(q)^-1`` into ``J``, ``J_inv``,
    and the body velocity estimate ``nu_hat = J(q)^-1 rate`` (eq. 10; ``rate`` = the
    observer's NED pose rate rho2 / o)."""
    for i in range(6):
        q[i] = q_meas[i]
    fill_jacobians(q, J, J_inv)
    matvec(J_inv, rate, nu_hat)
