"""High-gain observer of Elhaki & Shojaei (2020), Lemma 1, eqs. (7)-(10).

Per measured channel (six independent copies, one per pose component)::

    o rho1' = rho2                                  # eq. (8)
    o rho2' = -lambda1 rho2 - rho1 + q(t)           # eq. (9)
    nu_hat  = J(q)^-1 rho2 / o                      # eq. (10): rho2/o -> q'

so ``rho1 -> q`` and ``rho2 / o -> q'`` (NED pose rates, m/s and rad/s). The observer is
discretised by an exact zero-order hold on the measurement (docs/paper.md §3 item 4, P24)::

    [rho1; rho2]_{k+1} = Phi [rho1; rho2]_k + Gamma q_k,
    Phi = expm(A dt),  Gamma = A^-1 (Phi - I) B,
    A = [[0, 1/o], [-1/o, -lambda1/o]],  B = [0, 1/o]^T

which is stable for every period ``dt`` (``Phi``'s eigenvalues are ``exp(lambda_i dt)`` with
``Re lambda_i < 0``). ``expm`` of the 2x2 matrix is computed in closed form.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.base import ParameterSpec
from controllers.state import FlatState, detached

#: Default observer gain ``o`` (s), Section 4 of the paper.
DEFAULT_O = 0.02
#: Default observer coefficient ``lambda1`` (dimensionless), Section 4.
DEFAULT_LAMBDA1 = 4.0
#: Observer initialisations: ``paper`` = rho(0) = ones (as printed, causes start-up
#: peaking); ``measurement`` = rho1(0) = first measured pose, rho2(0) = 0.
OBSERVER_INITS = ("paper", "measurement")


def expm_2x2(a: np.ndarray) -> np.ndarray:
    """Matrix exponential of a real 2x2 matrix, closed form (numpy only).

    Uses ``expm(A) = e^s [cosh(d) I + sinh(d)/d (A - s I)]`` with ``s = tr(A)/2`` and
    ``d^2 = s^2 - det(A)``, written as a combination of ``exp`` of the eigenvalues in the
    real-distinct case (no overflow of ``cosh`` for stiff ``A``), with ``cos``/``sin`` in
    the complex case and the Jordan limit when ``d`` vanishes.
    """
    a = np.asarray(a, dtype=float)
    s = 0.5 * (a[0, 0] + a[1, 1])
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    d2 = s * s - det
    eye = np.eye(2)
    n = a - s * eye  # traceless part, n @ n = d2 I
    scale = max(abs(s), math.sqrt(abs(d2)), 1.0)
    if abs(d2) <= 1e-14 * scale * scale:
        return math.exp(s) * (eye + n)
    if d2 > 0:
        d = math.sqrt(d2)
        lam_hi, lam_lo = s + d, s - d
        e_hi, e_lo = math.exp(lam_hi), math.exp(lam_lo)
        # e^s cosh d = (e_hi + e_lo)/2 and e^s sinh(d)/d = (e_hi - e_lo)/(2d)
        return 0.5 * (e_hi + e_lo) * eye + (0.5 * (e_hi - e_lo) / d) * n
    w = math.sqrt(-d2)
    es = math.exp(s)
    return es * (math.cos(w) * eye + (math.sin(w) / w) * n)


def observer_matrices(o: float, lambda1: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time ``A`` (2, 2) and ``B`` (2,) of one observer channel, eqs. (8)-(9)."""
    a = np.array([[0.0, 1.0 / o], [-1.0 / o, -lambda1 / o]])
    b = np.array([0.0, 1.0 / o])
    return a, b


def zoh_matrices(o: float, lambda1: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of one observer channel.

    Parameters
    ----------
    o, lambda1 : float
        Observer gain (s) and coefficient (-), eqs. (8)-(9).
    dt : float
        Sampling period (s), > 0.

    Returns
    -------
    Phi : ndarray (2, 2)
        ``expm(A dt)``.
    Gamma : ndarray (2,)
        ``A^-1 (Phi - I) B`` (``A`` is invertible: ``det A = 1/o^2``).
    """
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    a, b = observer_matrices(o, lambda1)
    phi = expm_2x2(a * dt)
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    a_inv = np.array([[a[1, 1], -a[0, 1]], [-a[1, 0], a[0, 0]]]) / det
    gamma = a_inv @ ((phi - np.eye(2)) @ b)
    return phi, gamma


class HighGainObserver:
    """Six-channel high-gain observer (eqs. 7-10), exact ZOH update, in place.

    Parameters
    ----------
    o : float
        Observer gain ``o`` (s), > 0. Smaller is faster (poles ``∝ 1/o``).
    lambda1 : float
        Coefficient ``lambda1`` (-), > 0; the poles are real for ``lambda1 >= 2``.
    n : int
        Number of channels (6 for the pose).
    state : FlatState, optional
        Where the buffers live (slots ``obs.x``, ``obs.aug``, ``obs.rate``, ``obs.inv_o``),
        so that a compiled controller step can update them; detached by default.

    Attributes
    ----------
    rho1, rho2 : ndarray (n,)
        Observer states; ``rho1`` estimates ``q`` (m, rad), ``rho2 / o`` estimates ``q'``.
    rate : ndarray (n,)
        ``rho2 / o``, the NED pose-rate estimate (m/s, rad/s), refreshed by :meth:`update`
        and :meth:`reset`.
    """

    #: The slots of a :class:`~controllers.state.FlatState` it lives in, in the order its
    #: compiled twin (:func:`controllers.compiled.observers.observer_update`) reads them.
    SLOTS = ("obs.x", "obs.aug", "obs.rate", "obs.inv_o")

    def __init__(self, o: float = DEFAULT_O, lambda1: float = DEFAULT_LAMBDA1, n: int = 6,
                 state: FlatState | None = None):
        if not o > 0 or not lambda1 > 0:
            raise ValueError(f"o and lambda1 must be > 0, got o={o}, lambda1={lambda1}")
        state = state or detached()
        self.o = float(o)
        self.lambda1 = float(lambda1)
        self.n = int(n)
        # rows: rho1, rho2 and the held measurement q (so one 2x3 @ 3xn product updates both)
        self._x = state.take("obs.x", (3, self.n))
        self._x[:2] = 1.0
        self.rho1 = self._x[0]
        self.rho2 = self._x[1]
        self.rate = state.take("obs.rate", self.n)
        np.multiply(self.rho2, 1.0 / self.o, out=self.rate)
        self._inv_o = state.take("obs.inv_o", 1)  # 1/o, for the compiled update
        self._inv_o[0] = 1.0 / self.o
        self._aug = state.take("obs.aug", (2, 3))  # [Phi | Gamma]
        self._next = np.zeros((2, self.n))
        self.dt = 0.0

    def reset(self, dt: float, q0: np.ndarray, init: str = "paper") -> None:
        """Set the period ``dt`` (s) and the initial state.

        ``init="paper"``: ``rho1(0) = rho2(0) = 1`` (printed; start-up peaking intended).
        ``init="measurement"``: ``rho1(0) = q0``, ``rho2(0) = 0``.
        """
        phi, gamma = zoh_matrices(self.o, self.lambda1, dt)
        self.dt = float(dt)
        self._aug[:, :2] = phi
        self._aug[:, 2] = gamma
        if init == "paper":
            self.rho1[:] = 1.0
            self.rho2[:] = 1.0
        elif init == "measurement":
            self.rho1[:] = q0
            self.rho2[:] = 0.0
        else:
            raise ValueError(f"observer init must be one of {OBSERVER_INITS}, got {init!r}")
        np.multiply(self.rho2, 1.0 / self.o, out=self.rate)

    def update(self, q_meas: np.ndarray) -> None:
        """Advance one period with ``q_meas`` (n,) held over it (exact ZOH), in place."""
        self._x[2] = q_meas
        # [rho1; rho2] <- Phi rho + Gamma q, the three terms summed left to right as the
        # compiled update does (a BLAS product would round differently)
        aug, x, nxt = self._aug, self._x, self._next
        np.multiply(aug[:, 0:1], x[0], out=nxt)
        nxt += aug[:, 1:2] * x[1]
        nxt += aug[:, 2:3] * x[2]
        self._x[:2] = nxt
        np.multiply(self.rho2, 1.0 / self.o, out=self.rate)


def observer_parameters(default_init: str = "paper") -> dict[str, ParameterSpec]:
    """Parameter declarations ``o``, ``lambda1``, ``observer_init`` shared by controllers."""
    return {
        "o": ParameterSpec(DEFAULT_O, positive=True, doc="observer gain o (s), eqs. (8)-(9)"),
        "lambda1": ParameterSpec(DEFAULT_LAMBDA1, positive=True, doc="observer lambda1 (-)"),
        "observer_init": ParameterSpec(
            default_init, choices=OBSERVER_INITS, doc="rho(0): 'paper' ones or 'measurement'"
        ),
    }
