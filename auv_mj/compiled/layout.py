"""Slot layouts of the kernels' flat float64 vectors, generated from name tuples.

A kernel reaches its constants and state through one flat vector (the plant vector ``pv``,
the vehicle block ``vb``, the water block ``wb``, MjData's offsets ``mix``...) at named
offsets. :func:`layout` turns the declaration ``(("MA", 3), ("DAMP", 6), "DT", ...)`` (a
bare name is one slot) into those offsets and the total, so that no offset is numbered by
hand and inserting a slot moves every later one::

    PV = layout("PV", ("MA", 3), ("DAMP", 6), "DT")
    PV.MA, PV.DAMP, PV.DT, PV.SIZE  # 0, 3, 9, 10

The result is a named tuple of ints: numba freezes a global tuple into the compiled code,
so ``pv[PV.DT]`` costs what ``pv[9]`` does, and the Python path reads the same numbers.
A trailing slot of size 0 names where a variable-length part begins (``SIZE`` too).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

Field = str | tuple[str, int]


def layout(name: str, *fields: Field) -> Any:
    """Offsets of consecutive slots ``fields`` (``name`` or ``(name, size)``) and ``SIZE``.

    Returns a named tuple (type ``name``) whose fields are the slots' offsets, in the
    order declared, followed by ``SIZE``, the total number of slots.
    """
    names: list[str] = []
    offsets: list[int] = []
    total = 0
    for field in fields:
        slot, size = (field, 1) if isinstance(field, str) else field
        if size < 0 or slot in names or slot == "SIZE":
            raise ValueError(f"layout {name}: bad slot {field!r}")
        names.append(slot)
        offsets.append(total)
        total += int(size)
    return namedtuple(name, [*names, "SIZE"])(*offsets, total)


def sizes(table: Any) -> dict[str, int]:
    """The size of each slot of a :func:`layout` (the distance to the next offset)."""
    values = list(table)
    return {f: values[i + 1] - values[i] for i, f in enumerate(table._fields[:-1])}
