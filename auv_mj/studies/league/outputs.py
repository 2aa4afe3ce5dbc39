"""The league's outputs: ``league.md``, ``league.csv``, ``league.json`` and its figures.

They are written from a :class:`auv_mj.studies.league.protocol.LeagueResult` (the tasks
done so far: the CLI rewrites them after every task) and never re-run anything. Of the
league they import only its protocol and result types, and no step of the league imports
them: the ``league`` command's handler (:mod:`auv_mj.cli.league`) calls
:func:`write_outputs`. They are the league's own product, so they live with it rather
than in :mod:`auv_mj.outputs` (which sits below the studies and imports none of them).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj.outputs.atomic import atomic_path, atomic_write
from auv_mj.run.metrics import to_jsonable
from auv_mj.studies.criteria import FAILURE_COST
from auv_mj.studies.league.protocol import COLUMNS, CONFIDENCE, MD_COLUMNS, TUNE_BATCH, LeagueResult, Protocol
from auv_mj.studies.sweep import stepping_paths


def _fmt(value: float | None, digits: int = 3) -> str:
    return "—" if value is None else f"{value:.{digits}g}"


def _cell(stat: Mapping[str, Any]) -> str:
    """``mean [low, high]`` (95 % interval) or the mean alone when n <= 1."""
    if stat["mean"] is None:
        return "—"
    if stat.get("low") is None or stat["n"] <= 1:
        return f"{stat['mean']:.3g}"
    return f"{stat['mean']:.3g} [{stat['low']:.2g}, {stat['high']:.2g}]"


def _percent(x: float) -> str:
    return f"{100 * x:.0f}" if x >= 0.1 or x == 0 else f"{100 * x:.2g}"


def _share_cell(share: Mapping[str, Any]) -> str:
    if share["share"] is None:
        return "—"
    return f"{_percent(share['share'])} % [{_percent(share['low'])}, {_percent(share['high'])}]"


def _status(row: Mapping[str, Any]) -> str:
    if row["runs"] == 0:
        return "—"
    if row["ok"] == row["runs"]:
        return f"ok {row['ok']}/{row['runs']}"
    return f"ok {row['ok']}/{row['runs']}, {row['runs'] - row['ok']} not ok"


def _seed_text(seeds: Sequence[int]) -> str:
    seeds = list(seeds)
    if len(seeds) > 3 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def protocol_dict(league: LeagueResult) -> dict[str, Any]:
    """``league.json``'s ``protocol``."""
    p = league.protocol or Protocol(evaluation_seeds=tuple(league.seeds))
    horizons = sorted({t.horizon_s for t in league.tasks})
    first = next((t.criterion for t in league.tasks if t.criterion is not None), None)
    objective = dict(first.describe()) if first else {"criterion": p.primary}
    objective.pop("eta_inf", None)  # per task: in each task's "criterion"
    return {
        "tuning_seeds": list(p.tuning_seeds) if p.trials else [],
        "evaluation_seeds": list(p.evaluation_seeds),
        "trials": p.trials,
        "horizon_s": horizons[0] if len(horizons) == 1 else {t.name: t.horizon_s
                                                            for t in league.tasks},
        "objective": objective,
        "primary": p.primary,
        "test": p.test_name(),
        "alpha": p.alpha,
        "confidence": CONFIDENCE,
        "league_seed": p.league_seed,
        "tune_batch": TUNE_BATCH,
        "randomize": {t.name: t.randomize for t in league.tasks if t.randomize},
    }


def markdown_report(league: LeagueResult) -> str:
    """The league as Markdown: protocol, overall ranking, Pareto table, one table per task."""
    p = league.protocol or Protocol(evaluation_seeds=tuple(league.seeds))
    tuning = (f"every entrant with a search space tuned by `auv-mj tune` with {p.trials} "
              f"trials, each at tuning seeds {_seed_text(p.tuning_seeds)}, over the task's "
              f"full horizon, on the criterion below" if p.trials else
              "no tuning: the gains written in the task files")
    lines = [f"# League of `{league.directory.name}`: {len(league.tasks)} tasks, "
             f"evaluation seeds {_seed_text(league.seeds)}", "",
             "## Protocol", "",
             f"- Tuning: {tuning}; entrants marked *as written* were not tuned.",
             "- Evaluation: every entrant at every seed; a task's `randomize:` draws one "
             "instance per seed, the same for every entrant.",
             f"- Criterion ({p.primary}): "
             + ("cost = A + w_E E + w_X X, A = mean e_f / eta_inf over the actuated DOFs, "
                f"E = mean thrust total variation / range (1/s, last third of the run), "
                f"X = share of DOFs outside the envelope; w_E = {p.effort_weight:g} s, "
                "w_X = 1" if p.primary == "cost" else "A = mean e_f / eta_inf")
             + f"; a run not ok costs {FAILURE_COST:g}.",
             f"- Verdict: {p.test_name()}, alpha = {p.alpha:g}; rank groups span the places "
             "the data cannot separate; intervals are 95 %.", "",
             "## Overall ranking", "",
             "| place | rank group | controller | told | mean log10 criterion | tasks won "
             "| tasks all ok | tasks inside every envelope | mean energy |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in league.ranking:
        lines.append(f"| {r['place'] or '—'} | {r['rank_group'] or '—'} | {r['controller']} "
                     f"| {r['information'] or '—'} | {_fmt(r['mean_log10_criterion'])} "
                     f"| {r['wins']} | {r['tasks_ok']}/{r['tasks']} "
                     f"| {r['tasks_inside']}/{r['tasks']} | {_fmt(r['mean_energy'], 4)} |")
    partial = [r["controller"] for r in league.ranking if r.get("partial")]
    if partial:
        lines += ["", f"Not placed: {', '.join(partial)}, entrants of some tasks only (their "
                  "mean is over other tasks than the rest's; each one's rank on its tasks is in "
                  "the task tables below). The places and rank groups above are over the "
                  "entrants of every task."]
    if any(t.pareto for t in league.tasks):
        lines += ["", "## Accuracy against effort", "",
                  "Mean accuracy A (e_f / eta_inf) and effort E (thrust ranges swept per "
                  "second) per task; **bold**: on the task's Pareto front (no entrant is "
                  "better in both).", "",
                  "| task | " + " | ".join(league.ranking[i]["controller"]
                                           for i in range(len(league.ranking))) + " |",
                  "| --- |" + " --- |" * len(league.ranking)]
        for task in league.tasks:
            rows = {r["controller"]: r for r in task.table}
            cells = []
            for r in league.ranking:
                row = rows.get(r["controller"])
                if row is None or row["stats"]["accuracy"]["mean"] is None:
                    cells.append("—")
                    continue
                text = (f"{row['stats']['accuracy']['mean']:.3g} / "
                        f"{row['stats']['effort']['mean']:.3g}")
                cells.append(f"**{text}**" if row.get("pareto") else text)
            lines.append(f"| {task.name} | " + " | ".join(cells) + " |")
    for task in league.tasks:
        n = len(task.seeds)
        seeds_note = (f"seeds {_seed_text(task.seeds)}" if task.seed_dependent or n > 1
                      else f"seed {task.seeds[0]} only: the task has no random element, "
                      "every seed gives the same run")
        lines += ["", f"## Task `{task.name}` ({task.path.name})", "",
                  f"{task.description} — {seeds_note}"
                  + (f"; randomised: {', '.join(task.randomize)}" if task.randomize else "")
                  + ".", ""]
        has_groups = any("rank_group" in r for r in task.table)
        header = ["controller", "told", "tuning", "status",
                  *(f"{COLUMNS[k][0]} ({COLUMNS[k][1]})" for k in MD_COLUMNS),
                  "inside every envelope", "rank group" if has_groups else "task rank"]
        lines.append("| " + " | ".join(header) + " |")
        lines.append("| " + " | ".join("---" for _ in header) + " |")
        ordered = sorted(task.table, key=lambda r: r["rank"])
        for row in ordered:
            stats = dict(row["stats"])
            if "criterion" in row:
                stats["criterion"] = row["criterion"]
            cells = [row["controller"], row.get("information") or "—",
                     row.get("tuning") or "—", _status(row),
                     *(_cell(stats[k]) for k in MD_COLUMNS), _share_cell(row["inside"]),
                     row["rank_group"] if has_groups else f"{row['rank']:.2g}"]
            lines.append("| " + " | ".join(cells) + " |")
        tuned = [e for e in task.entrants if e.tuned]
        if tuned:
            lines += ["", "Tuned values (best criterion on the tuning seeds):", ""]
            for e in tuned:
                params = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                   for k, v in e.tuning["best_params"].items())
                lines.append(f"- {e.label}: {params} ({e.tuning['best_value']:.4g})")
        notes = []
        for row in task.table:
            shown = row["failures"][:5]
            for f in shown:
                what = f["status"] + (f" ({f['reason']})" if f["reason"] else "")
                detail = "; ".join(f["notes"]) if f["notes"] else ""
                notes.append(f"- {row['controller']}, seed {f['seed']}: {what}"
                             + (f"; {detail}" if detail else ""))
            if len(row["failures"]) > len(shown):
                notes.append(f"- {row['controller']}: {len(row['failures']) - len(shown)} "
                             "more (league.json)")
        if notes:
            lines += ["", "Failures and envelope exits:", "", *notes]
    return "\n".join(lines) + "\n"


def csv_table(league: LeagueResult) -> str:
    """One row per (task, controller): counts, shares, mean/std/interval of every column,
    ranks and groups."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    stat_cols = [f"{k}_{s}" for k in COLUMNS for s in ("mean", "std", "low", "high")]
    w.writerow(["task", "file", "controller", "controller_name", "information", "tuning",
                "runs", "ok", "inside_fraction", "failed_share", *stat_cols, "task_rank",
                "rank_group", "pareto", "overall_place", "overall_rank_group"])
    place = {r["controller"]: r for r in league.ranking}
    for task in league.tasks:
        for row in task.table:
            cells = []
            for k in COLUMNS:
                stat = row["criterion"] if (k == "criterion" and "criterion" in row) \
                    else row["stats"][k]
                for s in ("mean", "std", "low", "high"):
                    v = stat.get(s)
                    cells.append("" if v is None else repr(v))
            overall = place.get(row["controller"], {})
            w.writerow([task.name, task.path.name, row["controller"], row["controller_name"],
                        row.get("information") or "", row.get("tuning") or "",
                        row["runs"], row["ok"],
                        "" if row["inside_fraction"] is None else repr(row["inside_fraction"]),
                        "" if row["failed"]["share"] is None else repr(row["failed"]["share"]),
                        *cells, repr(row["rank"]), row.get("rank_group") or "",
                        row.get("pareto", ""), overall.get("place") or "",
                        overall.get("rank_group") or ""])
    return buf.getvalue()


def league_dict(league: LeagueResult) -> dict[str, Any]:
    """Everything as plain JSON values."""
    tuning = [{k: v for k, v in e.tuning.items() if k != "cached"}
              for t in league.tasks for e in t.entrants if e.tuning is not None]
    comparisons = [c for t in league.tasks for c in t.comparisons] + league.comparisons
    return to_jsonable({
        "directory": str(league.directory), "seeds": league.seeds,
        "stepping": stepping_paths(r for t in league.tasks for r in t.runs),
        "protocol": protocol_dict(league),
        "tuning": tuning,
        "comparisons": comparisons,
        "tasks": [{"name": t.name, "file": t.path.name, "description": t.description,
                   "seeds": t.seeds, "seed_dependent": t.seed_dependent,
                   "horizon_s": t.horizon_s, "randomize": t.randomize,
                   "criterion": t.criterion.describe() if t.criterion else None,
                   "pareto": t.pareto, "timing_s": t.timing,
                   "table": t.table, "runs": t.runs} for t in league.tasks],
        "ranking": league.ranking,
    })


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _grid(n: int) -> tuple[int, int]:
    cols = min(3, max(1, n))
    return math.ceil(n / cols), cols


def write_figure(league: LeagueResult, path: Path) -> Path:
    """Mean criterion per task and entrant with its 95 % interval (log scale)."""
    plt = _pyplot()
    labels = [r["controller"] for r in league.ranking]
    fig, ax = plt.subplots(figsize=(12, 4.8), constrained_layout=True)
    width = 0.8 / max(1, len(labels))
    x = np.arange(len(league.tasks))
    for j, label in enumerate(labels):
        means, lows, highs = [], [], []
        for task in league.tasks:
            row = next((r for r in task.table if r["controller"] == label), None)
            stat = (row.get("criterion") or row["stats"]["criterion"]) if row else None
            m = stat["mean"] if stat else None
            means.append(np.nan if m is None else m)
            lows.append(np.nan if not stat or stat["low"] is None else max(stat["low"], 1e-12))
            highs.append(np.nan if not stat or stat["high"] is None else stat["high"])
        means_a = np.array(means)
        err = np.array([means_a - np.array(lows), np.array(highs) - means_a])
        err = np.where(np.isfinite(err), np.maximum(err, 0.0), 0.0)
        ax.bar(x + (j - (len(labels) - 1) / 2) * width, means_a, width, yerr=err,
               capsize=2, label=label)
    ax.set_yscale("log")
    ax.set_xticks(x, [t.name for t in league.tasks], rotation=12)
    ax.set_ylabel("mean criterion (95 % interval)")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8, ncols=2)
    fig.suptitle("League: the criterion per task (lower is better; a failed run costs "
                 f"{FAILURE_COST:g})")
    with atomic_path(path, suffix=path.suffix) as tmp:  # never through a link
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def write_pareto_figure(league: LeagueResult, path: Path) -> Path:
    """Accuracy A against effort E per task, one point per entrant, the front joined."""
    plt = _pyplot()
    rows_n, cols_n = _grid(len(league.tasks))
    fig, axes = plt.subplots(rows_n, cols_n, figsize=(5 * cols_n, 4 * rows_n),
                             constrained_layout=True, squeeze=False)
    for ax, task in zip(axes.flat, league.tasks, strict=False):
        pts = []
        for row in task.table:
            a, e = row["stats"]["accuracy"]["mean"], row["stats"]["effort"]["mean"]
            if a is None or e is None:
                continue
            on = row.get("pareto", False)
            ax.scatter([e], [a], marker="o" if on else "x", s=40 if on else 30)
            ax.annotate(row["controller"], (e, a), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
            if on:
                pts.append((e, a))
        if pts:
            pts.sort()
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "k--", lw=0.8, alpha=0.6)
        ax.set_xscale("symlog", linthresh=1e-3)
        ax.set_yscale("log")
        ax.set_xlabel("effort E (thrust ranges swept / s)")
        ax.set_ylabel("accuracy A (e_f / eta_inf)")
        ax.set_title(task.name, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(league.tasks):]:
        ax.set_visible(False)
    fig.suptitle("Accuracy against effort (lower-left is better; o: Pareto front)")
    with atomic_path(path, suffix=path.suffix) as tmp:  # never through a link
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def write_tuning_figure(league: LeagueResult, path: Path) -> Path | None:
    """Best criterion so far against trial, per task and tuned entrant."""
    tuned = [t for t in league.tasks if any(e.tuned for e in t.entrants)]
    if not tuned:
        return None
    plt = _pyplot()
    rows_n, cols_n = _grid(len(tuned))
    fig, axes = plt.subplots(rows_n, cols_n, figsize=(5 * cols_n, 3.6 * rows_n),
                             constrained_layout=True, squeeze=False)
    for ax, task in zip(axes.flat, tuned, strict=False):
        for e in task.entrants:
            if e.tuned:
                h = e.tuning["history"]
                ax.plot(np.arange(1, len(h) + 1), h, label=e.label, lw=1.2)
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.set_ylabel("best criterion so far")
        ax.set_title(task.name, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(tuned):]:
        ax.set_visible(False)
    fig.suptitle("Tuning budget: best criterion on the tuning seeds against trials")
    with atomic_path(path, suffix=path.suffix) as tmp:  # never through a link
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def write_outputs(league: LeagueResult, out: Path, figure: bool = True) -> list[Path]:
    """Write league.json, league.md, league.csv (and the figures) into ``out``."""
    paths = [
        atomic_write(out / "league.json", json.dumps(league_dict(league), indent=2,
                                                    allow_nan=False, ensure_ascii=False) + "\n"),
        atomic_write(out / "league.md", markdown_report(league)),
        atomic_write(out / "league.csv", csv_table(league)),
    ]
    if figure and league.tasks:
        paths.append(write_figure(league, out / "league.png"))
        paths.append(write_pareto_figure(league, out / "league_pareto.png"))
        tuning = write_tuning_figure(league, out / "league_tuning.png")
        if tuning is not None:
            paths.append(tuning)
    return paths
