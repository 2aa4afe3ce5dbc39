"""Input limits: the bounds every scenario, override and output path is held to.

One job: refuse, before the first file is written, anything that could only fail later
(an overflow, an allocation that cannot succeed, a path outside the output folder, a
YAML document that expands without bound). Every other module imports its limits from
here, so that one table (``docs/input-limits.md``) documents them all:

===========================  ===========================================================
scenario file                a regular file of at most :data:`MAX_SCENARIO_BYTES` bytes
YAML nesting                 at most :data:`MAX_YAML_DEPTH` levels (aliases expanded)
YAML expansion               at most :data:`MAX_YAML_NODES` nodes with aliases expanded;
                             no alias inside the node it names (recursive documents)
physics steps per run        ``duration / dt`` at most :data:`MAX_STEPS`
frequencies (rad/s)          ``|w| <= pi / dt`` (the Nyquist frequency of the physics step)
memory of one run            its preallocated arrays must fit in the available memory
labels                       at most :data:`MAX_LABEL_LENGTH` characters, not reserved
===========================  ===========================================================

The helpers raise ``ValueError`` (or :class:`YAMLLimitError`, a ``yaml.YAMLError``) with
the message to show; callers turn it into a ``ScenarioError`` naming the dotted key.
Sizes are computed with Python integers, which cannot overflow.
"""

from __future__ import annotations

import math
import os
import re
import stat
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

#: Largest scenario file read (bytes). Shipped scenarios are ~2 KB.
MAX_SCENARIO_BYTES = 1 << 20
#: Largest vehicle (MJCF) file read (bytes). The shipped one is ~5 KB.
MAX_MODEL_BYTES = 16 << 20
#: Deepest nesting of a YAML document (sequences and mappings, aliases expanded).
MAX_YAML_DEPTH = 40
#: Most nodes of a YAML document once every alias is expanded ("billion laughs").
MAX_YAML_NODES = 100_000
#: Most physics steps of one run (10^7: about 2.8 h at dt = 1 ms).
MAX_STEPS = 10_000_000
#: Longest controller label (it names files ``<label>.npz``, ``<label>.rrd``).
MAX_LABEL_LENGTH = 64
#: Labels that name something else in the outputs: ``comparison.rrd`` and Rerun's
#: ``/world`` root.
RESERVED_LABELS = frozenset({"comparison", "world"})
#: Longest scenario ``name`` (it names the default output folder).
MAX_NAME_LENGTH = 100
#: Most runs of one sweep (points x controllers).
MAX_SWEEP_RUNS = 100_000
#: Bytes of one float64.
FLOAT_BYTES = 8


# ---------------------------------------------------------------------------------------
# Files and YAML


class YAMLLimitError(yaml.YAMLError):
    """A YAML document exceeds a limit (depth, expansion, recursion)."""

    def __init__(self, problem: str, mark: Any = None) -> None:
        super().__init__(problem)
        self.problem = problem
        self.problem_mark = mark


def read_limited_text(path: Path, limit: int = MAX_SCENARIO_BYTES) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes.

    Refuses devices, FIFOs and directories without reading them (``/dev/zero`` would never
    end, a FIFO would block). Raises ``FileNotFoundError``, ``OSError`` (with a message),
    ``UnicodeDecodeError`` or ``ValueError`` (too large, not a regular file, NUL in the path).
    """
    if "\x00" in str(path):
        raise ValueError("the path contains a NUL byte")
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise ValueError("expected a regular file (not a directory, device or FIFO)")
    if st.st_size > limit:
        raise ValueError(f"expected at most {limit} bytes, the file has {st.st_size}")
    # O_NONBLOCK: should the file be swapped for a FIFO after the stat, open does not hang
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"expected at most {limit} bytes")
    return data.decode("utf-8")


class LimitedSafeLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses deep, recursive or exponentially aliased documents.

    Depth is counted while composing (the composer recurses, so 3,000 nested ``[`` would
    otherwise end in a RecursionError); an alias naming one of its own enclosing nodes is
    refused (a recursive structure); after composing, the size and depth of the document
    with every alias expanded are bounded (:data:`MAX_YAML_NODES`, :data:`MAX_YAML_DEPTH`).
    """

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0
        self._open_anchors: list[str] = []

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            if event.anchor in self._open_anchors:
                raise YAMLLimitError(
                    f"alias *{event.anchor} refers to a node that contains it "
                    "(a recursive document)", event.start_mark)
            return super().compose_node(parent, index)
        event = self.peek_event()
        self._depth += 1
        if self._depth > MAX_YAML_DEPTH:
            raise YAMLLimitError(
                f"nested deeper than {MAX_YAML_DEPTH} levels", event.start_mark)
        anchor = getattr(event, "anchor", None)
        if anchor is not None:
            self._open_anchors.append(anchor)
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1
            if anchor is not None:
                self._open_anchors.pop()

    def get_single_node(self) -> Any:
        node = super().get_single_node()
        if node is not None:
            check_expansion(node)
        return node


def check_expansion(root: yaml.Node) -> None:
    """Bound the node count and depth of a composed document with its aliases expanded.

    Iterative (no recursion) and memoised per node, so a "billion laughs" document is
    measured in time linear in its text.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if key in size and not done:
            continue
        children = _children(node)
        if not done:
            stack.append((node, True))
            stack.extend((c, False) for c in children if id(c) not in size)
            continue
        size[key] = 1 + sum(size[id(c)] for c in children)
        depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
        if size[key] > MAX_YAML_NODES:
            raise YAMLLimitError(
                f"expands to more than {MAX_YAML_NODES} nodes (aliases expanded)",
                node.start_mark)
        if depth[key] > MAX_YAML_DEPTH:
            raise YAMLLimitError(
                f"nested deeper than {MAX_YAML_DEPTH} levels (aliases expanded)",
                node.start_mark)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def load_yaml(text: str) -> Any:
    """``yaml.safe_load`` under the limits of :class:`LimitedSafeLoader`.

    Raises ``yaml.YAMLError`` for a syntax error or a limit; ``ValueError`` from the
    constructor (an integer of more than 4300 digits) is re-raised as a ``yaml.YAMLError``.
    """
    try:
        return yaml.load(text, Loader=LimitedSafeLoader)  # noqa: S506 (a SafeLoader)
    except (ValueError, OverflowError, RecursionError) as exc:
        raise YAMLLimitError(f"cannot read a value: {exc}") from None


# ---------------------------------------------------------------------------------------
# Numbers


def finite(value: float, what: str = "value") -> float:
    """``value`` if it is finite, else ``ValueError`` (e.g. after a unit conversion)."""
    if not math.isfinite(value):
        raise ValueError(f"expected a finite {what}, got {value!r}")
    return value


def check_steps(duration: float, dt: float, what: str = "duration / dt") -> int:
    """``ceil(duration / dt)`` as an int, refused above :data:`MAX_STEPS` (or non-finite)."""
    ratio = duration / dt if dt > 0 else math.inf
    if not ratio <= MAX_STEPS:
        raise ValueError(
            f"expected at most {MAX_STEPS:,} physics steps per run, got {what} = {ratio:.6g}")
    return math.ceil(ratio)


def nyquist(dt: float) -> float:
    """The highest angular frequency ``pi / dt`` (rad/s) a step ``dt`` (s) can represent."""
    return math.pi / dt


def check_frequency(omega: float, dt: float) -> None:
    """``|omega| <= pi / dt``: beyond it the signal aliases, and ``omega t`` may overflow."""
    if not abs(omega) <= nyquist(dt):
        raise ValueError(
            f"expected an angular frequency |w| <= pi / dt = {nyquist(dt):.6g} rad/s (the "
            f"Nyquist frequency of simulation.dt = {dt:g} s), got {omega:.6g} rad/s")


def hold_steps(rate_hz: float, dt: float, n_steps: int) -> int:
    """Physics steps a sample taken at ``rate_hz`` is held for: ``round(1 / (rate dt))``.

    At least 1, at most ``n_steps + 1`` (a rate so low that one sample lasts the run);
    never overflows (``1e-320`` Hz is one sample for the whole run).
    """
    steps_per_sample = 1.0 / (rate_hz * dt) if rate_hz * dt > 0 else math.inf
    if not steps_per_sample <= n_steps + 1:
        return n_steps + 1
    return max(1, round(steps_per_sample))


# ---------------------------------------------------------------------------------------
# Labels and paths

_SAFE_STEM_RE = re.compile(r"[^A-Za-z0-9_.\-]+")


def check_label(label: str) -> None:
    """A controller label must be short and not reserved (the file-name rule is the loader's)."""
    if len(label) > MAX_LABEL_LENGTH:
        raise ValueError(
            f"expected a label of at most {MAX_LABEL_LENGTH} characters (it names output "
            f"files), got {len(label)}")
    if label.lower() in RESERVED_LABELS:
        what = {"comparison": "the file comparison.rrd",
                "world": "the 3-D root /world of the recordings"}[label.lower()]
        raise ValueError(f"label {label!r} is reserved (it names {what}); expected another label")


def check_text(value: str, what: str = "text", max_length: int | None = None) -> str:
    """Refuse control characters (NUL, newline, ...) and, if given, overlong text."""
    bad = [c for c in value if ord(c) < 32 or ord(c) == 127]
    if bad:
        raise ValueError(f"expected a {what} without control characters, got {value!r}")
    if max_length is not None and len(value) > max_length:
        raise ValueError(f"expected a {what} of at most {max_length} characters, "
                         f"got {len(value)}")
    return value


def safe_file_stem(name: str, default: str = "scenario", max_length: int = MAX_NAME_LENGTH) -> str:
    """``name`` as one path component: runs of other characters than letters, digits,
    ``_ . -`` become ``_``, no leading ``.`` or ``-`` (so never ``..``), at most
    ``max_length`` characters; ``default`` when nothing is left.

    >>> safe_file_stem("../../escaped")
    'escaped'
    """
    stem = _SAFE_STEM_RE.sub("_", name).lstrip(".-_")[:max_length]
    return stem or default


def check_output_folders(out: Path, names: Iterable[str]) -> None:
    """Every folder about to be made in ``out`` must be absent or a directory (not a file,
    nor a link: what is written there must stay inside ``out``)."""
    for name in names:
        p = out / name
        if p.is_symlink() or (p.exists() and not p.is_dir()):
            raise ValueError(f"cannot write into {p}: it exists and is not a directory")


def check_output_dir(out: Path) -> None:
    """``--out`` must be a non-empty path without NUL, not an existing non-directory."""
    text = str(out)
    if text == "" or text.strip() == "":
        raise ValueError("expected a directory path, got an empty string")
    if "\x00" in text:
        raise ValueError(f"expected a directory path without NUL bytes, got {text!r}")
    if out.exists() and not out.is_dir():
        raise ValueError(f"expected a directory, but {out} is an existing file")
    for parent in out.parents:  # the first existing ancestor must be a directory
        if parent.exists() or parent.is_symlink():
            if not parent.is_dir():
                raise ValueError(f"expected a directory path, but {parent} is a file")
            break


def check_output_files(out: Path, names: Iterable[str]) -> None:
    """Every file about to be written in ``out`` must be absent or a regular file."""
    for name in names:
        p = out / name
        if (p.exists() or p.is_symlink()) and not p.is_file():
            raise ValueError(
                f"cannot write {p}: it exists and is not a regular file (a directory?)")


def make_output_dir(out: Path) -> list[Path]:
    """``mkdir -p out``; returns the directories it created (outermost first).

    On failure every directory it created is removed again before the ``OSError``
    propagates, so that a refused output leaves nothing behind (not even ``runs/``).
    """
    missing: list[Path] = []
    p = out
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    missing.reverse()
    created: list[Path] = []
    try:
        for d in missing:
            d.mkdir()
            created.append(d)
    except OSError:
        remove_created(created)
        raise
    return created


def remove_created(created: Iterable[Path]) -> None:
    """Remove directories made by :func:`make_output_dir` that are still empty."""
    for d in reversed(list(created)):
        try:
            d.rmdir()
        except OSError:
            pass


# ---------------------------------------------------------------------------------------
# Memory


def array_bytes(*shapes: tuple[int, ...]) -> int:
    """Bytes of float64 arrays of the given shapes (exact, Python ints)."""
    return sum(FLOAT_BYTES * math.prod(int(s) for s in shape) for shape in shapes)


#: Environment variable capping the memory a run may plan to use (bytes; suffix K, M, G).
MEMORY_ENV = "AUV_MJ_MAX_MEMORY"
_SIZE_RE = re.compile(r"^\s*(\d+)\s*([KMGT]?)i?B?\s*$", re.IGNORECASE)


def parse_size(text: str) -> int:
    """``"512M"`` -> 536870912 (binary multiples); ``ValueError`` otherwise."""
    m = _SIZE_RE.match(text)
    if not m:
        raise ValueError(f"expected a size in bytes like 2G or 512M, got {text!r}")
    power = "KMGT".find(m.group(2).upper()) + 1 if m.group(2) else 0
    return int(m.group(1)) * 1024**power


class MemoryCapError(ValueError):
    """``$AUV_MJ_MAX_MEMORY`` is set but is not a size: an error, never a cap turned off."""


def memory_cap() -> int | None:
    """``$AUV_MJ_MAX_MEMORY`` in bytes; None when unset or empty.

    Raises :class:`MemoryCapError` when it is set to anything but a whole number of bytes
    with an optional binary suffix (``0.06G``, ``1e9``, ``-1``, ``garbage``): a typo must
    not silently lift the cap.
    """
    cap = os.environ.get(MEMORY_ENV)
    if cap is None or cap.strip() == "":
        return None
    try:
        return parse_size(cap)
    except ValueError:
        raise MemoryCapError(
            f"expected a whole number of bytes with an optional suffix K, M, G or T (like "
            f"2G or 512M), got {cap!r}") from None


#: Address space (bytes) the compiled stack maps when it loads after the memory preflight:
#: numba and llvmlite (about 350 MiB measured for the import alone) and their code arenas.
COMPILED_STACK_RESERVE = 768 * 2**20


def mapped_memory() -> int:
    """Bytes of address space this process has mapped (``VmSize``); 0 if unknown."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def available_memory() -> int | None:
    """Bytes this process may still allocate: the least of MemAvailable, the cgroup's
    headroom, the address-space limit and ``$AUV_MJ_MAX_MEMORY``; ``None`` if none is known.
    """
    found: list[int] = []
    cap = memory_cap()
    if cap is not None:
        found.append(cap)
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    found.append(int(line.split()[1]) * 1024)
                    break
    except (OSError, ValueError, IndexError):
        pass
    if not found:
        try:
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            pass
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        used = Path("/sys/fs/cgroup/memory.current").read_text().strip()
        if limit != "max":
            found.append(max(0, int(limit) - int(used)))
    except (OSError, ValueError):
        pass
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            # the limit bounds the address space, of which the process has mapped some
            # already (the interpreter, numpy, MuJoCo: about 1-2 GiB); numba is imported on a
            # kernel's first use, after this check, and maps its own share then
            mapped = mapped_memory()
            if "numba" not in sys.modules and os.environ.get("AUV_MJ_NO_JIT", "").strip() in ("", "0"):
                mapped += COMPILED_STACK_RESERVE
            found.append(max(0, int(soft) - mapped))
    except (ImportError, OSError, ValueError):
        pass
    return min(found) if found else None


def format_bytes(n: int) -> str:
    """``1536`` -> ``'1.5 KiB'`` (binary units)."""
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if value < 1024 or unit == "PiB":
            return f"{value:.3g} {unit}" if unit != "B" else f"{n} B"
        value /= 1024
    return f"{n} B"  # pragma: no cover


def check_memory(needed: int, what: str, available: int | None = None,
                 hint: str = "shorten simulation.duration or lengthen simulation.dt") -> None:
    """Refuse ``needed`` bytes when more than the available memory (``None``: unknown, ok)."""
    if available is None:
        available = available_memory()
    if available is not None and needed > available:
        raise ValueError(
            f"{what} would need {format_bytes(needed)} ({needed} bytes) of memory, but only "
            f"{format_bytes(available)} is available; {hint}")
