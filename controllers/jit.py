"""The one compilation switch of the project: :func:`enabled` and :func:`njit`.

Every numba kernel (the controllers' compiled steps here, the plant's and the loop's in
``auv_mj.compiled``) is decorated with this :func:`njit`, so one environment variable turns
all of them off. ``AUV_MJ_NO_JIT=1`` keeps numba unimported and every decorated function the
plain Python it was written as: the numpy path, the readable reference the tests compare the
compiled code with. Compiled code is cached on disk (``cache=True``; numba's
``NUMBA_CACHE_DIR`` applies).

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
        """Stand-in for ``numba.njit`` that returns the function unchanged."""
        if args and callable(args[0]):
            return args[0]
        return lambda f: f


__all__ = ["enabled", "njit"]
