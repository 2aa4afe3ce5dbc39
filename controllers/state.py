"""One flat float64 array holding a controller's state, carved into named views.

The numpy code of a controller and of its building blocks (observer, network, command
filter, envelope) keeps working on ordinary ``ndarray`` attributes; when they are views of
one flat array, a compiled step (:mod:`controllers.compiled`) can read and write all of it
through a single argument plus an index of offsets, instead of one argument per buffer
(each argument costs a compiled call about 0.1 µs to unbox).

A kernel never numbers slots by hand: :func:`positions` turns a tuple of slot names (the
order of the kernel's index, :meth:`FlatState.index`) into their numbers, and the same for
the entries of a small constants vector; :func:`block_start` finds where a building block's
slots begin in a controller's list.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np


class FlatState:
    """Named views into one preallocated float64 array.

    Parameters
    ----------
    capacity : int or None
        Number of float64 entries. ``None`` makes a detached state: :meth:`take` returns
        fresh zero arrays and nothing is indexed (a building block used on its own).

    Notes
    -----
    :meth:`take` is idempotent by name: asking again for a name with the same shape
    returns the same view, zeroed (so an object rebuilt at ``reset`` reuses its slots).
    """

    def __init__(self, capacity: int | None) -> None:
        self.flat = None if capacity is None else np.zeros(int(capacity))
        self._used = 0
        self._slots: dict[str, tuple[int, tuple[int, ...]]] = {}

    def take(self, name: str, shape: int | tuple[int, ...]) -> np.ndarray:
        """A zeroed C-contiguous view of ``shape`` registered under ``name``."""
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        if self.flat is None:
            return np.zeros(shape)
        size = int(np.prod(shape))
        if name in self._slots:
            offset, old = self._slots[name]
            if old != shape:
                raise ValueError(f"state slot {name!r} has shape {old}, asked for {shape}")
        else:
            offset = self._used
            if offset + size > self.flat.size:
                raise ValueError(f"state capacity {self.flat.size} exceeded by slot {name!r}")
            self._used += size
            self._slots[name] = (offset, shape)
        view = self.flat[offset:offset + size].reshape(shape)
        view.fill(0.0)
        return view

    def offset(self, name: str) -> int:
        """Offset (in float64 entries) of the slot ``name`` in :attr:`flat`."""
        return self._slots[name][0]

    def index(self, names: tuple[str, ...]) -> np.ndarray:
        """The offsets of ``names``, in that order, as an int64 array (a kernel's index)."""
        missing = [n for n in names if n not in self._slots]
        if missing:
            raise KeyError(f"state slots not allocated: {', '.join(missing)}")
        return np.array([self._slots[n][0] for n in names], dtype=np.int64)


def detached() -> FlatState:
    """A state whose :meth:`FlatState.take` just allocates (no shared flat array)."""
    return FlatState(None)


def positions(typename: str, names: tuple[str, ...], prefix: str = "") -> Any:
    """The position of every name in ``names``, as the fields of a namedtuple instance.

    A field is named after its entry with ``prefix`` removed and dots made underscores
    (``positions("Obs", ("obs.x", "obs.rate"), "obs.")`` has ``.x == 0``, ``.rate == 1``;
    without the prefix ``.obs_rate == 1``); ``len()`` is the number of names. Compiled code
    reads the fields as constants (numba freezes a global tuple), so ``x[ix[S.tau]]`` costs
    what ``x[ix[9]]`` does, and adding a name renumbers every use.

    Raises
    ------
    ValueError
        If two names give the same field, or a name does not start with ``prefix``.
    """
    fields = []
    for name in names:
        if not name.startswith(prefix):
            raise ValueError(f"{typename}: {name!r} does not start with {prefix!r}")
        fields.append(name[len(prefix):].replace(".", "_"))
    return namedtuple(typename, fields)(*range(len(names)))


def block_start(names: tuple[str, ...], block: tuple[str, ...]) -> int:
    """Number of ``block``'s first slot in ``names``, where the whole block must stand in order.

    Raises
    ------
    ValueError
        If ``block`` is not a contiguous run of ``names``.
    """
    start = names.index(block[0]) if block and block[0] in names else -1
    if start < 0 or names[start:start + len(block)] != block:
        raise ValueError(f"the slots {block} are not one run of {names}")
    return start
