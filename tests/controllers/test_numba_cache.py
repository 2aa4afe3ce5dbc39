"""The keyed numba cache (:mod:`controllers.numba_cache`): an edited callee in another file
is compiled again, never served from a stale cache."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from controllers import numba_cache
from controllers.numba_cache import PREFIX, cache_key, cache_root, prune, use_keyed_cache

REPO = Path(__file__).resolve().parents[2]


def _tree(base: Path) -> None:
    for d in ("controllers", "auv_mj/compiled", "auv_mj/physics"):
        (base / d).mkdir(parents=True)
    (base / "controllers" / "a.py").write_text("X = 1\n")
    (base / "auv_mj" / "compiled" / "b.py").write_text("Y = 2\n")
    (base / "auv_mj" / "physics" / "c.py").write_text("Z = 3\n")
    (base / "auv_mj" / "cli").mkdir()
    (base / "auv_mj" / "cli" / "d.py").write_text("W = 4\n")


def test_the_key_changes_with_any_compiled_or_physics_source_and_only_those(tmp_path):
    _tree(tmp_path)
    k0 = cache_key(tmp_path)
    assert k0 == cache_key(tmp_path) and len(k0) == 16
    seen = {k0}
    for rel in ("controllers/a.py", "auv_mj/compiled/b.py", "auv_mj/physics/c.py"):
        f = tmp_path / rel
        old = f.read_text()
        f.write_text(old.replace("= ", "= 1"))  # an edit of the same length or not
        k = cache_key(tmp_path)
        assert k not in seen, rel
        seen.add(k)
        f.write_text(old)
        assert cache_key(tmp_path) == k0
    (tmp_path / "auv_mj" / "cli" / "d.py").write_text("W = 5\n")  # not compiled code
    assert cache_key(tmp_path) == k0
    (tmp_path / "controllers" / "new.py").write_text("")  # a new file counts
    assert cache_key(tmp_path) != k0


def test_the_key_covers_the_library_versions(tmp_path, monkeypatch):
    _tree(tmp_path)
    k0 = cache_key(tmp_path)
    monkeypatch.setattr(numba_cache, "_version", lambda name: "9.9" if name == "numba" else "1")
    assert cache_key(tmp_path) != k0


def test_the_root_honours_numba_cache_dir_and_a_child_inherits_the_same_folder(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "user")}
    folder = use_keyed_cache(env)
    assert folder.parent == tmp_path / "user" and folder.name.startswith(PREFIX)
    assert folder.is_dir() and env["NUMBA_CACHE_DIR"] == str(folder)
    assert cache_root(env) == tmp_path / "user"  # not nested again in a child process
    assert use_keyed_cache(env) == folder


def test_prune_keeps_the_current_and_the_most_recent_keyed_folders(tmp_path):
    names = [f"{PREFIX}{i:016x}" for i in range(5)]
    for i, n in enumerate(names):
        (tmp_path / n).mkdir()
        os.utime(tmp_path / n, (1000 + i, 1000 + i))
    (tmp_path / "mine").mkdir()  # not a keyed folder: never touched
    current = tmp_path / names[0]  # the oldest, but in use
    removed = prune(tmp_path, current, keep=3)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([names[0], names[3], names[4],
                                                                 "mine"])
    assert sorted(p.name for p in removed) == names[1:3]


CALLEE = "from controllers.jit import njit\n\n\n@njit(cache=True)\ndef callee(x):\n" \
         "    return x + {value}\n"
CALLER = "from controllers.jit import njit\nfrom controllers.probe_callee import callee\n\n\n" \
         "@njit(cache=True)\ndef caller(x):\n    return 2.0 * callee(x)\n"


@pytest.mark.skipif(os.environ.get("AUV_MJ_NO_JIT", "").strip() not in ("", "0"),
                    reason="compiles kernels")
def test_an_edited_callee_in_another_file_is_compiled_again(tmp_path):
    """numba alone keeps the caller's cached code when only the callee's file changes (it
    checks the caller's file); the keyed folder changes with the callee, so the caller is
    compiled again and sees the new callee."""
    pkg = tmp_path / "src" / "controllers"
    shutil.copytree(REPO / "controllers", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "probe_caller.py").write_text(CALLER)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(tmp_path / "src")}
    code = "from controllers.probe_caller import caller; print(caller(1.0))"

    def run(value: str) -> float:
        (pkg / "probe_callee.py").write_text(CALLEE.format(value=value))
        out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                             capture_output=True, text=True, check=True)
        return float(out.stdout)

    assert run("1.0") == 4.0
    assert run("1.0") == 4.0  # loaded from the cache
    assert run("3.0") == 8.0  # same length, same caller file: compiled again
    assert len(list((tmp_path / "cache").iterdir())) == 2
