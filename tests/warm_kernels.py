"""Compile, in a process of its own, the kernels the whole suite compiles later on.

Usage (conftest.py starts it when the whole suite runs; by hand it fills the cache)::

    python tests/warm_kernels.py

A first (cold) run of the suite spends most of its time in numba compiling each kernel the
first time a test touches it, one after the other in the one pytest process, while the
machine's second core idles. This script runs a tiny closed loop (10 ms) of every
controller of the scenarios below, so that each (controller law, plant terms, navigation)
block and the navigation and EKF entries are compiled here and written to numba's disk
cache (the keyed folder of :mod:`controllers.numba_cache`, the same one the tests use); a
test reaching that kernel later loads it instead of compiling it. It changes nothing the
tests compute: the same kernels, the same machine code, loaded rather than compiled (and
when a test gets there first, it compiles the kernel itself, as without this script).

The order is the order the suite needs them in (tests/compiled, tests/controllers,
tests/end_to_end, tests/outputs, the league of tests/studies), the paper's still-water
blocks last (tests/cli compiles those in its first seconds). Output: nothing; a failure
here only means the tests compile for themselves.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: (scenario file, extra overrides): every controller of each is run for 10 ms.
WARM = (
    ("scenarios/bluerov2_heavy_navigation.yaml", ("controllers=[{name: pid}]",)),
    ("scenarios/bluerov2_current.yaml", ()),
    ("scenarios/bluerov2_station.yaml", ()),
    ("scenarios/bluerov2_helix.yaml", ()),
    ("scenarios/league/60_paper_current.yaml", ()),
    ("scenarios/league/40_bluerov2_heavy_helix.yaml", ()),
    ("scenarios/bluerov2_heavy_navigation.yaml", ()),
    ("scenarios/league/80_bluerov2_heavy_navigation.yaml", ()),
    ("scenarios/bluerov2_navigation.yaml", ()),
    ("scenarios/league/50_bluerov2_station.yaml", ()),
    ("scenarios/paper_nominal.yaml", ()),
    ("scenarios/league/10_paper_nominal.yaml", ()),
)


def warm(cases=WARM) -> None:
    """Run every controller of each case for 10 ms (errors of a case are skipped)."""
    sys.path.insert(0, str(ROOT))
    from auv_mj.run.loop import prepare, simulate
    from auv_mj.scenario.loader import load_scenario

    for path, overrides in cases:
        try:
            sc = load_scenario(ROOT / path, ["simulation.duration=0.01", "randomize=null",
                                             *overrides])
            for i, entry in enumerate(sc.controllers):
                simulate(sc, prepare(sc, entry, i))
        except Exception:  # noqa: BLE001 - a test compiles what is missing itself
            continue


if __name__ == "__main__":
    warm()
