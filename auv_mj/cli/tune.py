"""``auv-mj tune``: search a controller entry's parameters with Optuna (TPE)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auv_mj import limits
from auv_mj.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    base_overrides,
    check_jobs,
    check_resume_has_out,
    load,
    make_backend,
    make_out_dir,
    printer,
    progress_bar,
    resume_command,
    seeds_of,
)
from auv_mj.outputs.atomic import atomic_write
from auv_mj.outputs.report import write_summary
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.search_space import parse_space
from auv_mj.scenario.selection import select_controllers


def _stepping(trials: list[dict]) -> list[str]:
    """The stepping paths of the trials' runs (``tune.json``'s ``stepping``)."""
    from auv_mj.studies.sweep import stepping_paths

    return stepping_paths(r for trial in trials for r in trial["runs"])


def tune_command(args: argparse.Namespace) -> int:
    """Check the space, flags and both ends of every range, then tune; write ``tune.json``
    and the tuned scenario file."""
    from auv_mj.studies import sweep, tune

    scenario = load(args)
    base = base_overrides(args)
    seeds = seeds_of(args, scenario)
    index = select_controllers(scenario, [args.controller], "--controller")[0]
    label = scenario.controllers[index].label
    penalty = tune.DEFAULT_PENALTY if args.penalty is None else args.penalty
    checks = [("--space", lambda: parse_space(args.space)),
              ("--weights", lambda: tune.parse_weights(args.weights)),
              ("--objective", lambda: tune.check_metric(args.objective)),
              ("--penalty", lambda: tune.check_penalty(penalty))]
    parsed = {}
    for flag, parse in checks:
        try:
            parsed[flag] = parse()
        except ValueError as exc:
            raise sweep.scenario_error(args.scenario, flag, exc) from None
    dims = tune.bind_scales(args.scenario, base, index, parsed["--space"])
    objective = tune.Objective(args.objective, parsed["--weights"], penalty)
    if args.trials < 1:
        raise ScenarioError(args.scenario, "--trials",
                            f"expected a positive count, got {args.trials}")
    check_jobs(args.scenario, args.jobs)
    if args.trials > limits.MAX_SWEEP_RUNS:
        raise ScenarioError(args.scenario, "--trials", f"expected at most "
                            f"{limits.MAX_SWEEP_RUNS:,} trials, got {args.trials:,}")
    if not 0 <= args.sampler_seed < 2**32:
        raise ScenarioError(args.scenario, "--sampler-seed", f"expected a seed in 0..2**32 - 1, "
                            f"got {args.sampler_seed}")
    tune.check_space(args.scenario, base, index, dims, seeds[0])
    tuned_name = f"{Path(args.scenario).stem.removesuffix('-tuned')}-tuned.yaml"  # chainable
    backend = make_backend(args)
    try:
        check_resume_has_out(args, "tuning")
        out = make_out_dir(args, scenario, files=["tune.json", tuned_name], folders=["runs"])
        say = printer(args.quiet)
        bar = None if args.quiet else progress_bar(args.trials, f"tune {label}")
        if bar is not None:
            bar.unit, bar.unit_scale = "trial", False

        def done(record: dict, best: float) -> None:
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"best {best:.5g}")
            else:
                say(f"trial {record['number'] + 1}/{args.trials}: {record['value']:.6g} "
                    f"({record['status']}), best {best:.6g}")

        try:
            result = tune.tune(args.scenario, base, index, dims, objective, seeds, args.trials,
                               backend, sampler_seed=args.sampler_seed,
                               batch=max(1, args.jobs // len(seeds)), on_trial=done,
                               cache=sweep.RunCache(out / "runs"), resume=args.resume)
        finally:
            if bar is not None:
                bar.close()
    except tune.TuneInterrupted as stop:  # the trials finished are kept, marked interrupted
        partial = stop.result()
        summary = {"scenario": scenario.name, "controller": label, "seeds": seeds,
                   "objective": objective.describe(), "space": [d.as_dict() for d in dims],
                   "sampler": {"name": "TPESampler", "seed": args.sampler_seed},
                   "status": "interrupted", "trials_planned": args.trials,
                   "stepping": _stepping(stop.records),
                   "trials": stop.records,
                   "best": partial.best if partial else None,
                   "best_value": partial.best_value if partial else None,
                   "history": stop.history, "tuned_scenario": None}
        write_summary(out / "tune.json", summary)
        print(f"interrupted: {len(stop.records)} of {args.trials} trials finished, kept in "
              f"{out / 'tune.json'} and {out / 'runs'}; resume with:\n  "
              f"{resume_command(args, out)}", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    finally:
        backend.close()
    summary = {"scenario": scenario.name, "controller": label, "seeds": seeds,
               "objective": objective.describe(), "space": [d.as_dict() for d in dims],
               "sampler": {"name": "TPESampler", "seed": args.sampler_seed},
               "stepping": _stepping(result.trials),
               "trials": result.trials, "best": result.best, "best_value": result.best_value,
               "history": result.history, "tuned_scenario": tuned_name}
    write_summary(out / "tune.json", summary)
    text = tune.tuned_scenario_text(args.scenario, base, index, dims, result, label, objective,
                                    seeds)
    atomic_write(out / tuned_name, text)  # replaces a link planted there, never follows it
    best = ", ".join(f"{k} = {v:.6g}" for k, v in result.best.items())
    say(f"best of {len(result.trials)} trials: {best}, {objective.metric} = "
        f"{result.best_value:.6g}")
    say(f"outputs in {out} (tune.json, {tuned_name})")
    return EXIT_OK
