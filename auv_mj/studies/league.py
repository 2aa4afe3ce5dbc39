"""The league: every controller on every task of a directory, tuned alike, judged alike.

``auv-mj league scenarios/league --tune-trials 30 --tune-seeds 1000 --seeds 0:20``
runs one protocol for every entrant (a controller entry of a task file) of every task
(``*.yaml``, sorted by file name):

1. **Tuning.** Each entrant whose entry declares a search space (``tune: {space: [...]}``,
   the ``auv-mj tune --space`` syntax) is tuned by :func:`auv_mj.studies.tune.tune` with the same
   budget: ``--tune-trials`` trials, each run at every ``--tune-seeds`` seed over the
   task's full horizon, scored by the league's own criterion (:mod:`auv_mj.studies.criteria`).
   Each entrant's sampler has its own seed, derived from ``--seed`` (the league's) and the
   task and label, so no two entrants start from the same random trials; entries that are
   identical but for their label are one entrant and share one tuning. An entry without
   ``tune:`` is evaluated as written (an extra, labelled entrant such as the paper's
   printed gains). The tuned values are kept under ``<out>/tuning/`` and reused by a rerun
   into the same directory (same task, space, budget, seeds and criterion).
2. **Evaluation.** Every entrant, with its tuned values, runs at every ``--seeds`` seed,
   which must be disjoint from the tuning seeds. A task's ``randomize:`` section draws a
   new instance per seed (start pose, disturbance phases, plant mismatch, current
   direction), the same instance for every entrant: the runs are paired by seed. A task
   without any random element runs once (unless ``--all-seeds``). Every run is stored as
   it finishes under ``<out>/runs/``; ``--resume`` reuses them.
3. **Verdict.** Per task, over the seeds: e_f pos/ang, IAE pos/ang, control energy, thrust
   total variation per thruster, saturation share, the criterion, each with a 95 %
   Student-t interval, and the envelope-kept and failure shares with Wilson intervals.
   Entrants are compared pairwise by a paired t-test of the per-seed log10 criterion
   (a ratio; a failed run costs :data:`auv_mj.studies.criteria.FAILURE_COST`), Holm-corrected over
   the task's pairs at ``--alpha``; each entrant's rank group runs from 1 + (entrants
   significantly better) to n - (entrants significantly worse), so entrants the data
   cannot separate share places (``"2-4"``). The overall ranking does the same over every
   (task, seed) pair. A Pareto table and figure (accuracy vs effort) and the tuning
   curves (best criterion vs trial) complete it.

Outputs (``--out``, written by :mod:`auv_mj.outputs.league`): ``league.md``,
``league.csv`` (one row per task and entrant), ``league.json`` (``protocol``, ``tuning``,
``comparisons``, every task's runs and table, ``ranking``), and the figures ``league.png``,
``league_pareto.png`` and
``league_tuning.png`` (unless ``--no-figure``). The text outputs are rewritten after every
task, so an interrupted league keeps what it finished.

Per run, ``e_f pos`` is the largest e_f of x, y, z (m) and ``e_f ang`` that of phi, theta,
psi (rad); ``IAE pos``/``IAE ang`` sum the three IAEs (m s, rad s). A DOF the vehicle's
thrusters cannot produce (the standard BlueROV2's pitch) is left out of these figures and
of the criterion: no controller commands it.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
import tempfile
import time
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj.outputs.report import new_file_mode
from auv_mj.run.metrics import to_jsonable
from auv_mj.scenario.schema import Scenario, ScenarioError, load_scenario
from auv_mj.studies import statistics, sweep
from auv_mj.studies.backends import make_backend
from auv_mj.studies.criteria import (
    DEFAULT_EFFORT_WEIGHT,
    DEFAULT_PRIMARY,
    FAILURE_COST,
    PRIMARY_CRITERIA,
    Criterion,
    actuated_dofs,
)
from controllers.base import ControllerParameterError, controller_information, make_controller

POSITIONS, ANGLES = ("x", "y", "z"), ("phi", "theta", "psi")
#: Per-run scalars of the tables: key -> (column header, unit).
COLUMNS: dict[str, tuple[str, str]] = {
    "e_f_pos": ("e_f pos", "m"),
    "e_f_ang": ("e_f ang", "rad"),
    "iae_pos": ("IAE pos", "m s"),
    "iae_ang": ("IAE ang", "rad s"),
    "energy": ("energy ∫‖u‖²dt", "N² s"),
    "thrust_tv": ("thrust TV", "N/s per thruster"),
    "saturation": ("saturated", "% of steps"),
    "accuracy": ("accuracy A", "e_f / eta_inf"),
    "effort": ("effort E", "ranges/s"),
    "criterion": ("criterion", "-"),
}
#: The columns of league.md's task tables (the others are in league.csv and league.json).
MD_COLUMNS = ("criterion", "e_f_pos", "e_f_ang", "iae_pos", "iae_ang", "energy", "thrust_tv",
              "saturation")
#: Significance level of the pairwise comparisons.
DEFAULT_ALPHA = 0.05
#: Level of every interval.
CONFIDENCE = 0.95
#: Trials an entrant's tuning asks at a time: one (the entrants of a task are tuned in
#: lockstep, so the workers stay busy), whatever the worker count, so that a league's result
#: does not depend on the machine it ran on.
TUNE_BATCH = 1
#: Version of the tuning cache's records; bump it when a change makes old ones wrong.
TUNING_FORMAT = 1
#: Scenario sections whose content is known not to draw random numbers (except sensor
#: noise, checked separately); anything else makes a task seed-dependent.
_DETERMINISTIC_SECTIONS = frozenset({
    "name", "description", "vehicle", "simulation", "initial", "reference", "disturbances",
    "sensors", "performance", "controllers", "recording",
})
_DETERMINISTIC_DISTURBANCES = frozenset({"kinematic", "dynamic"})
_DETERMINISTIC_CURRENT_PARTS = frozenset({"constant", "profile"})


@dataclass(frozen=True)
class Protocol:
    """What every entrant of the league gets: budget, seeds, criterion, test."""

    evaluation_seeds: tuple[int, ...]
    tuning_seeds: tuple[int, ...] = (1000,)
    trials: int = 0
    primary: str = DEFAULT_PRIMARY
    effort_weight: float = DEFAULT_EFFORT_WEIGHT
    alpha: float = DEFAULT_ALPHA
    league_seed: int = 0

    def __post_init__(self) -> None:
        if self.primary not in PRIMARY_CRITERIA:
            raise ValueError(f"expected one of {', '.join(PRIMARY_CRITERIA)}, got {self.primary!r}")
        if not (0 < self.alpha < 1):
            raise ValueError(f"expected 0 < alpha < 1, got {self.alpha}")
        if self.trials < 0:
            raise ValueError(f"expected a trial count >= 0, got {self.trials}")
        if not (math.isfinite(self.effort_weight) and self.effort_weight >= 0):
            raise ValueError(f"expected an effort weight >= 0, got {self.effort_weight}")

    def criterion(self, scenario: Scenario) -> Criterion:
        """The task's criterion (its envelope's final widths ``beta eta_inf``... see
        :mod:`auv_mj.studies.criteria`)."""
        return Criterion(eta_inf=tuple(float(v) for v in scenario.performance.eta_inf),
                         primary=self.primary, effort_weight=self.effort_weight)

    def sampler_seed(self, task: str, label: str) -> int:
        """The TPE sampler seed of one entrant on one task: from the league seed, the task
        and the label (so two entrants never share their random start-up trials)."""
        ss = np.random.SeedSequence(self.league_seed, spawn_key=(
            zlib.crc32(task.encode()), zlib.crc32(label.encode())))
        return int(ss.generate_state(1)[0])

    def test_name(self) -> str:
        return (f"paired t-test of log10 {self.primary} over the evaluation seeds, "
                f"Holm-corrected over each task's pairs")


@dataclass
class Entrant:
    """One controller entry of a task: its index, what it is told, how it is tuned."""

    index: int
    label: str
    name: str
    information: str
    space: list[str] | None
    tuning: dict[str, Any] | None = None
    overrides: list[str] = field(default_factory=list)

    @property
    def tuned(self) -> bool:
        return self.tuning is not None and self.tuning["trials"] > 0


@dataclass
class TaskResult:
    """One task: its file, the seeds it ran, its entrants and every run's summary entry."""

    path: Path
    name: str
    description: str
    seeds: list[int]
    seed_dependent: bool
    labels: list[str]
    controller_names: list[str]
    runs: list[dict[str, Any]] = field(default_factory=list)
    table: list[dict[str, Any]] = field(default_factory=list)
    entrants: list[Entrant] = field(default_factory=list)
    horizon_s: float = 0.0
    randomize: dict[str, Any] | None = None
    criterion: Criterion | None = None
    comparisons: list[dict[str, Any]] = field(default_factory=list)
    pareto: list[str] = field(default_factory=list)
    timing: dict[str, float] = field(default_factory=dict)


@dataclass
class LeagueResult:
    """Every task's result and the overall ranking."""

    directory: Path
    seeds: list[int]
    tasks: list[TaskResult]
    ranking: list[dict[str, Any]] = field(default_factory=list)
    protocol: Protocol | None = None
    comparisons: list[dict[str, Any]] = field(default_factory=list)

    @property
    def any_diverged(self) -> bool:
        return any(r["status"] != "ok" for t in self.tasks for r in t.runs)


# ----------------------------------------------------------------------------- tasks

def discover_tasks(directory: str | Path) -> list[Path]:
    """The ``*.yaml``/``*.yml`` files of ``directory``, sorted by name.

    Raises :class:`ScenarioError` (key ``<directory>``) when it is not a directory or holds
    no task file.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise ScenarioError(directory, "<directory>", "expected a directory of scenario files")
    paths = sorted(p for p in directory.iterdir() if p.suffix in (".yaml", ".yml") and p.is_file())
    if not paths:
        raise ScenarioError(directory, "<directory>", "expected at least one *.yaml task file")
    return paths


def seed_dependent(scenario: Scenario) -> bool:
    """Whether a run of ``scenario`` can depend on ``simulation.seed``.

    The random elements of a run are the sensor noise, a Gauss-Markov current, waves'
    phases and the draws of ``randomize:``: a scenario without them (a constant current
    included) gives the same run for every seed. To stay safe as the scenario schema
    grows, any section (or disturbance kind) not known to be deterministic counts as
    seed-dependent when it is set.
    """
    if np.any(scenario.noise_std() > 0):
        return True
    for name in scenario.model_fields_set:
        if name not in _DETERMINISTIC_SECTIONS and getattr(scenario, name) is not None:
            return True
    dist = scenario.disturbances
    for name in dist.model_fields_set:
        part = getattr(dist, name)
        if part is None or name in _DETERMINISTIC_DISTURBANCES:
            continue
        if name == "current" and set(part.model_fields_set) <= _DETERMINISTIC_CURRENT_PARTS:
            continue  # a constant current (depth-scaled or not) draws from no random stream
        return True
    return False


def _select(scenario: Scenario, wanted: Sequence[str] | None) -> list[int]:
    if not wanted:
        return list(range(len(scenario.controllers)))
    # as `auv-mj compare --controllers`: a label, else every entry of that registry name
    labels = scenario.controller_labels()
    out: list[int] = []
    for w in wanted:
        hits = [i for i, label in enumerate(labels) if label == w]
        hits = hits or [i for i, c in enumerate(scenario.controllers) if c.name == w]
        out.extend(h for h in hits if h not in out)
    return sorted(out)


def _entrant(scenario: Scenario, index: int) -> Entrant:
    entry = scenario.controllers[index]
    tune_spec = getattr(entry, "tune", None)
    information = getattr(entry, "information", None) or controller_information(entry.name)
    return Entrant(index=index, label=str(entry.label), name=entry.name,
                   information=information,
                   space=list(tune_spec.space) if tune_spec is not None else None)


def _check_space(path: Path, base: Sequence[str], entrant: Entrant, seed: int) -> None:
    from auv_mj.studies import tune

    try:
        dims = tune.parse_space(entrant.space or [])
    except ValueError as exc:
        raise ScenarioError(path, f"controllers.{entrant.index}.tune.space", str(exc)) from None
    dims = tune.bind_scales(path, base, entrant.index, dims)
    try:
        tune.check_space(path, base, entrant.index, dims, seed)
    except ScenarioError as exc:
        raise ScenarioError(path, f"controllers.{entrant.index}.tune.space",
                            exc.expected) from None


def plan_tasks(directory: str | Path, seeds: Sequence[int], base_overrides: Sequence[str] = (),
               controllers: Sequence[str] | None = None, all_seeds: bool = False,
               protocol: Protocol | None = None) -> list[tuple[TaskResult, list[int]]]:
    """Load, select and validate every task before anything runs.

    Returns ``(TaskResult without runs, controller indices)`` per task. Raises
    :class:`ScenarioError` on any bad task file, override, controller entry or search
    space (at the low and high end of every range), when ``controllers`` names a label
    that no task has (key ``--controllers``), or when tuning and evaluation seeds overlap
    (key ``--tune-seeds``).
    """
    protocol = protocol or Protocol(evaluation_seeds=tuple(int(s) for s in seeds))
    tuning = protocol.trials > 0
    shared = sorted(set(protocol.tuning_seeds) & {int(s) for s in seeds})
    if tuning and shared:
        raise ScenarioError(directory, "--tune-seeds",
                            "expected tuning seeds disjoint from the evaluation seeds "
                            f"(--seeds); both have {', '.join(map(str, shared))}")
    loaded = []
    found: set[str] = set()
    for path in discover_tasks(directory):  # cheap checks of every task first
        sc = load_scenario(path, base_overrides)
        indices = _select(sc, controllers)
        for i in indices:
            entry = sc.controllers[i]
            found.update((entry.label, entry.name))
            try:
                make_controller(entry.name, entry.params)
            except ControllerParameterError as exc:
                sub = f".params.{exc.parameter}" if exc.parameter else ".params"
                raise ScenarioError(path, f"controllers.{i}{sub}", str(exc)) from None
        loaded.append((path, sc, indices))
    missing = sorted(set(controllers or ()) - found)
    if missing:
        raise ScenarioError(directory, "--controllers",
                            f"no task has a controller entry {', '.join(map(repr, missing))}")
    planned = []
    for path, sc, indices in loaded:  # then build every run once (plant, task checks)
        dependent = seed_dependent(sc)
        task_seeds = list(seeds) if (dependent or all_seeds) else [int(seeds[0])]
        sweep.check_points(path, base_overrides, sweep.expand_points(task_seeds, []), indices)
        entrants = [_entrant(sc, i) for i in indices]
        if tuning:
            for e in entrants:
                if e.space is not None:
                    _check_space(path, base_overrides, e, protocol.tuning_seeds[0])
        randomize = getattr(sc, "randomize", None)
        planned.append((TaskResult(
            path=path, name=str(sc.name), description=sc.description, seeds=task_seeds,
            seed_dependent=dependent, labels=[e.label for e in entrants],
            controller_names=[e.name for e in entrants], entrants=entrants,
            horizon_s=float(sc.simulation.duration),
            randomize=to_jsonable(randomize) if randomize else None,
            criterion=protocol.criterion(sc)), indices))
    return planned


# ----------------------------------------------------------------------------- tuning

def _tuning_key(task: TaskResult, entrant: Entrant, base: Sequence[str],
                protocol: Protocol) -> str:
    content = {"format": TUNING_FORMAT,
               "scenario": sweep.portable_data(task.path, base), "index": entrant.index,
               "space": entrant.space, "trials": protocol.trials,
               "seeds": list(protocol.tuning_seeds), "batch": TUNE_BATCH,
               "criterion": task.criterion.describe() if task.criterion else None,
               "sampler_seed": protocol.sampler_seed(task.name, entrant.label)}
    content["scenario"].pop("description", None)
    text = json.dumps(content, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:24]


def _tuning_path(out: Path, task: TaskResult, entrant: Entrant) -> Path:
    return out / "tuning" / task.path.stem / f"{entrant.label}.json"


def _load_tuning(path: Path, key: str) -> dict[str, Any] | None:
    try:
        record = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("key") != key:
        return None
    return record


def tune_entrants(task: TaskResult, entrants: Sequence[Entrant], protocol: Protocol,
                  base: Sequence[str], backend: Any, cache: Path | None = None,
                  ) -> dict[str, dict[str, Any]]:
    """Tune entrants of one task with the protocol's budget, in lockstep (or take the
    cached results).

    Each round asks one trial of every entrant still tuning and runs all their runs on
    ``backend`` at once; each entrant's sampler sees its trials strictly one after the
    other, so the result depends on neither the worker count nor the other entrants.
    Returns ``{label: record}``, each record ``league.json``'s ``tuning`` entry: ``{task,
    controller, trials, best_value, best_params, history, values, sampler_seed, seeds,
    space, overrides, key, cached}``; with ``cache`` (``<out>``), records are read from and
    written to ``<out>/tuning/<task file stem>/<label>.json``.
    """
    from auv_mj.studies import tune

    records: dict[str, dict[str, Any]] = {}
    running = []
    for e in entrants:
        key = _tuning_key(task, e, base, protocol)
        path = _tuning_path(cache, task, e) if cache is not None else None
        record = _load_tuning(path, key) if path is not None else None
        if record is not None:
            records[e.label] = {**record, "cached": True}
            continue
        dims = tune.bind_scales(task.path, base, e.index, tune.parse_space(e.space or []))
        seed = protocol.sampler_seed(task.name, e.label)
        running.append((e, key, path, dims, seed,
                        tune.Tuning(task.path, base, e.index, dims, task.criterion,
                                    list(protocol.tuning_seeds), protocol.trials,
                                    sampler_seed=seed)))
    while any(not t.done for *_, t in running):
        active = [t for *_, t in running if not t.done]
        asked = [t.ask(1) for t in active]
        entries = tune.run_entries(backend, [job for jobs in asked for job in jobs])
        k = 0
        for t, jobs in zip(active, asked, strict=True):
            t.tell(entries[k:k + len(jobs)])
            k += len(jobs)
    for e, key, path, dims, seed, t in running:
        result = t.result()
        record = to_jsonable({
            "task": task.name, "file": task.path.name, "controller": e.label,
            "trials": protocol.trials, "best_value": result.best_value,
            "best_params": result.best, "history": result.history,
            "values": [r["value"] for r in result.trials],
            "sampler_seed": seed, "seeds": list(protocol.tuning_seeds),
            "space": list(e.space or []),
            "overrides": tune.trial_overrides(e.index, dims, result.best), "key": key})
        if path is not None:
            _write_text(path, json.dumps(record, indent=2, allow_nan=False) + "\n")
        records[e.label] = {**record, "cached": False}
    return records


def _twins(task: TaskResult, base: Sequence[str]) -> dict[str, Entrant]:
    """Each entrant's first entrant with the same entry but for its label and information.

    Identical entrants are one entrant under two names: they share one tuning (the first
    one's, with its sampler seed), so that they run the same gains and always share a rank
    group; distinct entrants have distinct sampler seeds.
    """
    entries = sweep.portable_data(task.path, base)["controllers"]
    first: dict[str, Entrant] = {}
    out = {}
    for e in task.entrants:
        content = {k: v for k, v in entries[e.index].items() if k not in ("label", "information")}
        key = json.dumps(content, sort_keys=True, default=str)
        out[e.label] = first.setdefault(key, e)
    return out


# ----------------------------------------------------------------------------- running

def run_league(directory: str | Path, seeds: Sequence[int], *,
               base_overrides: Sequence[str] = (), controllers: Sequence[str] | None = None,
               jobs: int = 1, all_seeds: bool = False,
               on_result: Callable[[dict[str, Any]], None] | None = None,
               planned: list[tuple[TaskResult, list[int]]] | None = None,
               on_task: Callable[[LeagueResult], None] | None = None,
               protocol: Protocol | None = None, out: Path | None = None,
               resume: bool = False,
               on_tuned: Callable[[dict[str, Any]], None] | None = None) -> LeagueResult:
    """Tune, evaluate and judge every task (see the module docstring).

    ``planned`` is the output of :func:`plan_tasks` for the same arguments (it validates
    everything); when omitted it is computed here. ``out`` keeps the tuning results and
    every evaluation run (``resume`` reuses the runs). ``on_task(partial league)`` is
    called after each task with the tasks done so far.
    """
    protocol = protocol or Protocol(evaluation_seeds=tuple(int(s) for s in seeds))
    if planned is None:
        planned = plan_tasks(directory, seeds, base_overrides, controllers, all_seeds, protocol)
    league = LeagueResult(Path(directory), list(seeds), [], protocol=protocol)
    cache = sweep.RunCache(out / "runs") if out is not None else None
    for task, indices in planned:
        if indices:
            backend = make_backend("process", jobs)
            try:
                started = time.perf_counter()
                twins = _twins(task, base_overrides)
                tuned = [e for e in task.entrants if protocol.trials > 0
                         and e.space is not None and twins[e.label] is e]
                records = tune_entrants(task, tuned, protocol, base_overrides, backend, out)
                for entrant in task.entrants:
                    first = twins[entrant.label]
                    if first.label not in records:
                        continue
                    record = records[first.label]
                    if first is not entrant:  # the same entry under another label
                        prefix = f"controllers.{first.index}."
                        record = {**record, "controller": entrant.label, "same_as": first.label,
                                  "overrides": [f"controllers.{entrant.index}." + o[len(prefix):]
                                                for o in record["overrides"]]}
                    entrant.tuning = record
                    entrant.overrides = list(record["overrides"])
                    if on_tuned is not None:
                        on_tuned(record)
                tuned_at = time.perf_counter()
                points = sweep.expand_points(task.seeds, [])
                run_jobs = []
                for entrant in task.entrants:
                    run_jobs += sweep.plan_runs(task.path, [*base_overrides, *entrant.overrides],
                                                points, [entrant.index])
                result = sweep.run_sweep(
                    run_jobs, backend, cache=cache, resume=resume,
                    on_result=None if on_result is None else (lambda e, _cached: on_result(e)))
                task.timing = {"tuning_s": tuned_at - started,
                               "evaluation_s": time.perf_counter() - tuned_at}
            finally:
                backend.close()
            task.runs = result.runs
        judge_task(task, protocol)
        league.tasks.append(task)
        league.ranking, league.comparisons = overall_ranking(league.tasks, protocol.alpha)
        if on_task is not None:
            on_task(league)
    return league


# ----------------------------------------------------------------------------- statistics

def run_scalars(entry: Mapping[str, Any],
                criterion: Criterion | None = None) -> dict[str, float | None]:
    """The per-run figures of the tables (see the module docstring); ``None`` if missing.
    ``accuracy``, ``effort`` and ``criterion`` need the task's ``criterion``."""
    metrics = entry.get("metrics") or {}

    def agg(dofs: Sequence[str], key: str, how: Callable[[list[float]], float]) -> float | None:
        values = [metrics.get(d, {}).get(key) for d in actuated_dofs(entry, dofs)]
        if any(v is None or not math.isfinite(v) for v in values):
            return None
        return float(how(values))

    sat = (entry.get("saturation_fraction") or {}).get("any")
    tv = (entry.get("thrust_variation") or {}).get("mean")
    parts = criterion.parts(entry) if criterion is not None else {}
    return {
        "e_f_pos": agg(POSITIONS, "e_f", max),
        "e_f_ang": agg(ANGLES, "e_f", max),
        "iae_pos": agg(POSITIONS, "iae", sum),
        "iae_ang": agg(ANGLES, "iae", sum),
        "energy": entry.get("control_energy"),
        "thrust_tv": tv,
        "saturation": None if sat is None else 100.0 * sat,
        "accuracy": parts.get("accuracy"),
        "effort": parts.get("effort"),
        "criterion": criterion.value(entry) if criterion is not None else None,
    }


def _summary(values: Sequence[float | None]) -> dict[str, float | int | None]:
    """Mean, sample std, n and the 95 % Student-t interval of the finite values."""
    finite = [float(v) for v in values if v is not None and math.isfinite(v)]
    ci = statistics.mean_interval(finite, CONFIDENCE)
    std = float(np.std(finite, ddof=1)) if len(finite) > 1 else (0.0 if finite else None)
    return {"mean": ci.mean, "std": std, "n": ci.n, "low": ci.low, "high": ci.high}


def _inside(entry: Mapping[str, Any]) -> bool:
    metrics = entry.get("metrics") or {}
    return bool(metrics) and all(m.get("envelope_inside") for m in metrics.values())


def _share(k: int, n: int) -> dict[str, float | int | None]:
    ci = statistics.proportion_interval(k, n, CONFIDENCE)
    return {"share": ci.mean, "k": k, "n": n, "low": ci.low, "high": ci.high}


def criterion_by_seed(runs: Sequence[Mapping[str, Any]], label: str, seeds: Sequence[int],
                      criterion: Criterion) -> list[float]:
    """The criterion of ``label``'s run at each seed (a missing run: NaN)."""
    by_seed = {r.get("seed"): criterion.value(r) for r in runs if r["controller"] == label}
    return [float(by_seed.get(s, math.nan)) for s in seeds]


def task_table(runs: Sequence[Mapping[str, Any]], labels: Sequence[str],
               names: Sequence[str], criterion: Criterion | None = None,
               seeds: Sequence[int] | None = None,
               alpha: float = DEFAULT_ALPHA) -> list[dict[str, Any]]:
    """One row per controller label: counts, mean/std/95 % interval of :func:`run_scalars`
    over the ok runs, the envelope-kept and failure shares, the failures (seed, status,
    reason, notes); with a ``criterion``, the per-seed criterion, the rank group and the
    order by mean criterion (``rank``, 1 = best). Without one (no criterion known), ``rank``
    is the mean of the ranks by e_f pos and e_f ang."""
    rows = []
    for label, name in zip(labels, names, strict=True):
        rs = [r for r in runs if r["controller"] == label]
        ok = [r for r in rs if r["status"] == "ok"]
        scalars = [run_scalars(r, criterion) for r in ok]
        stats = {key: _summary([s[key] for s in scalars]) for key in COLUMNS}
        failures = [{"seed": r.get("seed"), "status": r["status"], "reason": r.get("reason"),
                     "notes": list(r.get("notes") or [])}
                    for r in rs if r["status"] != "ok" or not _inside(r)]
        row = {
            "controller": label, "controller_name": name, "runs": len(rs), "ok": len(ok),
            "inside_fraction": (sum(_inside(r) for r in rs) / len(rs)) if rs else None,
            "inside": _share(sum(_inside(r) for r in rs), len(rs)),
            "failed": _share(len(rs) - len(ok), len(rs)),
            "stats": stats, "failures": failures,
        }
        if criterion is not None:
            seeds_here = seeds if seeds is not None else sorted({r.get("seed") for r in rs})
            values = criterion_by_seed(runs, label, seeds_here, criterion)
            row["criterion_by_seed"] = values
            row["criterion"] = _summary(values)  # failures included, at the failure cost
        rows.append(row)
    if criterion is None:
        _rank_by_final_error(rows)
        return rows
    comparisons = compare(rows, alpha)
    groups = statistics.rank_groups(
        {r["controller"]: _log_mean(r["criterion_by_seed"]) for r in rows},
        statistics.better_from_pairwise(comparisons))
    order = sorted(rows, key=lambda r: _log_mean(r["criterion_by_seed"]))
    for i, r in enumerate(order):
        r["rank"] = float(i + 1)
    for r in rows:
        r["rank_group"] = groups[r["controller"]]
    return rows


def _log10(values: Sequence[float]) -> list[float]:
    return [math.log10(v) if (math.isfinite(v) and v > 0) else
            (math.log10(FAILURE_COST) if math.isinf(v) else math.nan) for v in values]


def _log_mean(values: Sequence[float]) -> float:
    logs = [v for v in _log10(values) if math.isfinite(v)]
    return float(np.mean(logs)) if logs else math.inf


def compare(rows: Sequence[Mapping[str, Any]], alpha: float = DEFAULT_ALPHA) -> list[dict[str, Any]]:
    """Pairwise paired t-tests of the per-seed log10 criterion of a task's rows,
    Holm-corrected over the task's pairs (:func:`auv_mj.studies.statistics.pairwise`)."""
    samples = {r["controller"]: _log10(r["criterion_by_seed"]) for r in rows}
    return statistics.pairwise(samples, alpha=alpha, level=CONFIDENCE)


def _rank_by_final_error(rows: list[dict[str, Any]]) -> None:
    """Rank without a criterion: mean of the ranks by e_f pos and e_f ang; any non-ok run
    ranks last."""
    n = len(rows)
    complete = [r for r in rows if r["runs"] and r["ok"] == r["runs"]
                and r["stats"]["e_f_pos"]["mean"] is not None
                and r["stats"]["e_f_ang"]["mean"] is not None]
    ranks: dict[str, list[float]] = {r["controller"]: [] for r in complete}
    for key in ("e_f_pos", "e_f_ang"):
        ordered = sorted(complete, key=lambda r, k=key: r["stats"][k]["mean"])
        for i, r in enumerate(ordered):
            ranks[r["controller"]].append(i + 1.0)
    for row in rows:
        row["rank"] = float(np.mean(ranks[row["controller"]])) if row["controller"] in ranks \
            else float(n)


def judge_task(task: TaskResult, protocol: Protocol) -> None:
    """Fill ``task.table`` (rows with groups), ``task.comparisons`` and ``task.pareto``."""
    task.table = task_table(task.runs, task.labels, task.controller_names, task.criterion,
                            task.seeds, protocol.alpha)
    by_label = {e.label: e for e in task.entrants}
    for row in task.table:
        e = by_label.get(row["controller"])
        row["information"] = e.information if e else None
        row["tuning"] = (f"{e.tuning['trials']} trials" if e and e.tuned else "as written")
    metric = f"log10_{protocol.primary}"
    task.comparisons = [{"task": task.name, "metric": metric, **c}
                        for c in compare(task.table, protocol.alpha)]
    points = {}
    for row in task.table:
        a, e = row["stats"]["accuracy"]["mean"], row["stats"]["effort"]["mean"]
        if row["ok"] == row["runs"] and a is not None and e is not None:
            points[row["controller"]] = (a, e)
    task.pareto = statistics.pareto_front(points)
    for row in task.table:
        row["pareto"] = row["controller"] in task.pareto


def overall_ranking(tasks: Sequence[TaskResult],
                    alpha: float = DEFAULT_ALPHA) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Entrants over every task: rank groups from paired t-tests of the log10 criterion
    over every (task, seed) pair they share (Holm-corrected), ordered by group then mean
    log10 criterion; also the counts of tasks run, all ok, inside every envelope and won
    (rank group starting at 1), and the mean task rank. Returns ``(ranking, comparisons)``.
    """
    labels: list[str] = []
    names: dict[str, str] = {}
    info: dict[str, str | None] = {}
    for task in tasks:
        for row in task.table:
            if row["controller"] not in names:
                labels.append(row["controller"])
                names[row["controller"]] = row["controller_name"]
                info[row["controller"]] = row.get("information")
    samples: dict[str, list[float]] = {label: [] for label in labels}
    agg = {label: {"ranks": [], "energies": [], "tasks": 0, "tasks_ok": 0, "tasks_inside": 0,
                   "wins": 0} for label in labels}
    for task in tasks:
        rows = {r["controller"]: r for r in task.table}
        n_seeds = max((len(r.get("criterion_by_seed") or []) for r in task.table), default=0)
        for label in labels:
            row = rows.get(label)
            samples[label] += (_log10(row["criterion_by_seed"])
                               if row is not None and "criterion_by_seed" in row
                               else [math.nan] * n_seeds)
            if row is None:
                continue
            a = agg[label]
            a["tasks"] += 1
            a["ranks"].append(row["rank"])
            all_ok = row["runs"] > 0 and row["ok"] == row["runs"]
            a["tasks_ok"] += all_ok
            a["tasks_inside"] += all_ok and row["inside_fraction"] == 1.0
            group = row.get("rank_group")
            a["wins"] += (group.split("-")[0] == "1") if group else (
                row["rank"] == min(r["rank"] for r in task.table))
            e = row["stats"]["energy"]["mean"]
            if e is not None:
                a["energies"].append(e)
    has_criterion = any("criterion_by_seed" in r for t in tasks for r in t.table)
    comparisons: list[dict[str, Any]] = []
    groups: dict[str, str] = {}
    score = {label: math.inf for label in labels}
    if has_criterion and labels:
        comparisons = [{"task": "overall", "metric": "log10_criterion", **c}
                       for c in statistics.pairwise(samples, alpha=alpha, level=CONFIDENCE)]
        score = {label: (float(np.nanmean(v)) if np.isfinite(v).any() else math.inf)
                 for label, v in ((k, np.array(s, dtype=float)) for k, s in samples.items())}
        groups = statistics.rank_groups(score, statistics.better_from_pairwise(comparisons))
    out = []
    for label in labels:
        a = agg[label]
        out.append({
            "controller": label, "controller_name": names[label], "information": info[label],
            "rank_group": groups.get(label),
            "mean_log10_criterion": None if not math.isfinite(score[label]) else score[label],
            "mean_rank": float(np.mean(a["ranks"])) if a["ranks"] else None,
            "tasks": a["tasks"], "tasks_ok": a["tasks_ok"], "tasks_inside": a["tasks_inside"],
            "wins": a["wins"],
            "mean_energy": float(np.mean(a["energies"])) if a["energies"] else None,
        })
    if has_criterion:
        out.sort(key=lambda r: (statistics.group_sort_key(r["rank_group"]),
                                score[r["controller"]]))
    else:
        out.sort(key=lambda r: (r["mean_rank"], math.inf if r["mean_energy"] is None
                                else r["mean_energy"]))
    for i, r in enumerate(out):
        r["place"] = i + 1
    return out, comparisons


# ----------------------------------------------------------------------------- files

def _write_text(path: Path, text: str) -> Path:
    """Write ``text`` beside ``path`` and rename it into place (no half-written file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        os.chmod(tmp, new_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


# ----------------------------------------------------------------------------- CLI

def add_parser(sub: Any) -> None:
    """Add the ``league`` subcommand to the ``auv-mj`` parser's subparsers."""
    p = sub.add_parser("league", help="every controller on every task of a directory: tuned "
                                      "alike, evaluated over randomised seeds, judged with ties")
    p.add_argument("directory", type=Path, help="directory of task scenario files")
    p.add_argument("--seeds", default="0:20",
                   help="evaluation seeds: START:STOP (stop excluded), N or N,M,... "
                        "(default 0:20)")
    p.add_argument("--tune-trials", type=int, default=30,
                   help="tuning trials per entrant and task (default 30; 0: evaluate the "
                        "gains written in the files)")
    p.add_argument("--tune-seeds", default="1000",
                   help="seeds every tuning trial runs, disjoint from --seeds "
                        "(default 1000)")
    p.add_argument("--seed", type=int, default=0,
                   help="the league's seed, from which each entrant's sampler seed is "
                        "derived (default 0)")
    p.add_argument("--primary", choices=PRIMARY_CRITERIA, default=DEFAULT_PRIMARY,
                   help="the criterion entrants are tuned and ranked by (default cost: "
                        "accuracy + effort + envelope exits; accuracy: e_f / eta_inf alone)")
    p.add_argument("--effort-weight", type=float, default=DEFAULT_EFFORT_WEIGHT,
                   help="weight w_E of the effort in the cost (s; default 1)")
    p.add_argument("--alpha", type=float, default=DEFAULT_ALPHA,
                   help="significance level of the pairwise comparisons (default 0.05)")
    p.add_argument("--duration", type=float, default=None,
                   help="override simulation.duration (s) of every task")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key in every task (repeatable)")
    p.add_argument("--controllers", default=None,
                   help="comma-separated labels (or names); default: every entry of each task")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: the number of CPUs)")
    p.add_argument("--all-seeds", action="store_true",
                   help="run every seed even on tasks without a random element")
    p.add_argument("--resume", action="store_true",
                   help="reuse the evaluation runs already in --out (tuned values are "
                        "reused whenever they match)")
    p.add_argument("--no-figure", action="store_true", help="do not write the figures")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: runs/league-<time>)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _protocol(args: Any, directory: Path, seeds: list[int]) -> Protocol:
    try:
        tune_seeds = sweep.parse_seeds(args.tune_seeds)
    except ValueError as exc:
        raise sweep.scenario_error(directory, "--tune-seeds", exc) from None
    checks = (("--tune-trials", args.tune_trials >= 0, "a trial count >= 0"),
              ("--alpha", 0 < args.alpha < 1, "a level in (0, 1)"),
              ("--effort-weight", math.isfinite(args.effort_weight) and args.effort_weight >= 0,
               "a finite weight >= 0"),
              ("--seed", args.seed >= 0, "a seed >= 0"))
    for flag, ok, what in checks:
        if not ok:
            raise ScenarioError(directory, flag, f"expected {what}, got "
                                f"{getattr(args, flag[2:].replace('-', '_'))}")
    return Protocol(evaluation_seeds=tuple(seeds), tuning_seeds=tuple(tune_seeds),
                    trials=args.tune_trials, primary=args.primary,
                    effort_weight=args.effort_weight, alpha=args.alpha, league_seed=args.seed)


def command(args: Any) -> int:
    """Run ``auv-mj league``; returns the exit status (0 ok, 1 a run not ok; bad input
    raises :class:`ScenarioError` before anything is written)."""
    directory = Path(args.directory)
    try:
        seeds = sweep.parse_seeds(args.seeds)
    except ValueError as exc:
        raise sweep.scenario_error(directory, "--seeds", exc) from None
    protocol = _protocol(args, directory, seeds)
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        raise ScenarioError(directory, "--jobs", f"expected a positive count, got {jobs}")
    base = list(args.overrides)
    if args.duration is not None:
        base.append(f"simulation.duration={args.duration!r}")
    wanted = [w.strip() for w in args.controllers.split(",") if w.strip()] \
        if args.controllers else None
    planned = plan_tasks(directory, seeds, base, wanted, args.all_seeds,
                         protocol)  # bad input first
    out = args.out or Path("runs") / f"league-{_dt.datetime.now():%Y%m%d-%H%M%S}"
    if out.exists() and not out.is_dir():
        raise ScenarioError(directory, "--out", f"expected a directory, but {out} is a file")
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))

    def done(entry: dict) -> None:
        say(f"  {entry['controller']} seed {entry['seed']}: {entry['status']}"
            + (f" ({entry['reason']})" if entry.get("reason") else ""))

    def tuned(record: dict) -> None:
        how = "cached" if record.get("cached") else f"{record['trials']} trials"
        say(f"  tuned {record['controller']} on {record['task']} ({how}): "
            f"best {record['best_value']:.4g}")

    from auv_mj.outputs.league import markdown_report, write_outputs  # matplotlib: at the end

    total = len(planned)
    started = time.perf_counter()

    def task_done(partial: LeagueResult) -> None:
        out.mkdir(parents=True, exist_ok=True)
        final = len(partial.tasks) == total
        write_outputs(partial, out, figure=final and not args.no_figure)
        say(f"task {len(partial.tasks)}/{total} done: {partial.tasks[-1].name} "
            f"({time.perf_counter() - started:.0f} s so far)")

    out.mkdir(parents=True, exist_ok=True)
    league = run_league(directory, seeds, base_overrides=base, controllers=wanted, jobs=jobs,
                        all_seeds=args.all_seeds, on_result=done, planned=planned,
                        on_task=task_done, protocol=protocol, out=out, resume=args.resume,
                        on_tuned=tuned)
    if not league.tasks:
        write_outputs(league, out, figure=False)
    say(markdown_report(league))
    say(f"outputs in {out} ({time.perf_counter() - started:.0f} s)")
    return 1 if league.any_diverged else 0
