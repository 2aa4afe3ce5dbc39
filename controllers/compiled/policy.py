"""Compiled twin of :meth:`controllers.policy.PolicyController.step` (``policy``).

One control step of a learned policy: the observation ``[q_meas, q_d, dq_d, a_prev]``, its
normalisation ``x = (obs - obs_mean) / obs_std`` (0 and 1 when the file has none: both are
exact), the tanh layers ``h_{i+1} = tanh(W_i h_i + b_i)`` and the action map
(:func:`action_command`), all on the controller's flat state (:data:`POLICY_SLOTS`).

The network has a variable number of layers (at most :data:`MAX_LAYERS`): every layer's
weights stand one after the other in the slot ``mlp.weights`` (layer 0 first, each (out, in)
row-major), the biases in ``mlp.biases``, the outputs of every layer in ``mlp.hidden`` (the
last layer's is the action) and the layer sizes ``n_obs, out_0, ..., out_{L-1}`` in the
constants slot ``mlp.c`` (:data:`MLP_CONSTANTS`). Each sum runs ``j`` ascending from 0.0 and
the tanh is the C library's (``math.tanh``), so that the numpy reference
(:meth:`controllers.policy.MLP.act`, through :mod:`controllers.ordered`) computes the same
floats, bit for bit.
"""

from __future__ import annotations

import math

from controllers.compiled.rows import finite_copy
from controllers.compiled.views import matrix, vector
from controllers.jit import njit
from controllers.state import positions

#: The most layers a policy may have (a file with more is refused).
MAX_LAYERS = 32

#: The network's slots (:class:`controllers.policy.MLP`), in kernel order: the first of
#: :data:`POLICY_SLOTS`, so that an index of either serves :func:`mlp_forward`.
MLP_SLOTS = ("mlp.x", "mlp.mean", "mlp.std", "mlp.weights", "mlp.biases", "mlp.hidden", "mlp.c")
#: The entries of ``mlp.c``: the number of layers L, then the L + 1 sizes from ``sizes`` on
#: (the inputs, then every layer's outputs).
MLP_CONSTANTS = positions("MLPConstants", ("n_layers", "sizes"))
#: The controller's own slots: the raw observation, the previous action (the ``action``
#: telemetry), the action map (layout ``B`` (6, n), limits ``lo``/``hi``, the commanded
#: components ``f``), the command ``tau`` and the constants ``policy.c``.
POLICY_OWN = ("obs", "action", "B", "lo", "hi", "f", "tau", "policy.c")
#: policy's slots, in the order of its kernel's index.
POLICY_SLOTS = MLP_SLOTS + POLICY_OWN
#: The entries of ``policy.c``: 1.0 when the action map is the identity (``B`` unused),
#: the actuator gain l.
POLICY_CONSTANTS = positions("PolicyConstants", ("identity", "gain"))

_S = positions("PolicySlots", POLICY_SLOTS)
_MC = MLP_CONSTANTS
_C = POLICY_CONSTANTS


def mlp_constants_size(n_layers: int) -> int:
    """Length of the slot ``mlp.c`` for ``n_layers`` layers."""
    return len(_MC) + int(n_layers)


def mlp_state_size(sizes: list[int]) -> int:
    """Float64 entries of the slots :data:`MLP_SLOTS` of a network of layer sizes ``sizes``
    (the inputs, then every layer's outputs)."""
    n_obs, outs = int(sizes[0]), [int(n) for n in sizes[1:]]
    weights = sum(o * i for i, o in zip(sizes[:-1], outs, strict=True))
    return 3 * n_obs + weights + 2 * sum(outs) + mlp_constants_size(len(outs))


@njit(cache=True)
def action_command(action, B, lo, hi, gain, f, tau):
    """The map of :class:`controllers.policy.ActionMap`: ``f`` (n,) the commanded components
    of ``action`` (n,) and ``tau`` (6,) the loop's command, ``B`` (6, n) the actuator layout
    or an empty (0, 0) array for the identity. One function for the controller, its compiled
    step and the environments' compiled step, so that all compute the same floats."""
    n = action.shape[0]
    for j in range(n):
        x = action[j]
        f[j] = x * hi[j] if x >= 0.0 else (-x) * lo[j]
    if B.shape[0] == 0:
        for i in range(6):
            tau[i] = f[i]
    else:
        for i in range(6):
            s = 0.0
            for j in range(n):
                s += B[i, j] * f[j]
            tau[i] = s
    if gain != 1.0:
        for i in range(6):
            tau[i] = tau[i] / gain


@njit(cache=True, inline="always")
def mlp_forward(x, ix):
    """:meth:`controllers.policy.MLP.act` on the input already in slot ``mlp.x`` (n_obs,):
    normalised in place, then every layer into ``mlp.hidden``. Returns the offset of the
    action (the last layer's outputs) in ``x`` and its length."""
    c = ix[_S.mlp_c]
    n_layers = int(x[c + _MC.n_layers])
    n_in = int(x[c + _MC.sizes])
    h_in, mean, std = ix[_S.mlp_x], ix[_S.mlp_mean], ix[_S.mlp_std]
    for j in range(n_in):
        x[h_in + j] = (x[h_in + j] - x[mean + j]) / x[std + j]
    w, b, h_out = ix[_S.mlp_weights], ix[_S.mlp_biases], ix[_S.mlp_hidden]
    for layer in range(n_layers):
        n_out = int(x[c + _MC.sizes + 1 + layer])
        for i in range(n_out):
            acc = 0.0
            row = w + i * n_in
            for j in range(n_in):
                acc += x[row + j] * x[h_in + j]
            x[h_out + i] = math.tanh(acc + x[b + i])
        w += n_out * n_in
        b += n_out
        h_in = h_out
        h_out += n_out
        n_in = n_out
    return h_in, n_in


@njit(cache=True)
def mlp_act(x, ix, obs, out):
    """MLP.act on its own flat state (``ix`` the index of :data:`MLP_SLOTS`): the action of
    ``obs`` (n_obs,) into ``out`` (n_act,)."""
    xin = ix[_S.mlp_x]
    for j in range(obs.shape[0]):
        x[xin + j] = obs[j]
    a, n = mlp_forward(x, ix)
    for j in range(n):
        out[j] = x[a + j]


@njit(cache=True, inline="always")
def policy_step(x, ix, t, q_meas, q_d, dq_d):
    """PolicyController.step; the command is left in slot ``tau`` (6,), N and N m, body
    frame, the action in slot ``action`` (n_act,)."""
    obs, xin, prev = ix[_S.obs], ix[_S.mlp_x], ix[_S.action]
    n_act = int(x[ix[_S.mlp_c] + _MC.sizes]) - 18
    for i in range(6):
        x[obs + i] = q_meas[i]
        x[obs + 6 + i] = q_d[i]
        x[obs + 12 + i] = dq_d[i]
    for j in range(n_act):
        x[obs + 18 + j] = x[prev + j]
    for j in range(18 + n_act):
        x[xin + j] = x[obs + j]
    a, n = mlp_forward(x, ix)
    for j in range(n):
        x[prev + j] = x[a + j]
    c = vector(x, ix, _S.policy_c, len(_C))
    rows = 0 if c[_C.identity] != 0.0 else 6
    action_command(vector(x, ix, _S.action, n), matrix(x, ix, _S.B, rows, n),
                   vector(x, ix, _S.lo, n), vector(x, ix, _S.hi, n), c[_C.gain], vector(x, ix, _S.f, n),
                   vector(x, ix, _S.tau, 6))


@njit(cache=True, inline="always")
def policy_step_row(x, ix, t, q_meas, q_d, dq_d, ddq_d, k, out):
    """policy_step with the reference at row ``k`` (see :mod:`controllers.compiled.rows`)."""
    policy_step(x, ix, t, q_meas, q_d[k], dq_d[k])
    return finite_copy(vector(x, ix, _S.tau, 6), out)
