"""The controllers' compiled (numba) twins: one call per control step.

Each module mirrors, statement for statement, the numpy code of the module of the same name
one level up, which stays the readable reference (``tests/controllers/test_controllers_kernels.py``
compares the two):

* the building blocks: :mod:`.observers` (high-gain observer), :mod:`.filters` (DSC command
  filter), :mod:`.networks` (sigmoid network and its thrust input), :mod:`.performance`
  (prescribed performance);
* the laws, each a ``*_step`` and its ``*_step_row`` entry: :mod:`.elhaki2020` (``ppc_nn``),
  :mod:`.nppofc`, :mod:`.pid`, :mod:`.openloop`, :mod:`.lcppc`, :mod:`.stsmc`, :mod:`.fbl`,
  :mod:`.policy` (a learned policy's MLP and its action map);
* :mod:`.rows` (the row entries' shared tail, :func:`~.rows.row_stepper` and the
  controllers' ``compiled_step``, :class:`~.rows.CompiledRowStep`) and :mod:`.views` (a
  slot's view, the 6x6 products, every law's first step :func:`~.views.take_pose`).

A kernel sees a controller's whole state through two arguments: the flat float64 array ``x``
of its :class:`~controllers.state.FlatState` and ``ix``, the offsets of the slots its
``*_SLOTS`` tuple lists (in that order), so a step costs one compiled call (each extra array
argument would cost ~0.1 µs). No slot is numbered by hand: every number comes from a tuple of
names through :func:`controllers.state.positions` (a law's own slots and constants here, a
building block's from the ``SLOTS`` and ``CONSTANTS`` of its reference class).

Copies between arrays are loops (``for i in range(6): a[i] = b[i]``), never slice
assignments (``a[:] = b``): numba compiles, for the first slice assignment of a process, the
formatting of its shape-mismatch message (string joins and reprs, ~3 s of the first run's
compile time); a test (``tests/compiled/test_compile_cost.py``) keeps kernels free
of them.

``AUV_MJ_NO_JIT=1`` turns compilation off (:mod:`controllers.jit`): numba is not imported,
the controllers run their numpy code, and the functions here stay plain (slow) Python.

This package exports the ``*_step_row`` entries, the ones a loop that holds the reference
as tables calls (:func:`auv_mj.compiled.loop.loop_block`).
"""

from controllers.compiled.elhaki2020 import ppc_nn_step_row
from controllers.compiled.fbl import fbl_step_row
from controllers.compiled.lcppc import lcppc_step_row
from controllers.compiled.nppofc import nppofc_step_row
from controllers.compiled.openloop import openloop_step_row
from controllers.compiled.pid import pid_step_row
from controllers.compiled.policy import policy_step_row
from controllers.compiled.stsmc import stsmc_step_row

__all__ = [
    "fbl_step_row",
    "lcppc_step_row",
    "nppofc_step_row",
    "openloop_step_row",
    "pid_step_row",
    "policy_step_row",
    "ppc_nn_step_row",
    "stsmc_step_row",
]
