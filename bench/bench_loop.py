"""Step rates: MuJoCo's own ``mj_step`` on the vehicle model vs the testbed's loop.

Usage, from the repository root::

    python bench/bench_loop.py [--steps N] [--repeats R] [--json]
                               [--scenario-steps S] [--scenarios PATTERNS] [--only-scenarios]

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
The thruster vehicles (key ``vehicles``): bare ``mj_step`` on ``models/bluerov2/bluerov2.xml`` and
``models/bluerov2_heavy/bluerov2_heavy.xml`` and the closed loops of ``scenarios/bluerov2_helix.yaml`` and
``scenarios/bluerov2_heavy_helix.yaml``, each ratio to its own vehicle's bare step.

Every shipped scenario (key ``scenarios``, one row per closed loop; ``scenario_steps``):
each controller of ``scenarios/*.yaml`` and ``scenarios/league/*.yaml``, and of the storm
case (``storm``: ``scenarios/bluerov2_heavy_helix.yaml`` with :data:`STORM_OVERRIDES`, a
Gauss-Markov current, JONSWAP waves and pose noise), each run ``S`` steps (default 3000: 3 s
at the shipped 1 ms; a scenario with ``events`` later than that runs through its last event
and ``S`` steps after it, its row's ``steps`` says how many) after a warm-up round, with
its ratio to bare ``mj_step`` on a copy of its own plant's model (same MJCF, fluid model
on) timed just before it, and the path it ran on: ``not_compiled_reason`` is why the run
stepped on the Python loop (its ``stepping`` without ``python: ``; None: the compiled
loop), ``controller_in_block`` whether
:func:`auv_mj.compiled.stepper.builtin_controller` knows the controller's compiled step,
i.e. ``loop_block`` steps it (False: the loop calls the controller from Python every
control period). The loop's rate is over all of
:func:`simulate`, so a run's fixed setup (arrays, kernels' state, the water drawn ahead:
a few ms) weighs more on these short runs than on a 60 s one (about +0.1 to +0.3 on the
ratio at 3000 steps against 20 000). ``--scenarios`` keeps the cases whose name
(``paper_nominal``, ``league/10_paper_nominal``, ``storm``) matches one of its
comma-separated shell patterns (``none``: no case; ``case:controller`` keeps only the
controllers whose label matches, as in ``league/*:fbl*``); ``--only-scenarios`` measures only them
(the other keys are then absent).

Rates are steps per second of this process's CPU time (``time.process_time``, which also
counts the recorder's threads), not of wall time: on a shared machine the wall clock
mostly measures the other processes. The one wall-time figure is the recording's, since
sending in the background trades CPU for the loop's waiting.
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import sys
import tempfile
from dataclasses import dataclass, replace
from fnmatch import fnmatch
from pathlib import Path
from time import perf_counter as wall
from time import process_time as clock

import mujoco
import numpy as np

from auv_mj.compiled import accelerate
from auv_mj.compiled.stepper import builtin_controller
from auv_mj.outputs.recording.file import Recording
from auv_mj.physics.disturbances import Environment
from auv_mj.physics.plant import Plant
from auv_mj.physics.vehicle import Vehicle, resolve_model
from auv_mj.run.loop import prepare, simulate
from auv_mj.run.task import reference_table
from auv_mj.scenario.loader import load_scenario

try:
    from controllers.jit import enabled as _compiled
except ImportError:
    try:  # a checkout from before the one switch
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
#: steps of each per-scenario run (3 s at 1 ms): ~80 loops x rounds fit in a minute or two
SCENARIO_STEPS = 3000
#: the storm case: the Heavy's helix with every kind of disturbance at once, the
#: combination issue 22 found on the Python path (Gauss-Markov current and heading as in
#: scenarios/bluerov2_current.yaml, a JONSWAP sea of docs/water.md's default 50 components,
#: pose noise as in scenarios/paper_noise.yaml), on top of the helix's own wrench disturbance
STORM_SCENARIO = "scenarios/bluerov2_heavy_helix.yaml"
STORM_OVERRIDES = (
    "disturbances.current={gauss_markov: {mean: 0.3, mu: 0.05, sigma: 0.02, min: 0.0, max: 0.6, "
    "direction: 90deg, direction_mu: 0.05, direction_sigma: 0.02}}",
    "disturbances.sea_state={significant_height: 0.4, peak_period: 5.0, components: 50}",
    "sensors.pose_noise_std=0.01",
)


def _bare_rate(m: mujoco.MjModel, d: mujoco.MjData, steps: int) -> float:
    """Steps/s of bare ``mj_step`` on ``m``, moving (so that the fluid model has work)."""
    d.qvel[:] = [0.5, 0.1, 0.0, 0.0, 0.0, 0.1]
    t0 = clock()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return steps / (clock() - t0)


def bare_mujoco(steps: int, model: str = "elhaki2020") -> float:
    v = Vehicle(resolve_model(model))
    return _bare_rate(v.model, v.data, steps)


def plant_only(steps: int) -> float:
    p = Plant(Vehicle(resolve_model("elhaki2020")), Environment.paper(), dt=1e-3)
    accelerate(p)  # its compiled twins, as a run's plant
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


@dataclass(frozen=True)
class Case:
    """One scenario of the per-scenario table: a file, with ``overrides`` (``--set``
    strings), its controllers whose label matches one of ``controllers`` (shell patterns)."""

    name: str
    path: Path
    overrides: tuple[str, ...] = ()
    controllers: tuple[str, ...] = ("*",)


def shipped_cases(patterns: str = "*") -> list[Case]:
    """Every shipped scenario and the storm case, those whose name matches one of the
    comma-separated shell ``patterns`` (``"none"``: none); ``case:controller`` keeps only
    the controllers whose label matches (``league/*:fbl*``)."""
    files = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted(
        (ROOT / "scenarios/league").glob("*.yaml"))
    cases = [Case(f.relative_to(ROOT / "scenarios").with_suffix("").as_posix(), f) for f in files]
    cases.append(Case("storm", ROOT / STORM_SCENARIO, STORM_OVERRIDES))
    pats = [p.strip().partition(":") for p in patterns.split(",") if p.strip() != "none"]
    out = []
    for c in cases:
        labels = tuple(lab or "*" for name, _, lab in pats if name and fnmatch(c.name, name))
        if labels:
            out.append(replace(c, controllers=labels))
    return out


def _controller_in_block(controller) -> bool:
    """Whether the compiled loop steps ``controller`` inside ``loop_block`` (False: it calls
    the controller from Python every control period). Valid until its next reset."""
    compiled_step = getattr(controller, "compiled_step", None)
    return compiled_step is not None and builtin_controller(compiled_step()) is not None


class ScenarioLoops:
    """The closed loops of one case, ``steps`` steps each, built once for every round: its
    scenario, reference tables and vehicle (each run's plant gets a copy, as in a sweep).
    """

    def __init__(self, case: Case, steps: int) -> None:
        base = load_scenario(case.path, case.overrides)
        self.case = case
        duration = steps * base.simulation.dt
        # a run shortened to S steps would end before an event (the loader refuses an event
        # outside the run): such a case runs through its last event and S steps after it
        last_event = max((e.time for e in base.events), default=-1.0)
        if last_event >= duration:
            duration += last_event
        self.scenario = load_scenario(
            case.path, [*case.overrides, f"simulation.duration={duration!r}"])
        self.labels = [lab for lab in self.scenario.controller_labels()
                       if any(fnmatch(lab, p) for p in case.controllers)]
        self.tables = reference_table(self.scenario)
        self._vehicles: dict = {}

    def measure(self, label: str) -> dict:
        """One round of controller ``label``: bare ``mj_step`` on a copy of its plant's model
        (same MJCF, fluid model on, the plant's time step), then its closed loop (no
        recording), moments apart; and which path it ran on."""
        sc = self.scenario
        i = sc.controller_labels().index(label)  # self.labels may be a filtered subset
        # markers are visual only; without them the model is the one a sweep steps
        run = prepare(sc, sc.controllers[i], i, self.tables, reference_markers=False,
                      vehicles=self._vehicles)
        m = copy.copy(run.plant.model)
        bare = _bare_rate(m, mujoco.MjData(m), sc.simulation.n_steps)
        t0 = clock()
        res = simulate(sc, run)
        rate = res.arrays.n / (clock() - t0)
        if res.label != label:
            raise RuntimeError(f"{self.case.name}: ran {res.label!r} instead of {label!r}")
        return {"bare": bare, "loop": rate, "status": res.status, "reason": res.reason,
                "steps": res.arrays.n, "model": sc.vehicle.model,
                "not_compiled_reason": (None if res.stepping == "compiled"
                                        else res.stepping.removeprefix("python: ")),
                "controller_in_block": _controller_in_block(run.controller)}


def _path_text(reason: str | None, in_block: bool) -> str:
    """Where a run's steps ran, in words, for the table."""
    if reason is not None:
        return f"Python loop: {reason}"
    if in_block:
        return "compiled, controller inside the block"
    return "compiled loop, controller called from Python every control period"


def measure_scenarios(cases: list[Case], steps: int, repeats: int) -> list[dict]:
    """Per-scenario rows: each closed loop of each case over ``repeats`` rounds after one
    warm-up round (kernels loaded, vehicles built), every run's rate next to that of bare
    ``mj_step`` on its own model timed just before it; medians of rates and of the
    per-round ratios ``bare / loop``."""
    loops = [ScenarioLoops(c, steps) for c in cases]
    for lp in loops:  # warm-up: load (or compile) every kernel, build every vehicle
        for label in lp.labels:
            lp.measure(label)
    rounds: dict[tuple[str, str], list[dict]] = {
        (lp.case.name, label): [] for lp in loops for label in lp.labels}
    for _ in range(repeats):
        for lp in loops:
            for label in lp.labels:
                rounds[lp.case.name, label].append(lp.measure(label))
    rows = []
    for lp in loops:
        for label in lp.labels:
            rs = rounds[lp.case.name, label]
            last = rs[-1]
            reason, in_block = last["not_compiled_reason"], last["controller_in_block"]
            rows.append({
                "case": lp.case.name,
                "scenario": lp.case.path.relative_to(ROOT).as_posix(),
                "overrides": list(lp.case.overrides),
                "controller": label, "model": last["model"], "steps": last["steps"],
                "status": last["status"] if not last["reason"] else
                f"{last['status']}: {last['reason']}",
                "bare_mj_step": {"steps_per_second": round(statistics.median(
                    r["bare"] for r in rs))},
                "steps_per_second": round(statistics.median(r["loop"] for r in rs)),
                "ratio_to_bare": round(statistics.median(r["bare"] / r["loop"] for r in rs), 2),
                "compiled": reason is None, "not_compiled_reason": reason,
                "controller_in_block": reason is None and in_block,
                "path": _path_text(reason, in_block)})
    return rows


def measure(steps: int, repeats: int, scenario_steps: int = SCENARIO_STEPS,
            cases: list[Case] | None = None, others: bool = True) -> dict:
    """Median rates and ratios over ``repeats`` rounds (all parts measured each round);
    ``scenarios``: :func:`measure_scenarios` of ``cases`` (default: every shipped one and
    the storm); ``others=False`` measures only those."""
    cases = shipped_cases() if cases is None else cases
    head = {"steps": steps, "repeats": repeats, "compiled": _compiled()}
    tail = {"scenario_steps": scenario_steps,
            "scenarios": measure_scenarios(cases, scenario_steps, repeats)}
    if not others:
        return head | tail
    return head | measure_parts(steps, repeats) | tail


def measure_parts(steps: int, repeats: int) -> dict:
    """The parts before the per-scenario rows: bare ``mj_step``, the plant, the paper's
    loops with and without a recording, the thruster vehicles."""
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
            # the paper's run length: the recording's fixed costs (the layout, the file)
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
    ap.add_argument("--scenario-steps", type=int, default=SCENARIO_STEPS,
                    help=f"steps of each per-scenario run (default {SCENARIO_STEPS})")
    ap.add_argument("--scenarios", default="*", metavar="PATTERNS",
                    help="per-scenario cases whose name matches one of these comma-separated "
                         "shell patterns (league/*, storm, paper_*; default all; none: skip); "
                         "case:controller keeps the matching controllers only (league/*:fbl*)")
    ap.add_argument("--only-scenarios", action="store_true",
                    help="measure only the per-scenario rows (the other keys are then absent)")
    a = ap.parse_args(argv)
    out = measure(a.steps_pos or a.steps, a.repeats, a.scenario_steps, shipped_cases(a.scenarios),
                  others=not a.only_scenarios)
    if a.json:
        print(json.dumps(out, indent=2))
        return
    parts = "bare_mj_step" in out  # absent with --only-scenarios
    print(f"{str(out['steps']) + ' steps, ' if parts else ''}median of {out['repeats']} rounds, "
          f"{'compiled' if out['compiled'] else 'numpy path (AUV_MJ_NO_JIT)'}")
    if parts:
        print_parts(out)
    if out["scenarios"]:
        print(f"every shipped scenario: {out['scenario_steps']} steps per run, ratio to bare "
              f"mj_step on its own model")
    for r in out["scenarios"]:
        status = "" if r["status"] == "ok" else f"  [{r['status']}]"
        print(f"  {r['case']:<34} {r['controller']:<22} {r['steps_per_second']:>9,} steps/s  "
              f"{r['ratio_to_bare']:>5.1f}x  {r['path']}{status}")


def print_parts(out: dict) -> None:
    """Print the parts of :func:`measure_parts` (as before the per-scenario rows)."""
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
