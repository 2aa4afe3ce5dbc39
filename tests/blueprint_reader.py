"""Read the viewer layout (blueprint) of an ``.rrd`` file back: views, contents, y-ranges."""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from rerun.chunk import RrdReader


@dataclass
class View:
    """One view of a blueprint, as stored (``/view/<id>`` and its property entities)."""

    kind: str = ""
    name: str = ""
    origin: str = ""
    contents: list[str] = field(default_factory=list)
    y_range: tuple[float, float] | None = None


def _last(rb, column: str):
    rows = [r for r in rb.column(column).to_pylist() if r is not None]
    return rows[-1] if rows else None


def blueprint_stores(reader: RrdReader) -> list:
    """The file's blueprint stores in the order they were made (chunk ids are time-ordered)."""
    def made(store) -> str:
        return min(str(ch.id) for ch in reader.stream(store=store).to_chunks())

    return sorted(reader.blueprints(), key=made)


def read_views(path: Path, which: int = -1) -> dict[str, View]:
    """Views of the ``which``-th blueprint of the file (in file order), by display name."""
    reader = RrdReader(path)
    store = blueprint_stores(reader)[which]
    views: dict[str, View] = {}
    for ch in reader.stream(store=store).to_chunks():
        m = re.match(r"^/view/([0-9a-f-]+)(/(\w+))?$", ch.entity_path)
        if not m:
            continue
        v = views.setdefault(m.group(1), View())
        rb = ch.to_record_batch()
        names = rb.schema.names
        if m.group(3) is None:
            if "ViewBlueprint:class_identifier" in names:
                v.kind = _last(rb, "ViewBlueprint:class_identifier")[0]
            if "ViewBlueprint:display_name" in names:
                v.name = _last(rb, "ViewBlueprint:display_name")[0]
            if "ViewBlueprint:space_origin" in names:
                v.origin = _last(rb, "ViewBlueprint:space_origin")[0]
        elif m.group(3) == "ViewContents" and "ViewContents:query" in names:
            v.contents = list(_last(rb, "ViewContents:query"))
        elif m.group(3) == "ScalarAxis" and "ScalarAxis:range" in names:
            lo, hi = _last(rb, "ScalarAxis:range")[0]
            v.y_range = (float(lo), float(hi))
    return {v.name: v for v in views.values()}


def first_chunk_store_kind(cli: str, path: Path) -> str:
    """``"Blueprint"`` or ``"Recording"``: the store of the file's first chunk (rrd print)."""
    out = subprocess.run([cli, "rrd", "print", str(path)], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    kind = ""
    lines = out.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("StoreInfo {"):
            for nxt in lines[i + 1 : i + 5]:
                if m := re.match(r"^\s+(Blueprint|Recording),", nxt):
                    kind = m.group(1)
                    break
        elif line.startswith("Chunk("):
            return kind
    raise AssertionError(f"no chunk in {path}")
