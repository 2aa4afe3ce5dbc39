"""Step rates: MuJoCo's own ``mj_step`` on the vehicle model vs the testbed's loop.

Usage, from the repository root::

    python bench/bench_loop.py [--steps N] [--repeats R] [--json]

Measures, in one process and ``R`` times over (default 5) so that every ratio compares
rates taken moments apart: bare ``mj_step`` (MuJoCo alone, same MJCF, fluid model on), the
plant alone (split step + custom hydrodynamics + disturbances, :meth:`Plant.step`), and the
closed loop of ``scenarios/paper_nominal.yaml`` for each controller (no recording), plus
``ppc_nn`` with a Rerun recording to a temporary file, sent in the background as ``auv-mj
run``/``compare`` send it (``recording_overhead``: CPU, ``recording_overhead_wall``: wall
time, and both again on a run of the paper's 60 s, ``recording_overhead_paper_length``).
Prints the median steps/s and the median of the per-repeat ratio ``bare rate / rate`` ("x
slower than bare mj_step"); with ``--json``, the same as one JSON object.
``AUV_MJ_NO_JIT=1`` measures the numpy path.
The thruster vehicles (key ``vehicles``): bare ``mj_step`` on ``models/bluerov2.xml`` and
``models/bluerov2_heavy.xml`` and the closed loops of ``scenarios/bluerov2_helix.yaml`` and
``scenarios/bluerov2_heavy_helix.yaml``, each ratio to its own vehicle's bare step.

Rates are steps per second of this process's CPU time (``time.process_time``, which also
counts the recorder's threads), not of wall time: on a shared machine the wall clock
mostly measures the other processes. The one wall-time figure is the recording's, since
sending in the background trades CPU for the loop's waiting.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path
from time import perf_counter as wall
from time import process_time as clock

import mujoco
import numpy as np

from auv_mj.environment import Environment
from auv_mj.plant import Plant
from auv_mj.recording import Recording
from auv_mj.scenario import load_scenario
from auv_mj.simulation import prepare, simulate
from auv_mj.vehicle import Vehicle, resolve_model

try:
    from controllers._kernels import enabled as _compiled
except ImportError:  # a checkout from before the compiled steps (for "before" figures)
    def _compiled() -> bool:
        return False

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("openloop", "pid", "nppofc", "ppc_nn")
#: vehicle model -> its helix scenario (placed thrusters, MuJoCo's fluid model, buoyancy)
VEHICLES = {"bluerov2": "bluerov2_helix", "bluerov2_heavy": "bluerov2_heavy_helix"}
VEHICLE_CONTROLLERS = ("ppc_nn", "nppofc", "pid")
#: steps of the paper's 60 s runs (at 1 ms), for the recording overhead at that length
PAPER_STEPS = 60_000


def bare_mujoco(steps: int, model: str = "elhaki2020") -> float:
    v = Vehicle(resolve_model(model))
    m, d = v.model, v.data
    d.qvel[:] = [0.5, 0.1, 0.0, 0.0, 0.0, 0.1]
    t0 = clock()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return steps / (clock() - t0)


def plant_only(steps: int) -> float:
    p = Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(), dt=1e-3)
    tau = np.full(6, 10.0)
    p.step(tau)  # first call: compiled code loaded
    t0 = clock()
    for _ in range(steps):
        p.step(tau)
    return steps / (clock() - t0)


def closed_loop(label: str, steps: int, record_to: Path | None = None,
                *, background: bool = True) -> tuple[float, float]:
    """(CPU, wall) steps/s of the closed loop of ``label``, recording to ``record_to`` if
    given (in the background, as ``auv-mj run``/``compare`` record, unless told not to)."""
    sc = load_scenario(ROOT / "scenarios/paper_nominal.yaml",
                       [f"simulation.duration={steps * 1e-3}",
                        "controllers=[{name: ppc_nn}, {name: nppofc}, {name: pid}, "
                        "{name: openloop}]"])
    i = sc.controller_labels().index(label)
    run = prepare(sc, sc.controllers[i], i)
    t0, w0 = clock(), wall()
    recs = []  # the file's opening counts (with background sends it overlaps the loop)
    if record_to is not None:
        recs = [Recording(record_to / f"{label}.rrd", f"bench-{label}", background=background)]
    try:
        res = simulate(sc, run, recs)
    finally:
        for r in recs:
            r.close()  # the recorder's remaining work counts
    return res.arrays.n / (clock() - t0), res.arrays.n / (wall() - w0)


def vehicle_loop(scenario: str, label: str, steps: int) -> float:
    """Closed-loop rate of controller ``label`` in ``scenarios/<scenario>.yaml``."""
    sc = load_scenario(ROOT / f"scenarios/{scenario}.yaml", [f"simulation.duration={steps * 1e-3}"])
    i = sc.controller_labels().index(label)
    run = prepare(sc, sc.controllers[i], i)
    t0 = clock()
    res = simulate(sc, run)
    return res.arrays.n / (clock() - t0)


def measure(steps: int, repeats: int) -> dict:
    """Median rates and ratios over ``repeats`` rounds (all parts measured each round)."""
    for label in CONTROLLERS:  # load (or compile) every kernel before timing
        closed_loop(label, 50)
    for scenario in VEHICLES.values():
        for label in VEHICLE_CONTROLLERS:
            vehicle_loop(scenario, label, 50)
    rounds: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            r = {"bare": bare_mujoco(steps), "plant": plant_only(steps)}
            for label in CONTROLLERS:
                r[label], r[f"{label}:wall"] = closed_loop(label, steps)
            r["ppc_nn+recording"], r["ppc_nn+recording:wall"] = closed_loop(
                "ppc_nn", steps, Path(tmp))
            # the paper's run length: the recording's fixed costs (two layouts, the file)
            # weigh on a 20 s run about three times as much as on the paper's 60 s
            r["paper"], r["paper:wall"] = closed_loop("ppc_nn", PAPER_STEPS)
            r["paper+recording"], r["paper+recording:wall"] = closed_loop(
                "ppc_nn", PAPER_STEPS, Path(tmp))
            for model, scenario in VEHICLES.items():
                r[f"{model}:bare"] = bare_mujoco(steps, model)
                for label in VEHICLE_CONTROLLERS:
                    r[f"{model}:{label}"] = vehicle_loop(scenario, label, steps)
            rounds.append(r)

    def row(key: str, bare: str = "bare") -> dict:
        rates = [r[key] for r in rounds]
        return {"steps_per_second": round(statistics.median(rates)),
                "ratio_to_bare": round(statistics.median(r[bare] / r[key] for r in rounds), 2)}

    vehicles = {
        model: {"scenario": f"scenarios/{scenario}.yaml",
                "bare_mj_step": {"steps_per_second": round(statistics.median(
                    r[f"{model}:bare"] for r in rounds))},
                "closed_loop": {label: row(f"{model}:{label}", f"{model}:bare")
                                for label in VEHICLE_CONTROLLERS}}
        for model, scenario in VEHICLES.items()}

    return {
        "steps": steps, "repeats": repeats, "compiled": _compiled(),
        "bare_mj_step": {"steps_per_second": round(statistics.median(r["bare"] for r in rounds))},
        "plant": row("plant"),
        "closed_loop": {label: row(label) for label in CONTROLLERS},
        "closed_loop_recording": {"ppc_nn": row("ppc_nn+recording")},
        "recording_overhead": round(statistics.median(
            r["ppc_nn"] / r["ppc_nn+recording"] - 1.0 for r in rounds), 3),
        "recording_overhead_wall": round(statistics.median(
            r["ppc_nn:wall"] / r["ppc_nn+recording:wall"] - 1.0 for r in rounds), 3),
        "recording_overhead_paper_length": {
            "steps": PAPER_STEPS,
            "cpu": round(statistics.median(
                r["paper"] / r["paper+recording"] - 1.0 for r in rounds), 3),
            "wall": round(statistics.median(
                r["paper:wall"] / r["paper+recording:wall"] - 1.0 for r in rounds), 3)},
        "vehicles": vehicles,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("steps_pos", nargs="?", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--steps", type=int, default=20_000, help="steps per measurement")
    ap.add_argument("--repeats", type=int, default=5, help="rounds (medians are reported)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    out = measure(a.steps_pos or a.steps, a.repeats)
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{out['steps']} steps, median of {out['repeats']} rounds, "
          f"{'compiled' if out['compiled'] else 'numpy path (AUV_MJ_NO_JIT)'}")
    print(f"{'bare mj_step (MuJoCo alone)':<40} {out['bare_mj_step']['steps_per_second']:>10,} steps/s")
    rows = [("plant (hydrodynamics + disturbances)", out["plant"])]
    rows += [(f"closed loop, {k}", v) for k, v in out["closed_loop"].items()]
    rows += [("closed loop, ppc_nn, recording on", out["closed_loop_recording"]["ppc_nn"])]
    for name, r in rows:
        print(f"{name:<40} {r['steps_per_second']:>10,} steps/s  ({r['ratio_to_bare']:.1f}x bare)")
    print(f"recording overhead on ppc_nn: {100 * out['recording_overhead']:+.1f} % CPU "
          f"(all threads), {100 * out['recording_overhead_wall']:+.1f} % wall")
    p = out["recording_overhead_paper_length"]
    print(f"  the same on a {p['steps'] // 1000} s run: {100 * p['cpu']:+.1f} % CPU, "
          f"{100 * p['wall']:+.1f} % wall")
    for model, v in out["vehicles"].items():
        print(f"{model} ({v['scenario']}): bare mj_step "
              f"{v['bare_mj_step']['steps_per_second']:,} steps/s")
        for label, r in v["closed_loop"].items():
            print(f"  {'closed loop, ' + label:<38} {r['steps_per_second']:>10,} steps/s  "
                  f"({r['ratio_to_bare']:.1f}x bare)")


if __name__ == "__main__":
    sys.exit(main())
