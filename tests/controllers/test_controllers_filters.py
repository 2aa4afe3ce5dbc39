"""The DSC command filter (eq. 13) and the network's thrust input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.filters import CommandFilter
from controllers.networks import SigmoidNetwork, TauInput


def test_command_filter_starts_at_its_first_input_and_follows_the_exact_step_response():
    f = CommandFilter(0.05)
    f.reset(1e-3)
    x0, x1 = np.arange(6.0), np.full(6, 10.0)
    assert np.array_equal(f.derivative(x0), np.zeros(6))  # z_df(0) = z_d(0)
    f.advance(x0)
    for k in range(1, 200):
        expected = x1 + (x0 - x1) * math.exp(-(k - 1) * 1e-3 / 0.05)
        assert np.allclose(f.z_f, expected, atol=1e-12)
        assert np.allclose(f.derivative(x1), (x1 - expected) / 0.05)
        f.advance(x1)


def test_tau_input_modes_give_the_raw_the_saturated_or_no_command():
    tau = np.array([100.0, -100, 10, -10, 0, 50])
    seen = {}
    for mode in TauInput.MODES:
        t = TauInput(mode)
        t.reset(np.full(6, -80.0), np.full(6, 80.0), gain=2.0)
        t.store(tau)
        seen[mode] = t.value.copy()
    assert np.array_equal(seen["command"], tau)
    assert np.array_equal(seen["applied"], np.clip(2.0 * tau, -80, 80))
    assert np.array_equal(seen["none"], np.zeros(6))
    with pytest.raises(ValueError):
        TauInput("bogus")


def test_network_input_is_bias_then_the_parts_in_order():
    net = SigmoidNetwork()
    parts = [np.full(6, float(i)) for i in range(1, 6)]
    net.load_input(*parts)
    assert np.array_equal(net.x_hat, np.concatenate([[1.0], *parts]))
    with pytest.raises(ValueError):
        net.load_input(np.zeros(6))
