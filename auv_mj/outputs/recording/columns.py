"""The columnar transport of a recording: Arrow columns for ``send_columns``, built from numpy.

Columns are built straight from numpy (no archetype validation per block): ``Scalars.columns``
and friends cost ~60 us per call, more than sending the column itself. Descriptors and
datatypes are taken from the archetypes so they match what ``.columns()`` produces.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

from auv_mj.outputs.recording.paths import TIMELINE


def sim_time(t: np.ndarray) -> list[rr.TimeColumn]:
    """The ``sim_time`` index of rows at times ``t`` (s), rounded to the nanosecond."""
    ns = np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype("timedelta64[ns]")
    return [rr.TimeColumn(TIMELINE, duration=ns)]


class Column:
    """A ready component column: what ``send_columns`` reads from an ``rr.ComponentColumn``.

    ``send_columns`` only calls ``component_descriptor()`` and ``as_arrow_array()``.
    """

    __slots__ = ("_array", "_descriptor")

    def __init__(self, descriptor: rr.ComponentDescriptor, array: pa.Array) -> None:
        self._descriptor, self._array = descriptor, array

    def component_descriptor(self) -> rr.ComponentDescriptor:
        return self._descriptor

    def as_arrow_array(self) -> pa.Array:
        return self._array


_OFFSETS: dict[tuple[int, int], pa.Array] = {}


def _offsets(rows: int, width: int) -> pa.Array:
    """Cached int32 list offsets of ``rows`` lists of ``width`` items."""
    key = (rows, width)
    if key not in _OFFSETS:
        if len(_OFFSETS) > 64:
            _OFFSETS.clear()
        _OFFSETS[key] = pa.array(np.arange(0, rows * width + 1, width, dtype=np.int32))
    return _OFFSETS[key]


# the components the per-block columns fill
SCALARS = rr.Scalars.descriptor_scalars()
TRANSLATION = rr.Transform3D.descriptor_translation()
QUATERNION = rr.Transform3D.descriptor_quaternion()
ARROWS = rr.Arrows3D.descriptor_vectors()
_ITEM_TYPES: dict[str, pa.DataType] = {}


def scalars(values: np.ndarray) -> Column:
    """A Scalars column of ``(N,)`` or ``(N, k)`` float64 values: N rows of k scalars."""
    v = np.ascontiguousarray(values, dtype=np.float64)
    rows = v.shape[0]
    width = 1 if v.ndim == 1 else int(np.prod(v.shape[1:]))
    flat = pa.array(v.reshape(-1), type=pa.float64())
    return Column(SCALARS, pa.ListArray.from_arrays(_offsets(rows, width), flat))


def vectors(descriptor: rr.ComponentDescriptor, values: np.ndarray) -> Column:
    """A column of one fixed-size float32 vector per row, ``(N, d)`` (translations etc.)."""
    if descriptor.component not in _ITEM_TYPES:
        probe = {TRANSLATION.component: lambda: rr.Transform3D.columns(translation=[[0, 0, 0]]),
                 QUATERNION.component: lambda: rr.Transform3D.columns(quaternion=[[0, 0, 0, 1]]),
                 ARROWS.component: lambda: rr.Arrows3D.columns(vectors=[[0, 0, 0]])}
        col = next(iter(probe[descriptor.component]()))
        _ITEM_TYPES[descriptor.component] = col.as_arrow_array().type.value_type
    item_type = _ITEM_TYPES[descriptor.component]
    v = np.ascontiguousarray(values, dtype=np.float32)
    flat = pa.array(v.reshape(-1), type=pa.float32())
    arr = pa.FixedSizeListArray.from_arrays(flat, type=item_type)
    return Column(descriptor, pa.ListArray.from_arrays(_offsets(v.shape[0], 1), arr))


class StaticStyles:
    """Static styles (SeriesLines, SeriesPoints) of many entities, sent in one go.

    ``rec.log(path, rr.SeriesLines(...), static=True)`` builds the archetype in Python
    (~0.25 ms each, ~60 per run); here each field is converted once for every entity
    (``Archetype.columns``), split per entity and sent as one static chunk per entity
    (``send_columns`` without an index): the same components in the file.
    """

    def __init__(self, archetype: type) -> None:
        self.archetype = archetype
        self.rows: list[tuple[str, dict[str, list]]] = []

    def add(self, path: str, **fields: Any) -> None:
        """One entity's style; each field a value or a list of values (one per series)."""
        self.rows.append((path, {k: list(v) if isinstance(v, list) else [v]
                                 for k, v in fields.items()}))

    def send(self, rec: rr.RecordingStream) -> None:
        groups: dict[tuple[str, ...], list[tuple[str, dict[str, list]]]] = {}
        for path, fields in self.rows:
            groups.setdefault(tuple(fields), []).append((path, fields))
        for keys, rows in groups.items():
            flat = {k: [v for _, f in rows for v in f[k]] for k in keys}
            if "colors" in flat:
                flat["colors"] = np.asarray(flat["colors"], dtype=np.uint8)
            columns = list(self.archetype.columns(**flat))
            parts = []
            for col in columns:
                key = next(k for k in keys if col.component_descriptor().component.endswith(
                    f":{k}"))
                part = col.partition([len(f[key]) for _, f in rows])
                parts.append((col.component_descriptor(), part.as_arrow_array()))
            for i, (path, _) in enumerate(rows):
                rec.send_columns(path, indexes=[], columns=[
                    Column(desc, arr.slice(i, 1)) for desc, arr in parts])
        self.rows.clear()
