"""The repository documents itself: generated reference pages are current and complete, and
nothing points outside the repository."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import BaseModel

from auv_mj.scenario import docs as docgen
from auv_mj.scenario.schema import Scenario
from controllers.base import available_controllers, controller_class

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


@pytest.mark.parametrize("page", sorted(docgen.PAGES))
def test_generated_reference_page_is_current(page):
    committed = (DOCS / page).read_text(encoding="utf-8")
    assert committed == docgen.PAGES[page](), (
        f"docs/{page} is out of date: run `python -m auv_mj.scenario.docs`")


def _schema_keys(model: type[BaseModel], prefix: str = "") -> set[str]:
    """Every dotted key of the schema, walked independently of docgen's own walk."""
    keys = set()
    for name, info in model.model_fields.items():
        key = prefix + name
        keys.add(key)
        found = []
        stack = [info.annotation]
        while stack:  # every pydantic model anywhere inside the annotation
            tp = stack.pop()
            if isinstance(tp, type) and issubclass(tp, BaseModel):
                found.append(tp)
            stack.extend(getattr(tp, "__args__", ()) or ())
            origin = getattr(tp, "__origin__", None)
            if origin is not None and origin is not tp:
                stack.append(origin)
        list_like = "list[" in str(info.annotation)
        for sub in found:
            keys |= _schema_keys(sub, key + ("[i]." if list_like else "."))
    return keys


def test_every_scenario_key_is_documented():
    text = (DOCS / "scenarios.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `([^`]+)` \|", text, flags=re.M))
    missing = sorted(_schema_keys(Scenario) - documented)
    assert not missing, f"keys missing from docs/scenarios.md: {missing}"


def test_every_controller_parameter_is_documented():
    text = (DOCS / "controllers.md").read_text(encoding="utf-8")
    sections = dict(re.findall(r"^## `([^`]+)`\n(.*?)(?=^## |\Z)", text, flags=re.M | re.S))
    for name in available_controllers():
        assert name in sections, f"controller {name} missing from docs/controllers.md"
        module = sys.modules[controller_class(name).__module__]
        for param in getattr(module, "PARAMETERS", {}):
            assert f"| `{param}` |" in sections[name], f"{name}.{param} is not documented"


def _table_rows(page: str) -> list[tuple[str, str, list[str]]]:
    """``(section, key, cells)`` of every key row of a generated page's tables."""
    rows, section = [], ""
    for line in docgen.PAGES[page]().splitlines():
        if line.startswith("## "):
            section = line[3:].strip()
        elif line.startswith("| `"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            rows.append((section, cells[0], cells))
    return rows


@pytest.mark.parametrize("page", sorted(docgen.PAGES))
def test_every_table_row_has_a_meaning(page):
    rows = _table_rows(page)
    assert len(rows) > 20, f"docs/{page}: too few table rows parsed ({len(rows)})"
    assert all(len(cells) == 5 for _, _, cells in rows), f"docs/{page}: a row is not 5 cells"
    empty = [f"{section}: {key}" for section, key, cells in rows if not cells[-1]]
    assert not empty, (f"docs/{page}: rows without a meaning (add the field's docstring or "
                       f"the parameter's doc): {empty}")


def test_every_schema_row_has_a_meaning():
    # docgen's own row builder, so a key is named even if the Markdown layout changes
    empty = [row[0] for kind, row in docgen.walk_schema(Scenario) if kind == "key" and not row[4]]
    assert not empty, f"scenario keys without a docstring: {empty}"


def test_scalar_angle_fields_are_typed_angle():
    # a plain `Angle` field keeps its parse_angle validator in FieldInfo.metadata, not in
    # the annotation: the page must still say it takes "90deg"
    types = {row[0]: row[1] for kind, row in docgen.walk_schema(Scenario) if kind == "key"}
    for key in ("disturbances.current.constant.direction", "disturbances.sea_state.direction",
                "disturbances.dynamic.waves[i].phase",
                "disturbances.current.gauss_markov.direction_min"):
        assert types[key] == "angle", (key, types[key])
    assert types["disturbances.current.constant.speed"] == "number"


def test_docgen_check_mode_agrees():
    out = subprocess.run([sys.executable, "-m", "auv_mj.scenario.docs", "--check"], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


#: What may not appear in the repository: the developers' private paper notes, paths outside
#: the repository, absolute paths of a developer's machine.
FORBIDDEN = [
    (re.compile(r"(?<!hex)digest(?!\()", re.I), "a mention of a paper digest"),
    (re.compile(r"\.\./shared"), "a path outside the repository"),
    (re.compile(r"/work/|/root/|/home/\w+"), "an absolute path of a developer's machine"),
    (re.compile(r"DESIGN(\.md| §)"), "a reference to a design document outside the repository"),
]
SUFFIXES = {".py", ".md", ".yaml", ".yml", ".xml", ".toml", ".txt", ".cfg", ".sh"}


def _repository_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                         cwd=ROOT, capture_output=True, text=True, check=True)
    files = [ROOT / line for line in out.stdout.splitlines()]
    return [p for p in files if p.is_file() and (p.suffix in SUFFIXES or p.name in {"Makefile", "run"})]


def test_nothing_refers_outside_the_repository():
    this = Path(__file__).resolve()
    problems = []
    for path in _repository_files():
        if path.resolve() == this:
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            for pattern, what in FORBIDDEN:
                if pattern.search(line):
                    problems.append(f"{path.relative_to(ROOT)}:{n}: {what}: {line.strip()[:90]}")
    assert not problems, "\n".join(problems)
