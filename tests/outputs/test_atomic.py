"""The one atomic write (auv_mj.outputs.atomic): whole files or none, with open()'s mode."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from auv_mj.outputs.atomic import atomic_path, atomic_write, new_file_mode


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def umask():
    """``os.umask`` for one test: the process umask is restored after it."""
    previous = os.umask(0o022)
    os.umask(previous)
    yield os.umask
    os.umask(previous)


def test_text_and_bytes_are_written_whole(tmp_path):
    text = "a,b\r\nü,2\n"  # newlines as given, UTF-8
    assert atomic_write(tmp_path / "t.csv", text) == tmp_path / "t.csv"
    assert (tmp_path / "t.csv").read_bytes() == text.encode("utf-8")
    atomic_write(tmp_path / "b.bin", b"\x00\xff" * 1000)
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\xff" * 1000
    atomic_write(tmp_path / "t.csv", "replaced")  # an existing file is replaced
    assert (tmp_path / "t.csv").read_text(encoding="utf-8") == "replaced"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.bin", "t.csv"]  # no temporary left


def test_the_parent_directory_is_created(tmp_path):
    atomic_write(tmp_path / "a" / "b" / "c.json", "{}\n")
    assert (tmp_path / "a" / "b" / "c.json").read_text() == "{}\n"


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_the_mode_is_the_one_open_gives(tmp_path, umask, mask):
    umask(mask)
    assert new_file_mode() == 0o666 & ~mask
    with open(tmp_path / "plain", "w") as f:
        f.write("x")
    atomic_write(tmp_path / "atomic", "x")
    with atomic_path(tmp_path / "arrays.npz", suffix=".npz") as tmp:
        np.savez(tmp, a=np.arange(3))
    assert _mode(tmp_path / "atomic") == _mode(tmp_path / "plain") == 0o666 & ~mask
    assert _mode(tmp_path / "arrays.npz") == 0o666 & ~mask  # not mkstemp's 0600
    assert os.umask(mask) == mask  # asking for the mode left the umask as it was


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_a_crash_mid_write_leaves_no_partial_file(tmp_path, error):
    target = tmp_path / "out.json"
    with pytest.raises(error):
        with atomic_path(target) as tmp:
            tmp.write_text('{"half": ')  # half the file, then the crash
            raise error()
    assert list(tmp_path.iterdir()) == []  # neither the file nor its temporary
    atomic_write(target, "old\n")
    with pytest.raises(error):
        with atomic_path(target) as tmp:
            tmp.write_text("new, but only par")
            raise error()
    assert target.read_text() == "old\n"  # the previous file is kept whole
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_a_failed_rename_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    atomic_write(target, "old\n")

    def refuse(src, dst):
        raise OSError("disk gone")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(OSError, match="disk gone"):
        atomic_write(target, "new\n")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_the_temporary_is_hidden_beside_the_target_with_its_suffix(tmp_path):
    with atomic_path(tmp_path / "pid.npz", suffix=".npz") as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".pid.npz.")
        assert tmp.suffix == ".npz"  # np.savez would append .npz to any other name
        np.savez(tmp, x=np.ones(2))
    assert not tmp.exists()
    assert np.load(tmp_path / "pid.npz")["x"].tolist() == [1.0, 1.0]
