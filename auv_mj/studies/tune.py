"""Tuning a controller's parameters: Optuna's TPE sampler around the sweep's run function.

A trial sets the searched parameters of one controller entry (``--space
'params.kp=[1, 50, log]'``), runs it at every seed with :func:`auv_mj.studies.sweep.execute_run` on
a backend of :mod:`auv_mj.studies.backends`, and scores it with an :class:`Objective`: a per-DOF
metric of the run's summary entry (``itae``, ``iae``, ``rms``, ...) summed over the DOFs
with weights, averaged over the seeds. A run that diverged or failed scores the penalty
``P``; a run that left the prescribed envelope in ``k`` of the ``n`` weighted DOFs scores
its metric plus ``P k / (2 n)``, so with ``P`` larger than twice any finite objective a
trial inside the envelope always beats one outside, which beats one that diverged.

Runs are deterministic and the sampler is seeded, so a tuning run is reproducible for a
given ``--jobs`` (trials are asked ``max(1, jobs // seeds)`` at a time; with one worker
they are strictly sequential). The first :func:`startup_trials` trials are random (Optuna's
10, or a third of a budget under 30).

A dimension flagged ``scale`` (``--space 'params.k2=[0.3, 3, log, scale]'``) searches a
factor on the values written in the entry (every component multiplied by it), so a vector
parameter keeps the per-DOF shape the scenario gives it (e.g. gains derived from the
vehicle's inertia) while its level is tuned; it is named ``NAME_scale`` in the trials and
``best``, and the tuned scenario holds the scaled values.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from auv_mj.run.results import DOF_NAMES
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import apply_overrides
from auv_mj.scenario.search_space import SearchDim
from auv_mj.studies.sweep import (
    FAILED,
    RunCache,
    SweepPoint,
    _yaml_value,
    check_points,
    execute_run,
    plan_runs,
    portable_data,
    run_sweep,
)

#: Per-DOF metrics an objective may use (smaller is better for every one).
OBJECTIVE_METRICS = ("itae", "iae", "ise", "rms", "rms_paper", "e_f", "overshoot",
                     "settling_time", "settling_time_5pct")
#: Metrics for which ``None`` means "never happened within the run" (counted as its duration).
_NEVER_KEYS = ("settling_time", "settling_time_5pct")
#: Default penalty of a diverged or failed run (units of the objective).
DEFAULT_PENALTY = 1e6
#: Trial status, worst last.
TRIAL_STATUSES = ("ok", "outside_envelope", "diverged", "failed")


def distribution(dim: SearchDim) -> Any:
    """The Optuna distribution ``dim`` samples from."""
    import optuna

    if dim.integer:
        return optuna.distributions.IntDistribution(int(dim.low), int(dim.high), log=dim.log)
    return optuna.distributions.FloatDistribution(dim.low, dim.high, log=dim.log)


def bind_scales(path: str | Path, base: Sequence[str], index: int,
                dims: Sequence[SearchDim]) -> list[SearchDim]:
    """``dims`` with every scale dimension bound to the value written in entry ``index`` of
    the scenario (with ``base`` applied); ``ScenarioError`` on ``--space`` when a scaled
    parameter is not written there as a number or a list of numbers."""
    if not any(d.scale for d in dims):
        return list(dims)
    entry = portable_data(path, base)["controllers"][index]
    params = entry.get("params") or {}
    bound = []
    for d in dims:
        if d.scale:
            name = d.key.removeprefix("params.")
            raw = params.get(name)
            numbers = raw if isinstance(raw, list) else [raw]
            if raw is None or not all(isinstance(v, int | float) and not isinstance(v, bool)
                                      for v in numbers):
                raise ScenarioError(path, "--space", f"{d.key} is searched as a scale factor, "
                                    f"so controllers.{index}.params.{name} must be written in "
                                    f"the entry as a number or a list of numbers, got {raw!r}")
            written = tuple(float(v) for v in raw) if isinstance(raw, list) else float(raw)
            d = SearchDim(d.key, d.low, d.high, d.log, d.integer, True, written)
        bound.append(d)
    return bound


def parse_weights(text: str | None) -> dict[str, float]:
    """``"x=1, y=1, psi=0.5"`` -> weights per DOF (the others 0); ``None`` -> every DOF 1."""
    if text is None:
        return dict.fromkeys(DOF_NAMES, 1.0)
    weights = dict.fromkeys(DOF_NAMES, 0.0)
    for part in text.split(","):
        dof, sep, raw = part.partition("=")
        dof = dof.strip()
        try:
            w = float(raw) if sep else float("nan")
        except ValueError:
            w = float("nan")
        if dof not in weights or not math.isfinite(w) or w < 0:
            raise ValueError(f"expected DOF=WEIGHT,... with DOF in {', '.join(DOF_NAMES)} and "
                             f"WEIGHT >= 0, got {part.strip()!r}")
        weights[dof] = w
    if not any(weights.values()):
        raise ValueError("expected at least one positive weight")
    return weights


def check_metric(name: str) -> str:
    """``name`` if it is one of :data:`OBJECTIVE_METRICS`, else ``ValueError`` listing them."""
    if name not in OBJECTIVE_METRICS:
        raise ValueError(f"unknown objective {name!r}; expected one of: "
                         f"{', '.join(OBJECTIVE_METRICS)}")
    return name


def check_penalty(value: float) -> float:
    """``value`` if it is a positive finite number, else ``ValueError``."""
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"expected a positive finite penalty, got {value}")
    return value


@dataclass(frozen=True)
class Objective:
    """``sum_dof w_dof metric_dof`` of a run, with penalties (see the module docstring)."""

    metric: str = "itae"
    weights: Mapping[str, float] = field(default_factory=lambda: dict.fromkeys(DOF_NAMES, 1.0))
    penalty: float = DEFAULT_PENALTY

    def __post_init__(self) -> None:
        check_metric(self.metric)
        check_penalty(self.penalty)

    def weighted_sum(self, entry: Mapping[str, Any]) -> tuple[float | None, int]:
        """``sum_dof w_dof metric_dof`` of a run (``None`` if a term is not finite or the run
        did not finish) and the number of weighted DOFs that left the envelope."""
        if entry.get("status") != "ok":
            return None, 0
        total, outside = 0.0, 0
        for dof in self.used_dofs():
            m = entry["metrics"][dof]
            value = m.get(self.metric)
            if value is None and self.metric in _NEVER_KEYS:
                value = entry.get("time_final")  # never settled: the whole run
            if value is None:
                return None, 0
            total += self.weights[dof] * float(value)
            outside += m.get("envelope_inside") is False
        return total, outside

    def used_dofs(self) -> list[str]:
        return [d for d in DOF_NAMES if self.weights.get(d, 0.0) > 0]

    def run_value(self, entry: Mapping[str, Any]) -> tuple[float, str]:
        """The score of one run's summary entry and its status (see :data:`TRIAL_STATUSES`)."""
        total, outside = self.weighted_sum(entry)
        if total is None:
            return self.penalty, FAILED if entry.get("status") == FAILED else "diverged"
        if outside:
            return (total + self.penalty * outside / (2 * len(self.used_dofs())),
                    "outside_envelope")
        return total, "ok"

    def describe(self) -> dict[str, Any]:
        return {"metric": self.metric, "weights": dict(self.weights), "penalty": self.penalty}


@dataclass
class TuneResult:
    """Every trial, the best parameters and value, and the best value after each trial."""

    trials: list[dict[str, Any]]
    best: dict[str, Any]
    best_value: float
    history: list[float]


def trial_overrides(index: int, dims: Sequence[SearchDim], params: Mapping[str, Any]) -> list[str]:
    """``--set``-style overrides putting a trial's parameters (by name) into entry ``index``."""
    return [f"controllers.{index}.{d.key}={_yaml_value(d.value(params[d.name]))}" for d in dims]


def check_space(path: str | Path, base: Sequence[str], index: int, dims: Sequence[SearchDim],
                seed: int) -> None:
    """Prepare the controller with every range at its low end, then at its high end; a
    parameter it refuses is a ``--space`` error naming the parameter and the value."""
    for end in ("low", "high"):
        values = {d.name: int(getattr(d, end)) if d.integer else getattr(d, end) for d in dims}
        try:
            check_points(path, [*base, *trial_overrides(index, dims, values)],
                         [SweepPoint(0, seed)], [index])
        except ScenarioError as exc:
            ends = ", ".join(f"{d.key}={_yaml_value(values[d.name])}" for d in dims)
            raise ScenarioError(path, "--space", f"refused at the {end} ends ({ends}): "
                                                 f"{exc.key}: {exc.expected}") from None


def startup_trials(trials: int) -> int:
    """Random trials before TPE models the results: Optuna's 10, or a third of a small budget."""
    return max(1, min(10, trials // 3))


class Tuning:
    """One tuning in progress, stepped from outside: :meth:`ask` trials as run jobs, run the
    jobs on any backend, :meth:`tell` their entries back.

    :func:`tune` drives one; the league drives several in lockstep (one trial of each
    entrant per round, all their runs on one backend), so that no worker waits for the
    slowest run of a single small batch.
    """

    def __init__(self, path: str | Path, base: Sequence[str], index: int,
                 dims: Sequence[SearchDim], objective: Objective, seeds: Sequence[int],
                 trials: int, *, sampler_seed: int = 0) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        sampler = optuna.samplers.TPESampler(seed=sampler_seed,
                                             n_startup_trials=startup_trials(trials))
        self.study = optuna.create_study(direction="minimize", sampler=sampler)
        self.path, self.base, self.index = path, list(base), index
        self.dims, self.objective, self.trials = list(dims), objective, trials
        self.distributions = {d.name: distribution(d) for d in dims}
        self.points = [SweepPoint(k, int(s)) for k, s in enumerate(seeds)]
        self.records: list[dict[str, Any]] = []
        self.history: list[float] = []
        self._asked: list[tuple[Any, list[Any]]] = []

    @property
    def done(self) -> bool:
        return len(self.records) >= self.trials

    def ask(self, n: int = 1) -> list[Any]:
        """Ask up to ``n`` more trials (none past the budget); their runs as
        :class:`~auv_mj.studies.sweep.RunJob` s, trials outer, seeds inner."""
        if self._asked:
            raise RuntimeError("tell the results of the trials asked before asking again")
        n = min(n, self.trials - len(self.records))
        for _ in range(n):
            trial = self.study.ask(self.distributions)
            overrides = trial_overrides(self.index, self.dims, trial.params)
            self._asked.append((trial, plan_runs(self.path, [*self.base, *overrides],
                                                 self.points, [self.index])))
        return [job for _, jobs in self._asked for job in jobs]

    def tell(self, entries: Sequence[Mapping[str, Any]],
             on_trial: Callable[[dict[str, Any], float], None] | None = None) -> None:
        """Score the asked trials from their runs' entries (in :meth:`ask`'s order) and tell
        the sampler; ``on_trial(record, best so far)`` after each, in trial order."""
        asked, self._asked = self._asked, []
        if len(entries) != sum(len(jobs) for _, jobs in asked):
            raise ValueError("expected one entry per job asked")
        k = 0
        for trial, jobs in asked:
            runs = []
            for job in jobs:
                entry = entries[k]
                k += 1
                value, status = self.objective.run_value(entry)
                runs.append({"seed": job.point.seed, "status": status, "value": value,
                             "metric": self.objective.weighted_sum(entry)[0],
                             "reason": entry.get("reason"),
                             "stepping": entry.get("stepping")})
            value = sum(r["value"] for r in runs) / len(runs)
            self.study.tell(trial, value)
            status = max((r["status"] for r in runs), key=TRIAL_STATUSES.index)
            record = {"number": trial.number, "params": dict(trial.params), "value": value,
                      "status": status, "runs": runs}
            self.records.append(record)
            self.history.append(min(value, self.history[-1]) if self.history else value)
            if on_trial:
                on_trial(record, self.history[-1])

    def result(self) -> TuneResult:
        best = self.study.best_trial
        return TuneResult(self.records, dict(best.params), float(best.value), self.history)


def run_entries(backend: Any, jobs: Sequence[Any], cache: RunCache | None = None,
                resume: bool = False) -> list[dict[str, Any]]:
    """Every job's summary entry, in job order (a run that failed: status ``failed``).

    With ``cache`` every finished run is stored as it arrives (as a sweep stores them) and,
    with ``resume``, a run already stored is not run again."""
    if cache is not None:
        return run_sweep(jobs, backend, cache=cache, resume=resume).runs
    entries: list[dict[str, Any] | None] = [None] * len(jobs)
    for k, result, failure in backend.run(execute_run, list(jobs)):
        entries[k] = result["entry"] if failure is None else {"status": FAILED,
                                                             "reason": failure}
    return entries  # type: ignore[return-value]


def tune(path: str | Path, base: Sequence[str], index: int, dims: Sequence[SearchDim],
         objective: Objective, seeds: Sequence[int], trials: int, backend: Any, *,
         sampler_seed: int = 0, batch: int = 1,
         on_trial: Callable[[dict[str, Any], float], None] | None = None,
         cache: RunCache | None = None, resume: bool = False) -> TuneResult:
    """Minimise ``objective`` over ``dims`` for controller entry ``index`` in ``trials`` trials.

    Each trial runs the entry at every seed (``batch`` trials at a time, all their runs in
    parallel on ``backend``) and is told the mean score. ``on_trial(record, best)`` is
    called after each trial, in trial order. With ``cache`` (and ``resume``), runs are
    stored (and reused) as :func:`run_entries` says: the sampler is deterministic for its
    seed and history, so a resumed tuning asks the same trials and reuses their runs.
    Ctrl-C or SIGTERM raises :class:`TuneInterrupted` holding the trials finished.
    """
    tuning = Tuning(path, base, index, dims, objective, seeds, trials, sampler_seed=sampler_seed)
    try:
        while not tuning.done:
            jobs = tuning.ask(batch)
            tuning.tell(run_entries(backend, jobs, cache, resume), on_trial)
    except KeyboardInterrupt:
        raise TuneInterrupted(tuning) from None
    return tuning.result()


class TuneInterrupted(KeyboardInterrupt):
    """An interrupted :func:`tune`: ``records`` and ``history`` of the trials finished;
    :meth:`result` the best of them (None before the first)."""

    def __init__(self, tuning: Tuning) -> None:
        super().__init__()
        self.tuning = tuning
        self.records = list(tuning.records)
        self.history = list(tuning.history)

    def result(self) -> TuneResult | None:
        return self.tuning.result() if self.records else None


def tuned_scenario_text(path: str | Path, base: Sequence[str], index: int,
                        dims: Sequence[SearchDim], result: TuneResult, label: str,
                        objective: Objective, seeds: Sequence[int]) -> str:
    """The scenario with the best parameters filled in, as YAML with a header comment.

    It is the file with ``base`` (the tuning's ``--set`` and ``--duration``) applied, so it
    describes exactly the task the parameters were tuned on.
    """
    data = apply_overrides(portable_data(path, base),
                           trial_overrides(index, dims, result.best), path)
    best = ", ".join(f"{k} = {_yaml_value(v)}" for k, v in result.best.items())
    header = [
        f"# {data.get('name')}: controller {label!r} tuned by `auv-mj tune` from {Path(path).name}",
        f"# objective: {objective.metric} weighted over DOFs, mean over seeds "
        f"{', '.join(map(str, seeds))}; {len(result.trials)} trials (Optuna TPE)",
        f"# best: {best} (value {result.best_value:.6g})",
    ]
    if base:
        header.append(f"# with overrides: {'; '.join(base)}")
    # the file's own leading comments (what the task is, earlier tunings) stay on top
    kept = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        kept.append(line)
    body = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
    return "\n".join([*header, *(["#"] if kept else []), *kept]) + "\n" + body
