"""``auv_mj.outputs.npz.save_npz``: what numpy.load reads back, and where it deflates."""

from __future__ import annotations

import io
import zipfile

import numpy as np

from auv_mj.outputs.npz import deflate_level, save_npz


def arrays() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    table = rng.standard_normal((5000, 9))
    return {
        "t": np.arange(5000) * 1e-3,
        "noise": rng.standard_normal((5000, 6)),  # does not deflate
        "flags": np.zeros((5000, 6)),  # deflates to almost nothing
        "strided": table[:, 2:8],  # a non-contiguous view, as the loop's row table gives
        "ints": np.arange(12, dtype=np.int32).reshape(3, 4),
        "empty": np.zeros((0, 6)),
    }


def test_numpy_load_reads_back_what_savez_compressed_would(tmp_path):
    a = arrays()
    save_npz(tmp_path / "new.npz", a)
    np.savez_compressed(tmp_path / "ref.npz", **a)
    with np.load(tmp_path / "new.npz") as new, np.load(tmp_path / "ref.npz") as ref:
        assert new.files == ref.files == list(a)
        for k in a:
            assert new[k].dtype == ref[k].dtype and new[k].shape == ref[k].shape
            np.testing.assert_array_equal(new[k], ref[k])


def test_every_member_is_deflate_and_only_what_shrinks_is_searched(tmp_path):
    save_npz(tmp_path / "x.npz", arrays())
    with zipfile.ZipFile(tmp_path / "x.npz") as zf:
        assert zf.testzip() is None  # CRCs match
        info = {i.filename: i for i in zf.infolist()}
    assert {i.compress_type for i in info.values()} == {zipfile.ZIP_DEFLATED}
    assert info["flags.npy"].compress_size < 0.01 * info["flags.npy"].file_size
    assert info["t.npy"].compress_size < 0.5 * info["t.npy"].file_size
    # stored blocks: the member is its size plus a few bytes of framing per 64 kB
    assert info["noise.npy"].file_size <= info["noise.npy"].compress_size \
        < 1.01 * info["noise.npy"].file_size


def test_deflate_level_of_noise_and_of_a_constant():
    rng = np.random.default_rng(0)
    assert deflate_level(memoryview(rng.standard_normal(100_000).tobytes())) == 0
    assert deflate_level(memoryview(np.zeros(100_000).tobytes())) == 1
    assert deflate_level(memoryview(b"")) == 0


def test_writes_to_a_file_object():
    buf = io.BytesIO()
    save_npz(buf, {"a": np.eye(3)})
    buf.seek(0)
    with np.load(buf) as z:
        np.testing.assert_array_equal(z["a"], np.eye(3))


def test_background_writer_runs_in_order_waits_and_reraises_the_first_error(tmp_path):
    import time

    from auv_mj.outputs.npz import BackgroundWriter

    done: list[int] = []

    def slow(i: int) -> None:
        time.sleep(0.05)
        done.append(i)

    def fails(msg: str) -> None:
        raise OSError(msg)

    w = BackgroundWriter()
    w.submit(slow, 1)
    w.submit(fails, "disk full")
    w.submit(slow, 2)
    w.submit(fails, "second")
    w.close()  # waits, never raises
    assert done == [1, 2] and not w.interrupted
    try:
        w.raise_error()
    except OSError as exc:
        assert str(exc) == "disk full"
    else:
        raise AssertionError("the first error is raised")
    ok = BackgroundWriter()
    ok.submit(save_npz, tmp_path / "a.npz", {"a": np.ones(3)})
    ok.close()
    ok.raise_error()
    with np.load(tmp_path / "a.npz") as z:
        np.testing.assert_array_equal(z["a"], np.ones(3))
