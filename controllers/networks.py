"""Three-layer sigmoid network with projection-type adaptive laws, eqs. (26), (28)-(29).

Structure (docs/paper.md §3 item 8, P8)::

    x_hat = [1, x_1 .. x_Ni]                   in R^(Ni+1)  (bias first)
    s     = F_hat^T x_hat                      in R^Nh      F_hat (Ni+1, Nh)
    sigma = [1, sigmoid(s_1) .. sigmoid(s_Nh)] in R^(Nh+1)  (hidden bias first)
    y     = S_hat^T sigma                      in R^No      S_hat (Nh+1, No)
    sigma' = [0_(Nh,1), diag(sigmoid'(s))]^T   in R^(Nh+1, Nh),  sigmoid' = sigmoid (1 - sigmoid)

Robustifying gain (eq. 26)::

    h_bar = (||sigma' F_hat^T x_hat|| + ||sigma||)^2 + ||x_hat||^2 ||S_hat^T sigma'||_F^2

Weight laws (eqs. 28-29) with the error signal ``z`` (here ``z2_hat``)::

    xi_s = Gamma_s (sigma - sigma' F_hat^T x_hat) z^T - delta_s Gamma_s S_hat
    xi_f = Gamma_f x_hat z^T S_hat^T sigma' - delta_f Gamma_f F_hat
    W_hat' = Proj_W(xi)

``Proj`` is the projection onto the Frobenius ball ``||W||_F <= r`` (docs/paper.md, P10; the gains
are scalar multiples of I, so the projection reduces to removing the outward normal
component on the boundary), followed by the discrete-time safeguard: after the Euler step,
``W <- r W / ||W||_F`` if the step left the ball.

``sigma'`` is never formed as a matrix: only its diagonal ``sigmoid'(s)`` is stored.
"""

from __future__ import annotations

import math

import numpy as np

from controllers import ordered
from controllers.base import ParameterSpec
from controllers.state import FlatState, detached, positions


def sigmoid(s: np.ndarray) -> np.ndarray:
    """Logistic function ``1 / (1 + e^-s)``, overflow-free."""
    s = np.asarray(s, dtype=float)
    return 0.5 * (1.0 + np.tanh(0.5 * s))


def sigmoid_prime(s: np.ndarray) -> np.ndarray:
    """Derivative ``sigmoid(s) (1 - sigmoid(s))``."""
    g = sigmoid(s)
    return g * (1.0 - g)


def project_frobenius(w: np.ndarray, xi: np.ndarray, radius: float) -> np.ndarray:
    """Projection of the update direction ``xi`` for the ball ``||w||_F <= radius``.

    Returns ``xi`` unchanged inside the ball or when ``<w, xi>_F <= 0``; otherwise
    ``xi - (<w, xi>_F / ||w||_F^2) w`` (the outward normal component removed). Works in
    place on ``xi`` and returns it.
    """
    norm2 = float(np.vdot(w, w))
    if norm2 >= radius * radius:
        inner = float(np.vdot(w, xi))
        if inner > 0.0:
            xi -= (inner / norm2) * w
    return xi


def rescale_into_ball(w: np.ndarray, radius: float) -> float:
    """Discrete-time safeguard: scale ``w`` in place back onto the ball if it left it.

    Returns the Frobenius norm of ``w`` after the rescale.
    """
    norm = math.sqrt(ordered.sum_squares(w))  # row-major sum, as the compiled twin
    if norm > radius:
        w *= radius / norm
        return radius
    return norm


class SigmoidNetwork:
    """The paper's NN approximator ``S_hat^T sigma(F_hat^T x_hat)`` with its adaptive laws.

    Parameters
    ----------
    n_inputs : int
        ``Ni`` (30 in the paper), not counting the bias.
    n_hidden : int
        ``Nh`` (5), not counting the hidden bias.
    n_outputs : int
        ``No`` (6).
    Gamma_s, Gamma_f : float
        Adaptation gains (scalar multiples of I), eqs. (28)-(29).
    delta_s, delta_f : float
        Leakage (sigma-modification) constants.
    S_radius, F_radius : float
        Frobenius radii of the constraint balls.
    state : FlatState, optional
        Where the weights and buffers live (slots ``net.*``), so that a compiled controller
        step can update them; detached by default.

    Attributes
    ----------
    x_hat : ndarray (Ni+1,)
        Input buffer; ``x_hat[0] = 1`` is the bias, the caller writes ``x_hat[1:]``.
    S_hat : ndarray (Nh+1, No)
    F_hat : ndarray (Ni+1, Nh)
    s, sigma, dsigma : ndarray
        ``F_hat^T x_hat`` (Nh,), ``sigma`` (Nh+1,), ``sigmoid'(s)`` (Nh,).
    output : ndarray (No,)
        ``S_hat^T sigma`` after :meth:`forward`.
    h_bar : float
        Eq. (26), after :meth:`forward`.
    S_norm, F_norm : float
        Frobenius norms of the weights (after :meth:`reset` / :meth:`update`).
    """

    #: The slots it lives in, in the order its compiled twin
    #: (:mod:`controllers.compiled.networks`) reads them.
    SLOTS = ("net.k", "net.x_hat", "net.S_hat", "net.F_hat", "net.s", "net.sigma", "net.dsigma",
             "net.output", "net.c", "net.ds_s")
    #: The entries of the slot ``net.k``: the constants and the dimensions.
    CONSTANTS = positions("SigmoidNetworkConstants", (
        "Gamma_s", "Gamma_f", "delta_s", "delta_f", "S_radius", "F_radius", "n_inputs",
        "n_hidden", "n_outputs"))
    #: The entries of the slot ``net.c``: what :meth:`forward` and :meth:`update` leave.
    RESULTS = positions("SigmoidNetworkResults", ("h_bar", "S_norm", "F_norm"))

    def __init__(
        self,
        n_inputs: int = 30,
        n_hidden: int = 5,
        n_outputs: int = 6,
        *,
        Gamma_s: float = 1.5,
        Gamma_f: float = 1.0,
        delta_s: float = 0.6,
        delta_f: float = 0.7,
        S_radius: float = 100.0,
        F_radius: float = 10.0,
        state: FlatState | None = None,
    ):
        state = state or detached()
        self.n_inputs, self.n_hidden, self.n_outputs = n_inputs, n_hidden, n_outputs
        self.Gamma_s, self.Gamma_f = float(Gamma_s), float(Gamma_f)
        self.delta_s, self.delta_f = float(delta_s), float(delta_f)
        self.S_radius, self.F_radius = float(S_radius), float(F_radius)
        # the constants and the dimensions, for the compiled step
        self._k = state.take("net.k", len(self.CONSTANTS))
        for name, i in zip(self.CONSTANTS._fields, self.CONSTANTS, strict=True):
            self._k[i] = getattr(self, name)
        self.x_hat = state.take("net.x_hat", n_inputs + 1)
        self.S_hat = state.take("net.S_hat", (n_hidden + 1, n_outputs))
        self.F_hat = state.take("net.F_hat", (n_inputs + 1, n_hidden))
        self.s = state.take("net.s", n_hidden)
        self.sigma = state.take("net.sigma", n_hidden + 1)
        self.dsigma = state.take("net.dsigma", n_hidden)
        self.output = state.take("net.output", n_outputs)
        self._c = state.take("net.c", len(self.RESULTS))
        # work buffers and views (no allocation per step)
        self._g_hidden = self.sigma[1:]
        self._S_hidden = self.S_hat[1:]
        self._dg_col = self.dsigma[:, None]
        self._dS = np.zeros((n_hidden, n_outputs))
        # sigmoid'(s) * s = the nonzero part of sigma' F^T x
        self._ds_s = state.take("net.ds_s", n_hidden)
        self._Sz = np.zeros(n_hidden + 1)
        self._Sz_hidden = self._Sz[1:]
        self._w = np.zeros(n_hidden)
        self._xi_s = np.zeros_like(self.S_hat)
        self._xi_f = np.zeros_like(self.F_hat)
        self._a = np.zeros(n_hidden + 1)
        self._a_hidden = self._a[1:]
        self.reset()

    @property
    def h_bar(self) -> float:
        return float(self._c[self.RESULTS.h_bar])

    @h_bar.setter
    def h_bar(self, value: float) -> None:
        self._c[self.RESULTS.h_bar] = value

    @property
    def S_norm(self) -> float:
        return float(self._c[self.RESULTS.S_norm])

    @S_norm.setter
    def S_norm(self, value: float) -> None:
        self._c[self.RESULTS.S_norm] = value

    @property
    def F_norm(self) -> float:
        return float(self._c[self.RESULTS.F_norm])

    @F_norm.setter
    def F_norm(self, value: float) -> None:
        self._c[self.RESULTS.F_norm] = value

    @staticmethod
    def state_size(n_inputs: int, n_hidden: int, n_outputs: int) -> int:
        """Float64 entries the ``net.*`` slots take in a :class:`FlatState`."""
        return (len(SigmoidNetwork.CONSTANTS) + n_inputs + 1 + (n_hidden + 1) * n_outputs
                + (n_inputs + 1) * n_hidden + 4 * n_hidden + 1 + n_outputs
                + len(SigmoidNetwork.RESULTS))

    @classmethod
    def from_parameters(cls, p: dict, state: FlatState | None = None) -> SigmoidNetwork:
        """The paper's network (30 inputs, ``Nh`` hidden, 6 outputs) from parsed
        :func:`network_parameters` values (both ``ppc_nn`` and ``nppofc`` build it so)."""
        return cls(N_INPUTS, p["Nh"], 6, Gamma_s=p["Gamma_s"], Gamma_f=p["Gamma_f"],
                   delta_s=p["delta_s"], delta_f=p["delta_f"], S_radius=p["S_radius"],
                   F_radius=p["F_radius"], state=state)

    def reset(self) -> None:
        """Zero weights (``S_hat(0) = F_hat(0) = 0``, as printed) and the input buffer."""
        self.S_hat.fill(0.0)
        self.F_hat.fill(0.0)
        self.x_hat.fill(0.0)
        self.x_hat[0] = 1.0
        self.sigma[0] = 1.0
        self.S_norm = self.F_norm = 0.0
        self.forward()

    def load_input(self, *parts: np.ndarray) -> None:
        """Fill ``x_hat = [1, parts...]`` in place (the bias stays first).

        Both of the paper's controllers use ``[1, nu_hat, z_f, z_f', q, tau_{k-1}]``.
        """
        x, i = self.x_hat, 1
        for part in parts:
            j = i + len(part)
            x[i:j] = part
            i = j
        if i != len(x):
            raise ValueError(f"network input has {len(x) - 1} entries, got {i - 1}")

    def forward(self) -> np.ndarray:
        """Evaluate ``s``, ``sigma``, ``sigmoid'``, the output and ``h_bar`` for ``x_hat``."""
        s, g, dg = self.s, self.sigma, self.dsigma
        # sums in the compiled twin's order (controllers.ordered): both agree to the last bit
        ordered.vecmat(self.x_hat, self.F_hat, s)  # F_hat^T x_hat
        gh = self._g_hidden
        np.multiply(s, 0.5, out=gh)
        ordered.tanh(gh, gh)
        gh += 1.0
        gh *= 0.5  # sigmoid(s) = (1 + tanh(s/2)) / 2
        np.subtract(1.0, gh, out=dg)
        dg *= gh  # sigmoid'(s)
        ordered.vecmat(g, self.S_hat, self.output)  # S_hat^T sigma
        # eq. (26). ||sigma' F^T x|| = ||sigmoid'(s) s||;
        # ||S^T sigma'||_F^2 = sum_ij (sigmoid'(s_i) S[1 + i, j])^2
        np.multiply(dg, s, out=self._ds_s)
        n1 = math.sqrt(ordered.sum_squares(self._ds_s))
        n2 = math.sqrt(ordered.sum_squares(g))
        xx = ordered.sum_squares(self.x_hat)
        np.multiply(self._S_hidden, self._dg_col, out=self._dS)
        sf2 = ordered.sum_squares(self._dS)
        n = n1 + n2
        self.h_bar = n * n + xx * sf2
        return self.output

    def update(self, z: np.ndarray, dt: float) -> None:
        """One Euler step of eqs. (28)-(29) with projection, using the last :meth:`forward`.

        The leakage and the projection's normal component are both multiples of the
        weight itself, so each law is applied as ``W <- c W + dt Gamma (outer term)`` with
        a scalar ``c``; ``<W, xi>_F`` comes from small products (``a^T S z``, ``s^T w``)
        instead of a full matrix inner product. Then the post-step rescale.

        Parameters
        ----------
        z : ndarray (No,)
            Error signal (``z2_hat``, m/s and rad/s).
        dt : float
            Step (s).
        """
        S, F = self.S_hat, self.F_hat
        # (S z), from the weights before this step, enters both laws
        ordered.matvec(S, z, self._Sz)
        # eq. (28): xi_s = Gamma_s [a z^T - delta_s S],  a = sigma - sigma' F^T x
        a = self._a
        a[0] = 1.0
        np.subtract(self._g_hidden, self._ds_s, out=self._a_hidden)
        # eq. (29): xi_f = Gamma_f [x w^T - delta_f F],  w_j = (S z)[1 + j] sigmoid'(s_j)
        np.multiply(self._Sz_hidden, self.dsigma, out=self._w)
        c_s = 1.0 - dt * self.Gamma_s * self.delta_s
        s_norm2 = self.S_norm * self.S_norm
        if s_norm2 > 0.0 and s_norm2 >= self.S_radius * self.S_radius:
            inner = self.Gamma_s * (ordered.dot(a, self._Sz) - self.delta_s * s_norm2)
            if inner > 0.0:  # Proj: remove the outward normal component
                c_s -= dt * inner / s_norm2
        c_f = 1.0 - dt * self.Gamma_f * self.delta_f
        f_norm2 = self.F_norm * self.F_norm
        if f_norm2 > 0.0 and f_norm2 >= self.F_radius * self.F_radius:
            inner = self.Gamma_f * (ordered.dot(self.s, self._w) - self.delta_f * f_norm2)
            if inner > 0.0:
                c_f -= dt * inner / f_norm2
        a *= dt * self.Gamma_s
        np.multiply.outer(a, z, out=self._xi_s)
        S *= c_s
        S += self._xi_s
        self._w *= dt * self.Gamma_f
        np.multiply.outer(self.x_hat, self._w, out=self._xi_f)
        F *= c_f
        F += self._xi_f
        self.S_norm = rescale_into_ball(S, self.S_radius)
        self.F_norm = rescale_into_ball(F, self.F_radius)


#: Number of NN inputs of both controllers (nu_hat, z_df, z_df', q_meas, tau: 5 x 6).
N_INPUTS = 30
#: Largest number of hidden units ``Nh`` accepted.
MAX_HIDDEN_UNITS = 1000
#: What the tau slot of the NN input holds: the previous unsaturated command (default,
#: the paper's tau), the previous applied (saturated) command, or zeros ("without
#: saturation compensation", docs/paper.md, P18).
NN_TAU_INPUTS = ("command", "applied", "none")


def network_parameters() -> dict[str, ParameterSpec]:
    """Parameter declarations of the NN shared by ``ppc_nn`` and ``nppofc`` (docs/paper.md §3 item 8)."""
    return {
        # bounded: F_hat (31, Nh) and S_hat (Nh + 1, 6) are allocated and updated per step
        "Nh": ParameterSpec(5, integer=True, positive=True, maximum=MAX_HIDDEN_UNITS,
                            doc="hidden units Nh"),
        "Gamma_s": ParameterSpec(1.5, positive=True, doc="S_hat adaptation gain, eq. (28)"),
        "Gamma_f": ParameterSpec(1.0, positive=True, doc="F_hat adaptation gain, eq. (29)"),
        "delta_s": ParameterSpec(0.6, nonnegative=True, doc="S_hat leakage delta_s"),
        "delta_f": ParameterSpec(0.7, nonnegative=True, doc="F_hat leakage delta_f"),
        "S_radius": ParameterSpec(100.0, positive=True, doc="projection radius ||S_hat||_F"),
        "F_radius": ParameterSpec(10.0, positive=True, doc="projection radius ||F_hat||_F"),
        "nn_tau_input": ParameterSpec(
            "command", choices=NN_TAU_INPUTS, doc="tau slot of x_hat: command/applied/none"
        ),
    }


class TauInput:
    """The thrust entry of the network input: the previous step's command (docs/paper.md, P9).

    ``mode`` is ``"command"`` (the unsaturated ``tau_{k-1}``, as printed), ``"applied"``
    (the saturated ``sat(l tau_{k-1})`` the vehicle received) or ``"none"`` (always zero:
    the network cannot model the saturation, "without compensation" of the paper's Fig. 19).
    """

    MODES = NN_TAU_INPUTS
    #: The slots it lives in, in the order its compiled twin
    #: (:func:`controllers.compiled.networks.tau_input_store`) reads them.
    SLOTS = ("tin.value", "tin.u_min", "tin.u_max", "tin.c")
    #: The entries of the slot ``tin.c``: the index of ``mode`` in :data:`MODES`, the gain l.
    CONSTANTS = positions("TauInputConstants", ("mode", "gain"))

    def __init__(self, mode: str, state: FlatState | None = None) -> None:
        if mode not in self.MODES:
            raise ValueError(f"expected one of {self.MODES}, got {mode!r}")
        state = state or detached()
        self.mode = mode
        self.value = state.take("tin.value", 6)
        self._u_min = state.take("tin.u_min", 6)
        self._u_max = state.take("tin.u_max", 6)
        self._u_min.fill(-np.inf)
        self._u_max.fill(np.inf)
        self._c = state.take("tin.c", len(self.CONSTANTS))
        self._c[self.CONSTANTS.mode] = self.MODES.index(mode)
        self._c[self.CONSTANTS.gain] = 1.0

    @property
    def _gain(self) -> float:
        return float(self._c[self.CONSTANTS.gain])

    def reset(self, u_min: np.ndarray, u_max: np.ndarray, gain: float) -> None:
        """``tau_{-1} = 0``; the actuator limits and gain define ``sat(l tau)``."""
        self._u_min[:] = np.asarray(u_min, dtype=float)
        self._u_max[:] = np.asarray(u_max, dtype=float)
        self._c[self.CONSTANTS.gain] = float(gain)
        self.value.fill(0.0)

    def set_bounds(self, u_min: np.ndarray, u_max: np.ndarray) -> None:
        """New actuator limits of ``sat(l tau)`` from now on (the stored input is kept)."""
        self._u_min[:] = np.asarray(u_min, dtype=float)
        self._u_max[:] = np.asarray(u_max, dtype=float)

    def store(self, tau: np.ndarray) -> None:
        """Remember this step's command for the next step's input."""
        if self.mode == "command":
            self.value[:] = tau
        elif self.mode == "applied":
            np.multiply(tau, self._gain, out=self.value)
            np.clip(self.value, self._u_min, self._u_max, out=self.value)
