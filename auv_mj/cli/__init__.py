"""The ``auv-mj`` command: its parser and one handler per subcommand."""

from auv_mj.cli.commands import main

__all__ = ["main"]
