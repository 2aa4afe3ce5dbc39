"""``auv-mj league``: every controller on every task of a directory, tuned alike, judged
alike (the protocol: :mod:`auv_mj.studies.league`; its files:
:mod:`auv_mj.studies.league.outputs`, written from here only)."""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import sys
import time
from pathlib import Path

from auv_mj import limits
from auv_mj.cli.common import (
    EXIT_DIVERGED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    base_overrides,
    check_jobs,
    labels_of,
    printer,
)
from auv_mj.outputs.atomic import atomic_write
from auv_mj.scenario.errors import ScenarioError
from auv_mj.studies import sweep
from auv_mj.studies.league.outputs import markdown_report, write_outputs
from auv_mj.studies.league.protocol import LeagueResult, Protocol
from auv_mj.studies.league.runner import run_league
from auv_mj.studies.league.tasks import plan_tasks

#: The files ``league`` writes in ``--out`` (auv_mj.studies.league.outputs).
LEAGUE_FILES = ("league.json", "league.md", "league.csv", "league.png", "league_pareto.png",
                "league_tuning.png")


def _protocol(args: argparse.Namespace, directory: Path, seeds: list[int]) -> Protocol:
    try:
        tune_seeds = sweep.parse_seeds(args.tune_seeds)
    except ValueError as exc:
        raise sweep.scenario_error(directory, "--tune-seeds", exc) from None
    checks = (("--tune-trials", args.tune_trials >= 0, "a trial count >= 0"),
              ("--alpha", 0 < args.alpha < 1, "a level in (0, 1)"),
              ("--effort-weight", math.isfinite(args.effort_weight) and args.effort_weight >= 0,
               "a finite weight >= 0"),
              ("--seed", args.seed >= 0, "a seed >= 0"))
    for flag, ok, what in checks:
        if not ok:
            raise ScenarioError(directory, flag, f"expected {what}, got "
                                f"{getattr(args, flag[2:].replace('-', '_'))}")
    return Protocol(evaluation_seeds=tuple(seeds), tuning_seeds=tuple(tune_seeds),
                    trials=args.tune_trials, primary=args.primary,
                    effort_weight=args.effort_weight, alpha=args.alpha, league_seed=args.seed)


def league_command(args: argparse.Namespace) -> int:
    """Run ``auv-mj league``; returns the exit status (0 ok, 1 a run not ok; bad input
    raises :class:`ScenarioError` before anything is written)."""
    directory = Path(args.directory)
    try:
        seeds = sweep.parse_seeds(args.seeds)
    except ValueError as exc:
        raise sweep.scenario_error(directory, "--seeds", exc) from None
    protocol = _protocol(args, directory, seeds)
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    check_jobs(directory, jobs)
    base = base_overrides(args)
    wanted = labels_of(args.controllers)
    planned = plan_tasks(directory, seeds, base, wanted, args.all_seeds,
                         protocol)  # bad input first
    out = args.out or Path("runs") / f"league-{_dt.datetime.now():%Y%m%d-%H%M%S}"
    if out.exists() and not out.is_dir():
        raise ScenarioError(directory, "--out", f"expected a directory, but {out} is a file")
    try:  # the whole layout before the first run: no exit 3 after hours of runs
        limits.check_output_dir(out)
        limits.check_output_files(out, LEAGUE_FILES)
        limits.check_output_folders(out, ["runs", "tuning"])
    except ValueError as exc:
        raise ScenarioError(directory, "--out", str(exc)) from None
    say = printer(args.quiet)

    def done(entry: dict) -> None:
        say(f"  {entry['controller']} seed {entry['seed']}: {entry['status']}"
            + (f" ({entry['reason']})" if entry.get("reason") else ""))

    def tuned(record: dict) -> None:
        how = "cached" if record.get("cached") else f"{record['trials']} trials"
        say(f"  tuned {record['controller']} on {record['task']} ({how}): "
            f"best {record['best_value']:.4g}")

    total = len(planned)
    started = time.perf_counter()
    finished: list[LeagueResult] = []

    def task_done(partial: LeagueResult) -> None:
        finished[:] = [partial]
        out.mkdir(parents=True, exist_ok=True)
        final = len(partial.tasks) == total
        write_outputs(partial, out, figure=final and not args.no_figure)
        say(f"task {len(partial.tasks)}/{total} done: {partial.tasks[-1].name} "
            f"({time.perf_counter() - started:.0f} s so far)")

    out.mkdir(parents=True, exist_ok=True)
    try:
        league = run_league(directory, seeds, base_overrides=base, controllers=wanted,
                            jobs=jobs, all_seeds=args.all_seeds, on_result=done,
                            planned=planned, on_task=task_done, protocol=protocol, out=out,
                            resume=args.resume, on_tuned=tuned)
    except KeyboardInterrupt:  # the tasks finished are kept, the league marked interrupted
        partial = finished[0] if finished else LeagueResult(directory, list(seeds), [],
                                                            protocol=protocol)
        write_outputs(partial, out, figure=False)
        done_names = {t.name for t in partial.tasks}
        record = json.loads((out / "league.json").read_text(encoding="utf-8"))
        record["status"] = "interrupted"
        record["tasks_not_done"] = [t.name for t, _ in planned if t.name not in done_names]
        atomic_write(out / "league.json", json.dumps(record, indent=2, allow_nan=False,
                                                    ensure_ascii=False) + "\n")
        print(f"interrupted: {len(partial.tasks)} of {total} tasks finished, kept in {out} "
              f"(league.json marked \"status\": \"interrupted\"; the runs in {out / 'runs'}); "
              "--resume with the same --out reuses them", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    if not league.tasks:
        write_outputs(league, out, figure=False)
    say(markdown_report(league))
    say(f"outputs in {out} ({time.perf_counter() - started:.0f} s)")
    return EXIT_DIVERGED if league.any_diverged else EXIT_OK
