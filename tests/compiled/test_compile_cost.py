"""What keeps the first run's compile short: no kernel assigns an array to a slice.

numba compiles, at the first slice assignment from an array in a process (``a[:] = b``,
``a[i:j] = b``), the formatting of its shape-mismatch message (string joins and reprs),
about 3 s of CPU of a first run; the kernels copy with loops instead."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
KERNEL_FILES = sorted([*(REPO / "controllers").rglob("*.py"), *(REPO / "auv_mj" / "compiled").rglob("*.py"),
                       REPO / "auv_mj" / "physics" / "frames.py"])


def _is_kernel(fn: ast.FunctionDef) -> bool:
    return any("njit" in ast.unparse(d) for d in fn.decorator_list)


def slice_assignments(source: str) -> list[str]:
    """``name: statement`` of every assignment to a subscript with a slice whose value is
    not a number literal, inside a function decorated with ``njit``."""
    found = []
    for fn in ast.walk(ast.parse(source)):
        if not isinstance(fn, ast.FunctionDef) or not _is_kernel(fn):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.Assign):
                targets, value = node.targets, node.value
            elif isinstance(node, ast.AugAssign):
                targets, value = [node.target], node.value
            else:
                continue
            if isinstance(value, ast.Constant) or (
                    isinstance(value, ast.UnaryOp) and isinstance(value.operand, ast.Constant)):
                continue  # a scalar fill compiles no message
            for t in targets:
                if any(isinstance(s, ast.Subscript) and any(isinstance(x, ast.Slice)
                                                            for x in ast.walk(s.slice))
                       for s in ast.walk(t)):
                    found.append(f"{fn.name}: {ast.unparse(node)}")
    return found


def test_the_finder_sees_a_slice_assignment_in_a_kernel_only():
    src = ("@njit(cache=True)\ndef k(a, b):\n    a[:] = b\n    a[1:3] += b[:2]\n    a[:] = 0.0\n"
           "    a[0] = b[0]\n\n\ndef plain(a, b):\n    a[:] = b\n")
    assert slice_assignments(src) == ["k: a[:] = b", "k: a[1:3] += b[:2]"]


def test_no_kernel_assigns_an_array_to_a_slice():
    found = [f"{p.relative_to(REPO)}: {s}" for p in KERNEL_FILES
             for s in slice_assignments(p.read_text())]
    assert not found, "copy with a loop instead (see this test's docstring):\n" + "\n".join(found)


def _calls(path: Path) -> set[str]:
    """The names called (``f(...)``, ``m.f(...)``) anywhere in the file."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            f = node.func
            out.add(f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", ""))
    return out


def test_the_navigation_and_estimator_steps_are_called_only_through_their_entries():
    """numba re-optimises a callee's code in every caller's module: the navigation step and
    the EKF step (most of the navigation code) are reached through their C entries
    (auv_mj/compiled/navigation_entry.py, estimator_entry.py), compiled once, never called
    directly by the kernels that nest them (a direct call tripled a first run's compile)."""
    compiled = REPO / "auv_mj" / "compiled"
    for name in ("loop.py", "variants.py", "plant.py", "stepper.py"):
        assert "navigation_measure" not in _calls(compiled / name), name
        assert "navigation_call" in _calls(compiled / "loop.py")
    assert "apply" not in _calls(compiled / "navigation.py")
    assert "estimator_call" in _calls(compiled / "navigation.py")
