"""The environments' reward: the league's criterion, per control step.

For the control step that ends at state ``s`` (time ``t = s dt``, a control period ``T_c``
long, the episode ``T`` long), over the actuated DOFs ``i`` (``d`` of them: the standard
BlueROV2's pitch is left out, as in the league) and the ``n`` actuators ``j``::

    e_i  = q_i(t) - q_d,i(t)                        true error (m, rad)
    eta_i(t) = (eta0_i - eta_inf_i) exp(-rate_i t) + eta_inf_i      the prescribed envelope's scale
    A = (1/d) sum_i |e_i| / eta_i(t)                 normalised tracking error (-)
    U = (1/n) sum_j (f_j / f_max,j)^2                effort: applied force over its largest magnitude
    V = (1/n) sum_j |f_j(t) - f_j(t - T_c)| / (hi_j - lo_j) / T_c
                                                      thrust variation: ranges swept per second (1/s)
    X = (1/d) #{i : not (-alpha_i eta_i(t) < e_i < beta_i eta_i(t))}   share of DOFs outside the envelope
    r = -(T_c / T) (w_A A + w_U U + w_V V + w_X X)

``f`` is each actuator's applied force after MuJoCo's saturation and lag (N; N and N m
for the paper's generalized actuators), ``[lo_j, hi_j]`` its limits, ``f_max,j =
max(|lo_j|, |hi_j|)``. The return of a whole episode is minus the time average of the
bracket; with the defaults (``w_A = 1``, ``w_U = 0``, ``w_V = 1 s``, ``w_X = 1``) the
bracket is the league's cost ``A + w_E E + w_X X`` taken at every step instead of over the
run's end (e_f over the last 5 s, TV over the last third, exits over the whole run;
:mod:`auv_mj.studies.criteria`). A step that ends the episode by divergence (termination)
has the reward ``-w_fail`` instead (default 1000). The episode's league criterion itself
is in the last step's ``info["summary"]["criterion"]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields

import numpy as np

from controllers.jit import njit

#: Order of the reward terms in ``info["terms"]``.
TERMS = ("error", "effort", "variation", "exits")

# layout of the reward vector ``ep`` (:func:`reward_vector`)
EP_ETA0, EP_ETA_INF, EP_RATE, EP_ALPHA, EP_BETA, EP_ACTUATED = 0, 6, 12, 18, 24, 30
EP_W = 36  # (4,) weights in TERMS order
EP_INV_T = 40  # 1 / episode duration (1/s)
EP_SIZE = 41


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward's terms (module docstring): ``error`` w_A, ``effort`` w_U,
    ``variation`` w_V (s), ``exits`` w_X, and ``failure`` w_fail, the reward of a step that
    ends the episode by divergence (its negative)."""

    error: float = 1.0
    effort: float = 0.0
    variation: float = 1.0
    exits: float = 1.0
    failure: float = 1000.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise ValueError(f"reward.{f.name}: expected a finite number >= 0, got {v!r}")

    @classmethod
    def of(cls, value: RewardWeights | Mapping[str, float] | None) -> RewardWeights:
        """``value`` as weights: None gives the defaults, a mapping overrides some of them
        (an unknown key is an error naming it and the valid ones)."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if not isinstance(value, Mapping):
            raise ValueError(f"reward: expected a mapping of weights, got {value!r}")
        names = [f.name for f in fields(cls)]
        unknown = sorted(str(k) for k in value if k not in names)
        if unknown:
            raise ValueError(f"reward: unknown weight(s) {', '.join(map(repr, unknown))}; "
                             f"valid: {', '.join(names)}")
        return cls(**{k: (float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
                      for k, v in value.items()})

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def reward_vector(weights: RewardWeights, spec, actuated: np.ndarray, duration: float) -> np.ndarray:
    """The constants of :func:`reward_terms` for one episode (envelope, actuated DOFs,
    weights, 1 / T)."""
    ep = np.zeros(EP_SIZE)
    for slot, values in ((EP_ETA0, spec.eta0), (EP_ETA_INF, spec.eta_inf), (EP_RATE, spec.rate),
                         (EP_ALPHA, spec.alpha), (EP_BETA, spec.beta)):
        ep[slot:slot + 6] = values
    ep[EP_ACTUATED:EP_ACTUATED + 6] = np.asarray(actuated, dtype=bool)
    if not ep[EP_ACTUATED:EP_ACTUATED + 6].any():
        ep[EP_ACTUATED:EP_ACTUATED + 6] = 1.0
    ep[EP_W:EP_W + 4] = weights.error, weights.effort, weights.variation, weights.exits
    ep[EP_INV_T] = 1.0 / duration
    return ep


def actuator_scales(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(hi - lo, max(|lo|, |hi|))`` of each actuator, the normalisers of V and U."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return hi - lo, np.maximum(np.abs(lo), np.abs(hi))


@njit(cache=True)
def reward_terms(q, q_d, t, span, ep, f, f_prev, width, scale, out):
    """The terms ``A, U, V, X`` into ``out[0:4]`` and the reward into ``out[4]`` for the
    state ``q`` (6,) against ``q_d`` (6,) at ``t`` after a control period ``span`` (s) in
    which the applied forces went from ``f_prev`` to ``f`` (n,); ``f_prev`` becomes ``f``."""
    err = 0.0
    exits = 0.0
    d = 0.0
    for i in range(6):
        if ep[EP_ACTUATED + i] != 0.0:
            eta = (ep[EP_ETA0 + i] - ep[EP_ETA_INF + i]) * math.exp(-ep[EP_RATE + i] * t) \
                + ep[EP_ETA_INF + i]
            e = q[i] - q_d[i]
            err += abs(e) / eta
            if not (-ep[EP_ALPHA + i] * eta < e < ep[EP_BETA + i] * eta):
                exits += 1.0
            d += 1.0
    n = f.shape[0]
    effort = 0.0
    variation = 0.0
    for j in range(n):
        r = f[j] / scale[j]
        effort += r * r
        variation += abs(f[j] - f_prev[j]) / width[j]
        f_prev[j] = f[j]
    err /= d
    exits /= d
    effort /= n
    variation /= n * span
    out[0], out[1], out[2], out[3] = err, effort, variation, exits
    out[4] = -(span * ep[EP_INV_T]) * (ep[EP_W] * err + ep[EP_W + 1] * effort
                                       + ep[EP_W + 2] * variation + ep[EP_W + 3] * exits)
