"""The compiled entries built per combination: only the controller law and the plant terms a
run uses are compiled.

The generic entries of :mod:`auv_mj.compiled.plant` and :mod:`auv_mj.compiled.loop` branch at
run time on the plant vector (a vehicle block, moving water) and, for
:func:`~auv_mj.compiled.loop.loop_block`, on the controller's id: numba compiles every branch,
so the first run after installing compiled every controller law and every water and vehicle
kernel (~60 s of CPU). Here each entry is a copy of the same function (its code object, so the
same source and the same float operations) whose module globals differ:

* :data:`~auv_mj.compiled.plant.VEHICLE_TERMS` and :data:`~auv_mj.compiled.plant.MOVING_WATER`
  False when the plant has no vehicle block or no moving water, and
  :data:`~auv_mj.compiled.loop.NAVIGATION` False for a run without navigation sensors:
  numba drops a branch on a False global before typing it, so the kernels of those terms
  (the navigation sensors' and the estimator's, :mod:`auv_mj.compiled.navigation`) are
  never compiled;
* the functions a copy calls are the copies of the same combination;
* :func:`law_block` (the loop of :func:`~auv_mj.compiled.loop.loop_block`) calls the one law's
  ``*_step_row`` (the global ``STEP_ROW``) instead of choosing among all of them.

Each copy has a name of its own (``loop_step__still``, ``law_block__ppc_nn__water``), which
names its entry in numba's disk cache (``cache=True``, in the keyed folder of
:mod:`controllers.numba_cache`, which any change of a compiled source replaces). A copy
keeps its kernel's ``njit`` options (``nogil``, ``inline``). The combinations are built on
first use, once per process (:func:`plant_entries`, :func:`block_entry`).
``AUV_MJ_NO_JIT=1``: the plain Python functions, unchanged.
"""

from __future__ import annotations

import functools
import types
from typing import NamedTuple

from auv_mj.compiled import loop as L
from auv_mj.compiled import plant as P
from auv_mj.compiled.loop import loop_step
from controllers import compiled as C
from controllers.jit import Deferred, njit

#: The laws :func:`block_entry` builds a block for: id (``auv_mj.compiled.loop.CTRL_*``) ->
#: (name, ``*_step_row``).
LAWS = {L.CTRL_PPC_NN: ("ppc_nn", C.ppc_nn_step_row), L.CTRL_NPPOFC: ("nppofc", C.nppofc_step_row),
        L.CTRL_PID: ("pid", C.pid_step_row), L.CTRL_OPENLOOP: ("openloop", C.openloop_step_row),
        L.CTRL_LCPPC: ("lcppc", C.lcppc_step_row), L.CTRL_STSMC: ("stsmc", C.stsmc_step_row),
        L.CTRL_FBL: ("fbl", C.fbl_step_row),
        L.CTRL_POLICY: ("policy", C.policy_step_row)}

#: The functions copied per plant combination, callees before callers: (module, name).
_PLANT_CHAIN = ((P, "plant_begin"), (P, "apply_command"), (P, "step1"), (P, "_begin"),
                (P, "plant_begin_step"), (P, "plant_end_step"), (P, "plant_step"),
                (L, "loop_end_record"), (L, "_measure"), (L, "loop_begin_observe"),
                (L, "loop_step"))


class PlantEntries(NamedTuple):
    """The entries of one plant combination (each the function of the same name in
    :mod:`auv_mj.compiled.plant` or :mod:`auv_mj.compiled.loop`, its terms restricted)."""

    plant_begin_step: object
    plant_end_step: object
    plant_step: object
    loop_step: object
    #: ``(vehicle_terms, moving_water)``
    key: tuple[bool, bool]
    #: whether the loop's measurement runs the navigation sensors and the estimator
    navigation: bool = False


def _compiling() -> bool:
    """Whether the kernel modules were imported with compilation on (``AUV_MJ_NO_JIT``
    unset then: their functions are numba's, made on first use)."""
    return isinstance(L.loop_step, Deferred)


def _suffix(vehicle_terms: bool, moving_water: bool, navigation: bool = False) -> str:
    return "_".join(n for n, on in (("vehicle", vehicle_terms), ("water", moving_water),
                                    ("nav", navigation)) if on) or "still"


def _copy(kernel, name: str, overrides: dict):
    """``kernel`` (made by :func:`controllers.jit.njit`) compiled again from its code with its globals
    updated by ``overrides``, as the module-level function ``name``, cached on disk."""
    f = kernel.py_func
    g = dict(f.__globals__)
    g.update(overrides)
    new = types.FunctionType(f.__code__, g, name, f.__defaults__, f.__closure__)
    new.__qualname__, new.__module__, new.__doc__ = name, f.__module__, f.__doc__
    return njit(**{**kernel.options, "cache": True})(new)  # nogil, inline kept


def plant_entries(vehicle_terms: bool, moving_water: bool,
                  navigation: bool = False) -> PlantEntries:
    """:func:`_plant_entries` (one object per combination, however the flags are passed)."""
    return _plant_entries(bool(vehicle_terms), bool(moving_water), bool(navigation))


@functools.cache
def _plant_entries(vehicle_terms: bool, moving_water: bool, navigation: bool) -> PlantEntries:
    """The plant's per-step entries and :func:`~auv_mj.compiled.loop.loop_step` for a plant
    with (or without) a vehicle block and moving water, and a loop with (or without) the
    navigation sensors; with all three, the generic ones."""
    key = (vehicle_terms, moving_water)
    if (vehicle_terms and moving_water and navigation) or not _compiling():
        return PlantEntries(P.plant_begin_step, P.plant_end_step, P.plant_step, L.loop_step, key,
                            navigation)
    suffix = _suffix(vehicle_terms, moving_water, navigation)
    overrides: dict = {"VEHICLE_TERMS": vehicle_terms, "MOVING_WATER": moving_water,
                       "NAVIGATION": navigation}
    for module, name in _PLANT_CHAIN:
        overrides[name] = _copy(getattr(module, name), f"{name}__{suffix}", overrides)
    return PlantEntries(overrides["plant_begin_step"], overrides["plant_end_step"],
                        overrides["plant_step"], overrides["loop_step"], key, navigation)


#: The law :func:`law_block` steps (and ``loop_step`` the step after it): globals that each
#: copy replaces.
STEP_ROW = None


def law_block(x, ix, q_d, dq_d, ddq_d, mj, mix, pv, table, k0, k1, noise, warnings, tel_src,
              tel_idx, flags):
    """:func:`auv_mj.compiled.loop.loop_block` for the one law ``STEP_ROW`` (a global of
    each copy, :func:`block_entry`; this function itself is never called): the same loop,
    the same arguments but the controller's id, the same result ``(k, flags, bad)``."""
    every = int(pv[P.PV.EVERY])
    dt = pv[P.PV.DT]
    q_meas = pv[P.PV.QMEAS:P.PV.QMEAS + 6]
    tau = pv[P.PV.TAU:P.PV.TAU + 6]
    for k in range(k0, k1):
        if flags:
            return k, flags, False
        if k % every == 0:
            if not STEP_ROW(x, ix, k * dt, q_meas, q_d, dq_d, ddq_d, k, tau):
                return k, flags, True
        flags = loop_step(mj, mix, pv, table, k, noise, warnings, tel_src, tel_idx)
    return k1, flags, False


def block_entry(controller: int, vehicle_terms: bool, moving_water: bool,
                navigation: bool = False):
    """:func:`_block_entry` (one kernel per combination, however the flags are passed)."""
    return _block_entry(int(controller), bool(vehicle_terms), bool(moving_water),
                        bool(navigation))


@functools.cache
def _block_entry(controller: int, vehicle_terms: bool, moving_water: bool, navigation: bool):
    """The block kernel of the built-in law ``controller`` (``CTRL_*``) for that plant
    combination: ``f(x, ix, q_d, dq_d, ddq_d, mj, mix, pv, table, k0, k1, noise, warnings,
    tel_src, tel_idx, flags) -> (k, flags, bad)``, i.e. ``loop_block`` without its first
    argument. Without compilation (``AUV_MJ_NO_JIT=1``) the generic ``loop_block``, bound."""
    if not _compiling():
        return functools.partial(L.loop_block, controller)
    law, step_row = LAWS[controller]
    entries = plant_entries(vehicle_terms, moving_water, navigation)
    name = f"law_block__{law}__{_suffix(vehicle_terms, moving_water, navigation)}"
    # nogil as loop_block: a recording sends the previous block meanwhile
    g = dict(law_block.__globals__)
    g.update(STEP_ROW=step_row, loop_step=entries.loop_step)
    new = types.FunctionType(law_block.__code__, g, name)
    new.__qualname__, new.__module__, new.__doc__ = name, __name__, law_block.__doc__
    return njit(cache=True, nogil=True)(new)
