"""The environment tests need the rl extra; their helpers are in envs_helpers.py."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("dm_env")
sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture
def save_policy(tmp_path):
    def save(policy, name: str = "policy.npz") -> Path:
        path = tmp_path / name
        policy.save(str(path))
        return path
    return save
