"""The one compilation switch of the project: :func:`enabled` and :func:`njit`.

Every numba kernel (the controllers' compiled steps in :mod:`controllers.compiled`, the
plant's and the loop's in ``auv_mj.compiled``) is decorated with this :func:`njit`, so one
environment variable turns all of them off. ``AUV_MJ_NO_JIT=1`` keeps numba unimported and
every decorated function the plain Python it was written as: the numpy path, the readable
reference the tests compare the compiled code with. Compiled code is cached on disk
(``cache=True``; numba's ``NUMBA_CACHE_DIR`` applies).

A scalar helper both paths need (``controllers.kinematics.fill_jacobians``) is written once,
decorated here; the numpy path calls its ``.py_func`` (the plain function, in both modes), the
compiled code the function itself.

It lives in ``controllers`` because controllers may import nothing of ``auv_mj``, while
``auv_mj.compiled`` may import ``controllers``.
"""

from __future__ import annotations

import os


def enabled() -> bool:
    """True unless ``AUV_MJ_NO_JIT`` is set to something other than ``""`` or ``"0"``."""
    return os.environ.get("AUV_MJ_NO_JIT", "").strip() in ("", "0")


if enabled():
    from numba import njit
else:  # the numpy path: keep every kernel module importable without numba

    def njit(*args, **kwargs):
        """Stand-in for ``numba.njit`` that returns the function unchanged (with
        ``f.py_func = f``, as a numba dispatcher has it)."""

        def plain(f):
            f.py_func = f
            return f

        if args and callable(args[0]):
            return plain(args[0])
        return plain


__all__ = ["enabled", "njit"]
