"""The recording options of the command line: ``--rrd-rate``, the layout, compressed npz."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from blueprint_reader import read_views
from rerun.chunk import RrdReader

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from auv_mj.outputs.recording import paths

REPO = Path(__file__).resolve().parents[2]
NOMINAL = REPO / "scenarios" / "paper_nominal.yaml"
# the paper's envelope controller beside one that needs no envelope
WITH_PID = ("--set", "controllers.1.name=pid")


def scalars(path: Path, entity: str) -> tuple[np.ndarray, np.ndarray]:
    ts, vs = [], []
    for ch in RrdReader(path).stream().to_chunks():
        if ch.entity_path != entity or ch.is_static:
            continue
        rb = ch.to_record_batch()
        ts.append(rb.column("sim_time").cast("int64").to_numpy())
        vs += rb.column("Scalars:scalars").to_pylist()
    t = np.concatenate(ts)
    o = np.argsort(t, kind="stable")
    return t[o], np.asarray(vs, dtype=np.float64)[o]


@pytest.fixture(scope="module")
def compare_out(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cmp") / "out"
    assert main(["compare", str(NOMINAL), "--out", str(out), "--duration", "0.5", "--quiet",
                 *WITH_PID]) == EXIT_OK
    return out


def test_default_rate_records_every_fiftieth_step_equal_to_the_npz(compare_out):
    with np.load(compare_out / "ppc_nn.npz") as z:
        t, q, q_ref, tau = z["t"], z["q"], z["q_ref"], z["tau_cmd"]
    assert len(t) == 500, "the npz keeps every step"
    rows = np.r_[np.arange(0, 500, 50), 499]  # the default 20 Hz of a 1 ms step
    path = compare_out / "comparison.rrd"
    t_rec, e = scalars(path, paths.tracking_error("ppc_nn", "x"))
    np.testing.assert_array_equal(t_rec, np.rint(t[rows] * 1e9).astype(np.int64))
    np.testing.assert_array_equal(e[:, 0], (q - q_ref)[rows, 0])
    _, pair = scalars(path, paths.thrust_commanded_applied("ppc_nn", "yaw"))
    # the command is drawn clipped to 1.5 x the paper's +-80 N m (the npz keeps it)
    np.testing.assert_array_equal(pair[:, 0], np.clip(tau[rows, 5], -120.0, 120.0))


def test_npz_files_are_compressed(compare_out):
    for name in ("ppc_nn.npz", "pid.npz"):
        with zipfile.ZipFile(compare_out / name) as zf:
            assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_DEFLATED}


def test_layout_from_a_real_comparison_has_e_over_eta_for_every_run(compare_out):
    views = read_views(compare_out / "comparison.rrd", which=0)
    # envelope of the paper at half the 0.5 s run, widened by 1.2, rounded out
    eta = (np.array([1.0, 1, 1, 1, 1, 2]) - np.array([0.002] * 3 + [0.02] * 3)) \
        * np.exp(-0.2 * 0.25) + np.array([0.002] * 3 + [0.02] * 3)
    alpha, beta = np.array([10.0, 10, 10, 0.3, 0.3, 0.5]), np.array([15.0, 15, 15, 0.3, 0.3, 0.5])
    for i, (dof, unit) in enumerate(zip(["x", "y", "z", "phi", "theta", "psi"],
                                        ["m"] * 3 + ["rad"] * 3, strict=True)):
        lo, hi = views[f"e_{dof} [{unit}]"].y_range
        assert lo <= -1.2 * alpha[i] * eta[i] and hi >= 1.2 * beta[i] * eta[i]
        assert hi - lo <= 8 * 1.2 * (alpha[i] + beta[i]) * eta[i]
        n = views[f"e_{dof}/eta_{dof} [-] vs -alpha, beta"].contents
        assert paths.normalised_ratio("ppc_nn", dof) in n
        assert paths.normalised_ratio("pid", dof) in n, "pid is judged against it too"
    entities = {ch.entity_path for ch in RrdReader(compare_out / "comparison.rrd").stream()
                .to_chunks()}
    assert paths.normalised_ratio("ppc_nn", "x") in entities
    assert paths.normalised_ratio("pid", "x") in entities


def test_rrd_rate_full_records_every_step_and_a_scenario_key_sets_it(tmp_path, capsys):
    out = tmp_path / "full"
    assert main(["run", str(NOMINAL), "--out", str(out), "--duration", "0.2", "--quiet",
                 "--controller", "nppofc", "--rrd-rate", "full"]) == EXIT_OK
    t, _ = scalars(out / "nppofc.rrd", paths.tracking_error("nppofc", "z"))
    assert len(t) == 200
    out = tmp_path / "key"
    assert main(["run", str(NOMINAL), "--out", str(out), "--duration", "0.2", "--quiet",
                 "--controller", "nppofc", "--set", "recording.rrd_rate=20"]) == EXIT_OK
    t, _ = scalars(out / "nppofc.rrd", paths.tracking_error("nppofc", "z"))
    assert (t // 1_000_000).tolist() == [0, 50, 100, 150, 199]


@pytest.mark.parametrize("value", ["fast", "0", "-5"])
def test_bad_rrd_rate_is_bad_input_and_writes_nothing(tmp_path, capsys, value):
    out = tmp_path / "bad"
    assert main(["compare", str(NOMINAL), "--out", str(out), "--duration", "0.1",
                 "--rrd-rate", value]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "paper_nominal.yaml: recording.rrd_rate: expected a positive rate in Hz or 'full'" \
        in err and "Traceback" not in err
    assert not out.exists()
