"""The one compilation switch of the project: :func:`enabled` and :func:`njit`.

Every numba kernel (the controllers' compiled steps in :mod:`controllers.compiled`, the
plant's and the loop's in ``auv_mj.compiled``) is decorated with this :func:`njit`, so one
environment variable turns all of them off. ``AUV_MJ_NO_JIT=1`` keeps numba unimported and
every decorated function the plain Python it was written as: the numpy path, the readable
reference the tests compare the compiled code with. Compiled code is cached on disk
(``cache=True``) in a folder keyed by the sources of all compiled code and the libraries'
versions (:mod:`controllers.numba_cache`; under ``NUMBA_CACHE_DIR`` if set), so an edited
callee in another file is never served stale. numba is imported at the first kernel's
first use, not before (:class:`Deferred`).

A scalar helper both paths need (``controllers.kinematics.fill_jacobians``) is written once,
decorated here; the numpy path calls its ``.py_func`` (the plain function, in both modes), the
compiled code the function itself.

It lives in ``controllers`` because controllers may import nothing of ``auv_mj``, while
``auv_mj.compiled`` may import ``controllers``.
"""

from __future__ import annotations

import functools
import os


def enabled() -> bool:
    """True unless ``AUV_MJ_NO_JIT`` is set to something other than ``""`` or ``"0"``."""
    return os.environ.get("AUV_MJ_NO_JIT", "").strip() in ("", "0")


class Deferred:
    """A numba object made on first use: numba is imported then, not when the modules
    holding the kernels are (importing it costs ~0.4 s, which a command that compiles
    nothing, ``auv-mj validate``, does not pay).

    ``Deferred(make)``: :attr:`target` is ``make()``, called once; calling the object calls
    the target, other attributes are the target's. numba itself types a ``Deferred`` found
    as a global of a kernel as its target, so kernels call each other as before (a loop
    calling a kernel from Python every step should call :func:`dispatcher` of it once:
    each call through here costs an extra Python call).
    """

    def __init__(self, make) -> None:
        self._make = make
        self._target = None

    @property
    def target(self):
        """The numba object (numba imported and :func:`when_numba_loads` hooks run first)."""
        if self._target is None:
            _load_numba()
            self._target = self._make()
        return self._target

    def __call__(self, *args, **kwargs):
        return self.target(*args, **kwargs)

    def __getattr__(self, name: str):
        if name.startswith("__") or name in ("_make", "_target"):
            raise AttributeError(name)
        return getattr(self.target, name)


_hooks: list = []
_loaded = False


def when_numba_loads(hook) -> None:
    """Call ``hook()`` once numba is imported, before the first kernel is made (at once if
    it already was): a module defines there what needs numba at its definition
    (intrinsics)."""
    if _loaded:
        hook()
    else:
        _hooks.append(hook)


def _load_numba() -> None:
    global _loaded
    if _loaded:
        return
    import numba  # noqa: F401  (its version, for the cache key, without a metadata scan)

    from controllers.numba_cache import use_keyed_cache

    # before any kernel is made: its cache folder is keyed by every compiled source
    use_keyed_cache()
    from numba.core.registry import cpu_target
    from numba.extending import typeof_impl

    @typeof_impl.register(Deferred)
    def _typeof_deferred(val, c):
        # any global numba resolves (a dispatcher, an intrinsic, numba's own functions)
        return cpu_target.typing_context.resolve_value_type(val.target)

    _loaded = True
    for hook in _hooks:
        hook()
    _hooks.clear()


def dispatcher(kernel):
    """The numba dispatcher behind ``kernel`` (a :class:`Deferred`), or ``kernel`` itself."""
    return kernel.target if isinstance(kernel, Deferred) else kernel


if enabled():

    def njit(*args, **kwargs):
        """``numba.njit``, made on first use (:class:`Deferred`): the decorated object has
        the function's ``py_func``, name and docstring, and ``options`` (the keywords).
        ``njit(signature, ...)``: a signature string, compiled for those types only (numba
        then converts the arguments, literal constants included, instead of compiling one
        specialisation per literal)."""
        signature = args[0] if args and isinstance(args[0], str) else None

        def deferred(f):
            def make():
                import numba

                if signature is not None:
                    return numba.njit(signature, **kwargs)(f)
                return numba.njit(**kwargs)(f)

            d = Deferred(make)
            functools.update_wrapper(d, f)
            d.py_func, d.options = f, dict(kwargs)
            return d

        if args and callable(args[0]):
            return deferred(args[0])
        return deferred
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


__all__ = ["Deferred", "dispatcher", "enabled", "njit", "when_numba_loads"]
