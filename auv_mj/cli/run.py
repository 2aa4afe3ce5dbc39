"""``auv-mj run``, ``compare`` and ``validate``: one scenario's controllers, run or checked.

``run`` writes one recording per controller, ``compare`` one recording of them all; both
write every run's arrays (``<label>.npz``), ``summary.json`` and the tables. ``validate``
prepares every run (the plant, the controller, the reference) and writes nothing.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auv_mj.cli.common import (
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    labels_of,
    load,
    make_out_dir,
    printer,
)
from auv_mj.outputs.atomic import atomic_path
from auv_mj.outputs.npz import BackgroundWriter, save_npz
from auv_mj.outputs.report import markdown_report, summary_dict, write_summary, write_table
from auv_mj.run.assembly import PreparedRun, check_run_memory, prepare
from auv_mj.run.metrics import run_metrics
from auv_mj.run.results import RunResult
from auv_mj.run.task import performance_spec, reference_table
from auv_mj.scenario.schema import Scenario
from auv_mj.scenario.selection import select_controllers

#: Names of this module imported on first use (PEP 562): the loop and the recording pull in
#: Rerun (0.7-1.2 s), which ``validate`` and ``--no-rrd`` runs never use.
_LAZY = {"plan_of": "auv_mj.outputs.recording.layout", "Recording": "auv_mj.outputs.recording.file",
         "make_recording_id": "auv_mj.outputs.recording.file", "progress_bar": "auv_mj.run.loop",
         "simulate": "auv_mj.run.loop"}


def __getattr__(name: str) -> Any:
    """The names of :data:`_LAZY`, imported when first asked for (then module globals)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def _lazy(name: str) -> Any:
    """A name of :data:`_LAZY` as the module holds it now (so a monkeypatch is seen)."""
    return globals()[name] if name in globals() else __getattr__(name)


def _prepare_all(scenario: Scenario, indices: list[int],
                 reference_markers: bool = True) -> list[PreparedRun]:
    """Prepare the runs ``indices`` of ``scenario``; ``reference_markers``: draw the reference
    path into the model, for the recordings only (200 visual sites, no physics, but
    serialising them is most of the ~0.3 s of building the vehicle's MJCF)."""
    check_run_memory(scenario, runs=len(indices))  # before the reference tables exist
    tables = reference_table(scenario)
    vehicles: dict = {}  # one scenario, one vehicle: compiled once, copied per run
    return [prepare(scenario, scenario.controllers[i], i, tables,
                    reference_markers=reference_markers, vehicles=vehicles)
            for i in indices]


def _run_files(labels: Sequence[str], compare: bool, rrd: bool, per_run_rrd: bool) -> list[str]:
    """Names of every file ``run``/``compare`` writes in ``--out``."""
    names = ["summary.json", "table.md", "table.csv", *(f"{lb}.npz" for lb in labels)]
    if rrd and compare:
        names.append("comparison.rrd")
    if rrd and (not compare or per_run_rrd):
        names += [f"{lb}.rrd" for lb in labels]
    return names


def _save_npz(path: Path, result: RunResult) -> None:
    with atomic_path(path, suffix=".npz") as tmp:
        save_npz(tmp, result.arrays.trimmed())  # deflated where it pays (auv_mj.outputs.npz)


def performance_dict(scenario: Scenario) -> dict[str, list[float]]:
    """The scenario's prescribed envelope (``eta0``, ``eta_inf``, ``rate``, ``alpha``, ``beta``)."""
    spec = performance_spec(scenario)
    return {k: [float(v) for v in getattr(spec, k)]
            for k in ("eta0", "eta_inf", "rate", "alpha", "beta")}


def run_command(args: argparse.Namespace) -> int:
    """``auv-mj run``: every (or the ``--controller``) entry, one recording each."""
    return _execute(args, compare=False)


def compare_command(args: argparse.Namespace) -> int:
    """``auv-mj compare``: every (or the ``--controllers``) entry in one recording."""
    return _execute(args, compare=True)


def _execute(args: argparse.Namespace, compare: bool) -> int:
    scenario = load(args)
    if compare:
        wanted = labels_of(args.controllers)
    else:
        wanted = [args.controller] if args.controller else None
    indices = select_controllers(scenario, wanted, "--controllers" if compare else "--controller")
    # every bad input is caught before writing; without a recording nobody sees the markers
    runs = _prepare_all(scenario, indices, reference_markers=not args.no_rrd)
    files = _run_files([r.entry.label for r in runs], compare, not args.no_rrd,
                       getattr(args, "per_run_rrd", False))
    out = make_out_dir(args, scenario, files)
    seed = scenario.simulation.seed
    say = printer(args.quiet)
    entries, any_diverged, interrupted = [], False, False
    comparison = None
    rrd_rate = scenario.recording.rrd_rate_hz
    simulate, progress_bar = _lazy("simulate"), _lazy("progress_bar")
    if args.no_rrd:  # the plans only describe recordings: without one, Rerun is not imported
        plans: list[Any] = [None] * len(runs)
    else:
        plan_of, Recording, make_recording_id = (  # noqa: N806 -- the imported names
            _lazy("plan_of"), _lazy("Recording"), _lazy("make_recording_id"))
        plans = [plan_of(scenario, run, i) for i, run in enumerate(runs)]
    writer = BackgroundWriter()  # a run's npz is written while the next one steps
    if compare and not args.no_rrd:
        comparison = Recording(out / "comparison.rrd",
                               make_recording_id(scenario.name, "comparison", seed),
                               rrd_rate=rrd_rate, plans=plans, background=True)
    try:
        for run, plan in zip(runs, plans, strict=True):
            label = run.entry.label
            recs = [comparison] if comparison is not None else []
            own = None
            if not args.no_rrd and (not compare or args.per_run_rrd):
                own = Recording(out / f"{label}.rrd", make_recording_id(scenario.name, label, seed),
                                rrd_rate=rrd_rate, plans=[plan], background=True)
                recs.append(own)
            bar = None if args.quiet else progress_bar(scenario.simulation.n_steps, label)
            try:
                last = [0]

                def tick(n: int, bar=bar, last=last) -> None:
                    if bar is not None:
                        bar.update(n - last[0])
                        last[0] = n

                result = simulate(scenario, run, recs, progress=tick)
                writer.submit(_save_npz, out / f"{label}.npz", result)
                entry = run_metrics(result, performance_spec(scenario), run.plant.u_min,
                                    run.plant.u_max, gain=run.plant.gain,
                                    thrusters=run.plant.thrusters)
                for rec in recs:  # the run card: this run's line, from this entry
                    rec.run_card(entry)
            finally:
                if bar is not None:
                    bar.close()
                if own is not None:
                    own.close()
                    interrupted |= own.interrupted
            entry["limits"] = {"u_min": [float(v) for v in run.plant.u_min],
                               "u_max": [float(v) for v in run.plant.u_max]}
            if scenario.randomize is not None:  # without the section the entry is unchanged
                entry["randomized"] = scenario.randomized
            entries.append(entry)
            any_diverged |= result.status != "ok"
            n = result.arrays.n
            rate = n / result.wall_time_s if result.wall_time_s > 0 else float("nan")
            say(f"{label}: {result.status}"
                + (f" ({result.reason})" if result.reason else "")
                + f", {n} steps in {result.wall_time_s:.2f} s ({rate:,.0f} steps/s)"
                + "".join(f"\n  note: {note}" for note in entry["notes"])
                + (f"\n  stepping: {result.stepping}" if result.stepping != "compiled" else ""))
            if result.status == "interrupted":
                interrupted = True
                break
    except KeyboardInterrupt:  # between two runs, or while saving one
        interrupted = True
    finally:
        try:
            if comparison is not None:
                comparison.close()  # waits for its background sends (through Ctrl-C too)
                interrupted |= comparison.interrupted
        finally:
            writer.close()  # every npz complete (waits through Ctrl-C); raises nothing here
    interrupted |= writer.interrupted
    writer.raise_error()  # a failed write fails the command, as before
    summary = summary_dict(scenario.name, seed, entries)
    if interrupted:
        summary["status"] = "interrupted"
        summary["runs_not_done"] = [r.entry.label for r in runs[len(entries):]]
    summary["performance"] = performance_dict(scenario)  # for `auv-mj plot` (e/eta)
    write_summary(out / "summary.json", summary)
    write_table(out / "table.md", summary)
    write_table(out / "table.csv", summary)
    say("")
    say(markdown_report(summary))
    if getattr(args, "plot", False):
        from auv_mj.outputs.plots import plot_output

        figures = plot_output(out, out / "figures", ["png"])
        say(f"{len(figures)} figures in {out / 'figures'}")
    say(f"outputs in {out}")
    if interrupted:
        print(f"interrupted: the runs done are in {out}, marked \"status\": \"interrupted\"",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_DIVERGED if any_diverged else EXIT_OK


def validate_command(args: argparse.Namespace) -> int:
    """``auv-mj validate``: load the scenario and prepare every run; write nothing."""
    scenario = load(args)
    _prepare_all(scenario, list(range(len(scenario.controllers))), reference_markers=False)
    if not args.quiet:
        sim = scenario.simulation
        print(f"{args.scenario}: ok - {scenario.name}: {sim.n_steps} steps of {sim.dt:g} s, "
              f"controllers: {', '.join(scenario.controller_labels())}")
    return EXIT_OK


