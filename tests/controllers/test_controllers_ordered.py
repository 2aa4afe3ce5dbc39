"""controllers.ordered: sums in the compiled steps' order and the C library's tanh, each
against a plain Python loop of float operations (the compiled kernels' order, written out)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import ordered


def _loop_dot(a, b) -> float:
    acc = 0.0
    for x, y in zip(np.ravel(a).tolist(), np.ravel(b).tolist(), strict=True):
        acc += x * y
    return acc


@pytest.mark.parametrize("seed", range(4))
def test_sums_are_the_loops_to_the_last_bit(seed):
    rng = np.random.default_rng(seed)
    # magnitudes over many decades, so that a reordered sum rounds differently
    a = rng.normal(0.0, 1.0, 31) * 10.0 ** rng.uniform(-8, 8, 31)
    b = rng.normal(0.0, 1.0, 31) * 10.0 ** rng.uniform(-8, 8, 31)
    assert ordered.dot(a, b) == _loop_dot(a, b)
    W = rng.normal(0.0, 1.0, (7, 6)) * 10.0 ** rng.uniform(-6, 6, (7, 6))
    assert ordered.sum_squares(W) == _loop_dot(W, W)  # row-major
    A = rng.normal(0.0, 1.0, (6, 6)) * 10.0 ** rng.uniform(-6, 6, (6, 6))
    x = rng.normal(0.0, 1.0, 6) * 10.0 ** rng.uniform(-6, 6, 6)
    out = np.empty(6)
    ordered.matvec(A, x, out)
    assert out.tolist() == [_loop_dot(A[i], x) for i in range(6)]
    ordered.vecmat(x, A, out)
    assert out.tolist() == [_loop_dot(x, A[:, j]) for j in range(6)]
    wide = np.empty(6)
    ordered.vecmat(W[:, 0], W, wide)
    assert wide.tolist() == [_loop_dot(W[:, 0], W[:, j]) for j in range(6)]


def test_a_sum_of_negative_zeros_is_positive_zero_as_in_the_loop():
    a = np.array([-0.0, -0.0, 0.0])
    b = np.array([1.0, 1.0, -1.0])
    assert math.copysign(1.0, ordered.dot(a, b)) == math.copysign(1.0, _loop_dot(a, b)) == 1.0
    out = np.empty(2)
    ordered.matvec(np.array([[-0.0, -0.0], [1.0, -1.0]]), np.array([1.0, 1.0]), out)
    assert [math.copysign(1.0, v) for v in out] == [1.0, 1.0]
    assert ordered.dot(np.zeros(0), np.zeros(0)) == 0.0


def test_tanh_is_the_c_librarys():
    x = np.random.default_rng(1).normal(0.0, 3.0, 600).reshape(20, 30)
    out = np.empty_like(x)
    ordered.tanh(x, out)
    assert out.tolist() == [[math.tanh(v) for v in row] for row in x.tolist()]
    ordered.tanh(x[0], x[0])  # in place
    assert x[0].tolist() == out[0].tolist()


@pytest.mark.parametrize("name", ["exp", "log", "sin", "cos", "sqrt"])
def test_the_numpy_functions_the_steps_keep_agree_with_the_c_library(name):
    """What controllers.ordered leaves to numpy: its float64 results are the C library's."""
    x = np.abs(np.random.default_rng(2).normal(0.0, 3.0, 4000))
    x[::2] *= -1.0 if name not in ("log", "sqrt") else 1.0
    assert getattr(np, name)(x).tolist() == [getattr(math, name)(v) for v in x.tolist()]
