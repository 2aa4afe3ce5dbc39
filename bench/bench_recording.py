"""Overhead of the ``.rrd`` recording (auv_mj.outputs.recording) on a closed-loop run's wall time.

Times a 60 s run (60 000 physics steps at 1 ms) without and with a
:class:`~auv_mj.outputs.recording.file.Recording`, per repetition, and prints the recording's overhead as
a percentage of the loop's wall time (target: <= 10 %). The simulation loop records as
``auv-mj run``/``compare`` do: in the background (``Recording(background=True)``: the loop
hands each block to a worker thread and steps on); ``--sync`` sends in the loop's thread.
Three figures are given:

* ``in-recorder``: time the loop's thread spends inside the recording calls
  (``Recording()``, ``add_run``, ``flush``, ``finish``, ``close``, which waits for the
  worker), summed, over the wall time without recording; the wait the recording adds;
* ``wall delta``: (best wall with recording - best wall without) / best wall without; it
  also includes indirect costs (Rerun's writer thread and the worker competing for a core)
  but is noisy on shared cores;
* ``CPU delta``: the same with the process's CPU time (all threads, so it counts the worker
  and Rerun's encoding/compression/writer threads too): the total work, whatever the
  machine's load.

Loops (``--loop``):

* ``simulation`` (default): the real loop, ``auv_mj.run.loop.simulate`` on a scenario
  (default ``scenarios/paper_nominal.yaml``, each of its controllers or ``--controller``);
* ``plant``: auv_mj.physics.plant.Plant on models/elhaki2020/elhaki2020.xml driven by a plain PD law on a
  helix, writing RunArrays as the loop does (a cheap controller: the worst case);
* ``synthetic``: no MuJoCo, comparable per-step Python work.

Usage::

    .venv/bin/python bench/bench_recording.py [--loop simulation|plant|synthetic]
        [--scenario scenarios/paper_nominal.yaml] [--controller ppc_nn] [--repeat 2] [--sync]
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import mujoco  # noqa: E402

from auv_mj.outputs.recording.file import Recording, make_recording_id  # noqa: E402
from auv_mj.run.results import RunArrays  # noqa: E402

MODEL = REPO / "models" / "elhaki2020" / "elhaki2020.xml"
DT = 1e-3  # (Seconds) physics step
U_LIM = 80.0  # (N, N m) the paper's thrust limits
KP = np.array([40.0, 40.0, 40.0, 30.0, 30.0, 30.0])
KD = np.array([30.0, 30.0, 30.0, 20.0, 20.0, 20.0])


class Timer:
    """Accumulates the wall time spent inside wrapped calls."""

    def __init__(self) -> None:
        self.total = 0.0

    def __call__(self, fn: Callable, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            self.total += time.perf_counter() - t0


def helix(t: np.ndarray) -> np.ndarray:
    """Desired pose q_d(t), (N, 6): a slow helix with a yaw that follows it."""
    q = np.zeros((len(t), 6))
    q[:, 0] = 2.0 * np.sin(0.1 * t)
    q[:, 1] = 2.0 * (1.0 - np.cos(0.1 * t))
    q[:, 2] = 0.05 * t
    q[:, 5] = 0.1 * t
    return q


def make_step(loop: str) -> tuple[Callable[[int, RunArrays], None], Callable[[], None]]:
    """(step(k, arrays) writing row k, reset()) for the chosen loop."""
    if loop == "plant":
        from auv_mj.compiled import accelerate
        from auv_mj.physics.plant import Plant
        from auv_mj.physics.vehicle import Vehicle

        plant = Plant(Vehicle(MODEL), dt=DT)
        accelerate(plant)  # its compiled twins, as a run's plant
        tau = np.zeros(6)

        def reset() -> None:
            plant.reset(np.zeros(6), np.zeros(6))

        def step(k: int, a: RunArrays) -> None:
            plant.begin_step()
            q, nu = a.q[k], a.nu[k]
            plant.truth(q, nu)
            a.q_meas[k] = plant.pose_sensor.measure()
            u = tau
            np.multiply(KP, q - a.q_ref[k], out=u)
            u += KD * nu
            np.negative(u, out=u)
            a.tau_cmd[k] = u
            plant.end_step(u)
            a.u_applied[k] = plant.applied_thrust()
        return step, reset

    rng = np.random.default_rng(0)
    state = np.zeros(12)

    def reset_synthetic() -> None:
        state[:] = 0.0

    def step_synthetic(k: int, a: RunArrays) -> None:
        q, nu = state[:6], state[6:]
        e = q - a.q_ref[k]
        tau = -(KP * e + KD * nu)
        u = np.clip(tau, -U_LIM, U_LIM)
        nu += DT * (u - 30.0 * nu) / 25.0
        q += DT * nu
        a.q[k] = q
        a.nu[k] = nu
        a.q_meas[k] = q + 1e-3 * rng.standard_normal(6)
        a.tau_cmd[k] = tau
        a.u_applied[k] = u
        for _ in range(20):  # the Python work of a controller and a plant step
            math.sin(float(k) * DT)
    return step_synthetic, reset_synthetic


def run_once(steps: int, loop: str, out: Path | None, block: int) -> tuple[float, float, float]:
    """One run; returns (loop wall time, time inside recording calls, CPU time) in s."""
    step, reset = make_step(loop)
    reset()
    a = RunArrays.allocate(steps, {"rho": (6,)}, with_nu_hat=True)
    t = np.arange(steps) * DT
    a.q_ref[:] = helix(t)
    timer = Timer()
    c0, t0 = time.process_time(), time.perf_counter()
    rec = None
    if out is not None:
        rec = timer(Recording, out, make_recording_id("bench", "pd", 0))
    try:
        run = None
        if rec is not None:
            model = mujoco.MjModel.from_xml_path(str(MODEL))
            run = timer(rec.add_run, "pd", a, model=model, u_min=np.full(6, -U_LIM),
                        u_max=np.full(6, U_LIM))
            run.block = block
        for k in range(steps):
            a.t[k] = k * DT
            step(k, a)
            rho = 1.0 * math.exp(-0.5 * k * DT) + 0.05
            a.upper[k] = rho
            a.lower[k] = -rho
            a.nu_hat[k] = a.nu[k]
            a.telemetry["rho"][k] = rho
            a.n = k + 1
            if run is not None and a.n - run.sent >= run.block:
                timer(run.flush, a.n)
        if run is not None:
            timer(run.finish, "ok")
    finally:
        if rec is not None:
            timer(rec.close)
    return time.perf_counter() - t0, timer.total, time.process_time() - c0


class TimedRecording(Recording):
    """A Recording whose calls (and its runs' flush/finish) add their time to ``timer``."""

    def __init__(self, path: Path, recording_id: str, timer: Timer, background: bool) -> None:
        self.timer = timer
        t0 = time.perf_counter()
        super().__init__(path, recording_id, background=background)
        timer.total += time.perf_counter() - t0

    def add_run(self, *args, **kwargs):
        run = self.timer(super().add_run, *args, **kwargs)
        run.flush = functools.partial(self.timer, run.flush)
        run.finish = functools.partial(self.timer, run.finish)
        return run

    def close(self, reason: str = "") -> None:
        self.timer(super().close, reason)


def run_simulation(scenario, index: int, out: Path | None,
                   background: bool = True) -> tuple[float, float, int, float]:
    """One real run: (wall time incl. recording set-up and close, in-recorder, n, CPU time)."""
    from auv_mj.run.loop import prepare, simulate

    entry = scenario.controllers[index]
    prepared = prepare(scenario, entry, index)
    timer = Timer()
    c0, t0 = time.process_time(), time.perf_counter()
    if out is None:
        res = simulate(scenario, prepared)
    else:
        with TimedRecording(out, make_recording_id("bench", entry.label, 0), timer,
                            background) as rec:
            res = simulate(scenario, prepared, [rec])
    return time.perf_counter() - t0, timer.total, res.arrays.n, time.process_time() - c0


def report(label: str, steps: int, plain: list, recorded: list, inside: list,
           sizes: list, cpu: list) -> float:
    w0, w1 = min(plain), min(recorded)
    c0, c1 = min(c for c, _ in cpu), min(c for _, c in cpu)
    rec_t = float(np.median(inside))
    pct = 100 * rec_t / w0
    print(f"[{label}] loop without recording (best): {w0:.3f} s "
          f"({1e6 * w0 / steps:.1f} us/step)")
    print(f"[{label}] loop with recording (best):    {w1:.3f} s")
    print(f"[{label}] recording overhead, in-recorder (median): {rec_t:.3f} s = "
          f"{pct:.1f} % of the loop")
    print(f"[{label}] recording overhead, wall delta (best):    "
          f"{100 * (w1 - w0) / w0:.1f} % of the loop")
    print(f"[{label}] recording overhead, CPU delta (best, all threads incl. Rerun's writer): "
          f"{100 * (c1 - c0) / c0:.1f} %")
    print(f"[{label}] file: {np.median(sizes) / 1e6:.1f} MB "
          f"({np.median(sizes) / steps:.0f} B/step)")
    return pct


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--loop", choices=("simulation", "plant", "synthetic"),
                        default="simulation")
    parser.add_argument("--scenario", type=Path, default=REPO / "scenarios" / "paper_nominal.yaml")
    parser.add_argument("--controller", action="append", help="label(s); default: all")
    parser.add_argument("--steps", type=int, default=60_000,
                        help="physics steps (plant and synthetic loops)")
    parser.add_argument("--repeat", type=int, default=2, help="repetitions of each variant")
    parser.add_argument("--sync", action="store_true",
                        help="simulation loop: send in the loop's thread (Recording's default) "
                             "instead of in the background as `auv-mj run`/`compare` do")
    parser.add_argument("--block", type=int, default=1000,
                        help="rows per block (plant and synthetic loops)")
    args = parser.parse_args()
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        if args.loop == "simulation":
            try:
                from auv_mj.scenario.loader import load_scenario

                scenario = load_scenario(args.scenario, [])
            except Exception as exc:  # noqa: BLE001 -- fall back, say why
                print(f"simulation loop unavailable ({type(exc).__name__}: {exc}); "
                      "using the plant loop")
                args.loop = "plant"
        if args.loop == "simulation":
            labels = [c.label for c in scenario.controllers]
            for label in args.controller or labels:
                i = labels.index(label)
                print(f"simulation: {args.scenario.name}, controller {label}, "
                      f"{args.repeat} repetitions, "
                      f"{'synchronous' if args.sync else 'background'} sends")
                plain, recorded, inside, sizes, cpu = [], [], [], [], []
                for r in range(args.repeat):
                    w0, _, n, cpu0 = run_simulation(scenario, i, None)
                    path = Path(tmp) / f"{label}_{r}.rrd"
                    w1, rec_t, _, cpu1 = run_simulation(scenario, i, path, not args.sync)
                    cpu.append((cpu0, cpu1))
                    plain.append(w0)
                    recorded.append(w1)
                    inside.append(rec_t)
                    sizes.append(path.stat().st_size)
                    print(f"  rep {r}: {n} steps, without {w0:.3f} s, with {w1:.3f} s, "
                          f"in recorder {rec_t:.3f} s ({100 * rec_t / w0:.1f} %)")
                worst = max(worst, report(label, n, plain, recorded, inside, sizes, cpu))
        else:
            loop = args.loop
            if loop == "plant":
                try:
                    make_step("plant")
                except Exception as exc:  # noqa: BLE001 -- fall back, say why
                    print(f"plant loop unavailable ({type(exc).__name__}: {exc}); "
                          "using synthetic")
                    loop = "synthetic"
            print(f"loop: {loop}, {args.steps} steps, block {args.block}, "
                  f"{args.repeat} repetitions")
            plain, recorded, inside, sizes, cpu = [], [], [], [], []
            for r in range(args.repeat):
                w0, _, cpu0 = run_once(args.steps, loop, None, args.block)
                path = Path(tmp) / f"bench_{r}.rrd"
                w1, rec_t, cpu1 = run_once(args.steps, loop, path, args.block)
                cpu.append((cpu0, cpu1))
                plain.append(w0)
                recorded.append(w1)
                inside.append(rec_t)
                sizes.append(path.stat().st_size)
                print(f"  rep {r}: without {w0:.3f} s, with {w1:.3f} s, "
                      f"in recorder {rec_t:.3f} s ({100 * rec_t / w0:.1f} %)")
            worst = report(loop, args.steps, plain, recorded, inside, sizes, cpu)
    verdict = "meets" if worst <= 10.0 else "MISSES"
    print(f"target: in-recorder overhead <= 10 % of the loop; worst {worst:.1f} % ({verdict})")


if __name__ == "__main__":
    main()
