"""The environments reach the testbed through one module: every import of its run,
scenario, physics, compiled and study modules made by auv_mj.envs is in _testbed.py."""

from __future__ import annotations

import ast
from pathlib import Path

import auv_mj.envs

TESTBED = ("auv_mj.run", "auv_mj.scenario", "auv_mj.physics", "auv_mj.compiled",
           "auv_mj.studies", "auv_mj.outputs", "auv_mj.cli")


def test_only_the_adapter_imports_the_testbed():
    package = Path(auv_mj.envs.__file__).parent
    found = {}
    for path in sorted(package.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                if name.startswith(TESTBED):
                    found.setdefault(path.name, set()).add(name)
    assert set(found) == {"_testbed.py"}, found
