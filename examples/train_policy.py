"""Train an MLP policy on one scenario by the cross-entropy method (numpy only), save it.

Usage, from the repository root (the ``rl`` extra installed)::

    python examples/train_policy.py [--scenario FILE] [--out FILE.npz] [--generations G1 G2]
                                    [--workers W] [--population P] [--seeds-per-generation K]
                                    [--first-seed S] [--fitness criterion|return] [--duration T]
                                    [--minutes M] [--seed N]

The policy is the ``policy`` controller's network (``controllers/policy.py``): observation
``[q_meas, q_d, dq_d, a_prev]`` (24 values on a vehicle with 6 actuators) -> 12 tanh units
-> one tanh output per actuator. Training runs the environment ``auv_mj/Track-v0`` of the
scenario (the same runs as ``auv-mj run``), its episodes cut to ``--duration`` (30 s: the
policy is time-invariant and the vehicle has settled by then; half the cost of the full
60 s), and, for every candidate, the episodes of K seeds drawn afresh each generation from
``--first-seed`` on (disjoint from the league's evaluation seeds 0-19 and tuning seed
1000), the same seeds for every candidate.

Fitness (minimised): ``criterion`` (default), the mean over the generation's seeds of
log10 of the league's criterion of each episode (``info["summary"]["criterion"]`` at the
last step, the number the league ranks by); or ``return``, minus the mean episode return
(the per-step reward of docs/learning.md).

Two stages of the cross-entropy method (a diagonal Gaussian over parameters; each
generation samples P = 12 candidates, the mean among them, runs each on K = 2 seeds,
keeps the best quarter, moves the mean to their average and the standard deviation
halfway to theirs, with a floor), 25 generations each by default: 1200 episodes of 30 s,
about 22 minutes of the workers' CPU with the final checks (W = 2 worker processes: about
11-12 min of wall time on 2 idle cores; the script prints both); the same ``--seed``
gives the same policy. The
``--minutes`` cap stops a stage early on a busy machine (then the result depends on the
machine's speed):

1. a structured start, 18 numbers: per DOF a gain on the error ``q_d - q_meas``, a gain on
   ``dq_d`` and an output scale, giving one hidden unit per DOF (the other six zero);
2. every weight and bias of the MLP, from stage 1's mean, for the rest of the time budget,
   the first layer's columns of ``q_meas`` and ``q_d`` tied (weights ``-E`` and ``+E``: the
   network sees the error and the reference's velocity, not where on the helix the vehicle
   is; 306 numbers for 6 actuators).

The saved file holds stage 1's or stage 2's final mean, whichever has the better fitness on
four validation seeds (8000-8003) over the scenario's full duration, the training notes as
``meta_*`` entries, and an input normalisation (``obs_std``: 1 m, 1 rad, 0.1 m/s, 0.1 rad/s,
1). The script ends with the league's criterion of the start, of stage 1 and of stage 2 on
four held-out seeds (9000-9003) over the full duration.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from controllers.policy import MLP  # noqa: E402 -- after the path

HIDDEN = 12
#: input scales (obs_std): pose m / rad, reference velocity m/s / rad/s, previous action
SCALES = (1.0,) * 12 + (0.1,) * 6


# -- the policy family --------------------------------------------------------------------
def shapes(n_obs: int, n_act: int) -> list[tuple[int, ...]]:
    return [(HIDDEN, n_obs), (HIDDEN,), (n_act, HIDDEN), (n_act,)]


def unflatten(theta: np.ndarray, n_obs: int, n_act: int) -> list[np.ndarray]:
    out, o = [], 0
    for s in shapes(n_obs, n_act):
        size = int(np.prod(s))
        out.append(theta[o:o + size].reshape(s))
        o += size
    return out


def structured(z: np.ndarray, n_obs: int, n_act: int) -> np.ndarray:
    """The MLP weights of stage 1's 18 numbers: hidden unit i = tanh(g_i (q_d,i - q_i) +
    f_i dq_d,i) (inputs normalised), output i = tanh(w_i h_i) (needs 6 actuators)."""
    W1 = np.zeros((HIDDEN, n_obs))
    b1 = np.zeros(HIDDEN)
    W2 = np.zeros((n_act, HIDDEN))
    b2 = np.zeros(n_act)
    g, f, w = np.exp(z[0:6]), z[6:12], np.exp(z[12:18])
    for i in range(6):
        W1[i, i] = -g[i] * SCALES[i]
        W1[i, 6 + i] = g[i] * SCALES[6 + i]
        W1[i, 12 + i] = f[i] * SCALES[12 + i]
        W2[i, i] = w[i]
    return np.concatenate([W1.ravel(), b1, W2.ravel(), b2])


def tied(x: np.ndarray, n_obs: int, n_act: int) -> np.ndarray:
    """The MLP weights of stage 2's numbers: every weight and bias, the first layer's
    columns of ``q_meas`` and ``q_d`` tied (their weights are ``-E`` and ``+E``: the network
    sees the error, not where the vehicle is). ``x`` = [E (H, 6), the other columns of the
    first layer (H, n_obs - 12), b1 (H,), W2 (n_act, H), b2 (n_act,)]."""
    H = HIDDEN
    o = 0
    E = x[o:o + 6 * H].reshape(H, 6)
    o += 6 * H
    rest = x[o:o + H * (n_obs - 12)].reshape(H, n_obs - 12)
    o += H * (n_obs - 12)
    W1 = np.concatenate([-E, E, rest], axis=1)
    return np.concatenate([W1.ravel(), x[o:]])


def untie(theta: np.ndarray, n_obs: int, n_act: int) -> np.ndarray:
    """Stage 2's numbers of MLP weights whose q_d columns are minus their q_meas columns."""
    W1, b1, W2, b2 = unflatten(theta, n_obs, n_act)
    return np.concatenate([W1[:, 6:12].ravel(), W1[:, 12:].ravel(), b1, W2.ravel(), b2])


def stage2_std(x: np.ndarray, n_obs: int, n_act: int) -> np.ndarray:
    """Stage 2's first standard deviations: 3 % of each weight plus 0.2 % of its block's
    largest (cross-couplings start small beside the per-DOF weights), with small floors for
    the blocks that start at zero (the previous action's columns: a feedback through them
    can latch the output at full thrust)."""
    H = HIDDEN
    sizes = [6 * H, H * 6, H * (n_obs - 18), H, n_act * H, n_act]  # E, F, A, b1, W2, b2
    floors = [0.0, 0.0, 0.002, 0.005, 0.0, 0.005]
    out, o = [], 0
    for size, floor in zip(sizes, floors, strict=True):
        block = x[o:o + size]
        top = np.abs(block).max() if size else 0.0
        out.append(np.maximum(0.03 * np.abs(block) + 0.002 * top, floor))
        o += size
    return np.concatenate(out)


def policy_of(theta: np.ndarray, n_obs: int, n_act: int, action: str) -> MLP:
    W1, b1, W2, b2 = unflatten(theta, n_obs, n_act)
    std = np.ones(n_obs)
    std[:18] = SCALES
    return MLP([W1, W2], [b1, b2], np.zeros(n_obs), std, action=action)


# -- evaluation (in worker processes) ---------------------------------------------------
_ENV = None


def _init(scenario: str, overrides: list[str], action: str) -> None:
    global _ENV
    import auv_mj.envs  # noqa: F401
    from auv_mj.envs.core import TrackCore

    _ENV = TrackCore(scenario, overrides, action)


def episode(job: tuple[np.ndarray, int, str]) -> tuple[float, float, float]:
    """(league criterion, return, CPU seconds) of the episode of one seed with parameters
    theta."""
    cpu = time.process_time()
    theta, seed, action = job
    env = _ENV
    pol = policy_of(theta, env.n_obs, env.n_act, action)
    obs, _ = env.reset(seed)
    total = 0.0
    act = pol.act
    step = env.step
    while True:
        obs, r, term, trunc, info = step(act(obs))
        total += r
        if term or trunc:
            return float(info["summary"]["criterion"]), total, time.process_time() - cpu


def fitness(results: list[tuple[float, float, float]], kind: str) -> float:
    if kind == "return":
        return -float(np.mean([r for _, r, _ in results]))
    return float(np.mean([math.log10(max(c, 1e-12)) for c, _, _ in results]))


CPU = [0.0]  # CPU seconds of every episode run so far (the workers')


def generation(pool, thetas: list[np.ndarray], seeds: list[int], action: str,
               kind: str) -> np.ndarray:
    jobs = [(th, s, action) for th in thetas for s in seeds]
    res = pool.map(episode, jobs, chunksize=1)
    CPU[0] += sum(c for _, _, c in res)
    k = len(seeds)
    return np.array([fitness(res[i * k:(i + 1) * k], kind) for i in range(len(thetas))])


def cem(pool, mean, std, to_theta, generations, population, n_seeds, seed_counter, action,
        kind, rng, label, floor, deadline=math.inf):
    """``generations`` of the cross-entropy method (fewer if the wall clock passes
    ``deadline``); returns (mean, std, history)."""
    n_elite = max(2, population // 4)
    history = []
    t0 = time.perf_counter()
    for g in range(1, generations + 1):
        seeds = [next(seed_counter) for _ in range(n_seeds)]
        z = mean + std * rng.standard_normal((population, mean.shape[0]))
        z[0] = mean  # the mean itself is a candidate: its fitness is the generation's report
        f = generation(pool, [to_theta(x) for x in z], seeds, action, kind)
        elite = z[np.argsort(f)[:n_elite]]
        mean = elite.mean(axis=0)
        # smoothed, with a floor: a few elites would otherwise collapse the search at once
        std = np.maximum(0.5 * std + 0.5 * elite.std(axis=0), floor)
        elapsed = time.perf_counter() - t0
        history.append((g, float(f[0]), float(f.min()), elapsed))
        print(f"{label} gen {g:3d}: mean's fitness {f[0]:+.4f}, best {f.min():+.4f}, "
              f"median {np.median(f):+.4f}  ({elapsed:.0f} s, {CPU[0] / 60:.1f} CPU min)",
              flush=True)
        if time.perf_counter() + elapsed / g > deadline:
            print(f"{label}: stopped by --minutes after {g} generations", flush=True)
            break
    return mean, std, history


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenarios/league/10_paper_nominal.yaml")
    ap.add_argument("--out", default="policies/paper_nominal_cem.npz")
    ap.add_argument("--action", default="actuators", choices=("actuators", "wrench"))
    ap.add_argument("--generations", type=int, nargs=2, default=(25, 25), metavar=("G1", "G2"),
                    help="generations of stage 1 and stage 2")
    ap.add_argument("--minutes", type=float, default=None,
                    help="optional wall-clock cap on the two stages (stops a stage early)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--population", type=int, default=12)
    ap.add_argument("--seeds-per-generation", type=int, default=2)
    ap.add_argument("--first-seed", type=int, default=5000)
    ap.add_argument("--fitness", default="criterion", choices=("criterion", "return"))
    ap.add_argument("--duration", type=float, default=30.0,
                    help="training episode length (s; the held-out check runs the scenario's)")
    ap.add_argument("--seed", type=int, default=0, help="the sampler's seed")
    a = ap.parse_args(argv)
    overrides = [f"simulation.duration={a.duration!r}"]
    t_start = time.perf_counter()
    deadline = math.inf if a.minutes is None else t_start + 60.0 * a.minutes
    _init(a.scenario, overrides, a.action)
    n_obs, n_act = _ENV.n_obs, _ENV.n_act
    if n_act != 6:
        sys.exit(f"this script's structured start needs 6 actions, the environment has {n_act} "
                 f"(use --action wrench)")
    rng = np.random.default_rng(a.seed)
    counter = iter(range(a.first_seed, 2**31 - 1))
    ctx = mp.get_context("spawn")
    with ctx.Pool(a.workers, initializer=_init, initargs=(a.scenario, overrides, a.action)) as pool:
        # stage 1: gains (log), feed-forward, output scales (log)
        mean = np.concatenate([np.full(6, math.log(30.0)), np.full(6, 0.2),
                               np.full(6, math.log(2.0))])
        std = np.concatenate([np.full(6, 1.5), np.full(6, 0.1), np.full(6, 0.5)])
        stage1_deadline = t_start + 0.5 * (deadline - t_start)
        m1, _, h1 = cem(pool, mean, std, lambda z: structured(z, n_obs, n_act),
                        a.generations[0], a.population, a.seeds_per_generation, counter,
                        a.action, a.fitness, rng, "stage 1", deadline=stage1_deadline,
                        floor=np.concatenate([np.full(6, 0.15), np.full(6, 0.01), np.full(6, 0.15)]))
        print("stage 1: gains " + " ".join(f"{v:.3g}" for v in np.exp(m1[0:6]))
              + ", feed-forward " + " ".join(f"{v:.3g}" for v in m1[6:12])
              + ", output scales " + " ".join(f"{v:.3g}" for v in np.exp(m1[12:18])), flush=True)
        # stage 2: every weight (q_meas and q_d columns tied), from stage 1's mean
        x0 = untie(structured(m1, n_obs, n_act), n_obs, n_act)
        std2 = stage2_std(x0, n_obs, n_act)
        m2x, _, h2 = cem(pool, x0, std2, lambda x: tied(x, n_obs, n_act), a.generations[1],
                         a.population, a.seeds_per_generation, counter, a.action, a.fitness,
                         rng, "stage 2", floor=0.1 * std2, deadline=deadline)
        m2 = tied(m2x, n_obs, n_act)
        trained = time.perf_counter() - t_start
        trained_cpu = CPU[0]
    # over the scenario's own duration (the league's runs): stage 1's or stage 2's mean,
    # whichever is better on validation seeds, then every candidate on held-out seeds
    start = structured(mean, n_obs, n_act)
    stage1 = structured(m1, n_obs, n_act)
    validation = [8000, 8001, 8002, 8003]
    held_out = [9000, 9001, 9002, 9003]
    candidates = (("start", start), ("stage 1", stage1), ("stage 2", m2))
    with ctx.Pool(a.workers, initializer=_init, initargs=(a.scenario, [], a.action)) as pool:
        runs = pool.map(episode, [(th, s, a.action) for _, th in candidates[1:]
                                  for s in validation]
                        + [(th, s, a.action) for _, th in candidates for s in held_out])
    nv, nh = len(validation), len(held_out)
    CPU[0] += sum(c for _, _, c in runs)
    valid = {"stage 1": fitness(runs[:nv], "criterion"),
             "stage 2": fitness(runs[nv:2 * nv], "criterion")}
    chosen = min(valid, key=valid.get)
    best = stage1 if chosen == "stage 1" else m2
    rest = runs[2 * nv:]
    rows = {name: [c for c, _, _ in rest[i * nh:(i + 1) * nh]]
            for i, (name, _) in enumerate(candidates)}
    pol = policy_of(best, n_obs, n_act, a.action)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    crit = rows[chosen]
    pol.save(str(out), scenario=str(a.scenario), overrides=np.array(overrides, dtype=str),
             method="cross-entropy method, stage 1 structured (18), stage 2 every weight "
                    "(pose and reference columns tied)",
             fitness=a.fitness, first_seed=a.first_seed, seeds_used=next(counter) - a.first_seed,
             generations=np.array([len(h1), len(h2)]), population=a.population,
             training_seconds=trained, training_cpu_seconds=trained_cpu, chosen=chosen,
             validation_seeds=np.array(validation),
             held_out_seeds=np.array(held_out), held_out_criterion=np.array(crit))
    total = time.perf_counter() - t_start
    print(f"trained in {trained / 60:.1f} min of wall time, {trained_cpu / 60:.1f} min of the "
          f"workers' CPU ({len(h1)} + {len(h2)} generations of {a.population} x "
          f"{a.seeds_per_generation} episodes); {total / 60:.1f} min, {CPU[0] / 60:.1f} CPU min "
          f"in all; saved {out} ({chosen}'s mean: "
          + ", ".join(f"{k} {v:+.3f}" for k, v in valid.items()) + " on validation seeds)")
    print("league criterion on held-out seeds " + ", ".join(map(str, held_out)) + ":")
    for name, values in rows.items():
        print(f"  {name:8s} " + ", ".join(f"{c:.4g}" for c in values)
              + f"   (mean {np.mean(values):.4g})")


if __name__ == "__main__":
    main()
