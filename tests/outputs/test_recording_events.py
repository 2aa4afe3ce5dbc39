"""A run's timed events in its recording (event log lines, a marker on every panel) and
in its figures."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest
from test_recording import Contents

from auv_mj.cli import EXIT_OK, main
from auv_mj.outputs.plots import event_times, load_runs, mark_events, run_figures
from auv_mj.outputs.recording import paths
from auv_mj.outputs.recording.file import Recording
from auv_mj.run.loop import prepare, simulate
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES
from auv_mj.scenario.loader import load_scenario

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def failure_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("failure")
    sc = load_scenario(ROOT / "scenarios/bluerov2_heavy_thruster_failure.yaml",
                       ["simulation.duration=0.6", "events.0.time=0.25",
                        "controllers=[{name: pid, params: {kp: 40, kd: 30}}]"])
    run = prepare(sc, sc.controllers[0], 0)
    with Recording(out / "run.rrd", "events-test") as rec:
        res = simulate(sc, run, [rec])
    return sc, res, out


def test_events_are_in_the_log_and_on_every_panel(failure_run):
    sc, res, out = failure_run
    c = Contents(out / "run.rrd")
    t, texts = c.texts(paths.events("pid"))
    hit = [(ti, x) for ti, x in zip(t, texts, strict=True) if x.startswith("event:")]
    assert hit == [(250_000_000, "event: thruster 2 (thruster3) efficiency 0 (known: "
                                 "reallocated, all six DOFs actuated)")]
    a = res.arrays
    panels = [paths.tracking_event("pid", d) for d in DOF_NAMES] + [
        paths.thrust_event("pid", act) for act in ACTUATOR_NAMES] + [
        paths.thruster_event("pid", f"thruster{i}") for i in range(1, 9)] + [
        paths.velocity_event("pid", nu) for nu in paths.NU_NAMES]
    for marker in panels:
        tm, v = c.scalars(marker)
        assert list(tm) == [250_000_000], marker
    _, v = c.scalars(paths.tracking_event("pid", "x"))
    assert v[0, 0] == pytest.approx(a.q[250, 0] - a.q_ref[250, 0])
    _, v = c.scalars(paths.thruster_event("pid", "thruster3"))
    assert v[0, 0] == 0.0  # what the reallocation commands of the dead thruster


def test_figures_mark_the_events(tmp_path):
    assert main(["compare", str(ROOT / "scenarios/bluerov2_heavy_thruster_failure.yaml"),
                 "--out", str(tmp_path), "--duration", "0.6", "--set", "events.0.time=0.25",
                 "--controllers", "pid", "--no-rrd", "--quiet"]) == EXIT_OK
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    (ev,) = summary["runs"][0]["events"]
    assert (ev["time"], ev["applied_at"], ev["kind"], ev["known"], ev["thruster"]) == (
        0.25, 0.25, "thruster", True, 2)
    assert ev["unactuated"] == [] and len(ev["wrench_min"]) == 6
    with np.load(tmp_path / "pid.npz") as z:  # the arrays keep their shapes
        assert z["thrust_cmd"].shape == z["thrust_applied"].shape == (600, 8)
        assert np.all(z["thrust_applied"][250:, 2] == 0.0)
    figs = run_figures(tmp_path)
    _, runs = load_runs(tmp_path)
    assert event_times(runs) == [0.25]
    for name, fig in figs.items():
        if name == "path_3d":
            continue
        for ax in fig.axes:
            lo, hi = ax.get_xlim()
            if not lo <= 0.25 <= hi:  # (the steady view shows the final window only)
                continue
            xs = [line.get_xdata() for line in ax.get_lines() if line.get_linestyle() == ":"]
            assert any(np.allclose(x, 0.25) for x in xs), name


def test_mark_events_keeps_the_view():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1])
    ax.set_xlim(0.4, 1.0)
    mark_events(fig, [0.2, 0.5])
    assert ax.get_xlim() == (0.4, 1.0)
    assert len([ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]) == 1
