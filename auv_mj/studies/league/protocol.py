"""The league's protocol and result types: what every entrant gets and what a league holds.

The constants and dataclasses here are shared by the league's steps (``tasks``,
``tuning``, ``judging``, ``runner`` of :mod:`auv_mj.studies.league`) and by its files
(:mod:`auv_mj.studies.league.outputs`), which import nothing else of the league.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj.scenario.schema import Scenario
from auv_mj.studies.criteria import DEFAULT_EFFORT_WEIGHT, DEFAULT_PRIMARY, PRIMARY_CRITERIA, Criterion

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
