"""The league's verdict: per-task tables with intervals, pairwise tests, rank groups, Pareto
fronts, and the overall ranking (numbers from :mod:`auv_mj.studies.statistics` and
:mod:`auv_mj.studies.ranking`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from auv_mj.studies import ranking, statistics
from auv_mj.studies.criteria import FAILURE_COST, Criterion, actuated_dofs
from auv_mj.studies.league.protocol import (
    ANGLES,
    COLUMNS,
    CONFIDENCE,
    DEFAULT_ALPHA,
    POSITIONS,
    Protocol,
    TaskResult,
)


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
    groups = ranking.rank_groups(
        {r["controller"]: _log_mean(r["criterion_by_seed"]) for r in rows},
        ranking.better_from_pairwise(comparisons))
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
    task.pareto = ranking.pareto_front(points)
    for row in task.table:
        row["pareto"] = row["controller"] in task.pareto


def overall_ranking(tasks: Sequence[TaskResult],
                    alpha: float = DEFAULT_ALPHA) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Entrants over every task: rank groups from paired t-tests of the log10 criterion
    over every (task, seed) pair (Holm-corrected), ordered by group then mean log10
    criterion; also the counts of tasks run, all ok, inside every envelope and won (rank
    group starting at 1), and the mean task rank. Returns ``(ranking, comparisons)``.

    Only the entrants of every task are placed (``place`` 1, 2, ...; ``partial`` False):
    the mean of an entrant of some tasks only is over other tasks than the rest's (a
    learned policy of the easiest task would stand second on it), so it is listed after
    them with ``place``, ``rank_group`` None and ``partial`` True, its counts and mean over
    its own tasks (its per-task ranks are in the task tables). When no entrant ran every
    task, all are placed over the pairs they share, as before.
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
    complete = [label for label in labels if agg[label]["tasks"] == len(tasks)]
    placed = set(complete) if complete else set(labels)
    comparisons: list[dict[str, Any]] = []
    groups: dict[str, str] = {}
    score = {label: math.inf for label in labels}
    if has_criterion and labels:
        comparisons = [{"task": "overall", "metric": "log10_criterion", **c}
                       for c in statistics.pairwise({k: v for k, v in samples.items()
                                                     if k in placed},
                                                    alpha=alpha, level=CONFIDENCE)]
        score = {label: (float(np.nanmean(v)) if np.isfinite(v).any() else math.inf)
                 for label, v in ((k, np.array(s, dtype=float)) for k, s in samples.items())}
        groups = ranking.rank_groups({k: v for k, v in score.items() if k in placed},
                                     ranking.better_from_pairwise(comparisons))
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
            "partial": label not in placed,
        })
    if has_criterion:
        out.sort(key=lambda r: (r["partial"], (0, 0) if r["partial"]
                                else ranking.group_sort_key(r["rank_group"]),
                                score[r["controller"]]))
    else:
        out.sort(key=lambda r: (r["partial"], r["mean_rank"],
                                math.inf if r["mean_energy"] is None else r["mean_energy"]))
    for i, r in enumerate(out):
        r["place"] = None if r["partial"] else i + 1
    return out, comparisons
