"""``make test`` (what CI runs, from a fresh venv) installs every extra the tests import, so
the environment tests (tests/envs, skipped without gymnasium and dm_env) run in CI."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_make_test_installs_the_rl_extra_with_gymnasium_and_dm_env():
    make = (ROOT / "Makefile").read_text()
    installs = re.findall(r"pip install[^\n]*-e '\.\[([a-z,]+)\]'", make)
    assert installs and "rl" in installs[0].split(","), installs
    assert re.search(r"^test: setup$", make, re.M)
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    names = {re.split(r"[<>=!~ \[]", r, maxsplit=1)[0] for r in extras["rl"]}
    assert {"gymnasium", "dm-env"} <= names
    assert not any("torch" in r or "stable" in r for reqs in extras.values() for r in reqs)
