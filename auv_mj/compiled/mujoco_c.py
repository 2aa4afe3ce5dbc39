"""MuJoCo's C step functions, callable from compiled (numba) code.

A kernel calls ``mj_step1``, ``mj_step2`` and ``mj_factorM`` itself, so that one compiled
call does a whole plant step (:func:`auv_mj.compiled.plant.plant_step`) or a whole loop step
(:func:`auv_mj.compiled.loop.loop_step`) instead of six calls through the Python bindings, each
with its own argument checking and dispatch (0.3-1 µs apiece, as much as MuJoCo's own work).

How: :func:`call_mj` takes the address of a ``void f(const mjModel*, mjData*)`` and the
two struct addresses as int64 and emits an indirect call (a numba intrinsic). The
addresses are *arguments*, never constants of the compiled code: they change with every
process, and numba's on-disk cache (``cache=True``) stays valid because nothing
process-specific is baked in. The function addresses come from the ``libmujoco`` shared
library the ``mujoco`` package ships and its bindings link to; opening it again with
``ctypes`` returns the copy already loaded (the dynamic loader matches the file), so the
functions and the ``MjModel``/``MjData`` the bindings allocated (``._address``) belong to
one and the same library.

Why it is safe for the plants compiled here, and what a MuJoCo error would do:

* The bindings wrap every call to catch ``mju_error`` and raise a Python exception. A call
  from here bypasses that wrapper: an ``mju_error`` would reach MuJoCo's default handler,
  which prints ``ERROR: ...`` and exits the process (status 1) - no exception, no
  recording footer. Warnings are unaffected: ``mj_warning`` counts them in
  ``d.warning`` and prints them exactly as through the bindings (the loop reads the
  counters and stops a run on the fatal ones).
* The compiled plants (:func:`auv_mj.compiled.admission.unsupported_reason`) are one free body whose
  geoms collide with nothing (no contacts, no joint limits, no equality constraints), so
  ``mj_step1``/``mj_step2``/``mj_factorM`` use a fixed amount of MjData's arena, the same
  at every step: the arena overflow, the one ``mju_error`` these functions can raise at
  run time, does not happen once the same computation has been made through the bindings
  (:meth:`auv_mj.physics.plant.Plant.reset` runs ``mj_forward`` through them, which does the work
  of ``mj_step1`` and ``mj_step2`` on the same arena, before any compiled step). This is an
  argument about these models, not a guarantee of MuJoCo's: a plant with contacts or
  constraints stays on the bindings' path (:func:`auv_mj.compiled.admission.unsupported_reason`).
* The callee keeps the GIL (numba's default); MuJoCo's global callbacks (``mjcb_*``), if
  someone installs Python ones, are called as they would be from the bindings.
* The functions' signatures and MjData's layout are those of the MuJoCo release the kernels
  were tested with: under any other minor release every plant stays on the bindings' path
  (:data:`auv_mj.compiled.admission.TESTED_MUJOCO`, which ``pyproject.toml``'s pin matches).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os

import numpy as np

from controllers.jit import enabled

#: The C functions a kernel calls, in the order of :func:`function_addresses`: the step
#: functions, then the pose routines the Python reference calls through the bindings
#: (:meth:`auv_mj.physics.plant.Plant._drift`, :meth:`auv_mj.physics.plant.Plant.truth`), called by the
#: kernels too so that both paths do the same float operations to the last bit.
FUNCTIONS = ("mj_step1", "mj_step2", "mj_factorM", "mju_quat2Mat", "mj_integratePos")


@functools.cache
def _library() -> ctypes.CDLL | None:
    import mujoco

    here = os.path.dirname(mujoco.__file__)
    paths = sorted(glob.glob(os.path.join(here, "libmujoco.so*"))
                   + glob.glob(os.path.join(here, "libmujoco*.dylib")))
    if not paths:
        return None
    try:
        return ctypes.CDLL(paths[-1])
    except OSError:
        return None


def function_addresses() -> np.ndarray | None:
    """(len(FUNCTIONS),) int64 addresses of the C functions, or None when MuJoCo's
    shared library is not where the ``mujoco`` package keeps it."""
    lib = _library()
    if lib is None:
        return None
    return np.array([ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
                     for name in FUNCTIONS], dtype=np.int64)


if enabled():
    from controllers.jit import Deferred, njit, when_numba_loads

    #: the objects :func:`_intrinsics` made
    _MADE: dict = {}

    def _intrinsics() -> None:
        """MuJoCo's calls as numba intrinsics, defined into this module once numba is
        imported (:func:`controllers.jit.when_numba_loads`): importing the kernels' modules
        does not import numba."""
        from llvmlite import ir
        from numba import carray, types
        from numba.extending import intrinsic

        @intrinsic
        def call_mj(typingctx, fn, model, data):
            """``((void (*)(const mjModel*, mjData*)) fn)(model, data)``; all three int64.

            Any ``void f(T*, U*)`` has this signature: ``mju_quat2Mat(res, quat)`` is called
            the same way, with the two arrays' addresses."""
            sig = types.void(types.int64, types.int64, types.int64)

            def codegen(context, builder, signature, args):
                ptr = ir.IntType(8).as_pointer()
                fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr])
                f = builder.inttoptr(args[0], fnty.as_pointer())
                builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
                return context.get_dummy_value()

            return sig, codegen

        @intrinsic
        def call_mj_integrate_pos(typingctx, fn, model, qpos, qvel, dt):
            """``mj_integratePos(model, qpos, qvel, dt)`` at address ``fn``: the addresses
            int64, ``dt`` float64."""
            sig = types.void(types.int64, types.int64, types.int64, types.int64, types.float64)

            def codegen(context, builder, signature, args):
                ptr = ir.IntType(8).as_pointer()
                fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr, ptr, ir.DoubleType()])
                f = builder.inttoptr(args[0], fnty.as_pointer())
                builder.call(f, [builder.inttoptr(a, ptr) for a in args[1:4]] + [args[4]])
                return context.get_dummy_value()

            return sig, codegen

        @intrinsic
        def _f64_pointer(typingctx, address):
            sig = types.CPointer(types.float64)(types.int64)

            def codegen(context, builder, signature, args):
                return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

            return sig, codegen

        made = {"call_mj": call_mj, "call_mj_integrate_pos": call_mj_integrate_pos,
                "_f64_pointer": _f64_pointer, "carray": carray}
        _MADE.update(made)
        globals().update(made)  # f64_view below compiles with the objects themselves

    when_numba_loads(_intrinsics)
    # the names other modules import before numba is loaded (numba types each as the object
    # it stands for)
    call_mj = Deferred(lambda: _MADE["call_mj"])
    call_mj_integrate_pos = Deferred(lambda: _MADE["call_mj_integrate_pos"])
    _f64_pointer = Deferred(lambda: _MADE["_f64_pointer"])
    carray = Deferred(lambda: _MADE["carray"])

    @njit(cache=True)
    def f64_view(address, n):
        """The (n,) float64 array at ``address`` (int64), not owned: its owner must outlive
        the call (one array argument fewer for numba to unbox, ~0.2 µs each)."""
        return carray(_f64_pointer(address), n)
else:  # AUV_MJ_NO_JIT: the same through ctypes (the kernels then run as Python)

    _SIGNATURE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)

    _INTEGRATE_POS = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                      ctypes.c_double)

    def call_mj(fn: int, model: int, data: int) -> None:
        """``((void (*)(const mjModel*, mjData*)) fn)(model, data)``."""
        _SIGNATURE(int(fn))(int(model), int(data))

    def call_mj_integrate_pos(fn: int, model: int, qpos: int, qvel: int, dt: float) -> None:
        """``mj_integratePos(model, qpos, qvel, dt)`` at address ``fn``."""
        _INTEGRATE_POS(int(fn))(int(model), int(qpos), int(qvel), float(dt))

    def f64_view(address: int, n: int) -> np.ndarray:
        """The (n,) float64 array at ``address``, not owned."""
        return np.ctypeslib.as_array((ctypes.c_double * int(n)).from_address(int(address)))
