"""One flat float64 array holding a controller's state, carved into named views.

The numpy code of a controller and of its building blocks (observer, network, command
filter, envelope) keeps working on ordinary ``ndarray`` attributes; when they are views of
one flat array, a compiled step (:mod:`controllers._kernels`) can read and write all of it
through a single argument plus an index of offsets, instead of one argument per buffer
(each argument costs a compiled call about 0.1 µs to unbox).
"""

from __future__ import annotations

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
