"""Sums and functions evaluated in the order of the compiled steps, so that the numpy
reference and :mod:`controllers.compiled` agree to the last bit.

An elementwise numpy operation rounds each entry once, exactly as the compiled loops do;
what differs are the reductions and one function:

- ``np.dot`` / ``np.vdot`` / ``@`` call BLAS, which blocks and vectorises its sums (and
  may fuse a multiply and an add): a different rounding from the compiled kernels' plain
  loop ``acc = 0.0; acc += a[i] * b[i]`` over ``i`` ascending. Here the products are
  summed with ``np.add.accumulate``, a recurrence ``s[i] = s[i - 1] + p[i]`` that no
  implementation may reorder; ``+ 0.0`` at the end gives the loop's ``+0.0`` where every
  product is ``-0.0``.
- ``np.tanh`` has its own SIMD implementation (AVX2 and up), which differs from the C
  library's ``tanh`` (what ``math.tanh`` and the compiled code call) in the last bit of
  about a quarter of its results; here it is the C library's.

``np.exp``, ``np.log``, ``np.sin``, ``np.cos`` and ``np.sqrt`` agree with the C library on
float64 (checked by ``tests/controllers/test_controllers_ordered.py``).
"""

from __future__ import annotations

import math

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> float:
    """``sum_i a[i] b[i]`` over the flattened (row-major) entries, ``i`` ascending."""
    p = np.multiply(a, b).ravel()
    if p.size == 0:
        return 0.0
    return float(np.add.accumulate(p)[-1]) + 0.0


def sum_squares(w: np.ndarray) -> float:
    """``sum w^2`` over the entries in row-major order (a Frobenius norm squared)."""
    return dot(w, w)


def matvec(A: np.ndarray, b: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out[i] = sum_j A[i, j] b[j]``, ``j`` ascending (``A b``)."""
    products = A * b[None, :]
    np.add(np.add.accumulate(products, axis=1)[:, -1], 0.0, out=out)
    return out


def vecmat(b: np.ndarray, A: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out[j] = sum_i b[i] A[i, j]``, ``i`` ascending (``A^T b``)."""
    products = b[:, None] * A
    np.add(np.add.accumulate(products, axis=0)[-1], 0.0, out=out)
    return out


def residual(b: np.ndarray, A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``b - A x`` (a new array): ``r[i] = b[i] - A[i, 0] x[0] - A[i, 1] x[1] - ...``, the
    products subtracted one by one in column order (as the compiled allocation does)."""
    terms = np.concatenate([np.asarray(b, dtype=float)[:, None], -(A * x[None, :])], axis=1)
    return np.add.accumulate(terms, axis=1)[:, -1].copy()


def tanh(x: np.ndarray, out: np.ndarray) -> np.ndarray:
    """The C library's ``tanh`` of every entry of ``x`` into ``out`` (same shape)."""
    out[...] = np.reshape([math.tanh(v) for v in np.ravel(x).tolist()], np.shape(x))
    return out


__all__ = ["dot", "matvec", "residual", "sum_squares", "tanh", "vecmat"]
