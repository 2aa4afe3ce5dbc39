"""What several ``auv-mj`` handlers share: exit statuses, loading, the output directory.

Exit status: 0 when every run is ``ok``, 1 when a run diverged (everything is still
written), 2 on bad input (nothing is written), 3 on an internal error (a bug: one line on
stderr, the traceback in a log file it names), 130 on Ctrl-C or SIGTERM (the runs done and
the interrupted one are written, marked ``"status": "interrupted"``).
"""

from __future__ import annotations

import argparse
import datetime as _dt
from collections.abc import Callable, Sequence
from pathlib import Path

from auv_mj import limits
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import load_scenario
from auv_mj.scenario.schema import Scenario

EXIT_OK, EXIT_DIVERGED, EXIT_BAD_INPUT = 0, 1, 2
#: An unexpected error (a bug), distinct from a diverged run; and an interrupted command.
EXIT_INTERNAL_ERROR, EXIT_INTERRUPTED = 3, 130
#: Most worker processes of a sweep.
MAX_JOBS = 256
#: Longest --run-timeout (s): one year; beyond it the deadline arithmetic overflows (inf).
MAX_RUN_TIMEOUT = 365 * 86400.0


def printer(quiet: bool) -> Callable[..., None]:
    """``print`` flushed at once, or nothing with ``--quiet``."""
    return (lambda *a: None) if quiet else (lambda *a: print(*a, flush=True))


def progress_bar(total: int, label: str):
    """The loop's progress bar (:func:`auv_mj.run.loop.progress_bar`), imported only when a
    bar is wanted: the loop pulls in Rerun."""
    from auv_mj.run.loop import progress_bar as loop_progress_bar

    return loop_progress_bar(total, label)


def labels_of(text: str | None) -> list[str] | None:
    """A ``--controllers`` value: its comma-separated labels (blanks dropped), or ``None``."""
    return [w.strip() for w in text.split(",") if w.strip()] if text else None


def load(args: argparse.Namespace) -> Scenario:
    """``args.scenario`` with ``--set``, ``--seed``, ``--duration`` and ``--rrd-rate``."""
    overrides = list(args.overrides)
    if getattr(args, "seed", None) is not None:
        overrides.append(f"simulation.seed={args.seed}")
    if getattr(args, "duration", None) is not None:
        overrides.append(f"simulation.duration={args.duration!r}")
    if getattr(args, "rrd_rate", None) is not None:
        overrides.append(f"recording.rrd_rate={args.rrd_rate}")
    return load_scenario(args.scenario, overrides)


def out_dir(args: argparse.Namespace, scenario: Scenario) -> Path:
    """``--out``, else ``runs/<scenario name>-<time>``."""
    if args.out is not None:
        return args.out
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    # the name is the user's: one safe path component, never '..' or a separator
    return Path("runs") / f"{limits.safe_file_stem(str(scenario.name))}-{stamp}"


def make_out_dir(args: argparse.Namespace, scenario: Scenario,
                 files: Sequence[str] = (), folders: Sequence[str] = ()) -> Path:
    """Check ``--out``, the ``files`` and ``folders`` to be written in it, then create it
    (only then)."""
    out = out_dir(args, scenario)
    try:
        limits.check_output_dir(out)
        limits.check_output_files(out, files)
        limits.check_output_folders(out, folders)
    except ValueError as exc:
        raise ScenarioError(scenario.source, "--out", str(exc)) from None
    try:
        limits.make_output_dir(out)  # removes what it made if it fails
    except OSError as exc:
        raise ScenarioError(scenario.source, "--out",
                            f"cannot create the output directory {out}: {exc.strerror}") from None
    return out


def base_overrides(args: argparse.Namespace) -> list[str]:
    """The ``--set`` overrides and ``--duration`` every run of a sweep or tuning gets."""
    base = list(args.overrides)
    if args.duration is not None:
        base.append(f"simulation.duration={args.duration!r}")
    return base


def seeds_of(args: argparse.Namespace, scenario: Scenario) -> list[int]:
    """``--seeds`` (a range or list), else ``--seed``, else the scenario's seed."""
    from auv_mj.studies import sweep

    try:
        return sweep.parse_seeds(args.seeds) if args.seeds is not None else (
            [args.seed] if args.seed is not None else [scenario.simulation.seed])
    except ValueError as exc:
        raise sweep.scenario_error(args.scenario, "--seeds", exc) from None


def make_backend(args: argparse.Namespace):
    """The backend of ``--backend``, ``--jobs``, ``--run-timeout`` and ``--address``."""
    from auv_mj.studies.backends import BackendError, make_backend

    if args.run_timeout is not None and not 0 < args.run_timeout <= MAX_RUN_TIMEOUT:
        raise ScenarioError(args.scenario, "--run-timeout",
                            f"expected a positive number of seconds of at most "
                            f"{MAX_RUN_TIMEOUT:g} (omit it for no limit), got {args.run_timeout}")
    try:
        return make_backend(args.backend, args.jobs, args.run_timeout, args.address)
    except BackendError as exc:
        raise ScenarioError(args.scenario, exc.flag, str(exc)) from None


def check_jobs(source, jobs: int) -> None:
    """``--jobs`` in 1..:data:`MAX_JOBS`, else :class:`ScenarioError` at ``source``."""
    if not 1 <= jobs <= MAX_JOBS:
        raise ScenarioError(source, "--jobs", f"expected a count in 1..{MAX_JOBS}, got {jobs}")


def check_resume_has_out(args: argparse.Namespace, what: str) -> None:
    """``--resume`` needs ``--out`` (the directory of the ``what`` to resume)."""
    if args.resume and args.out is None:
        raise ScenarioError(args.scenario, "--resume",
                            f"expected --out DIR too: the directory of the {what} to resume")


def resume_command(args: argparse.Namespace, out: Path) -> str:
    """The command line that resumes an interrupted command writing to ``out``: this one's
    arguments with ``--out out`` and ``--resume`` added if missing, shell-quoted."""
    import shlex
    import sys

    argv = list(getattr(args, "argv", None) or sys.argv[1:])
    if args.out is None:
        argv += ["--out", str(out)]
    if "--resume" not in argv:
        argv.append("--resume")
    return "auv-mj " + " ".join(shlex.quote(a) for a in argv)
