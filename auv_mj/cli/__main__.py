"""``python -m auv_mj.cli``: the ``auv-mj`` command."""

import sys

from auv_mj.cli.dispatch import main

if __name__ == "__main__":
    sys.exit(main())
