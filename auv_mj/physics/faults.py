"""Thruster faults: what a failed thruster gives the plant, and what a told allocation knows.

A fault of thruster ``i`` (an actuator of the MJCF) is either an *efficiency* ``e`` in
[0, 1] (its force scaled by ``e``, its limits with it; ``e = 0`` is a dead thruster) or a
*stuck* force ``s`` (N, within its limits) that it gives whatever it is commanded.

The plant side (:class:`ActuatorFaults`) changes MuJoCo's actuator itself, so the Python
plant and its compiled twin (which call the same ``mj_step2`` on the same ``MjModel``)
see the same thruster: the force of a MuJoCo ``<general>`` actuator is
``gain * act + bias0 + bias1 * length + bias2 * velocity`` (``act = ctrl`` without a lag),
so an efficiency is ``gain <- e gain`` and a stuck thruster is ``gain <- 0``, an affine
bias ``bias0 = s``. The command side is untouched: ``d.ctrl = f / gain`` keeps the nominal
gain, so ``thrust_cmd`` stays what was commanded and ``thrust_applied`` (``actuator_force``)
is what the faulty thruster gave.

The allocation side (:func:`faulted_allocation`): an allocation told of the faults
allocates over ``tau = B E f`` with ``E = diag(e)`` and the nominal limits (a thruster of
efficiency ``e`` commanded ``f`` gives ``e f``), a stuck thruster as the column of ``B``
with both limits at ``s`` (the solver then holds it there and the others make up the
rest). Its actuated DOFs are those of ``B E`` (a stuck thruster's column counts as zero:
it cannot be modulated), its per-DOF wrench bounds the linear programmes of
:func:`auv_mj.physics.thrusters.wrench_bounds` over the faulted columns and limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from auv_mj.physics.thrusters import WRENCH_NAMES, ThrusterLayout, actuated_dofs, wrench_bounds


@dataclass(frozen=True)
class Fault:
    """One thruster's fault: ``efficiency`` (0..1) or ``stuck_at`` (N); the other None."""

    index: int
    efficiency: float | None = None
    stuck_at: float | None = None


class ActuatorFaults:
    """Applies faults to a model's actuators and puts them back (the model's nominal
    ``gainprm``, ``biastype``, ``biasprm`` are read when this is made)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._gain = model.actuator_gainprm.copy()
        self._biastype = model.actuator_biastype.copy()
        self._bias = model.actuator_biasprm.copy()

    def apply(self, fault: Fault) -> None:
        """Thruster ``fault.index`` gives ``e gain ctrl`` (efficiency) or ``s`` (stuck) from
        the next ``mj_step2`` on."""
        m, i = self.model, fault.index
        if fault.stuck_at is not None:
            m.actuator_gainprm[i, 0] = 0.0
            m.actuator_biastype[i] = mujoco.mjtBias.mjBIAS_AFFINE
            m.actuator_biasprm[i, :] = 0.0
            m.actuator_biasprm[i, 0] = float(fault.stuck_at)
        else:
            m.actuator_gainprm[i, 0] = self._gain[i, 0] * float(fault.efficiency)
            m.actuator_biastype[i] = self._biastype[i]
            m.actuator_biasprm[i, :] = self._bias[i]

    def restore(self) -> None:
        """Every actuator as it was when this was made."""
        m = self.model
        m.actuator_gainprm[:] = self._gain
        m.actuator_biastype[:] = self._biastype
        m.actuator_biasprm[:] = self._bias


@dataclass(frozen=True)
class FaultedAllocation:
    """What an allocation told of the faults works with.

    Attributes
    ----------
    B : (6, N) columns ``e_k B_k`` (a stuck thruster's column unscaled).
    f_min, f_max : (N,) commanded-thrust limits (a stuck thruster: both ``s``).
    actuated : (6,) bool, the DOFs the faulted layout can still produce alone.
    wrench_min, wrench_max : (6,) per-DOF wrench bounds (N, N m).
    """

    B: np.ndarray
    f_min: np.ndarray
    f_max: np.ndarray
    actuated: np.ndarray
    wrench_min: np.ndarray
    wrench_max: np.ndarray

    @property
    def unactuated_names(self) -> tuple[str, ...]:
        """Names of the wrench components the faulted layout cannot produce alone."""
        return tuple(n for n, a in zip(WRENCH_NAMES, self.actuated, strict=True) if not a)


def faulted_allocation(layout: ThrusterLayout, faults: dict[int, Fault],
                       u_min: np.ndarray | None = None,
                       u_max: np.ndarray | None = None) -> FaultedAllocation:
    """The allocation's view of ``layout`` with the thrusters of ``faults`` (by index) failed.

    For the paper's vehicle (B = I, generalized actuators) there is nothing to reallocate:
    DOF i's bounds ``u_min``, ``u_max`` (the vehicle's, N and N m) scale with the
    efficiency, a stuck one is ``(s, s)`` and no longer actuated.

    Raises
    ------
    auv_mj.physics.thrusters.ThrusterError
        When a bound's linear programme has no solution (the others cannot hold a stuck
        thruster's wrench).
    """
    n = layout.n
    eff = np.ones(n)
    lo, hi = layout.f_min.copy(), layout.f_max.copy()
    movable = np.ones(n)
    for i, f in faults.items():
        if f.stuck_at is not None:
            lo[i] = hi[i] = float(f.stuck_at)
            movable[i] = 0.0
        else:
            eff[i] = float(f.efficiency)
    if layout.identity:
        wl = np.array(layout.f_min if u_min is None else u_min, dtype=float) * eff
        wh = np.array(layout.f_max if u_max is None else u_max, dtype=float) * eff
        stuck = movable == 0.0
        wl[stuck], wh[stuck] = lo[stuck], hi[stuck]
        actuated = (eff * movable) > 0.0
        return FaultedAllocation(layout.B * eff, lo, hi, actuated, wl, wh)
    B = layout.B * eff
    actuated, _ = actuated_dofs(layout.B * (eff * movable))
    wl, wh = wrench_bounds(B, lo, hi, actuated)
    return FaultedAllocation(B, lo, hi, actuated, wl, wh)
