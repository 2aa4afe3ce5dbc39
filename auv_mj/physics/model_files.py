"""The files a vehicle's MJCF file pulls in, checked before anything opens them.

An MJCF file may name other files: ``<include file>``, ``<mesh file>``, ``<hfield file>``,
``<texture file>`` (and its six cube faces ``fileright`` ...), ``<skin file>``. dm_control
and MuJoCo open them as they are named, so a FIFO would block the parse, ``/dev/zero``
would be read until memory runs out and a 200 MiB mesh would be read in full. Every such
file that exists must be a regular file (after symlinks) of at most
:data:`auv_mj.limits.MAX_MODEL_BYTES`, like the model file itself; included files are
scanned in turn. A file that does not exist is left to the parser, which names it.
"""

from __future__ import annotations

import os
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

from auv_mj import limits

#: Most files one model may pull in (includes, meshes, textures, ...).
MAX_MODEL_FILES = 1000
#: Deepest chain of ``<include>`` files.
MAX_INCLUDE_DEPTH = 10

#: Elements whose file attributes MuJoCo resolves against a compiler directory.
_ASSET_DIRS = {"mesh": "meshdir", "skin": "meshdir", "hfield": "assetdir",
               "texture": "texturedir"}


class ModelFileError(ValueError):
    """A file the model names is not a regular file within the size bound."""


def _check_regular(path: Path, named_by: str) -> bool:
    """True if ``path`` exists and passes; False if it does not exist; raises otherwise."""
    try:
        st = os.stat(path)  # follows symlinks: a link to /dev/zero is a device
    except FileNotFoundError:
        return False
    except OSError as exc:
        raise ModelFileError(f"{named_by}: cannot inspect {path}: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ModelFileError(f"{named_by} names {path}, which is not a regular file (a "
                             "directory, device or FIFO); expected a regular file")
    if st.st_size > limits.MAX_MODEL_BYTES:
        raise ModelFileError(f"{named_by} names {path}, which has {st.st_size} bytes; expected "
                             f"at most {limits.MAX_MODEL_BYTES}")
    return True


def _directories(root: ET.Element, model_dir: Path) -> dict[str, Path]:
    dirs: dict[str, Path] = {}
    for compiler in root.iter("compiler"):
        for name in ("meshdir", "texturedir", "assetdir"):
            if compiler.get(name):
                dirs[name] = model_dir / compiler.get(name)
    if "assetdir" in dirs:
        dirs.setdefault("meshdir", dirs["assetdir"])
        dirs.setdefault("texturedir", dirs["assetdir"])
    return dirs


def check_model_files(path: Path) -> list[Path]:
    """Check every file the MJCF file ``path`` names (recursively through ``<include>``).

    Returns the files found (included files first in document order). Raises
    :class:`ModelFileError` naming the element and the file.
    """
    model_dir = Path(path).parent
    found: list[Path] = []
    pending: list[tuple[Path, int]] = [(Path(path), 0)]
    dirs: dict[str, Path] = {}
    while pending:
        current, depth = pending.pop(0)
        try:
            text = limits.read_limited_text(current, limits.MAX_MODEL_BYTES)
            root = ET.fromstring(text)
        except (OSError, ValueError, ET.ParseError) as exc:
            if current == Path(path):
                return found  # the parser reports a malformed model file itself
            raise ModelFileError(f"<include file> names {current}: cannot read it: {exc}") from None
        dirs = {**_directories(root, model_dir), **dirs}
        for el in root.iter():
            for attr, value in el.attrib.items():
                if not attr.startswith("file") or not value:
                    continue
                named_by = f"<{el.tag} {attr}=\"{value}\">"
                plain = model_dir / value
                candidates = [plain]
                if el.tag in _ASSET_DIRS and _ASSET_DIRS[el.tag] in dirs:
                    candidates.insert(0, dirs[_ASSET_DIRS[el.tag]] / value)
                for candidate in candidates:
                    if _check_regular(candidate, named_by):
                        found.append(candidate)
                        if el.tag == "include":
                            if depth + 1 > MAX_INCLUDE_DEPTH:
                                raise ModelFileError(f"{named_by}: includes nested deeper than "
                                                     f"{MAX_INCLUDE_DEPTH} levels")
                            pending.append((candidate, depth + 1))
                        break
                if len(found) > MAX_MODEL_FILES:
                    raise ModelFileError(f"the model names more than {MAX_MODEL_FILES} files")
    return found
