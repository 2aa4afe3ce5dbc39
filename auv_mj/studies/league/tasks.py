"""The league's tasks: found, loaded, selected and validated before anything runs."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from auv_mj.run.metrics import to_jsonable
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import load_scenario
from auv_mj.scenario.schema import Scenario
from auv_mj.scenario.search_space import parse_space
from auv_mj.scenario.selection import match_controllers
from auv_mj.studies import sweep
from auv_mj.studies.league.protocol import Entrant, Protocol, TaskResult
from controllers.base import ControllerParameterError, controller_information, make_controller

#: Scenario sections whose content is known not to draw random numbers (except sensor
#: noise, checked separately); anything else makes a task seed-dependent.
_DETERMINISTIC_SECTIONS = frozenset({
    "name", "description", "vehicle", "simulation", "initial", "reference", "disturbances",
    "sensors", "performance", "controllers", "recording",
})
_DETERMINISTIC_DISTURBANCES = frozenset({"kinematic", "dynamic"})
_DETERMINISTIC_CURRENT_PARTS = frozenset({"constant", "profile"})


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
        dims = parse_space(entrant.space or [])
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
    unmatched = set(controllers or ())  # the wanted names no task has had so far
    for path in discover_tasks(directory):  # cheap checks of every task first
        sc = load_scenario(path, base_overrides)
        # a name missing from one task is fine (a league mixes vehicles): from every task,
        # bad input (below)
        indices, unknown = match_controllers(sc, controllers)
        indices = sorted(indices)  # a task's entrants in the file's order
        unmatched &= set(unknown)
        for i in indices:
            entry = sc.controllers[i]
            try:
                make_controller(entry.name, entry.params)
            except ControllerParameterError as exc:
                sub = f".params.{exc.parameter}" if exc.parameter else ".params"
                raise ScenarioError(path, f"controllers.{i}{sub}", str(exc)) from None
        loaded.append((path, sc, indices))
    missing = sorted(unmatched)
    if missing:
        raise ScenarioError(directory, "--controllers",
                            f"no task has a controller entry {', '.join(map(repr, missing))}")
    check_league_labels(loaded)
    check_league_size(directory, loaded, seeds, all_seeds)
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


def check_league_labels(loaded: Sequence[tuple[Path, Scenario, list[int]]]) -> None:
    """One label, one controller: the league ranks entrants by label across tasks, so a
    label that is ``pid`` in one task and ``openloop`` in another would merge two
    controllers into one row. Refused naming both files."""
    first: dict[str, tuple[str, Path, int]] = {}
    for path, sc, indices in loaded:
        for i in indices:
            entry = sc.controllers[i]
            label = str(entry.label)
            if label in first and first[label][0] != entry.name:
                name, other, j = first[label]
                raise ScenarioError(
                    path, f"controllers.{i}.label",
                    f"label {label!r} is controller {entry.name!r} here but {name!r} in {other} "
                    f"(controllers.{j}); expected one controller per label across the league's "
                    "tasks (it is ranked by label)")
            first.setdefault(label, (entry.name, path, i))


def check_league_size(directory: str | Path, loaded: Sequence[tuple[Path, Scenario, list[int]]],
                      seeds: Sequence[int], all_seeds: bool) -> None:
    """The sweep's bound (:data:`auv_mj.limits.MAX_SWEEP_RUNS`) on the league's evaluation
    runs (tasks x entrants x seeds), before any run is built."""
    total = sum(len(indices) * (len(seeds) if (all_seeds or seed_dependent(sc)) else 1)
                for _, sc, indices in loaded)
    try:
        sweep.check_run_count(total, "runs (tasks x entrants x seeds)")
    except ValueError as exc:
        raise ScenarioError(directory, "--seeds", str(exc).replace("in a sweep", "in a league")) from None
