"""The ``auv-mj`` argument parser: every subcommand and its flags (no handler runs here)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from auv_mj import __version__, bundled

#: The scenario argument: a YAML file, or the name of a bundled scenario (``auv-mj list``).
SCENARIO_HELP = "scenario YAML file, or the name of a bundled scenario (see `auv-mj list`)"


def _out_path(text: str) -> Path:
    """``--out``: a non-empty path without NUL bytes (``''`` would be the working directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a directory path, got an empty string")
    if "\x00" in text:
        raise argparse.ArgumentTypeError(f"expected a path without NUL bytes, got {text!r}")
    return Path(text)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=bundled.scenario_file, help=SCENARIO_HELP)
    p.add_argument("--out", type=_out_path, default=None,
                   help="output directory (default: runs/<name>-<time>)")
    p.add_argument("--no-rrd", action="store_true", help="do not write Rerun recordings")
    p.add_argument("--rrd-rate", default=None, metavar="HZ",
                   help="rate of the recorded series in Hz, or 'full' for every step (default: "
                        "the scenario's recording.rrd_rate, 20); the .npz keep every step")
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


def _add_league(sub: argparse._SubParsersAction) -> None:
    """The ``league`` subcommand (its handler: :mod:`auv_mj.cli.league`)."""
    from auv_mj.studies.criteria import DEFAULT_EFFORT_WEIGHT, DEFAULT_PRIMARY, PRIMARY_CRITERIA
    from auv_mj.studies.league.protocol import DEFAULT_ALPHA

    p = sub.add_parser("league", help="every controller on every task of a directory: tuned "
                                      "alike, evaluated over randomised seeds, judged with ties")
    p.add_argument("directory", type=Path, help="directory of task scenario files")
    p.add_argument("--seeds", default="0:20",
                   help="evaluation seeds: START:STOP (stop excluded), N or N,M,... "
                        "(default 0:20)")
    p.add_argument("--tune-trials", type=int, default=30,
                   help="tuning trials per entrant and task (default 30; 0: evaluate the "
                        "gains written in the files)")
    p.add_argument("--tune-seeds", default="1000",
                   help="seeds every tuning trial runs, disjoint from --seeds "
                        "(default 1000)")
    p.add_argument("--seed", type=int, default=0,
                   help="the league's seed, from which each entrant's sampler seed is "
                        "derived (default 0)")
    p.add_argument("--primary", choices=PRIMARY_CRITERIA, default=DEFAULT_PRIMARY,
                   help="the criterion entrants are tuned and ranked by (default cost: "
                        "accuracy + effort + envelope exits; accuracy: e_f / eta_inf alone)")
    p.add_argument("--effort-weight", type=float, default=DEFAULT_EFFORT_WEIGHT,
                   help="weight w_E of the effort in the cost (s; default 1)")
    p.add_argument("--alpha", type=float, default=DEFAULT_ALPHA,
                   help="significance level of the pairwise comparisons (default 0.05)")
    p.add_argument("--duration", type=float, default=None,
                   help="override simulation.duration (s) of every task")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key in every task (repeatable)")
    p.add_argument("--controllers", default=None,
                   help="comma-separated labels (or names); default: every entry of each task")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: the number of CPUs)")
    p.add_argument("--all-seeds", action="store_true",
                   help="run every seed even on tasks without a random element")
    p.add_argument("--resume", action="store_true",
                   help="reuse the evaluation runs already in --out (tuned values are "
                        "reused whenever they match)")
    p.add_argument("--no-figure", action="store_true", help="do not write the figures")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: runs/league-<time>)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand (``run``, ``compare``, ``sweep``, ``tune``, ``plot``,
    ``league``, ``validate``, ``list``)."""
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
    p.add_argument("--resume", action="store_true",
                   help="reuse the runs already finished in --out (runs/ there): an "
                        "interrupted tuning goes on where it stopped, trial for trial")
    p = sub.add_parser("plot", help="paper-style figures of a run, compare or sweep output")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                   help="an output directory of run/compare (summary.json) or sweep (sweep.json)")
    p.add_argument("--out", type=Path, default=None,
                   help="directory of the figures (default: RUN_DIR/figures)")
    p.add_argument("--format", default="png", metavar="png,svg,pdf",
                   help="comma-separated file formats (default: png)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    _add_league(sub)
    p = sub.add_parser("validate", help="check a scenario file without running it")
    p.add_argument("scenario", type=bundled.scenario_file, help=SCENARIO_HELP)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--quiet", action="store_true")
    sub.add_parser("list", help="list vehicles, controllers and scenarios")
    return parser
