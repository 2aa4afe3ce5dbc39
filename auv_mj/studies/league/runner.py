"""The league from start to end: per task, tune, evaluate, judge (see :mod:`auv_mj.studies.league`)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from auv_mj.studies import sweep
from auv_mj.studies.backends import make_backend
from auv_mj.studies.league.judging import judge_task, overall_ranking
from auv_mj.studies.league.protocol import LeagueResult, Protocol, TaskResult
from auv_mj.studies.league.tasks import plan_tasks
from auv_mj.studies.league.tuning import tune_entrants, twin_entrants


def run_league(directory: str | Path, seeds: Sequence[int], *,
               base_overrides: Sequence[str] = (), controllers: Sequence[str] | None = None,
               jobs: int = 1, all_seeds: bool = False,
               on_result: Callable[[dict[str, Any]], None] | None = None,
               planned: list[tuple[TaskResult, list[int]]] | None = None,
               on_task: Callable[[LeagueResult], None] | None = None,
               protocol: Protocol | None = None, out: Path | None = None,
               resume: bool = False,
               on_tuned: Callable[[dict[str, Any]], None] | None = None) -> LeagueResult:
    """Tune, evaluate and judge every task (see :mod:`auv_mj.studies.league`).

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
                twins = twin_entrants(task, base_overrides)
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
