"""Start-up time of ``auv-mj compare``: process start to first step, numba cache warm/cold.

Usage, from the repository root::

    python bench/bench_startup.py [--repeats R]

Runs ``auv-mj compare scenarios/paper_nominal.yaml --duration 0.001 --no-rrd --quiet`` (one
step per controller, so the whole process is start-up: imports, scenario, model, the
compiled kernels, one step, the outputs) as a child process and reports its wall and CPU
time, which bound the time to the first step from above:

* warm: the numba cache as it is (run once first, so it is filled);
* cold: ``NUMBA_CACHE_DIR`` pointing to a fresh empty directory, so every kernel compiles.

The difference cold - warm is the one-time compile of the kernels.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).with_name("auv-mj")


def run_once(env: dict[str, str]) -> tuple[float, float]:
    """(wall s, CPU s) of one child run of the CLI."""
    with tempfile.TemporaryDirectory() as out:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([str(CLI), "compare", "scenarios/paper_nominal.yaml", "--duration",
                        "0.001", "--no-rrd", "--quiet", "--out", out], cwd=ROOT, env=env,
                       check=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    env = dict(os.environ)
    run_once(env)  # fill the cache
    warm = [run_once(env) for _ in range(a.repeats)]
    cold = []
    for _ in range(a.repeats):
        with tempfile.TemporaryDirectory() as cache:
            cold.append(run_once({**env, "NUMBA_CACHE_DIR": cache}))
    for name, rows in (("warm cache", warm), ("cold cache", cold)):
        w = statistics.median(r[0] for r in rows)
        c = statistics.median(r[1] for r in rows)
        print(f"{name}: process start to exit after the first step: wall {w:.2f} s, CPU {c:.2f} s"
              f" (median of {len(rows)})")


if __name__ == "__main__":
    main()
