"""A sweep's rate against its loop's: the cost of a run in ``auv-mj sweep`` beyond stepping.

Usage, from the repository root::

    python bench/bench_sweep.py [--seeds N] [--duration S] [--repeats R] [--scenario FILE]

Runs ``auv-mj sweep FILE --seeds 0:N --duration S --jobs 1 --no-rrd --quiet`` and the same
with ``0:2N`` as child processes (``R`` times each, alternated, default 3), and reports:

* each command's wall time and the sum of its runs' loop times (``wall_time_s`` of
  ``runs/*.json``: the stepping alone, as the loop measures it);
* **the cost of a run**: (wall(2N) - wall(N)) / (runs(2N) - runs(N)), the time each added
  run costs the whole command, so start-up (imports, validation, the worker's start and
  its first kernel loads) cancels out;
* **the ratio** loop time of a run / cost of a run, i.e. the command's steps per second
  after start-up over the loop's own: 1.0 means no work outside the loop, and the target
  of issue 22 is >= 0.75 for 10 s runs.

Medians over the repeats; the machine's load is printed, as it moves every figure.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).with_name("auv-mj")


def sweep_once(scenario: str, seeds: int, duration: float) -> tuple[float, float, int]:
    """(command wall s, sum of the runs' loop s, runs) of one ``auv-mj sweep`` child."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        t0 = time.perf_counter()
        subprocess.run([str(CLI), "sweep", scenario, "--seeds", f"0:{seeds}", "--duration",
                        repr(duration), "--jobs", "1", "--no-rrd", "--quiet", "--out", str(out)],
                       cwd=ROOT, check=True)
        wall = time.perf_counter() - t0
        loops = [json.loads(p.read_text())["entry"]["wall_time_s"]
                 for p in (out / "runs").glob("*.json")]
    return wall, float(sum(loops)), len(loops)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenarios/paper_nominal.yaml")
    ap.add_argument("--seeds", type=int, default=10, help="seeds of the short sweep (N)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    sweep_once(a.scenario, 1, 0.01)  # numba cache and page cache warm
    short, long = [], []
    for _ in range(a.repeats):  # alternated: a change of the machine's load hits both
        short.append(sweep_once(a.scenario, a.seeds, a.duration))
        long.append(sweep_once(a.scenario, 2 * a.seeds, a.duration))
    costs, loops_per_run = [], []
    for (w1, l1, n1), (w2, l2, n2) in zip(short, long, strict=True):
        costs.append((w2 - w1) / (n2 - n1))
        loops_per_run.append((l1 + l2) / (n1 + n2))
    cost, loop = statistics.median(costs), statistics.median(loops_per_run)
    load = os.getloadavg()[0]
    for name, rows in ((f"0:{a.seeds}", short), (f"0:{2 * a.seeds}", long)):
        w = statistics.median(r[0] for r in rows)
        lp = statistics.median(r[1] for r in rows)
        print(f"sweep --seeds {name} ({rows[0][2]} runs): {w:.2f} s wall, loops {lp:.2f} s "
              f"(median of {len(rows)})")
    print(f"a run: loop {1e3 * loop:.0f} ms, cost in the command {1e3 * cost:.0f} ms, "
          f"ratio {loop / cost:.2f} (load {load:.1f})")


if __name__ == "__main__":
    main()
