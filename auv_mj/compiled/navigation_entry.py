"""The navigation sensors and the estimator (:func:`auv_mj.compiled.navigation.navigation_measure`)
compiled once, as one C function the loop's kernels call through its address.

Why: numba links a callee's code into every caller's module and optimises it again there
(LLVM inlines it). The navigation and EKF code is large, and the loop's measurement is
copied per plant combination and per controller law (:mod:`auv_mj.compiled.variants`), each
copy a caller: a first run with navigation compiled that code once per copy in the chain
(``_measure``, ``law_block``, ...), ~160 s of CPU. Called through an address the code is
compiled once (:data:`navigation_entry`, a ``numba.cfunc``, cached on disk) and every caller
holds one indirect call, made once per state measured. Same source, no fast-math: the same
float operations as a direct call, to the last bit.

The address is an argument, never a constant of the compiled code (it changes with every
process; numba's disk cache stays valid): :func:`navigation_block` (the loop's) writes it
into the navigation block's header (``NB.ENTRY``).

``AUV_MJ_NO_JIT=1``: :func:`navigation_call` is the Python ``navigation_measure`` itself.
"""

from __future__ import annotations

from auv_mj.compiled import navigation as NV
from controllers.jit import enabled

#: What :func:`navigation_call` returns when the navigation code raised (a NaN state makes
#: numba's ``np.linalg.solve`` raise, where numpy's returns NaN): the measurement is then
#: reported non-finite, as the numpy reference's NaN estimate is.
FAILED = 1

if enabled():
    from auv_mj.compiled.mujoco_c import carray
    from controllers.jit import Deferred, njit, when_numba_loads

    _MADE: dict = {}

    def navigation_entry_py(mj, mj_n, mix, mix_n, pv, pv_n, nb, nb_n, k):
        """``navigation_measure(mj, mix, pv, nb, k)`` on the arrays at those addresses;
        0, or :data:`FAILED` when it raised."""
        try:
            NV.navigation_measure(carray(mj, mj_n), carray(mix, mix_n), carray(pv, pv_n),
                                  carray(nb, nb_n), k)
        except Exception:  # reported as a non-finite measurement
            return FAILED
        return 0

    def _make() -> None:
        """The intrinsic calling the entry, once numba is imported."""
        from llvmlite import ir
        from numba import types
        from numba.extending import intrinsic

        @intrinsic
        def call_entry(typingctx, fn, mj, mj_n, mix, mix_n, pv, pv_n, nb, nb_n, k):
            """``((int64 (*)(double*, int64, int64*, int64, double*, int64, double*, int64,
            int64)) fn)(...)``: the addresses and sizes as int64."""
            sig = types.int64(*([types.int64] * 10))

            def codegen(context, builder, signature, args):
                p, n = ir.IntType(8).as_pointer(), ir.IntType(64)
                fnty = ir.FunctionType(n, [p, n, p, n, p, n, p, n, n])
                f = builder.inttoptr(args[0], fnty.as_pointer())
                rest = [builder.inttoptr(a, p) if i % 2 == 0 else a
                        for i, a in enumerate(args[1:9])]
                return builder.call(f, rest + [args[9]])

            return sig, codegen

        _MADE["call_entry"] = call_entry

    def _compile_entry():
        """The C entry, compiled (or loaded from the disk cache) at its first use only: a run
        without navigation never compiles the navigation code."""
        from numba import cfunc, types

        f64p, i64 = types.CPointer(types.float64), types.int64
        signature = types.int64(f64p, i64, types.CPointer(i64), i64, f64p, i64, f64p, i64, i64)
        return cfunc(signature, cache=True)(navigation_entry_py)

    when_numba_loads(_make)
    #: The compiled C entry (``.address``), made and compiled on first use.
    navigation_entry = Deferred(_compile_entry)
    _call_entry = Deferred(lambda: _MADE["call_entry"])

    def entry_address() -> float:
        """The address of :data:`navigation_entry` as a float64 (exact: below 2**53)."""
        address = int(navigation_entry.address)
        if not 0 < address < 2 ** 53:
            raise ValueError(f"navigation entry address {address:#x} is not exact in float64")
        return float(address)

    @njit(cache=True)
    def navigation_call(mj, mix, pv, nb, k):
        """:func:`auv_mj.compiled.navigation.navigation_measure` through the entry whose
        address is ``nb[NB.ENTRY]``; returns 0 or :data:`FAILED`. The arrays are
        contiguous (``nb`` flat)."""
        fn = int(nb[NV.NB.ENTRY])
        if fn == 0:
            raise ValueError("navigation block without its entry: build it with "
                             "auv_mj.compiled.navigation_entry.navigation_block")
        return _call_entry(fn, mj.ctypes.data, mj.size, mix.ctypes.data,
                           mix.size, pv.ctypes.data, pv.size, nb.ctypes.data, nb.size, k)
else:

    def entry_address() -> float:
        """Without compilation there is no entry (the header slot stays 0)."""
        return 0.0

    def navigation_call(mj, mix, pv, nb, k) -> int:
        """The Python :func:`auv_mj.compiled.navigation.navigation_measure` (errors raise)."""
        NV.navigation_measure(mj, mix, pv, nb, k)
        return 0


def navigation_block(nav, sensordata_offset: int, n_steps: int, dt: float):
    """:func:`auv_mj.compiled.navigation.navigation_block` with the address of the compiled
    entry in its header (``NB.ENTRY``), as :func:`navigation_call` needs it."""
    nb = NV.navigation_block(nav, sensordata_offset, n_steps, dt)
    nb[NV.NB.ENTRY] = entry_address()
    return nb
