"""The house's layering, read from the source: who may import whom, no circles, small modules.

The layers of ``auv_mj`` (docs/guide.md, "The layer map") point down::

    cli -> studies -> run -> (physics, compiled, scenario) ; outputs is handed to run

Every import statement of every module is read with :mod:`ast` (module level, inside
functions and under ``TYPE_CHECKING`` alike: a lazy import is still a dependency), so a
rule broken anywhere fails here, naming the file and the import.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("auv_mj", "controllers")
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            found[_module_name(path)] = path
    return found


MODULES = _modules()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(path: Path) -> list[tuple[str, int, bool]]:
    """(imported module, line, under TYPE_CHECKING) of every import in ``path``.

    ``from a.b import c`` counts as an import of ``a.b.c`` when that is a module of the
    house, else of ``a.b``; relative imports are resolved against the file's package.
    """
    tree = ast.parse(path.read_text(), filename=str(path))
    name = _module_name(path) if path.is_relative_to(ROOT) else path.stem
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: list[tuple[str, int, bool]] = []

    def visit(node: ast.AST, typing_only: bool) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.body:
                visit(child, True)
            for child in node.orelse:
                visit(child, typing_only)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append((alias.name, node.lineno, typing_only))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.append((sub if sub in MODULES else base, node.lineno, typing_only))
        for child in ast.iter_child_nodes(node):
            visit(child, typing_only)

    visit(tree, False)
    return found


IMPORTS = {name: _imports(path) for name, path in MODULES.items()}


def _layer(module: str) -> str:
    """``auv_mj.physics.plant`` -> ``auv_mj.physics``; top-level modules are their own layer."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "auv_mj" else parts[0]


def _violations(layer: str, allowed) -> list[str]:
    bad = []
    for name, imports in IMPORTS.items():
        if _layer(name) != layer and not (layer == "controllers" and name.startswith("controllers")):
            continue
        for target, line, _ in imports:
            if not allowed(target):
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{line} imports {target}")
    return bad


def _top(target: str) -> str:
    return target.split(".")[0]


def _stdlib(target: str) -> bool:
    return _top(target) in sys.stdlib_module_names or _top(target) == "__future__"


def _inside(target: str, *prefixes: str) -> bool:
    return any(target == p or target.startswith(p + ".") for p in prefixes)


HIGHER_THAN_PHYSICS = ("auv_mj.scenario", "auv_mj.run", "auv_mj.outputs", "auv_mj.studies",
                       "auv_mj.cli", "auv_mj.compiled", "auv_mj.envs")


def test_physics_is_the_numpy_reference():
    """physics imports no scenario, run, outputs, studies, cli or compiled code, and no numba."""
    assert _violations("auv_mj.physics", lambda t: not _inside(t, *HIGHER_THAN_PHYSICS)
                       and _top(t) != "numba") == []


def test_compiled_imports_only_physics_controllers_numba_mujoco_numpy():
    def allowed(t: str) -> bool:
        return (_stdlib(t) or _inside(t, "auv_mj.compiled", "auv_mj.physics", "controllers")
                or _top(t) in ("numba", "llvmlite", "mujoco", "numpy"))

    assert _violations("auv_mj.compiled", allowed) == []


def test_run_never_imports_outputs():
    """Recorders reach the loop through auv_mj.run.recorder's protocol."""
    assert _violations("auv_mj.run", lambda t: not _inside(t, "auv_mj.outputs", "auv_mj.studies",
                                                              "auv_mj.cli", "auv_mj.envs")) == []


def test_scenario_builds_no_runtime_object():
    """The schema validates; it does not build physics, runs or outputs."""
    assert _violations("auv_mj.scenario", lambda t: not _inside(t, *HIGHER_THAN_PHYSICS[1:],
                                                                   "auv_mj.physics")) == []


def test_outputs_and_studies_sit_below_the_cli():
    assert _violations("auv_mj.outputs", lambda t: not _inside(t, "auv_mj.studies", "auv_mj.cli")) == []
    assert _violations("auv_mj.studies", lambda t: not _inside(t, "auv_mj.cli")) == []


def test_envs_is_a_top_layer_beside_the_cli():
    """Nothing else in auv_mj imports the environments; they import no command line."""
    outside = []
    for name, imports in IMPORTS.items():
        if name.startswith("auv_mj") and _layer(name) != "auv_mj.envs":
            outside += [f"{MODULES[name].relative_to(ROOT)}:{line} imports {t}"
                        for t, line, _ in imports if _inside(t, "auv_mj.envs")]
    assert outside == []
    assert _violations("auv_mj.envs", lambda t: not _inside(t, "auv_mj.cli")) == []


def test_controllers_see_nothing_of_the_simulator():
    """controllers/ imports no auv_mj, mujoco or dm_control (they see only measurements)."""
    assert _violations("controllers", lambda t: _top(t) not in ("auv_mj", "mujoco", "dm_control")) == []


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a list of nodes, or None (iterative depth-first search)."""
    colour = dict.fromkeys(graph, 0)  # 0 new, 1 on the stack, 2 done
    for start in graph:
        if colour[start]:
            continue
        stack = [(start, iter(sorted(graph[start])))]
        colour[start] = 1
        while stack:
            node, children = stack[-1]
            for child in children:
                if colour.get(child, 2) == 1:
                    path = [n for n, _ in stack]
                    return path[path.index(child):] + [child]
                if colour.get(child) == 0:
                    colour[child] = 1
                    stack.append((child, iter(sorted(graph[child]))))
                    break
            else:
                colour[node] = 2
                stack.pop()
    return None


def _graph(key) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for name, imports in IMPORTS.items():
        node = key(name)
        graph.setdefault(node, set())
        for target, _, _typing_only in imports:
            # a type named under TYPE_CHECKING is a dependency too: two modules naming each
            # other's types are one room (move the shared type to a module of its own)
            if target not in MODULES or key(target) == node:
                continue
            graph[node].add(key(target))
    return graph


def test_no_import_circle_between_modules():
    """Not even through a function-local import (a lazy import is still a dependency)."""
    assert _cycle(_graph(lambda m: m)) is None


def test_no_import_circle_between_layers():
    """Dependencies point down: the subpackages form no circle either."""
    assert _cycle(_graph(_layer)) is None


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_over_600_lines(name):
    lines = MODULES[name].read_text().count("\n")
    assert lines <= MAX_LINES, f"{MODULES[name].relative_to(ROOT)} has {lines} lines"


def test_the_checker_sees_a_circle_and_a_forbidden_import(tmp_path):
    """The rules above can fail: a two-node circle is found, a numba import is named."""
    assert _cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
    fake = tmp_path / "m.py"
    fake.write_text("def f():\n    import numba\n")
    assert [t for t, _, _ in _imports(fake)] == ["numba"]
