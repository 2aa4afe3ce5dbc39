"""``auv-mj plot``: the paper-style figures of a run, compare or sweep output directory."""

from __future__ import annotations

import argparse
import sys

from auv_mj.cli.common import EXIT_BAD_INPUT, EXIT_OK


def plot_command(args: argparse.Namespace) -> int:
    """Write the figures of ``args.run_dir``; exit 2 on a bad format or directory."""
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
