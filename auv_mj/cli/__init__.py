"""The ``auv-mj`` command: its parser (:mod:`auv_mj.cli.parser`) and one handler module per
subcommand group (:mod:`auv_mj.cli.dispatch` runs them; statuses in :mod:`auv_mj.cli.common`)."""

from auv_mj.cli.common import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERNAL_ERROR, EXIT_INTERRUPTED, EXIT_OK
from auv_mj.cli.dispatch import main

__all__ = ["EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_INTERNAL_ERROR", "EXIT_INTERRUPTED", "EXIT_OK", "main"]
