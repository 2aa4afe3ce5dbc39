"""Start-up time of ``auv-mj``: process start to first step, numba cache warm/cold.

Usage, from the repository root::

    python bench/bench_startup.py [--repeats R] [--no-cold]

The targets of issue 22 (item 4): a warm ``validate`` <= 1 s, a warm ``run --no-rrd`` at
its first step within 1.5 s, a cold first run (every kernel it needs compiled) <= 15 s of
CPU. Four measurements, each as a child process, median of ``R`` (default 3):

* **validate**: ``auv-mj validate scenarios/paper_nominal.yaml`` to its exit, wall and CPU;
* **first step, run --no-rrd**: ``auv-mj run scenarios/paper_nominal.yaml --no-rrd``, as
  the first step below;
* **first step**: the real command, ``auv-mj compare scenarios/paper_nominal.yaml`` (60 s,
  recording on), with ``AUV_MJ_STARTUP_LOG=1``: the loop prints the time from the
  process's start (the kernel's record of it, so the interpreter's start and every import
  count) to its first step, and its CPU time (all threads), on stderr
  (:mod:`auv_mj.run.startup`). The child is stopped as soon as the line arrives;
* **1-step run**: ``... --duration 0.001 --no-rrd --quiet`` to its exit (one step per
  controller: imports, scenario, models, every kernel the loop calls, the outputs): wall
  and CPU, an upper bound that includes the loop's own kernels.

The last two with the numba cache warm (as it is, filled by a first run) and cold
(``NUMBA_CACHE_DIR`` pointing to a fresh empty directory: every kernel compiles). The
difference cold - warm of the 1-step run is the one-time compile of the kernels.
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
sys.path.insert(0, str(ROOT))
CLI = Path(sys.executable).with_name("auv-mj")

from auv_mj.run.startup import ENV, parse_line  # noqa: E402


def first_step(env: dict[str, str], command: tuple[str, ...] = ("compare",)) -> tuple[float, float]:
    """(s after process start, CPU s) at the first step of ``<command> paper_nominal``."""
    with tempfile.TemporaryDirectory() as out:
        child = subprocess.Popen(
            [str(CLI), *command[:1], "scenarios/paper_nominal.yaml", *command[1:], "--quiet",
             "--out", out],
            cwd=ROOT, env={**env, ENV: "1"}, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
            text=True)
        try:
            seen = ""
            for line in child.stderr:  # type: ignore[union-attr]
                seen += line
                got = parse_line(line)
                if got is not None:
                    return got
            raise RuntimeError(f"no start-up line from the child; its stderr:\n{seen}")
        finally:
            child.kill()
            child.wait()


def first_step_no_rrd(env: dict[str, str]) -> tuple[float, float]:
    """(s after process start, CPU s) at the first step of ``run paper_nominal --no-rrd``."""
    return first_step(env, ("run", "--no-rrd"))


def validate(env: dict[str, str]) -> tuple[float, float]:
    """(wall s, CPU s) of ``validate scenarios/paper_nominal.yaml`` as a child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([str(CLI), "validate", "scenarios/paper_nominal.yaml", "--quiet"], cwd=ROOT,
                   env=env, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def one_step_run(env: dict[str, str]) -> tuple[float, float]:
    """(wall s, CPU s) of a whole 1-step ``compare`` (no recording) as a child process."""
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


def _cold(fn, env: dict[str, str]) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as cache:
        return fn({**env, "NUMBA_CACHE_DIR": cache})


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-cache runs")
    a = ap.parse_args(argv)
    env = dict(os.environ)
    env.pop(ENV, None)
    one_step_run(env)  # fill the cache
    rows = {
        "validate, warm cache": [validate(env) for _ in range(a.repeats)],
        "first step of run --no-rrd, warm cache": [first_step_no_rrd(env)
                                                   for _ in range(a.repeats)],
        "first step, warm cache": [first_step(env) for _ in range(a.repeats)],
        "1-step run, warm cache": [one_step_run(env) for _ in range(a.repeats)],
    }
    if not a.no_cold:
        rows["first step, cold cache"] = [_cold(first_step, env) for _ in range(a.repeats)]
        rows["1-step run, cold cache"] = [_cold(one_step_run, env) for _ in range(a.repeats)]
    for name, r in rows.items():
        w = statistics.median(x[0] for x in r)
        c = statistics.median(x[1] for x in r)
        what = "after process start" if name.startswith("first") else "to exit"
        name = name.replace("first step,", "first step of compare,")
        print(f"{name}: {w:.2f} s {what}, CPU {c:.2f} s (median of {len(r)})")


if __name__ == "__main__":
    main()
