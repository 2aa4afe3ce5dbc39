"""What ``auv-mj plot`` reads, checked before anything is drawn.

A run directory handed to ``plot`` may have been edited, truncated or planted: every file
read lies inside RUN_DIR (a label such as ``../elsewhere/secret`` or an absolute path is
refused, and so is a link leading out), JSON files are regular files within a size bound,
npz members are checked from their headers (shape, type, size) before one byte is
decompressed, so a compression bomb is refused without being expanded, and every value a
figure uses has the type and shape the figure expects. Anything else is a
:class:`PlotError` naming the file and what was expected (exit 2).
"""

from __future__ import annotations

import json
import math
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj import limits

#: Largest summary.json / sweep.json read (a sweep of 100,000 runs is ~200 MB).
MAX_SUMMARY_BYTES = 256 << 20
#: Arrays every run's npz must hold: t (N,), the others (N, 6).
REQUIRED = ("t", "q", "q_ref", "tau_cmd", "u_applied", "nu")
#: Widest array of a run's npz (the controller's telemetry included).
MAX_COLUMNS = 4096
_LABEL_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")
_PERFORMANCE_KEYS = ("eta0", "eta_inf", "rate", "alpha", "beta")


class PlotError(ValueError):
    """The directory does not hold a plottable auv-mj output."""


def inside(run_dir: Path, path: Path) -> Path:
    """``path`` if it resolves (links followed) to a file inside ``run_dir``."""
    resolved = path.resolve()
    if not resolved.is_relative_to(run_dir.resolve()):
        raise PlotError(f"{path}: expected a file inside {run_dir}, but it leads to {resolved}")
    return resolved


def read_json(run_dir: Path, name: str) -> dict[str, Any]:
    """``run_dir/name`` as an auv-mj summary (a mapping with a ``runs`` list of mappings)."""
    path = run_dir / name
    try:
        data = json.loads(limits.read_limited_text(inside(run_dir, path), MAX_SUMMARY_BYTES))
    except (OSError, ValueError, RecursionError) as exc:
        if isinstance(exc, PlotError):
            raise
        raise PlotError(f"{path}: cannot read it as JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("runs"), list):
        raise PlotError(f"{path}: expected an auv-mj summary with a 'runs' list")
    for i, entry in enumerate(data["runs"]):
        if not isinstance(entry, dict) or not isinstance(entry.get("controller"), str):
            raise PlotError(f"{path}: runs.{i}: expected a run entry (a mapping with a "
                            f"'controller' label), got {_short(entry)}")
    return data


def run_file(run_dir: Path, label: str, index: int) -> Path:
    """The npz of the run labelled ``label``: a plain label naming a file inside RUN_DIR."""
    if not _LABEL_RE.fullmatch(label) or len(label) > limits.MAX_LABEL_LENGTH:
        raise PlotError(f"{run_dir / 'summary.json'}: runs.{index}.controller: expected a "
                        f"label of letters, digits, _ . - (it names <label>.npz in {run_dir}), "
                        f"got {_short(label)}")
    path = run_dir / f"{label}.npz"
    if not path.is_file():
        raise PlotError(f"{run_dir}: summary.json lists run {label!r} but {path.name} is "
                        f"missing")
    return inside(run_dir, path)


def load_npz(path: Path) -> dict[str, np.ndarray]:
    """A run's arrays, each member checked from its header before it is read."""
    try:
        with zipfile.ZipFile(path) as zf:
            shapes = {}
            for info in zf.infolist():
                name = info.filename.removesuffix(".npy")
                with zf.open(info) as f:
                    version = np.lib.format.read_magic(f)
                    shape, _, dtype = (np.lib.format.read_array_header_1_0(f) if version == (1, 0)
                                       else np.lib.format.read_array_header_2_0(f))
                _check_member(path, name, shape, dtype, info.file_size)
                shapes[name] = shape
            _check_shapes(path, shapes)
            limits.check_memory(sum(i.file_size for i in zf.infolist()), f"reading {path.name}",
                                hint="free memory or plot a shorter run")
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except PlotError:
        raise
    except Exception as exc:  # noqa: BLE001 -- zipfile, zlib and numpy raise many types
        raise PlotError(f"{path}: cannot read it as an auv-mj npz file "
                        f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})") from None


def _check_member(path: Path, name: str, shape: tuple[int, ...], dtype: np.dtype,
                  stored: int) -> None:
    if dtype.hasobject or dtype.kind not in "fiub":
        raise PlotError(f"{path}: {name}: expected numbers, got dtype {dtype}")
    if len(shape) > 2 or (len(shape) == 2 and shape[1] > MAX_COLUMNS) or (
            shape and shape[0] > limits.MAX_STEPS + 1):
        raise PlotError(f"{path}: {name}: expected at most {limits.MAX_STEPS + 1:,} rows of at "
                        f"most {MAX_COLUMNS} columns, got shape {shape}")
    declared = dtype.itemsize * math.prod(shape)
    if stored > declared + 4096:  # the npy header is < 4 KiB
        raise PlotError(f"{path}: {name}: holds {stored} bytes for an array of {declared}")


def _check_shapes(path: Path, shapes: Mapping[str, tuple[int, ...]]) -> None:
    missing = [k for k in REQUIRED if k not in shapes]
    if missing:
        raise PlotError(f"{path}: missing arrays {', '.join(sorted(missing))}")
    n = shapes["t"][0] if len(shapes["t"]) == 1 else -1
    if n < 2:
        raise PlotError(f"{path}: t: expected a time series of at least 2 rows, got shape "
                        f"{shapes['t']}")
    for k in REQUIRED[1:]:
        if shapes[k] != (n, 6):
            raise PlotError(f"{path}: {k}: expected shape ({n}, 6) (one row per time), got "
                            f"{shapes[k]}")


def finite_list(value: Any, size: int = 6) -> bool:
    """True for a list of ``size`` finite numbers (booleans are not numbers)."""
    return (isinstance(value, list) and len(value) == size
            and all(is_number(v) for v in value))


def is_number(value: Any) -> bool:
    """A finite real number (not a boolean, not a string)."""
    return (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value))


def check_performance(path: Path, performance: Any) -> Mapping[str, Any]:
    """The summary's ``performance``: five lists of 6 finite numbers."""
    if not isinstance(performance, dict) or not all(
            finite_list(performance.get(k)) for k in _PERFORMANCE_KEYS):
        raise PlotError(f"{path}: performance: expected {', '.join(_PERFORMANCE_KEYS)}, each "
                        f"a list of 6 finite numbers, got {_short(performance)}")
    return performance


def check_limits(path: Path, index: int, entry: Mapping[str, Any]) -> None:
    """A run entry's ``limits`` (optional): ``u_min`` and ``u_max``, 6 finite numbers each."""
    lim = entry.get("limits")
    if lim is None:
        return
    if not isinstance(lim, dict) or not all(
            lim.get(k) is None or finite_list(lim.get(k)) for k in ("u_min", "u_max")):
        raise PlotError(f"{path}: runs.{index}.limits: expected u_min and u_max, each a list "
                        f"of 6 finite numbers, got {_short(lim)}")


def metric_value(entry: Mapping[str, Any], dof: str, key: str) -> float | None:
    """``entry.metrics.<dof>.<key>`` if it is a finite number, else None (not plotted)."""
    metrics = entry.get("metrics")
    per_dof = metrics.get(dof) if isinstance(metrics, dict) else None
    value = per_dof.get(key) if isinstance(per_dof, dict) else None
    return float(value) if is_number(value) else None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
