"""The loop's rate with the entries compiled per combination against the generic ones.

Usage, from the repository root::

    python bench/bench_variants.py [--steps N] [--repeats R] [--cases CASES]

:mod:`auv_mj.compiled.variants` builds the loop's block kernel per (controller law, plant
terms) so that a first run compiles only what it uses; the generic
:func:`auv_mj.compiled.loop.loop_block` (every law, every term, chosen at run time) is the
same code with every branch kept. This bench runs the same closed loop (``simulate``, no
recording, ``N`` steps, default 20 000) with the one and the other in turn, ``R`` times
(default 7), in one process, and prints the median steps/s (CPU time) of each and the
median of the per-round ratios ``per combination / generic`` (1.0: the same rate; the
rows of both are compared bit for bit too). ``--cases`` is a comma-separated list of
``scenario:controller`` (default: the paper's ``ppc_nn`` and ``pid``, and the BlueROV2 in
its Gauss-Markov current with ``pid``).
"""

from __future__ import annotations

import argparse
import functools
import statistics
import sys
from pathlib import Path
from time import process_time as clock

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from auv_mj.compiled import loop as L  # noqa: E402
from auv_mj.compiled import plant as P  # noqa: E402
from auv_mj.compiled import stepper, variants  # noqa: E402
from auv_mj.run.loop import prepare, simulate  # noqa: E402
from auv_mj.scenario.loader import load_scenario  # noqa: E402

CASES = "paper_nominal:ppc_nn,paper_nominal:nppofc,quick_pid:pid,bluerov2_current:pid"


def _generic(controller: int, vehicle_terms: bool, moving_water: bool):
    return functools.partial(L.loop_block, controller)


def _generic_entries(vehicle_terms: bool, moving_water: bool) -> variants.PlantEntries:
    return variants.PlantEntries(P.plant_begin_step, P.plant_end_step, P.plant_step,
                                 L.loop_step, (vehicle_terms, moving_water))


def run_once(scenario_name: str, label: str, steps: int, generic: bool) -> tuple[float, dict]:
    """(steps/s of CPU time, the run's arrays) of one closed loop."""
    sc = load_scenario(ROOT / "scenarios" / f"{scenario_name}.yaml",
                       [f"simulation.duration={steps * 0.001}"])
    i = sc.controller_labels().index(label)
    saved = stepper.block_entry, stepper.plant_entries
    if generic:
        stepper.block_entry, stepper.plant_entries = _generic, _generic_entries
    try:
        run = prepare(sc, sc.controllers[i], i, reference_markers=False)
        t0 = clock()
        res = simulate(sc, run)
        dt = clock() - t0
    finally:
        stepper.block_entry, stepper.plant_entries = saved
    n = res.arrays.n
    return n / dt, {"q": res.arrays.q[:n].copy(), "tau": res.arrays.tau_cmd[:n].copy(),
                    "nu": res.arrays.nu[:n].copy()}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--cases", default=CASES)
    a = ap.parse_args(argv)
    for case in a.cases.split(","):
        name, label = case.split(":")
        run_once(name, label, 200, False)  # compile or load both
        run_once(name, label, 200, True)
        per, gen, ratio = [], [], []
        for r in range(a.repeats):
            order = (False, True) if r % 2 == 0 else (True, False)
            got = {}
            for generic in order:
                got[generic] = run_once(name, label, a.steps, generic)
            for key in got[False][1]:
                if not np.array_equal(got[False][1][key], got[True][1][key]):
                    raise SystemExit(f"{case}: {key} differs between the two kernels")
            per.append(got[False][0])
            gen.append(got[True][0])
            ratio.append(got[False][0] / got[True][0])
        print(f"{case}: per combination {statistics.median(per):,.0f} steps/s, generic "
              f"{statistics.median(gen):,.0f} steps/s, ratio {statistics.median(ratio):.3f} "
              f"(rounds {min(ratio):.3f}-{max(ratio):.3f}, rows bit-identical)", flush=True)


if __name__ == "__main__":
    main()
