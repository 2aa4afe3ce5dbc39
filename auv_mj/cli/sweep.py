"""``auv-mj sweep``: every controller over seeds x a grid of overrides, on a backend."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auv_mj.cli.common import (
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    base_overrides,
    check_jobs,
    check_resume_has_out,
    labels_of,
    load,
    make_backend,
    make_out_dir,
    printer,
    progress_bar,
    resume_command,
    seeds_of,
)
from auv_mj.outputs.atomic import atomic_write
from auv_mj.outputs.report import write_summary, write_table
from auv_mj.scenario.schema import Scenario
from auv_mj.scenario.selection import select_controllers


def sweep_command(args: argparse.Namespace) -> int:
    """Check every point, then run the sweep (exit 1 if a run diverged, 130 if interrupted)."""
    from auv_mj.studies import sweep

    scenario = load(args)  # the base scenario (file, --set, --duration) must be valid
    base = base_overrides(args)
    if args.rrd_rate is not None:
        base.append(f"recording.rrd_rate={args.rrd_rate}")
    seeds = seeds_of(args, scenario)
    try:
        grid = sweep.parse_grid(args.grid)
    except ValueError as exc:
        raise sweep.scenario_error(args.scenario, "--grid", exc) from None
    check_jobs(args.scenario, args.jobs)
    indices = select_controllers(scenario, labels_of(args.controllers), "--controllers")
    try:
        points = sweep.expand_points(seeds, grid)
        sweep.check_run_count(len(points) * len(indices), "runs (points x controllers)")
    except ValueError as exc:
        raise sweep.scenario_error(args.scenario, "--grid" if grid else "--seeds", exc) from None
    n_runs = len(points) * len(indices)
    backend = _early_process_backend(args, n_runs)
    try:
        # all bad input before writing
        sweep.check_points(args.scenario, base, points, indices, jobs=min(args.jobs, n_runs))
        check_resume_has_out(args, "sweep")
        jobs = sweep.plan_runs(args.scenario, base, points, indices, keep_arrays=args.npz)
        if backend is None:
            backend = make_backend(args)
        return _run_sweep(args, scenario, points, jobs, backend)
    finally:
        if backend is not None:
            backend.close()


def _early_process_backend(args: argparse.Namespace, n_runs: int):
    """The local process backend with its workers starting now, or None (another backend,
    or flags :func:`auv_mj.cli.common.make_backend` will refuse, in their usual order).

    A worker's start (a fresh interpreter importing the loop) takes 1-3 s; started before
    :func:`auv_mj.studies.sweep.check_points`, it overlaps the driver's validation of every point.
    """
    if args.backend != "process" or args.address is not None or (
            args.run_timeout is not None and not args.run_timeout > 0):
        return None
    from auv_mj.studies import sweep

    backend = make_backend(args)
    backend.prestart(sweep.execute_run, n_runs)
    return backend


def _run_sweep(args: argparse.Namespace, scenario: Scenario, points: list, jobs: list,
               backend) -> int:
    from auv_mj.studies import sweep

    files = ["sweep.json", "sweep.csv", "sweep.md"]
    if args.npz:
        files += [f"{j.label}-p{j.point.index:04d}.npz" for j in jobs]
    out = make_out_dir(args, scenario, files, folders=["runs"])
    cache = sweep.RunCache(out / "runs")
    npz_dir = out if args.npz else None
    say = printer(args.quiet)
    bar = None if args.quiet else progress_bar(len(jobs), "sweep")
    finished = [0]

    def done(entry: dict, from_cache: bool) -> None:
        finished[0] += 1
        if bar is not None:
            bar.update(1)
        elif entry["status"] != "ok" and not from_cache:
            say(f"{entry['controller']} seed {entry['seed']} {entry['overrides']}: "
                f"{entry['status']} ({entry['reason']})")

    try:
        result = sweep.run_sweep(jobs, backend, cache=cache, resume=args.resume,
                                 npz_dir=npz_dir, on_result=done)
    except sweep.SweepInterrupted as stop:
        if bar is not None:
            bar.close()
            bar = None
        # the runs finished are kept and marked: sweep.json lists them, status interrupted
        _write_sweep(out, points, stop.result, interrupted=True,
                     not_done=[{"controller": j.label, "point": j.point.index,
                                "seed": j.point.seed} for j in stop.not_done])
        print(f"interrupted: {finished[0]} of {len(jobs)} runs finished, kept in "
              f"{out / 'sweep.json'} and {out / 'runs'}; resume with:\n  "
              f"{resume_command(args, out)}", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    finally:
        if bar is not None:
            bar.close()
    if args.resume:
        say(f"resumed: {len(jobs) - result.executed} of {len(jobs)} runs were already "
            f"finished, {result.executed} run now")
    report = _write_sweep(out, points, result)
    say(report)
    say(f"outputs in {out}")
    return EXIT_DIVERGED if result.any_diverged else EXIT_OK


def _write_sweep(out: Path, points: list, result, interrupted: bool = False,
                 not_done: list | None = None) -> str:
    """``sweep.json``, ``sweep.csv`` and ``sweep.md`` of the runs in ``result``; an
    interrupted sweep's files say ``"status": "interrupted"`` and list the runs not done.
    Returns the markdown report."""
    from auv_mj.studies import sweep

    stats = sweep.aggregate(result.runs)
    summary = {"scenario": result.scenario, "seed": None,
               "points": [{"index": p.index, "seed": p.seed, "overrides": list(p.overrides)}
                          for p in points],
               "stepping": sweep.stepping_paths(result.runs),
               "runs": result.runs, "statistics": stats}
    if interrupted:
        summary["status"] = "interrupted"
        summary["runs_not_done"] = not_done or []
    write_summary(out / "sweep.json", summary)
    write_table(out / "sweep.csv", summary)
    report = sweep.markdown_summary(result.scenario, points, stats, result.runs)
    if interrupted:
        report += (f"\n\n**Interrupted**: {len(not_done or [])} runs not done "
                   "(`--resume` runs them).\n")
    atomic_write(out / "sweep.md", report)  # replaces a link planted there, never follows it
    return report
