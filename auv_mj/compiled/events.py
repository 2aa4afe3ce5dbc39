"""The compiled twin's side of the timed events (:mod:`auv_mj.run.events`).

The loop applies an event between two compiled calls (it ends a block there), to the
reference objects and, through the functions here, to the copies the kernels hold:

* :func:`reload_allocation` - a reconfigured :class:`~auv_mj.physics.thrusters.Allocator`
  (a known thruster fault) copied again into the vehicle block ``vb``;
* :func:`refresh_command` - :meth:`Plant.refresh_allocation`: the held command allocated
  again by the new allocation;
* :func:`set_constant_current` - a current step into the water block ``wb``;
* :func:`set_pose_hold` - a pose-sensor dropout starts or ends (``PV.HOLD``).

A thruster's own fault needs nothing here: it changes MuJoCo's actuator
(:class:`auv_mj.physics.faults.ActuatorFaults`), and the twin calls the same ``mj_step2``
on the same model.
"""

from __future__ import annotations

import numpy as np

from auv_mj.compiled import plant as P
from auv_mj.compiled import vehicle as V
from auv_mj.compiled import water as W
from controllers.jit import njit


def reload_allocation(allocator, vb: np.ndarray) -> None:
    """Copy the allocator's arrays, tolerances and (reset) warm start into ``vb`` again,
    through its public seam, as :func:`auv_mj.compiled.vehicle.vehicle_block` first did."""
    c, s = allocator.kernel_constants(), allocator.kernel_state()
    n = int(vb[V.VB.N])
    vb[V.VB.XTOL], vb[V.VB.ASCALE] = c["xtol"], c["a_scale"]
    vb[V.VB.ITER] = s["iterations"]
    values = {V.VB.A: c["A"], V.VB.PINV: c["pinv"], V.VB.TABLE: c["table"], V.VB.LO: c["lo"],
              V.VB.HI: c["hi"], V.VB.F: s["f"], V.VB.STATE: s["active_set"]}
    for slot, value in values.items():
        a = np.asarray(value, dtype=float).ravel()
        o = int(vb[slot])
        if slot in (V.VB.F, V.VB.STATE, V.VB.LO, V.VB.HI):
            assert a.size == n
        vb[o:o + a.size] = a


@njit(cache=True)
def refresh_command(mj, vb):
    """Plant.refresh_allocation: the last allocated command allocated again (nothing before
    the first one)."""
    if vb[V.VB.HAVE_LAST] == 0.0:
        return
    tau = vb[V.VB.LAST_TAU:V.VB.LAST_TAU + 6].copy()
    vb[V.VB.HAVE_LAST] = 0.0
    V.command_thrusters(mj, vb, tau)


def set_constant_current(wb: np.ndarray, vector) -> None:
    """The constant current (NED, m/s) the water block's next sample uses."""
    wb[W.WB.CONST:W.WB.CONST + 3] = vector


def set_pose_hold(pv: np.ndarray, hold: bool) -> None:
    """From the next measurement on, keep (True) or take (False) the pose samples."""
    pv[P.PV.HOLD] = 1.0 if hold else 0.0
