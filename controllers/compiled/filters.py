"""Compiled twin of :class:`controllers.filters.CommandFilter` (``derivative``, ``advance``)."""

from __future__ import annotations

from controllers.compiled.views import vector
from controllers.filters import CommandFilter
from controllers.jit import njit
from controllers.state import positions

#: The filter's slots, in the order of a kernel's index.
DSC_SLOTS = CommandFilter.SLOTS
_S = positions("CommandFilterSlots", DSC_SLOTS, "dsc.")
_C = CommandFilter.CONSTANTS


@njit(cache=True)
def dsc_derivative(x, ix, base, z_d):
    """CommandFilter.derivative: z_df' = (z_d - z_df) / tau_b (z_df = z_d on the first call);
    the filter's slots start at number ``base``."""
    z_f = vector(x, ix, base + _S.z_f, 6)
    dz_f = vector(x, ix, base + _S.dz_f, 6)
    c = vector(x, ix, base + _S.c, len(_C))
    if c[_C.first] != 0.0:
        for i in range(6):
            z_f[i] = z_d[i]
        c[_C.first] = 0.0
    for i in range(6):
        dz_f[i] = (z_d[i] - z_f[i]) * c[_C.inv_tau]


@njit(cache=True)
def dsc_advance(x, ix, base, z_d):
    """CommandFilter.advance: z_df <- z_d + (z_df - z_d) exp(-dt / tau_b)."""
    z_f = vector(x, ix, base + _S.z_f, 6)
    decay = x[ix[base + _S.c] + _C.decay]
    for i in range(6):
        z_f[i] = (z_f[i] - z_d[i]) * decay + z_d[i]
