"""Compiled twin of :class:`controllers.observers.HighGainObserver` (its ``update``)."""

from __future__ import annotations

from controllers.compiled.views import matrix, vector
from controllers.jit import njit
from controllers.observers import HighGainObserver
from controllers.state import positions

#: The observer's slots, in the order of a kernel's index.
OBS_SLOTS = HighGainObserver.SLOTS
_S = positions("ObserverSlots", OBS_SLOTS, "obs.")


@njit(cache=True)
def observer_update(x, ix, base, q):
    """HighGainObserver.update: [rho1; rho2] <- Phi rho + Gamma q (exact ZOH); the observer's
    slots start at number ``base``."""
    o = ix[base + _S.x]
    n = q.shape[0]
    X = x[o:o + 3 * n].reshape((3, n))
    aug = matrix(x, ix, base + _S.aug, 2, 3)
    rate = vector(x, ix, base + _S.rate, n)
    inv_o = x[ix[base + _S.inv_o]]
    for j in range(n):
        X[2, j] = q[j]
    for j in range(n):
        r1 = aug[0, 0] * X[0, j] + aug[0, 1] * X[1, j] + aug[0, 2] * X[2, j]
        r2 = aug[1, 0] * X[0, j] + aug[1, 1] * X[1, j] + aug[1, 2] * X[2, j]
        X[0, j] = r1
        X[1, j] = r2
        rate[j] = r2 * inv_o
