"""``auv-mj``'s entry point: parse, dispatch to the subcommand's handler, map errors to statuses.

Each handler lives in the module of its subcommand (:mod:`auv_mj.cli.run` for ``run``,
``compare`` and ``validate``; :mod:`auv_mj.cli.sweep`, :mod:`auv_mj.cli.tune`,
:mod:`auv_mj.cli.league`, :mod:`auv_mj.cli.plot`, :mod:`auv_mj.cli.listing`) and is
imported only when its command runs. The exit statuses are those of :mod:`auv_mj.cli.common`.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import signal
import sys
import tempfile
import traceback
from collections.abc import Sequence

from auv_mj import __version__
from auv_mj.cli.common import EXIT_BAD_INPUT, EXIT_INTERNAL_ERROR, EXIT_INTERRUPTED
from auv_mj.cli.parser import build_parser
from auv_mj.scenario.errors import ScenarioError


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


def _run_handler(args: argparse.Namespace) -> int:
    """The handler of ``args.command``, imported now (a command pays only for its own)."""
    command = args.command
    if command == "list":
        from auv_mj.cli.listing import list_command

        return list_command(args)
    if command == "validate":
        from auv_mj.cli.run import validate_command

        return validate_command(args)
    if command == "sweep":
        from auv_mj.cli.sweep import sweep_command

        return sweep_command(args)
    if command == "plot":
        from auv_mj.cli.plot import plot_command

        return plot_command(args)
    if command == "tune":
        from auv_mj.cli.tune import tune_command

        return tune_command(args)
    if command == "league":
        from auv_mj.cli.league import league_command

        return league_command(args)
    from auv_mj.cli.run import compare_command, run_command

    return compare_command(args) if command == "compare" else run_command(args)


def _dispatch(args: argparse.Namespace) -> int:
    try:
        return _run_handler(args)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 -- anything else is a bug: exit 3, not 1
        return _internal_error(exc)
