"""Recordings sent in the background (``Recording(background=True)``, as ``auv-mj run`` and
``compare`` record): the same file as the synchronous sends, failures raised in the caller's
thread, and the per-block bookkeeping that spares ``finish`` a scan of the whole run."""

from __future__ import annotations

import threading
from pathlib import Path

import mujoco
import numpy as np
import pytest
from blueprint_reader import first_chunk_store_kind
from test_recording import (
    U_MAX,
    U_MIN,
    Contents,
    _rerun_cli,
    assert_verifies,
    envelope_plan,
    synthetic_arrays,
)

from auv_mj.outputs.background import WorkerThread
from auv_mj.outputs.recording import paths
from auv_mj.outputs.recording.file import Recording, make_recording_id
from auv_mj.outputs.recording.geometry import MAX_PATH_POINTS, path_strip
from auv_mj.outputs.recording.run_recorder import RunRecorder


def _span(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference: each column's finite min and max over the whole run."""
    v = np.where(np.isfinite(values), values, np.nan)
    return np.nanmin(v, axis=0), np.nanmax(v, axis=0)


def activations(path: Path) -> list[str]:
    """The file's blueprint activation commands, as ``rerun rrd print`` shows them."""
    import subprocess

    cli = _rerun_cli()
    if cli is None:
        pytest.skip("the `rerun` CLI (rerun-sdk's rerun_cli) is not installed")
    out = subprocess.run([cli, "rrd", "print", str(path)], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    return [line for line in out.splitlines() if line.startswith("BlueprintActivationCommand")]


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(
        str(Path(__file__).resolve().parents[2] / "models" / "elhaki2020" / "elhaki2020.xml"))


def _record(path, model, arrays, *, background: bool, rrd_rate=100.0):
    with Recording(path, make_recording_id("test", "ppc_nn", 0), rrd_rate=rrd_rate,
                   plans=[envelope_plan()], background=background) as rec:
        run = rec.add_run("ppc_nn", arrays, model=model, u_min=U_MIN, u_max=U_MAX)
        n = arrays.n
        for k in range(run.block, n, run.block):
            run.flush(k)
        run.finish("ok")
    return run


def _series(c: Contents) -> dict:
    """Every temporal component's (times, values) and every static component's values."""
    out = {}
    for entity, batches in c.temporal.items():
        names = {n for rb in batches for n in rb.schema.names
                 if ":" in n and not n.startswith("rerun.")}
        for name in names:
            t, v = c.column(entity, name)
            out[(entity, name)] = (t.tolist(), v)
    for entity, batches in c.static.items():
        if entity == "/__properties":  # the recording's start time
            continue
        for rb in batches:
            for name in rb.schema.names:
                if ":" in name and not name.startswith("rerun."):
                    out[(entity, name, "static")] = rb.column(name).to_pylist()
    return out


@pytest.mark.parametrize("rrd_rate", [100.0, None])
def test_background_sends_make_the_same_recording_as_synchronous_ones(tmp_path, model,
                                                                      rrd_rate):
    arrays = synthetic_arrays(23_456)
    sync_run = _record(tmp_path / "sync.rrd", model, arrays, background=False, rrd_rate=rrd_rate)
    bg_run = _record(tmp_path / "bg.rrd", model, arrays, background=True, rrd_rate=rrd_rate)
    sync, bg = Contents(tmp_path / "sync.rrd"), Contents(tmp_path / "bg.rrd")
    assert bg.entities == sync.entities
    a, b = _series(sync), _series(bg)
    assert a.keys() == b.keys() and len(a) > 100
    for key in a:
        assert a[key] == b[key], key
    assert len(bg.blueprints) == len(sync.blueprints) == 1  # the first layout, the only one
    cli = _rerun_cli()
    if cli is not None:
        assert first_chunk_store_kind(cli, tmp_path / "bg.rrd") == "Blueprint"
    assert bg_run.sent == sync_run.sent == arrays.n and bg_run.finished


def test_a_failed_background_send_is_raised_once_and_the_file_is_still_closed(
    tmp_path, model, monkeypatch,
):
    arrays = synthetic_arrays(25_000)
    calls = []

    def failing_send(self, s, e):
        calls.append((s, e, threading.current_thread().name))
        raise OSError("No space left on device")

    rec = Recording(tmp_path / "bad.rrd", "bad", rrd_rate=100.0, background=True)
    run = rec.add_run("ppc_nn", arrays, model=model, u_min=U_MIN, u_max=U_MAX)
    monkeypatch.setattr(RunRecorder, "_send", failing_send)
    run.flush(run.block)
    rec._sender.wait()  # the failure has happened on the worker ...
    assert calls and calls[0][2].startswith("auv-mj-rrd")
    with pytest.raises(OSError, match="No space left"):  # ... and the next call raises it
        run.flush(2 * run.block)
    assert len(calls) == 1, "nothing is sent after a failure"
    rec.close()  # raised already: not again; the stream is still disconnected
    cli = _rerun_cli()
    if cli is not None:
        assert_verifies(cli, tmp_path / "bad.rrd")


def test_close_raises_a_failure_not_raised_yet(tmp_path, model, monkeypatch):
    arrays = synthetic_arrays(3000)
    rec = Recording(tmp_path / "late.rrd", "late", background=True)
    run = rec.add_run("ppc_nn", arrays, model=model, u_min=U_MIN, u_max=U_MAX)
    monkeypatch.setattr(RunRecorder, "_send",
                        lambda self, s, e: (_ for _ in ()).throw(RuntimeError("encoder broke")))
    run.finish("ok")
    with pytest.raises(RuntimeError, match="encoder broke"):
        rec.close()
    rec.close()  # idempotent


def test_the_span_and_path_gathered_per_block_equal_those_of_the_whole_run(tmp_path, model):
    arrays = synthetic_arrays(34_567)
    arrays.tau_cmd[12_000:12_010, 2] = np.nan  # a gap in one block
    arrays.tau_cmd[20_500, 4] = np.inf         # a non-finite value in another
    arrays.u_applied[30_000, 1] = 79.0         # the applied thrust counts too
    arrays.q[31_000, 0] = np.nan               # a non-finite position: the path skips it
    path = tmp_path / "gaps.rrd"
    with Recording(path, "gaps", rrd_rate=100.0) as rec:
        run = rec.add_run("ppc_nn", arrays, model=model, u_min=U_MIN, u_max=U_MAX)
        for k in range(run.block, arrays.n, run.block):
            run.flush(k)
        run.finish("ok")
    lo, hi = _span(np.vstack([arrays.tau_cmd[:arrays.n], arrays.u_applied[:arrays.n]]))
    np.testing.assert_array_equal(run._thrust_span[0], lo)   # what the limit lines follow
    np.testing.assert_array_equal(run._thrust_span[1], hi)
    (travelled,) = Contents(path).static[paths.travelled_path("ppc_nn")]
    strip = np.asarray(travelled.column("LineStrips3D:strips").to_pylist()[0][0])
    ref = path_strip(arrays.q[:arrays.n, :3])
    np.testing.assert_allclose(strip, ref.astype(np.float32))


def test_path_decimation_keeps_evenly_spaced_distinct_rows():
    xyz = np.arange(3 * 50_001, dtype=np.float64).reshape(-1, 3)
    out = path_strip(xyz)
    assert len(out) == MAX_PATH_POINTS
    rows = out[:, 0] / 3
    assert rows[0] == 0 and rows[-1] == 50_000 and np.all(np.diff(rows) >= 1)
    np.testing.assert_array_equal(out, path_strip(xyz, all_finite=True))


def test_worker_thread_runs_in_order_skips_after_a_failure_and_raises_once():
    done = []
    w = WorkerThread("test-worker")
    w.submit(done.append, 1)
    w.submit(lambda: 1 / 0)
    w.submit(done.append, 2, check=False)                  # skipped: an earlier call failed
    w.submit(done.append, 3, always=True, check=False)     # runs anyway
    w.wait()
    assert done == [1, 3] and isinstance(w.error, ZeroDivisionError)
    with pytest.raises(ZeroDivisionError):
        w.submit(done.append, 4)
    w.submit(done.append, 5, always=True)                  # raised once: no second raise
    w.close()
    assert done == [1, 3, 5]
    w.raise_error()  # already raised


def test_the_last_block_ends_a_third_and_a_tenth_of_a_block_before_the_end():
    from auv_mj.run.loop import early_block_ends

    assert early_block_ends(20_000, 10_000) == (16_667, 19_000)
    assert early_block_ends(60_000, 10_000) == (56_667, 59_000)
    assert early_block_ends(500, 1000) == (167, 400)      # a run shorter than a block
    assert early_block_ends(13_000, 10_000) == (12_000,)  # a third would be in the block before
    assert early_block_ends(10_999, 10_000) == ()         # the last block is short already
    assert early_block_ends(20_001, 10_000) == ()
    assert early_block_ends(5, 1) == ()


def test_a_loop_hands_over_at_every_block_and_twice_before_the_end(tmp_path):
    from auv_mj.run.loop import prepare, simulate
    from auv_mj.scenario.loader import load_scenario

    root = Path(__file__).resolve().parents[2] / "scenarios"
    # the compiled block loop; the compiled plant stepped after a controller run from Python
    # (its compiled step switched off); the Python loop (the plant's numpy reference code)
    for scenario, ctrl, how in (("paper_nominal", "pid", "block"),
                                ("paper_nominal", "pid", "python controller"),
                                ("paper_current", "pid", "python loop")):
        sc = load_scenario(root / f"{scenario}.yaml",
                           ["simulation.duration=2.5", f"controllers=[{{name: {ctrl}}}]"])
        run = prepare(sc, sc.controllers[0], 0)
        if how == "python controller":
            run.controller.compiled = False
        if how == "python loop":
            run.plant.use_kernels(None)
        assert (run.plant.kernels is None) == (how == "python loop")
        seen: list[int] = []
        with Recording(tmp_path / f"{scenario}-{how.replace(' ', '_')}.rrd", scenario, rrd_rate=None,
                       background=True) as rec:
            res = simulate(sc, run, [rec], progress=seen.append)
        assert res.status == "ok"
        assert seen == [1000, 2000, 2167, 2400, 2500], seen  # 1000-row blocks, full rate
        assert rec.runs[0].sent == 2500


@pytest.mark.parametrize("background", [False, True])
def test_the_first_layout_is_the_only_one_and_never_takes_the_users_tab(
    tmp_path, model, background,
):
    plans = [envelope_plan("a", 0), envelope_plan("b", 1)]
    path = tmp_path / "compare.rrd"
    with Recording(path, "cmp", rrd_rate=100.0, plans=plans, background=background) as rec:
        for root, seed in (("a", 1), ("b", 2)):
            arrays = synthetic_arrays(23_456, seed=seed)
            run = rec.add_run(root, arrays, model=model, u_min=U_MIN, u_max=U_MAX)
            for k in range(run.block, arrays.n, run.block):
                run.flush(k)
            run.finish("ok")
    c = Contents(path)
    assert len(c.blueprints) == 1
    # no container of the layout says which tab is active (the viewer opens the first), so
    # no layout can send the user back to it
    names = {n for rb in c.blueprint_batches for n in rb.schema.names}
    assert not [n for n in names if "active_tab" in n.lower()]
    acts = activations(path)
    assert acts and all("make_active: false" in a for a in acts), acts


@pytest.mark.parametrize("background", [False, True])
def test_runs_added_without_plans_get_one_default_layout_at_close(tmp_path, model, background):
    path = tmp_path / "unplanned.rrd"
    with Recording(path, "unplanned", rrd_rate=100.0, background=background) as rec:
        for root, seed in (("a", 1), ("b", 2)):
            arrays = synthetic_arrays(23_456, seed=seed)
            run = rec.add_run(root, arrays, model=model, u_min=U_MIN, u_max=U_MAX)
            for k in range(run.block, arrays.n, run.block):
                run.flush(k)
            run.finish("ok")
    # no first layout (no plans): one at close, holding both runs, the same with and
    # without a thread
    c = Contents(path)
    assert len(c.blueprints) == 1
    from blueprint_reader import read_views

    assert {paths.velocity_true_estimated("a", "u"), paths.velocity_true_estimated("b", "u")} <= set(
        read_views(path)["u vs u_hat [m/s]"].contents)
    acts = activations(path)
    assert acts and all("make_active: false" in a for a in acts), acts
