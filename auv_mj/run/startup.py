"""How long a command takes to start stepping: a debug line for benchmarks and tests.

With ``AUV_MJ_STARTUP_LOG=1`` in the environment, the first closed-loop step of the process
prints one line on stderr (:data:`LINE_PREFIX`), e.g.::

    auv-mj startup: first step 2.41 s after process start (CPU 2.30 s)

"process start" is the kernel's start time of the process (Linux ``/proc``, 10 ms
resolution), so it includes the interpreter's start-up and every import; elsewhere it is
the import of :mod:`auv_mj`'s first module that asked (later than the true start). CPU is
the process's CPU time (all threads) at that moment. ``bench/bench_startup.py`` reads it.
"""

from __future__ import annotations

import os
import sys
import time

__all__ = ["ENV", "LINE_PREFIX", "first_step", "parse_line", "process_age"]

#: The environment variable that turns the line on (any value but "", "0").
ENV = "AUV_MJ_STARTUP_LOG"
#: The start of the line.
LINE_PREFIX = "auv-mj startup: first step "

_IMPORTED = time.monotonic()
_done = False


def process_age() -> float:
    """Seconds since this process started (Linux: from ``/proc``; else since import)."""
    try:
        with open("/proc/self/stat", "rb") as f:
            # field 22 (starttime, clock ticks after boot); the name (field 2) may hold spaces
            start_ticks = int(f.read().rsplit(b")", 1)[1].split()[19])
        with open("/proc/uptime", "rb") as f:
            uptime = float(f.read().split()[0])
        return max(uptime - start_ticks / os.sysconf("SC_CLK_TCK"), 0.0)
    except (OSError, ValueError, IndexError):
        return time.monotonic() - _IMPORTED


def first_step() -> None:
    """Called by the loop just before its first step; prints the line once per process."""
    global _done
    if _done:
        return
    _done = True
    if os.environ.get(ENV, "").strip() in ("", "0"):
        return
    print(f"{LINE_PREFIX}{process_age():.2f} s after process start "
          f"(CPU {time.process_time():.2f} s)", file=sys.stderr, flush=True)


def parse_line(text: str) -> tuple[float, float] | None:
    """(seconds after process start, CPU seconds) of the line in ``text``, or None."""
    for line in text.splitlines():
        if line.startswith(LINE_PREFIX):
            words = line[len(LINE_PREFIX):].split()
            return float(words[0]), float(words[6])
    return None
