"""Writing ``.npz`` files compressed where it pays: deflate for what shrinks, fast for the rest.

``numpy.savez_compressed`` deflates every array at zlib's default level. A closed-loop
run's states, velocities and commands are noisy float64 that deflate to ~91 % of their
size at a cost of ~50 ns per byte (about 3 s of CPU for one 60 s run, more than its loop),
while the smooth or constant columns (time, reference, envelope, flags, network norms)
shrink to 0-75 %. :func:`save_npz` therefore deflates each member (zip method ``ZIP_DEFLATED``, so
every member is a deflate stream) at level 1 when a sample of it shrinks below
:data:`WORTH_IT` of its size, and at level 0 (deflate's stored blocks: no search, no
Huffman coding) otherwise. ``numpy.load`` reads the file exactly as one written by
``numpy.savez_compressed``; only the file is a few percent larger.
"""

from __future__ import annotations

import io
import zipfile
import zlib
from collections.abc import Callable, Mapping
from typing import BinaryIO

import numpy as np

from auv_mj.outputs.background import WorkerThread

__all__ = ["WORTH_IT", "BackgroundWriter", "deflate_level", "save_npz"]

#: A member is deflated at level 1 when a sample deflates to less than this share of its
#: size; otherwise it is written in deflate's stored blocks (level 0).
WORTH_IT = 0.8
#: Bytes sampled (in four slices spread over the member) to decide.
_SAMPLE = 1 << 16


def deflate_level(data: memoryview) -> int:
    """1 if a sample of ``data`` deflates below :data:`WORTH_IT` of its size, else 0."""
    n = len(data)
    if n <= 4 * _SAMPLE:
        sample = bytes(data)
    else:
        step = (n - _SAMPLE) // 3
        sample = b"".join(bytes(data[i * step : i * step + _SAMPLE]) for i in range(4))
    if not sample:
        return 0
    return 1 if len(zlib.compress(sample, 1)) < WORTH_IT * len(sample) else 0


def save_npz(file: str | BinaryIO, arrays: Mapping[str, np.ndarray]) -> None:
    """Write ``arrays`` to ``file`` as an ``.npz`` that ``numpy.load`` reads.

    Same members as ``numpy.savez_compressed(file, **arrays)`` (``<name>.npy``, no
    pickles), each deflated at the level :func:`deflate_level` picks.
    """
    with zipfile.ZipFile(file, mode="w", compression=zipfile.ZIP_DEFLATED,
                         allowZip64=True) as zf:
        for name, value in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(value), allow_pickle=False)
            data = buf.getbuffer()
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o600 << 16
            zf.writestr(info, data, compresslevel=deflate_level(data))
            del data
            buf.close()


class BackgroundWriter:
    """Runs file writes on one worker thread, so the next run steps while this one's
    arrays are deflated (``zlib`` and ``crc32`` release the GIL: on a multi-core machine
    the compression mostly overlaps the next run's loop).

    Every write runs, also after another failed. :meth:`close` waits for every write (also
    through Ctrl-C, so no file is left half written: :attr:`interrupted` tells) and never
    raises; :meth:`raise_error` then raises the first write's exception, if any, as the
    write itself would have.
    """

    def __init__(self) -> None:
        self._worker = WorkerThread("auv-mj-npz")

    @property
    def interrupted(self) -> bool:
        """True when :meth:`close` was interrupted by Ctrl-C (it kept waiting)."""
        return self._worker.interrupted

    def submit(self, fn: Callable[..., object], *args: object) -> None:
        """Call ``fn(*args)`` on the worker (calls run in order)."""
        self._worker.submit(fn, *args, always=True, check=False)

    def close(self) -> None:
        """Wait for every write; idempotent; never raises."""
        self._worker.close()

    def raise_error(self) -> None:
        """Raise the first write's exception (after :meth:`close`)."""
        self._worker.raise_error()
