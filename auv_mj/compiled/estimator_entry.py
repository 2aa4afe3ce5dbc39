"""The estimator's step (:func:`auv_mj.compiled.estimator.apply`) compiled once, as one C
function the navigation kernels call through its address.

Why: numba links a callee's code into every caller's module and optimises it again there.
The EKF is most of the navigation code, and its callers nest (``_fuse``, ``_late``,
``navigation_measure``): called directly, its code was optimised once per level. Called
through an address (:data:`estimator_entry`, a ``numba.cfunc``, cached on disk; ``apply``
is inlined into it, so it is the only copy) it is compiled once. Same source, no
fast-math: the same float operations as a direct call, to the last bit. The address is an
argument (the navigation block's ``NB.EKF_ENTRY``, written by
:func:`auv_mj.compiled.navigation.navigation_block`), never a constant of compiled code.

``AUV_MJ_NO_JIT=1``: :func:`estimator_call` is the Python ``apply`` itself.
"""

from __future__ import annotations

from auv_mj.compiled import estimator as E
from controllers.jit import enabled

#: What :data:`estimator_entry` returns when the estimator raised (numba's solve on a NaN
#: covariance, where numpy's returns NaN).
FAILED = 1

if enabled():
    from auv_mj.compiled.mujoco_c import carray
    from controllers.jit import Deferred, njit, when_numba_loads

    _MADE: dict = {}

    def estimator_entry_py(e, e_n, t, kind, z, z_n):
        """``apply(e, t, kind, z)`` on the arrays at those addresses; 0, or :data:`FAILED`
        when it raised."""
        try:
            E.apply(carray(e, e_n), t, kind, carray(z, z_n))
        except Exception:  # re-raised by estimator_call
            return FAILED
        return 0

    def _make() -> None:
        """The intrinsic calling the entry, once numba is imported."""
        from llvmlite import ir
        from numba import types
        from numba.extending import intrinsic

        @intrinsic
        def call_entry(typingctx, fn, e, e_n, t, kind, z, z_n):
            """``((int64 (*)(double*, int64, double, int64, double*, int64)) fn)(...)``: the
            addresses, sizes and ``kind`` int64, ``t`` float64."""
            i64 = types.int64
            sig = i64(i64, i64, i64, types.float64, i64, i64, i64)

            def codegen(context, builder, signature, args):
                p, n = ir.IntType(8).as_pointer(), ir.IntType(64)
                fnty = ir.FunctionType(n, [p, n, ir.DoubleType(), n, p, n])
                f = builder.inttoptr(args[0], fnty.as_pointer())
                return builder.call(f, [builder.inttoptr(args[1], p), args[2], args[3], args[4],
                                        builder.inttoptr(args[5], p), args[6]])

            return sig, codegen

        _MADE["call_entry"] = call_entry

    def _compile_entry():
        """The C entry, compiled (or loaded from the disk cache) at its first use only."""
        from numba import cfunc, types

        f64p, i64 = types.CPointer(types.float64), types.int64
        return cfunc(i64(f64p, i64, types.float64, i64, f64p, i64),
                     cache=True)(estimator_entry_py)

    when_numba_loads(_make)
    #: The compiled C entry (``.address``), made and compiled on first use.
    estimator_entry = Deferred(_compile_entry)
    _call_entry = Deferred(lambda: _MADE["call_entry"])

    def entry_address() -> float:
        """The address of :data:`estimator_entry` as a float64 (exact: below 2**53)."""
        address = int(estimator_entry.address)
        if not 0 < address < 2 ** 53:
            raise ValueError(f"estimator entry address {address:#x} is not exact in float64")
        return float(address)

    @njit(cache=True)
    def estimator_call(fn, e, t, kind, z):
        """:func:`auv_mj.compiled.estimator.apply` through the entry at address ``fn``
        (float64, as the navigation block holds it); ``e`` and ``z`` contiguous. Raises
        when the estimator did."""
        if _call_entry(int(fn), e.ctypes.data, e.size, t, kind, z.ctypes.data, z.size) != 0:
            raise FloatingPointError("the estimator failed (a non-finite state)")
else:

    def entry_address() -> float:
        """Without compilation there is no entry (the header slot stays 0)."""
        return 0.0

    def estimator_call(fn, e, t, kind, z) -> None:
        """The Python :func:`auv_mj.compiled.estimator.apply` (``fn`` unused)."""
        E.apply(e, t, kind, z)
