"""``auv-mj``: run, compare and validate scenario files headlessly; list what is available.

Exit status: 0 when every run is ``ok``, 1 when a run diverged (everything is still
written), 2 on bad input (nothing is written), 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from auv_mj import __version__
from auv_mj.metrics import run_metrics
from auv_mj.recording import Recording, make_recording_id
from auv_mj.report import markdown_report, new_file_mode, summary_dict, write_summary, write_table
from auv_mj.results import RunResult
from auv_mj.scenario import REPO_ROOT, Scenario, ScenarioError, list_scenarios, load_scenario
from auv_mj.simulation import PreparedRun, prepare, progress_bar, simulate
from auv_mj.vehicle import list_vehicles
from controllers.base import available_controllers

SCENARIOS_DIR = REPO_ROOT / "scenarios"
EXIT_OK, EXIT_DIVERGED, EXIT_BAD_INPUT = 0, 1, 2


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="scenario YAML file")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: runs/<name>-<time>)")
    p.add_argument("--no-rrd", action="store_true", help="do not write Rerun recordings")
    p.add_argument("--seed", type=int, default=None, help="override simulation.seed")
    p.add_argument("--duration", type=float, default=None,
                   help="override simulation.duration (s)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override any scenario key, e.g. --set controllers.0.params.k3=2 "
                        "(repeatable; the value is parsed as YAML)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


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


def _prepare_all(scenario: Scenario, indices: list[int]) -> list[PreparedRun]:
    tables = scenario.reference_table()
    return [prepare(scenario, scenario.controllers[i], i, tables) for i in indices]


def _out_dir(args: argparse.Namespace, scenario: Scenario) -> Path:
    if args.out is not None:
        return args.out
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{scenario.name}-{stamp}"


def _make_out_dir(args: argparse.Namespace, scenario: Scenario) -> Path:
    out = _out_dir(args, scenario)
    if out.exists() and not out.is_dir():
        raise ScenarioError(scenario.source, "--out",
                            f"expected a directory, but {out} is an existing file")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(scenario.source, "--out",
                            f"cannot create the output directory {out}: {exc.strerror}") from None
    return out


def _save_npz(path: Path, result: RunResult) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".npz")
    os.close(fd)
    try:
        np.savez(tmp, **result.arrays.trimmed())
        os.chmod(tmp, new_file_mode())  # mkstemp makes 0600 files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _execute(args: argparse.Namespace, compare: bool) -> int:
    scenario = _load(args)
    wanted = None
    if compare and args.controllers:
        wanted = [w.strip() for w in args.controllers.split(",") if w.strip()]
    elif not compare and args.controller:
        wanted = [args.controller]
    indices = _select(scenario, wanted, "--controllers" if compare else "--controller")
    runs = _prepare_all(scenario, indices)  # every bad input is caught before writing
    out = _make_out_dir(args, scenario)
    seed = scenario.simulation.seed
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    entries, any_diverged = [], False
    comparison = None
    if compare and not args.no_rrd:
        comparison = Recording(out / "comparison.rrd",
                               make_recording_id(scenario.name, "comparison", seed))
    try:
        for run in runs:
            label = run.entry.label
            recs = [comparison] if comparison is not None else []
            own = None
            if not args.no_rrd and (not compare or args.per_run_rrd):
                own = Recording(out / f"{label}.rrd", make_recording_id(scenario.name, label, seed))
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
            _save_npz(out / f"{label}.npz", result)
            entry = run_metrics(result, scenario.performance_spec(), run.plant.u_min,
                                run.plant.u_max, gain=run.plant.gain)
            entries.append(entry)
            any_diverged |= result.status != "ok"
            n = result.arrays.n
            rate = n / result.wall_time_s if result.wall_time_s > 0 else float("nan")
            say(f"{label}: {result.status}"
                + (f" ({result.reason})" if result.reason else "")
                + f", {n} steps in {result.wall_time_s:.2f} s ({rate:,.0f} steps/s)"
                + "".join(f"\n  note: {note}" for note in entry["notes"]))
    finally:
        if comparison is not None:
            comparison.close()
    summary = summary_dict(scenario.name, seed, entries)
    write_summary(out / "summary.json", summary)
    write_table(out / "table.md", summary)
    write_table(out / "table.csv", summary)
    say("")
    say(markdown_report(summary))
    say(f"outputs in {out}")
    return EXIT_DIVERGED if any_diverged else EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    from auv_mj import sweep

    scenario = _load(args)  # the base scenario (file, --set, --duration) must be valid
    base = list(args.overrides)
    if args.duration is not None:
        base.append(f"simulation.duration={args.duration!r}")
    try:
        seeds = sweep.parse_seeds(args.seeds) if args.seeds is not None else (
            [args.seed] if args.seed is not None else [scenario.simulation.seed])
    except ValueError as exc:
        raise sweep.scenario_error(args.scenario, "--seeds", exc) from None
    try:
        grid = sweep.parse_grid(args.grid)
    except ValueError as exc:
        raise sweep.scenario_error(args.scenario, "--grid", exc) from None
    if args.jobs < 1:
        raise ScenarioError(args.scenario, "--jobs", f"expected a positive count, got {args.jobs}")
    wanted = [w.strip() for w in args.controllers.split(",") if w.strip()] if args.controllers \
        else None
    indices = _select(scenario, wanted, "--controllers")
    points = sweep.expand_points(seeds, grid)
    sweep.check_points(args.scenario, base, points, indices)  # all bad input before writing
    out = _make_out_dir(args, scenario)
    npz_dir = out if args.npz else None
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    total = len(points) * len(indices)
    bar = None if args.quiet else progress_bar(total, "sweep")

    def done(entry: dict) -> None:
        if bar is not None:
            bar.update(1)
        elif entry["status"] != "ok":
            say(f"{entry['controller']} seed {entry['seed']} {entry['overrides']}: "
                f"{entry['status']} ({entry['reason']})")

    try:
        result = sweep.run_sweep(args.scenario, base, points, indices, jobs=args.jobs,
                                 npz_dir=npz_dir, on_result=done)
    finally:
        if bar is not None:
            bar.close()
    stats = sweep.aggregate(result.runs)
    summary = {"scenario": result.scenario, "seed": None,
               "points": [{"index": p.index, "seed": p.seed, "overrides": list(p.overrides)}
                          for p in points],
               "runs": result.runs, "statistics": stats}
    write_summary(out / "sweep.json", summary)
    write_table(out / "sweep.csv", summary)
    report = sweep.markdown_summary(result.scenario, points, stats)
    (out / "sweep.md").write_text(report, encoding="utf-8")
    say(report)
    say(f"outputs in {out}")
    return EXIT_DIVERGED if result.any_diverged else EXIT_OK


def _validate(args: argparse.Namespace) -> int:
    scenario = _load(args)
    _prepare_all(scenario, list(range(len(scenario.controllers))))
    if not args.quiet:
        sim = scenario.simulation
        print(f"{args.scenario}: ok - {scenario.name}: {sim.n_steps} steps of {sim.dt:g} s, "
              f"controllers: {', '.join(scenario.controller_labels())}")
    return EXIT_OK


def _vehicle_actuators(path: Path) -> str:
    """Thruster count and un-actuated DOFs of a vehicle file, or why it cannot be read."""
    import mujoco

    from auv_mj.thrusters import ThrusterError, describe_model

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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``auv-mj`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "list":
            return _list()
        if args.command == "validate":
            return _validate(args)
        if args.command == "sweep":
            return _sweep(args)
        return _execute(args, compare=args.command == "compare")
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
