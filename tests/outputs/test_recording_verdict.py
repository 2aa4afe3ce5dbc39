"""Recordings that give the verdict (issue 26), read back from what ``auv-mj compare`` wrote:
e/eta for every run, the run card equal to ``summary.json``, one layout that never takes the
user's tab, fixed ranges on the 1-2-5 grid; and the card's and the ranges' rules on their own.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from blueprint_reader import read_views
from test_recording import Contents, on_125_grid
from test_recording_background import activations

from auv_mj.cli.dispatch import main
from auv_mj.outputs.recording import paths
from auv_mj.outputs.recording.layout import nice_range
from auv_mj.outputs.run_card import COLUMNS, envelope_verdict, run_card_markdown
from auv_mj.run.results import DOF_NAMES

REPO = Path(__file__).resolve().parents[2]
HEAVY = REPO / "scenarios" / "bluerov2_heavy_helix.yaml"


@pytest.fixture(scope="module")
def heavy_out(tmp_path_factory) -> Path:
    """A short Heavy helix comparison (ppc_nn, nppofc, pid; placed thrusters), with --plot."""
    out = tmp_path_factory.mktemp("verdict") / "heavy"
    assert main(["compare", str(HEAVY), "--out", str(out), "--duration", "0.4", "--quiet",
                 "--plot"]) == 0
    return out


def _card_text(path: Path) -> str:
    batches = Contents(path).static[paths.RUN_CARD]
    return batches[-1].column("TextDocument:text").to_pylist()[0][0]


def test_every_run_has_its_e_over_eta_series_and_panels(heavy_out):
    summary = json.loads((heavy_out / "summary.json").read_text())
    roots = [r["controller"] for r in summary["runs"]]
    assert roots == ["ppc_nn", "nppofc", "pid"]
    c = Contents(heavy_out / "comparison.rrd")
    views = read_views(heavy_out / "comparison.rrd")
    for dof in DOF_NAMES:
        for root in roots:  # pid and nppofc leave the envelope: they are judged all the same
            t, r = c.scalars(paths.normalised_ratio(root, dof))
            assert len(t) >= 8 and np.isfinite(r).all()  # 0.4 s at the default 20 Hz
        panel = views[f"e_{dof}/eta_{dof} [-] vs -alpha, beta"]
        assert {paths.normalised_ratio(root, dof) for root in roots} <= set(panel.contents)
    # e/eta = e beta / upper, from the run's own arrays
    a = np.load(heavy_out / "pid.npz")
    beta = np.asarray(summary["performance"]["beta"], dtype=float)
    t, r = c.scalars(paths.normalised_ratio("pid", "x"))
    k = np.searchsorted(a["t"], t * 1e-9 - 1e-12)
    e = a["q"][k, 0] - a["q_ref"][k, 0]
    np.testing.assert_allclose(r[:, 0], e * beta[0] / a["envelope_upper"][k, 0],
                               rtol=1e-12, atol=1e-15)


def test_the_run_card_says_what_summary_json_says(heavy_out):
    summary = json.loads((heavy_out / "summary.json").read_text())
    card = _card_text(heavy_out / "comparison.rrd")
    assert card == run_card_markdown(summary["runs"])
    assert (heavy_out / "figures" / "run_card.md").read_text() == card, "plot writes the same"
    lines = card.strip().splitlines()
    assert lines[0] == "| " + " | ".join(COLUMNS) + " |" and len(lines) == 2 + 3
    for line, entry in zip(lines[2:], summary["runs"], strict=True):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[0] == entry["controller"] and cells[1].startswith(entry["status"])
        # independent reading of the same entry
        sat = entry["saturation_fraction"]["any"]
        assert float(cells[3].removesuffix(" %")) == pytest.approx(100 * sat, rel=5e-3, abs=1e-12)
        assert float(cells[4]) == pytest.approx(entry["max_abs_command"]["overall"], rel=1e-3)
        pos, ang = (float(v) for v in cells[5].split("/"))
        m = entry["metrics"]
        assert pos == pytest.approx(max(m[d]["e_f"] for d in ("x", "y", "z")), rel=5e-3)
        assert ang == pytest.approx(max(m[d]["e_f"] for d in ("phi", "theta", "psi")), rel=5e-3)
        inside = all(m[d]["envelope_inside"] for d in DOF_NAMES)
        assert (cells[2] == "yes") == inside
        assert cells[6] == entry["stepping"]


def test_the_comparison_has_one_layout_and_never_takes_the_users_tab(heavy_out):
    path = heavy_out / "comparison.rrd"
    assert len(Contents(path).blueprints) == 1
    acts = activations(path)
    assert acts and all("make_active: false" in a for a in acts), acts


def test_every_fixed_panel_range_is_on_the_125_grid(heavy_out):
    views = read_views(heavy_out / "comparison.rrd")
    ranged = {name: v.y_range for name, v in views.items() if v.y_range is not None}
    assert len(ranged) == 12, sorted(ranged)  # the e/eta and the error panels
    for name, (lo, hi) in ranged.items():
        assert on_125_grid(lo, hi), (name, lo, hi)


def test_nice_range_rounds_out_to_three_or_more_labelled_ticks():
    assert nice_range(-0.081, 0.081) == pytest.approx((-0.15, 0.15))  # the Heavy's e_x at 60 s
    assert nice_range(-12.0, 18.0) == pytest.approx((-15.0, 25.0))
    assert nice_range(-1.2, 1.2) == pytest.approx((-1.5, 1.5))
    assert nice_range(0.0, 1.0) == pytest.approx((-1.5, 1.5))
    rng = np.random.default_rng(3)
    for _ in range(2000):
        span = rng.uniform(0.1, 10) * 10.0 ** rng.integers(-6, 6)
        lo = span * rng.uniform(-20, 20)
        hi = lo + span
        a, b = nice_range(lo, hi)
        tol = 1e-9 * (b - a)  # a bound a hair off a tick is taken as on it
        assert a <= lo + tol and b >= hi - tol and on_125_grid(a, b), (lo, hi, a, b)
        assert b - a <= 8.0 * (hi - lo) * (1 + 1e-9), "rounded, not blown up"
        # three multiples of a power of ten inside, at most six in the range (labelled)
        p = 10.0 ** np.ceil(np.log10((hi - lo) / 5.0) - 1e-12)
        inside = np.arange(np.ceil(a / p - 1e-9), np.floor(b / p + 1e-9) + 1)
        inside = inside[(inside * p > a + tol) & (inside * p < b - tol)]
        assert len(inside) >= 3 and (b - a) / p <= 7.0 + 1e-9, (lo, hi, a, b)


def test_the_envelope_verdict_names_the_first_exit():
    def entry(first: dict[str, float | None]) -> dict:
        return {"metrics": {d: {"envelope_inside": first.get(d) is None,
                                "envelope_first_violation": first.get(d)} for d in DOF_NAMES}}

    assert envelope_verdict(entry({})) == "yes"
    assert envelope_verdict(entry({"z": 3.25, "psi": 1.5})) == "no: first exit at t = 1.500 s in psi"
    assert envelope_verdict(entry({"x": 0.0, "y": 0.0})) == "no: first exit at t = 0.000 s in x, y"
