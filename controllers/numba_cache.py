"""Where numba's on-disk cache lives: a folder keyed by the compiled code's sources and the
libraries' versions.

numba's cache (``cache=True``) checks only the file of the function it compiled: a kernel
calling a kernel of another file keeps its cached machine code when the callee's file
changes (numba inlines callees, and freezes the globals it reads, constants of other
modules included), so an edited or upgraded callee gave stale results. Here the cache
directory itself is keyed: :func:`cache_key` hashes the source of every module whose code
is compiled or read by compiled code (the whole ``controllers`` package and
``auv_mj/compiled`` and ``auv_mj/physics``, found beside this package, not imported) with
the versions of Python, numba, numpy and MuJoCo. Any change of those files or versions
gives a new folder, and every kernel compiles again there once.

:func:`use_keyed_cache` is called by :mod:`controllers.jit` once numba is imported and
before any kernel is made (numba reads the folder when a kernel is decorated; its
configuration is reloaded with the new value). The folder is
``<root>/auv-mj-<key>``, the root being, in order:

* ``NUMBA_CACHE_DIR`` if the user set it (a value that already names a keyed folder, as a
  child process inherits it, counts as its parent);
* ``controllers/__pycache__/numba`` in the installed package, where numba's own default
  kept the files, if that folder can be written;
* ``$XDG_CACHE_HOME/auv-mj/numba`` (``~/.cache/auv-mj/numba``) otherwise.

Folders of older keys under the root are removed, the most recently used :data:`KEEP` kept
(each process using a folder touches it), so switching between two branches does not
recompile at every switch.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
import tempfile
from importlib import metadata
from pathlib import Path

#: The package roots (relative to the folder holding ``controllers/``) whose ``*.py`` files
#: the key hashes: the compiled kernels and every module whose functions or constants they
#: compile.
SOURCE_DIRS = ("controllers", "auv_mj/compiled", "auv_mj/physics")
#: The libraries whose versions are part of the key.
LIBRARIES = ("numba", "llvmlite", "numpy", "mujoco")
#: How many keyed folders a root keeps (the current one included).
KEEP = 3
PREFIX = "auv-mj-"
_KEYED = re.compile(re.escape(PREFIX) + r"[0-9a-f]{16}")

#: The folder holding the ``controllers`` package (and ``auv_mj`` beside it).
BASE = Path(__file__).resolve().parents[1]


def source_files(base: Path = BASE, dirs: tuple[str, ...] = SOURCE_DIRS) -> list[Path]:
    """Every ``*.py`` file under ``base/<dir>`` for each of ``dirs``, sorted (missing folders
    skipped)."""
    files: list[Path] = []
    for d in dirs:
        files.extend(p for p in (base / d).rglob("*.py") if "__pycache__" not in p.parts)
    return sorted(set(files))


def _version(name: str) -> str:
    module = sys.modules.get(name)
    if isinstance(getattr(module, "__version__", None), str):
        return module.__version__
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "absent"


def cache_key(base: Path = BASE, dirs: tuple[str, ...] = SOURCE_DIRS) -> str:
    """16 hex digits of a SHA-256 over the sources (path relative to ``base`` and bytes of
    each of :func:`source_files`), the Python version, :data:`LIBRARIES`' versions and
    ``NUMBA_OPT``."""
    h = hashlib.sha256()
    h.update(sys.version.encode())
    for lib in LIBRARIES:
        h.update(f"\0{lib}={_version(lib)}".encode())
    # numba's optimisation level changes the machine code, and its index does not record it
    h.update(f"\0NUMBA_OPT={os.environ.get('NUMBA_OPT', '')}".encode())
    for path in source_files(base, dirs):
        h.update(b"\0" + path.relative_to(base).as_posix().encode() + b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder):
            pass
        return True
    except OSError:
        return False


def cache_root(environ=os.environ) -> Path:
    """The folder holding the keyed cache folders (see the module's docstring)."""
    user = environ.get("NUMBA_CACHE_DIR", "").strip()
    if user:
        path = Path(user).expanduser().resolve()
        return path.parent if _KEYED.fullmatch(path.name) else path
    beside = BASE / "controllers" / "__pycache__" / "numba"
    if _writable(beside):
        return beside
    xdg = environ.get("XDG_CACHE_HOME", "").strip()
    return (Path(xdg) if xdg else Path.home() / ".cache") / "auv-mj" / "numba"


def prune(root: Path, current: Path, keep: int = KEEP) -> list[Path]:
    """Remove the keyed folders under ``root`` but ``current`` and the ``keep - 1`` most
    recently used others; return the removed ones. Folders not named ``auv-mj-<key>`` are
    never touched."""
    try:
        others = [p for p in root.iterdir()
                  if p != current and p.is_dir() and _KEYED.fullmatch(p.name)]
    except OSError:
        return []
    others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    removed = others[max(keep - 1, 0):]
    for p in removed:
        shutil.rmtree(p, ignore_errors=True)
    return removed


def use_keyed_cache(environ=os.environ) -> Path:
    """Point numba's cache (``NUMBA_CACHE_DIR`` in ``environ``, read by numba at import and
    re-read when it changes) at ``<root>/auv-mj-<key>``, touch that folder, prune old
    ones; return it."""
    root = cache_root(environ)
    folder = root / f"{PREFIX}{cache_key()}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)
        prune(root, folder)
    except OSError:
        pass  # numba reports an unwritable cache itself (a warning) and compiles in memory
    environ["NUMBA_CACHE_DIR"] = str(folder)
    if "numba" in sys.modules:  # numba read NUMBA_CACHE_DIR at its import: re-read it
        from numba.core import config

        config.reload_config()
    return folder


__all__ = ["cache_key", "cache_root", "prune", "source_files", "use_keyed_cache"]
