"""``auv-mj``: run, compare and validate scenario files headlessly; plot outputs; list.

Exit status: 0 when every run is ``ok``, 1 when a run diverged (everything is still
written), 2 on bad input (nothing is written), 3 on an internal error (a bug: one line on
stderr, the traceback in a log file it names), 130 on Ctrl-C or SIGTERM (the runs done and
the interrupted one are written, marked ``"status": "interrupted"``).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib
import os
import signal
import sys
import tempfile
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auv_mj import __version__, limits
from auv_mj.outputs.npz import BackgroundWriter, save_npz
from auv_mj.outputs.report import markdown_report, new_file_mode, summary_dict, write_summary, write_table
from auv_mj.physics.vehicle import list_vehicles
from auv_mj.run.assembly import PreparedRun, check_run_memory, prepare
from auv_mj.run.metrics import run_metrics
from auv_mj.run.results import RunResult
from auv_mj.scenario.schema import REPO_ROOT, Scenario, ScenarioError, list_scenarios, load_scenario
from controllers.base import available_controllers

#: Names of this module imported on first use (PEP 562): the loop and the recording pull in
#: Rerun (0.7-1.2 s), which ``validate``, ``list``, ``plot`` and ``--no-rrd`` runs never use.
_LAZY = {"plan_of": "auv_mj.outputs.recording.layout", "Recording": "auv_mj.outputs.recording.recorder",
         "make_recording_id": "auv_mj.outputs.recording.recorder", "progress_bar": "auv_mj.run.loop",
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


SCENARIOS_DIR = REPO_ROOT / "scenarios"
EXIT_OK, EXIT_DIVERGED, EXIT_BAD_INPUT = 0, 1, 2
#: An unexpected error (a bug), distinct from a diverged run; and an interrupted command.
EXIT_INTERNAL_ERROR, EXIT_INTERRUPTED = 3, 130
#: Most worker processes of a sweep.
MAX_JOBS = 256


def _out_path(text: str) -> Path:
    """``--out``: a non-empty path without NUL bytes (``''`` would be the working directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a directory path, got an empty string")
    if "\x00" in text:
        raise argparse.ArgumentTypeError(f"expected a path without NUL bytes, got {text!r}")
    return Path(text)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--out", type=_out_path, default=None,
                   help="output directory (default: runs/<name>-<time>)")
    p.add_argument("--no-rrd", action="store_true", help="do not write Rerun recordings")
    p.add_argument("--rrd-rate", default=None, metavar="HZ",
                   help="rate of the recorded series in Hz, or 'full' for every step (default: "
                        "the scenario's recording.rrd_rate, 100); the .npz keep every step")
    p.add_argument("--seed", type=int, default=None, help="override simulation.seed")
    p.add_argument("--duration", type=float, default=None,
                   help="override simulation.duration (s)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override any scenario key, e.g. --set controllers.0.params.k3=2 "
                        "(repeatable; the value is parsed as YAML)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _scale_flags(p: argparse.ArgumentParser) -> None:
    """Where many runs execute: the flags ``sweep`` and ``tune`` share."""
    p.add_argument("--backend", choices=("process", "ray"), default="process",
                   help="run on local worker processes (default) or on Ray")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="Ray cluster to join (HOST:PORT, ray://HOST:PORT or auto); default: "
                        "start a local Ray instance with --jobs CPUs")
    p.add_argument("--run-timeout", type=float, default=None, metavar="S",
                   help="record a run that takes longer than S seconds as failed")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="auv-mj", description="MuJoCo testbed for AUV controllers: run scenario files.")
    parser.add_argument("--version", action="version", version=f"auv-mj {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("run", help="run a scenario's controllers, one recording each")
    _common(p)
    p.add_argument("--controller", default=None,
                   help="run only this controller entry (label or name); default: every entry")
    p = sub.add_parser("compare", help="run controllers on the same scenario, one recording")
    _common(p)
    p.add_argument("--controllers", default=None,
                   help="comma-separated labels (or names) to compare; default: every entry")
    p.add_argument("--per-run-rrd", action="store_true",
                   help="also write one <controller>.rrd per run")
    p.add_argument("--plot", action="store_true",
                   help="also write the figures of `auv-mj plot` into <out>/figures (PNG)")
    p = sub.add_parser("sweep", help="run every controller over seeds x a grid of overrides")
    _common(p)
    p.add_argument("--seeds", default=None,
                   help="seeds: START:STOP (stop excluded), N or N,M,... (default: the file's)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=[V1, V2, ...]",
                   help="sweep a scenario key over a YAML list of values (repeatable: the "
                        "cartesian product), e.g. --grid 'sensors.pose_noise_std=[0, 0.01]'")
    p.add_argument("--controllers", default=None,
                   help="comma-separated labels (or names); default: every entry")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="worker processes (default: the number of CPUs)")
    p.add_argument("--npz", action="store_true", help="also write every run's arrays")
    _scale_flags(p)
    p.add_argument("--resume", action="store_true",
                   help="skip the runs already finished in --out (see runs/ there)")
    p = sub.add_parser("tune", help="search a controller's parameters with Optuna (TPE)")
    _common(p)
    p.add_argument("--controller", required=True, help="the entry to tune (label or name)")
    p.add_argument("--space", action="append", default=[], metavar="params.NAME=[LOW, HIGH]",
                   help="a searched parameter and its range, optionally with flags log, int and "
                        "scale (a factor on the entry's written value), e.g. "
                        "--space 'params.kp=[1, 50, log]' (repeatable)")
    p.add_argument("--objective", default="itae",
                   help="per-DOF metric to minimise: itae (default), iae, ise, rms, rms_paper, "
                        "e_f, overshoot, settling_time, settling_time_5pct")
    p.add_argument("--weights", default=None, metavar="DOF=W,...",
                   help="weights of the DOFs in the objective, e.g. 'x=1,y=1,psi=0.5' (the "
                        "others 0); default: every DOF 1")
    p.add_argument("--trials", type=int, default=30, help="number of trials (default 30)")
    p.add_argument("--seeds", default=None,
                   help="seeds every trial runs: START:STOP, N or N,M,... (default: the file's)")
    p.add_argument("--sampler-seed", type=int, default=0,
                   help="seed of the TPE sampler (default 0)")
    p.add_argument("--penalty", type=float, default=None,
                   help="score of a diverged run; half of it (per share of DOFs) is added for "
                        "leaving the envelope (default 1e6)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="parallel runs (default: the number of CPUs)")
    _scale_flags(p)
    p = sub.add_parser("plot", help="paper-style figures of a run, compare or sweep output")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                   help="an output directory of run/compare (summary.json) or sweep (sweep.json)")
    p.add_argument("--out", type=Path, default=None,
                   help="directory of the figures (default: RUN_DIR/figures)")
    p.add_argument("--format", default="png", metavar="png,svg,pdf",
                   help="comma-separated file formats (default: png)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    from auv_mj.studies import league

    league.add_parser(sub)
    p = sub.add_parser("validate", help="check a scenario file without running it")
    p.add_argument("scenario", type=Path)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--quiet", action="store_true")
    sub.add_parser("list", help="list vehicles, controllers and scenarios")
    return parser


def _load(args: argparse.Namespace) -> Scenario:
    overrides = list(args.overrides)
    if getattr(args, "seed", None) is not None:
        overrides.append(f"simulation.seed={args.seed}")
    if getattr(args, "duration", None) is not None:
        overrides.append(f"simulation.duration={args.duration!r}")
    if getattr(args, "rrd_rate", None) is not None:
        overrides.append(f"recording.rrd_rate={args.rrd_rate}")
    return load_scenario(args.scenario, overrides)


def _select(scenario: Scenario, wanted: Sequence[str] | None, flag: str) -> list[int]:
    if not wanted:
        return list(range(len(scenario.controllers)))
    out = []
    for w in wanted:
        hits = [i for i, c in enumerate(scenario.controllers) if c.label == w]
        hits = hits or [i for i, c in enumerate(scenario.controllers) if c.name == w]
        if not hits:
            known = ", ".join(scenario.controller_labels())
            raise ScenarioError(scenario.source, flag,
                                f"no controller entry {w!r} in this scenario; expected one of: "
                                f"{known}")
        out.extend(h for h in hits if h not in out)
    return out


def _prepare_all(scenario: Scenario, indices: list[int],
                 reference_markers: bool = True) -> list[PreparedRun]:
    """Prepare the runs ``indices`` of ``scenario``; ``reference_markers``: draw the reference
    path into the model, for the recordings only (200 visual sites, no physics, but
    serialising them is most of the ~0.3 s of building the vehicle's MJCF)."""
    check_run_memory(scenario, runs=len(indices))  # before the reference tables exist
    tables = scenario.reference_table()
    vehicles: dict = {}  # one scenario, one vehicle: compiled once, copied per run
    return [prepare(scenario, scenario.controllers[i], i, tables,
                    reference_markers=reference_markers, vehicles=vehicles)
            for i in indices]


def _out_dir(args: argparse.Namespace, scenario: Scenario) -> Path:
    if args.out is not None:
        return args.out
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    # the name is the user's: one safe path component, never '..' or a separator
    return Path("runs") / f"{limits.safe_file_stem(str(scenario.name))}-{stamp}"


def _make_out_dir(args: argparse.Namespace, scenario: Scenario,
                  files: Sequence[str] = ()) -> Path:
    """Check ``--out`` and the ``files`` to be written in it, then create it (only then)."""
    out = _out_dir(args, scenario)
    try:
        limits.check_output_dir(out)
        limits.check_output_files(out, files)
    except ValueError as exc:
        raise ScenarioError(scenario.source, "--out", str(exc)) from None
    try:
        limits.make_output_dir(out)  # removes what it made if it fails
    except OSError as exc:
        raise ScenarioError(scenario.source, "--out",
                            f"cannot create the output directory {out}: {exc.strerror}") from None
    return out


def _run_files(labels: Sequence[str], compare: bool, rrd: bool, per_run_rrd: bool) -> list[str]:
    """Names of every file ``run``/``compare`` writes in ``--out``."""
    names = ["summary.json", "table.md", "table.csv", *(f"{lb}.npz" for lb in labels)]
    if rrd and compare:
        names.append("comparison.rrd")
    if rrd and (not compare or per_run_rrd):
        names += [f"{lb}.rrd" for lb in labels]
    return names


def _save_npz(path: Path, result: RunResult) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".npz")
    os.close(fd)
    try:
        save_npz(tmp, result.arrays.trimmed())  # deflated where it pays (auv_mj.outputs.npz)
        os.chmod(tmp, new_file_mode())  # mkstemp makes 0600 files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def performance_dict(scenario: Scenario) -> dict[str, list[float]]:
    """The scenario's prescribed envelope (``eta0``, ``eta_inf``, ``rate``, ``alpha``, ``beta``)."""
    spec = scenario.performance_spec()
    return {k: [float(v) for v in getattr(spec, k)]
            for k in ("eta0", "eta_inf", "rate", "alpha", "beta")}


def _execute(args: argparse.Namespace, compare: bool) -> int:
    scenario = _load(args)
    wanted = None
    if compare and args.controllers:
        wanted = [w.strip() for w in args.controllers.split(",") if w.strip()]
    elif not compare and args.controller:
        wanted = [args.controller]
    indices = _select(scenario, wanted, "--controllers" if compare else "--controller")
    # every bad input is caught before writing; without a recording nobody sees the markers
    runs = _prepare_all(scenario, indices, reference_markers=not args.no_rrd)
    files = _run_files([r.entry.label for r in runs], compare, not args.no_rrd,
                       getattr(args, "per_run_rrd", False))
    out = _make_out_dir(args, scenario, files)
    seed = scenario.simulation.seed
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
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
            finally:
                if bar is not None:
                    bar.close()
                if own is not None:
                    own.close()
                    interrupted |= own.interrupted
            writer.submit(_save_npz, out / f"{label}.npz", result)
            entry = run_metrics(result, scenario.performance_spec(), run.plant.u_min,
                                run.plant.u_max, gain=run.plant.gain,
                                thrusters=run.plant.thrusters)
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
                + "".join(f"\n  note: {note}" for note in entry["notes"]))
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


def _plot(args: argparse.Namespace) -> int:
    from auv_mj.outputs.plots import PlotError, parse_formats, plot_output

    try:
        formats = parse_formats(args.format)
    except ValueError as exc:
        print(f"error: --format: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        written = plot_output(args.run_dir, args.out, formats)
    except PlotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not args.quiet:
        for path in written:
            print(path)
    return EXIT_OK


def _base_overrides(args: argparse.Namespace) -> list[str]:
    """The ``--set`` overrides and ``--duration`` every run of a sweep or tuning gets."""
    base = list(args.overrides)
    if args.duration is not None:
        base.append(f"simulation.duration={args.duration!r}")
    return base


def _seeds(args: argparse.Namespace, scenario: Scenario) -> list[int]:
    """``--seeds`` (a range or list), else ``--seed``, else the scenario's seed."""
    from auv_mj.studies import sweep

    try:
        return sweep.parse_seeds(args.seeds) if args.seeds is not None else (
            [args.seed] if args.seed is not None else [scenario.simulation.seed])
    except ValueError as exc:
        raise sweep.scenario_error(args.scenario, "--seeds", exc) from None


def _sweep(args: argparse.Namespace) -> int:
    from auv_mj.studies import sweep

    scenario = _load(args)  # the base scenario (file, --set, --duration) must be valid
    base = _base_overrides(args)
    if args.rrd_rate is not None:
        base.append(f"recording.rrd_rate={args.rrd_rate}")
    seeds = _seeds(args, scenario)
    try:
        grid = sweep.parse_grid(args.grid)
    except ValueError as exc:
        raise sweep.scenario_error(args.scenario, "--grid", exc) from None
    if not 1 <= args.jobs <= MAX_JOBS:
        raise ScenarioError(args.scenario, "--jobs",
                            f"expected a count in 1..{MAX_JOBS}, got {args.jobs}")
    wanted = [w.strip() for w in args.controllers.split(",") if w.strip()] if args.controllers \
        else None
    indices = _select(scenario, wanted, "--controllers")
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
        if args.resume and args.out is None:
            raise ScenarioError(args.scenario, "--resume",
                                "expected --out DIR too: the directory of the sweep to resume")
        jobs = sweep.plan_runs(args.scenario, base, points, indices, keep_arrays=args.npz)
        if backend is None:
            backend = _make_backend(args)
        return _run_sweep(args, scenario, points, jobs, backend)
    finally:
        if backend is not None:
            backend.close()


def _early_process_backend(args: argparse.Namespace, n_runs: int):
    """The local process backend with its workers starting now, or None (another backend,
    or flags :func:`_make_backend` will refuse, in their usual order).

    A worker's start (a fresh interpreter importing the loop) takes 1-3 s; started before
    :func:`auv_mj.studies.sweep.check_points`, it overlaps the driver's validation of every point.
    """
    if args.backend != "process" or args.address is not None or (
            args.run_timeout is not None and not args.run_timeout > 0):
        return None
    from auv_mj.studies import sweep

    backend = _make_backend(args)
    backend.prestart(sweep.execute_run, n_runs)
    return backend


def _make_backend(args: argparse.Namespace):
    from auv_mj.studies.backends import BackendError, make_backend

    if args.run_timeout is not None and not args.run_timeout > 0:
        raise ScenarioError(args.scenario, "--run-timeout",
                            f"expected a positive number of seconds, got {args.run_timeout}")
    try:
        return make_backend(args.backend, args.jobs, args.run_timeout, args.address)
    except BackendError as exc:
        raise ScenarioError(args.scenario, exc.flag, str(exc)) from None


def _resume_command(args: argparse.Namespace, out: Path) -> str:
    import shlex

    argv = list(getattr(args, "argv", None) or sys.argv[1:])
    if args.out is None:
        argv += ["--out", str(out)]
    if "--resume" not in argv:
        argv.append("--resume")
    return "auv-mj " + " ".join(shlex.quote(a) for a in argv)


def _run_sweep(args: argparse.Namespace, scenario: Scenario, points: list, jobs: list,
               backend) -> int:
    from auv_mj.studies import sweep

    files = ["sweep.json", "sweep.csv", "sweep.md"]
    if args.npz:
        files += [f"{j.label}-p{j.point.index:04d}.npz" for j in jobs]
    out = _make_out_dir(args, scenario, files)
    cache = sweep.RunCache(out / "runs")
    npz_dir = out if args.npz else None
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    bar = None if args.quiet else _lazy("progress_bar")(len(jobs), "sweep")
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
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
            bar = None
        print(f"interrupted: {finished[0]} of {len(jobs)} runs finished, kept in "
              f"{out / 'runs'}; resume with:\n  {_resume_command(args, out)}",
              file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    finally:
        if bar is not None:
            bar.close()
    if args.resume:
        say(f"resumed: {len(jobs) - result.executed} of {len(jobs)} runs were already "
            f"finished, {result.executed} run now")
    stats = sweep.aggregate(result.runs)
    summary = {"scenario": result.scenario, "seed": None,
               "points": [{"index": p.index, "seed": p.seed, "overrides": list(p.overrides)}
                          for p in points],
               "runs": result.runs, "statistics": stats}
    write_summary(out / "sweep.json", summary)
    write_table(out / "sweep.csv", summary)
    report = sweep.markdown_summary(result.scenario, points, stats, result.runs)
    (out / "sweep.md").write_text(report, encoding="utf-8")
    say(report)
    say(f"outputs in {out}")
    return EXIT_DIVERGED if result.any_diverged else EXIT_OK


def _tune(args: argparse.Namespace) -> int:
    from auv_mj.studies import sweep, tune

    scenario = _load(args)
    base = _base_overrides(args)
    seeds = _seeds(args, scenario)
    index = _select(scenario, [args.controller], "--controller")[0]
    label = scenario.controllers[index].label
    penalty = tune.DEFAULT_PENALTY if args.penalty is None else args.penalty
    checks = [("--space", lambda: tune.parse_space(args.space)),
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
    for flag, value in (("--trials", args.trials), ("--jobs", args.jobs)):
        if value < 1:
            raise ScenarioError(args.scenario, flag, f"expected a positive count, got {value}")
    tune.check_space(args.scenario, base, index, dims, seeds[0])
    backend = _make_backend(args)
    try:
        out = _make_out_dir(args, scenario)
        say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
        bar = None if args.quiet else _lazy("progress_bar")(args.trials, f"tune {label}")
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
                               batch=max(1, args.jobs // len(seeds)), on_trial=done)
        finally:
            if bar is not None:
                bar.close()
    finally:
        backend.close()
    tuned_name = f"{Path(args.scenario).stem.removesuffix('-tuned')}-tuned.yaml"  # chainable
    summary = {"scenario": scenario.name, "controller": label, "seeds": seeds,
               "objective": objective.describe(), "space": [d.as_dict() for d in dims],
               "sampler": {"name": "TPESampler", "seed": args.sampler_seed},
               "trials": result.trials, "best": result.best, "best_value": result.best_value,
               "history": result.history, "tuned_scenario": tuned_name}
    write_summary(out / "tune.json", summary)
    text = tune.tuned_scenario_text(args.scenario, base, index, dims, result, label, objective,
                                    seeds)
    (out / tuned_name).write_text(text, encoding="utf-8")
    best = ", ".join(f"{k} = {v:.6g}" for k, v in result.best.items())
    say(f"best of {len(result.trials)} trials: {best}, {objective.metric} = "
        f"{result.best_value:.6g}")
    say(f"outputs in {out} (tune.json, {tuned_name})")
    return EXIT_OK


def _validate(args: argparse.Namespace) -> int:
    scenario = _load(args)
    _prepare_all(scenario, list(range(len(scenario.controllers))), reference_markers=False)
    if not args.quiet:
        sim = scenario.simulation
        print(f"{args.scenario}: ok - {scenario.name}: {sim.n_steps} steps of {sim.dt:g} s, "
              f"controllers: {', '.join(scenario.controller_labels())}")
    return EXIT_OK


def _vehicle_actuators(path: Path) -> str:
    """Thruster count and un-actuated DOFs of a vehicle file, or why it cannot be read."""
    import mujoco

    from auv_mj.physics.thrusters import ThrusterError, describe_model

    try:
        return describe_model(mujoco.MjModel.from_xml_path(str(path)))
    except (ValueError, ThrusterError) as exc:
        return f"(cannot read: {exc})"


def _list() -> int:
    print("vehicles:")
    for name, path in list_vehicles():
        print(f"  {name:<28} {_vehicle_actuators(path)}  [{path}]")
    print("controllers:")
    for name in available_controllers():
        print(f"  {name}")
    print("scenarios:")
    if SCENARIOS_DIR.is_dir():
        for name, desc, path in list_scenarios(SCENARIOS_DIR):
            print(f"  {name:<28} {desc}  [{path.name}]")
    return EXIT_OK


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt  # SIGTERM ends a command like Ctrl-C: outputs closed and marked


def _internal_error(exc: BaseException) -> int:
    """One line on stderr naming a log file that holds the traceback; exit status 3."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    text = "".join(traceback.format_exception(exc))
    log = None
    try:
        fd, name = tempfile.mkstemp(prefix=f"auv-mj-error-{stamp}-", suffix=".log")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(f"auv-mj {__version__}: {' '.join(sys.argv)}\n{text}")
        log = name
    except OSError:
        pass
    where = f"the traceback is in {log}" if log else "no log could be written"
    message = " ".join(f"{type(exc).__name__}: {exc}".split())
    print(f"internal error (a bug in auv-mj, please report it): {message[:300]}; {where}",
          file=sys.stderr)
    return EXIT_INTERNAL_ERROR


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``auv-mj`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # for the resume hint
    try:
        previous = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not the main thread: leave SIGTERM alone
        previous = None
    try:
        return _dispatch(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _dispatch(args: argparse.Namespace) -> int:
    try:
        if args.command == "list":
            return _list()
        if args.command == "validate":
            return _validate(args)
        if args.command == "sweep":
            return _sweep(args)
        if args.command == "plot":
            return _plot(args)
        if args.command == "tune":
            return _tune(args)
        if args.command == "league":
            from auv_mj.studies import league

            return league.command(args)
        return _execute(args, compare=args.command == "compare")
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 -- anything else is a bug: exit 3, not 1
        return _internal_error(exc)


if __name__ == "__main__":
    sys.exit(main())
