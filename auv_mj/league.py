"""The league: every controller on every task of a directory of scenarios, over seeds.

``auv-mj league scenarios/league --seeds 0:5`` runs each ``*.yaml`` task file of the
directory (sorted by file name) with every controller entry it lists, over the seeds,
through the sweep machinery (:func:`auv_mj.sweep.run_sweep`: same seeds, same noise
realisations for every controller), and writes:

* ``league.md``: one table per task (per controller, over the seeds: mean ± std of the
  final error e_f and the IAE of positions and angles, control energy, saturation fraction;
  share of runs inside every envelope; status), each failure with its reason and the run's
  notes, then the overall ranking;
* ``league.csv``: one row per (task, controller) with every figure at full precision;
* ``league.json``: every run's summary entry and the tables;
* ``league.png``: final errors per task and controller (unless ``--no-figure``).

The three text outputs are rewritten after every task (the tasks done so far), so an
interrupted league keeps what it finished; the figure is drawn at the end.

Per run, ``e_f pos`` is the largest e_f of x, y, z (m) and ``e_f ang`` that of phi, theta,
psi (rad); ``IAE pos``/``IAE ang`` sum the three IAEs (m s, rad s). A DOF the vehicle's
thrusters cannot produce (its ``saturation_fraction`` is ``None``: the standard BlueROV2's
pitch) is left out of these figures: no controller commands it, so ranking it would rank
the hull's passive swing. Statistics are over the
runs that finished ``ok`` (a diverged run's errors over its shortened life would flatter
it); the status column counts the others. A task whose run cannot depend on the seed (no
random element: see :func:`seed_dependent`) runs once, with ``n = 1`` in its table, unless
``--all-seeds``.

Ranking (per task, then overall): a controller's task rank is the mean of its ranks by
mean ``e_f pos`` and by mean ``e_f ang`` among the controllers of the task (1 = best); a
controller with any run not ``ok`` on the task takes the last rank there. The overall
table orders controllers by the mean of their task ranks (ties: lower mean energy first)
and counts the tasks on which every run was ``ok`` and inside every envelope.
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auv_mj import sweep
from auv_mj.backends import make_backend
from auv_mj.metrics import to_jsonable
from auv_mj.report import new_file_mode
from auv_mj.results import ACTUATOR_NAMES, DOF_NAMES
from auv_mj.scenario import Scenario, ScenarioError, load_scenario
from controllers.base import ControllerParameterError, make_controller

POSITIONS, ANGLES = ("x", "y", "z"), ("phi", "theta", "psi")
#: The saturation_fraction key of each DOF (auv_mj.metrics' actuator names).
_ACTUATOR_OF = dict(zip(DOF_NAMES, ACTUATOR_NAMES, strict=True))
#: Per-run scalars of the tables: key -> (column header, unit).
COLUMNS: dict[str, tuple[str, str]] = {
    "e_f_pos": ("e_f pos", "m"),
    "e_f_ang": ("e_f ang", "rad"),
    "iae_pos": ("IAE pos", "m s"),
    "iae_ang": ("IAE ang", "rad s"),
    "energy": ("energy ∫‖u‖²dt", "N² s"),
    "saturation": ("saturated", "% of steps"),
}
#: Scenario sections whose content is known not to draw random numbers (except sensor
#: noise, checked separately); anything else makes a task seed-dependent.
_DETERMINISTIC_SECTIONS = frozenset({
    "name", "description", "vehicle", "simulation", "initial", "reference", "disturbances",
    "sensors", "performance", "controllers",
})
_DETERMINISTIC_DISTURBANCES = frozenset({"kinematic", "dynamic"})
_DETERMINISTIC_CURRENT_PARTS = frozenset({"constant", "profile"})


@dataclass
class TaskResult:
    """One task: its file, the seeds it ran and every run's summary entry."""

    path: Path
    name: str
    description: str
    seeds: list[int]
    seed_dependent: bool
    labels: list[str]
    controller_names: list[str]
    runs: list[dict[str, Any]] = field(default_factory=list)
    table: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class LeagueResult:
    """Every task's result and the overall ranking."""

    directory: Path
    seeds: list[int]
    tasks: list[TaskResult]
    ranking: list[dict[str, Any]] = field(default_factory=list)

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

    The random elements of a run are the sensor noise, a Gauss-Markov current and waves'
    phases: a scenario without them (a constant current included) gives the same run for
    every seed. To stay safe as the scenario schema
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


def plan_tasks(directory: str | Path, seeds: Sequence[int], base_overrides: Sequence[str] = (),
               controllers: Sequence[str] | None = None,
               all_seeds: bool = False) -> list[tuple[TaskResult, list[int]]]:
    """Load, select and validate every task before anything runs.

    Returns ``(TaskResult without runs, controller indices)`` per task. Raises
    :class:`ScenarioError` on any bad task file, override or controller entry, or when
    ``controllers`` names a label that no task has (key ``--controllers``).
    """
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
        planned.append((TaskResult(
            path=path, name=str(sc.name), description=sc.description, seeds=task_seeds,
            seed_dependent=dependent, labels=[sc.controllers[i].label for i in indices],
            controller_names=[sc.controllers[i].name for i in indices]), indices))
    return planned


def run_league(directory: str | Path, seeds: Sequence[int], *,
               base_overrides: Sequence[str] = (), controllers: Sequence[str] | None = None,
               jobs: int = 1, all_seeds: bool = False,
               on_result: Callable[[dict[str, Any]], None] | None = None,
               planned: list[tuple[TaskResult, list[int]]] | None = None,
               on_task: Callable[[LeagueResult], None] | None = None) -> LeagueResult:
    """Run every task and build the tables.

    ``planned`` is the output of :func:`plan_tasks` for the same arguments (it validates
    everything); when omitted it is computed here. ``on_task(partial league)`` is called
    after each task with the tasks done so far (the CLI writes the outputs then, so a long
    league interrupted late keeps its finished tasks).
    """
    if planned is None:
        planned = plan_tasks(directory, seeds, base_overrides, controllers, all_seeds)
    league = LeagueResult(Path(directory), list(seeds), [])
    for task, indices in planned:
        if indices:
            points = sweep.expand_points(task.seeds, [])
            run_jobs = sweep.plan_runs(task.path, base_overrides, points, indices)
            backend = make_backend("process", jobs)
            try:
                result = sweep.run_sweep(
                    run_jobs, backend,
                    on_result=None if on_result is None else (lambda e, _cached: on_result(e)))
            finally:
                backend.close()
            task.runs = result.runs
        task.table = task_table(task.runs, task.labels, task.controller_names)
        league.tasks.append(task)
        league.ranking = overall_ranking(league.tasks)
        if on_task is not None:
            on_task(league)
    return league


# ----------------------------------------------------------------------------- statistics

def actuated_dofs(entry: Mapping[str, Any], dofs: Sequence[str]) -> list[str]:
    """``dofs`` without those the run's thrusters cannot produce (``saturation_fraction``
    of the DOF ``None`` while the run has one: the standard BlueROV2's pitch); all of them
    when that leaves none or the run has no saturation figures."""
    sat = entry.get("saturation_fraction") or {}
    if sat.get("any") is None:
        return list(dofs)
    kept = [d for d in dofs if not (_ACTUATOR_OF[d] in sat and sat[_ACTUATOR_OF[d]] is None)]
    return kept or list(dofs)


def run_scalars(entry: Mapping[str, Any]) -> dict[str, float | None]:
    """The per-run figures of the tables (see the module docstring); ``None`` if missing."""
    metrics = entry.get("metrics") or {}

    def agg(dofs: Sequence[str], key: str, how: Callable[[list[float]], float]) -> float | None:
        values = [metrics.get(d, {}).get(key) for d in actuated_dofs(entry, dofs)]
        if any(v is None or not math.isfinite(v) for v in values):
            return None
        return float(how(values))

    sat = (entry.get("saturation_fraction") or {}).get("any")
    return {
        "e_f_pos": agg(POSITIONS, "e_f", max),
        "e_f_ang": agg(ANGLES, "e_f", max),
        "iae_pos": agg(POSITIONS, "iae", sum),
        "iae_ang": agg(ANGLES, "iae", sum),
        "energy": entry.get("control_energy"),
        "saturation": None if sat is None else 100.0 * sat,
    }


def _mean_std(values: Sequence[float | None]) -> dict[str, float | int | None]:
    finite = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if finite.size == 0:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(finite.mean()), "std": float(finite.std()), "n": int(finite.size)}


def _inside(entry: Mapping[str, Any]) -> bool:
    metrics = entry.get("metrics") or {}
    return bool(metrics) and all(m.get("envelope_inside") for m in metrics.values())


def task_table(runs: Sequence[Mapping[str, Any]], labels: Sequence[str],
               names: Sequence[str]) -> list[dict[str, Any]]:
    """One row per controller label: counts, mean/std of :func:`run_scalars` over ok runs,
    the share inside every envelope, the failures (seed, status, reason, notes), and the
    task rank."""
    rows = []
    for label, name in zip(labels, names, strict=True):
        rs = [r for r in runs if r["controller"] == label]
        ok = [r for r in rs if r["status"] == "ok"]
        scalars = [run_scalars(r) for r in ok]
        stats = {key: _mean_std([s[key] for s in scalars]) for key in COLUMNS}
        failures = [{"seed": r.get("seed"), "status": r["status"], "reason": r.get("reason"),
                     "notes": list(r.get("notes") or [])}
                    for r in rs if r["status"] != "ok" or not _inside(r)]
        rows.append({
            "controller": label, "controller_name": name, "runs": len(rs), "ok": len(ok),
            "inside_fraction": (sum(_inside(r) for r in rs) / len(rs)) if rs else None,
            "stats": stats, "failures": failures,
        })
    _rank(rows)
    return rows


def _rank(rows: list[dict[str, Any]]) -> None:
    """Task rank: mean of the ranks by e_f pos and e_f ang; any non-ok run ranks last."""
    n = len(rows)
    for row in rows:
        row["rank"] = None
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


def overall_ranking(tasks: Sequence[TaskResult]) -> list[dict[str, Any]]:
    """Controllers ordered by their mean task rank (ties: lower mean energy)."""
    by_label: dict[str, dict[str, Any]] = {}
    for task in tasks:
        for row in task.table:
            agg = by_label.setdefault(row["controller"], {
                "controller": row["controller"], "controller_name": row["controller_name"],
                "ranks": [], "energies": [], "tasks": 0, "tasks_ok": 0, "tasks_inside": 0,
                "wins": 0})
            agg["tasks"] += 1
            agg["ranks"].append(row["rank"])
            all_ok = row["runs"] > 0 and row["ok"] == row["runs"]
            agg["tasks_ok"] += all_ok
            agg["tasks_inside"] += all_ok and row["inside_fraction"] == 1.0
            agg["wins"] += row["rank"] == min(r["rank"] for r in task.table)
            e = row["stats"]["energy"]["mean"]
            if e is not None:
                agg["energies"].append(e)
    out = []
    for agg in by_label.values():
        out.append({
            "controller": agg["controller"], "controller_name": agg["controller_name"],
            "mean_rank": float(np.mean(agg["ranks"])), "tasks": agg["tasks"],
            "tasks_ok": agg["tasks_ok"], "tasks_inside": agg["tasks_inside"],
            "wins": agg["wins"],
            "mean_energy": float(np.mean(agg["energies"])) if agg["energies"] else None,
        })
    out.sort(key=lambda r: (r["mean_rank"], math.inf if r["mean_energy"] is None
                            else r["mean_energy"]))
    for i, r in enumerate(out):
        r["place"] = i + 1
    return out


# ----------------------------------------------------------------------------- outputs

def _cell(stat: Mapping[str, Any]) -> str:
    if stat["mean"] is None:
        return "—"
    if stat["n"] <= 1:
        return f"{stat['mean']:.3g}"
    return f"{stat['mean']:.3g} ± {stat['std']:.2g}"


def _status(row: Mapping[str, Any]) -> str:
    if row["runs"] == 0:
        return "—"
    if row["ok"] == row["runs"]:
        return f"ok {row['ok']}/{row['runs']}"
    return f"ok {row['ok']}/{row['runs']}, {row['runs'] - row['ok']} not ok"


def markdown_report(league: LeagueResult) -> str:
    """The league as Markdown: the overall ranking, then one table per task."""
    seeds = ", ".join(map(str, league.seeds))
    lines = [f"# League of `{league.directory.name}`: {len(league.tasks)} tasks, seeds {seeds}",
             "", "## Overall ranking", "",
             "Mean of the per-task ranks (each the mean of the ranks by e_f pos and e_f ang; "
             "a task with a run not ok ranks last).", "",
             "| place | controller | mean rank | tasks won | tasks all ok | tasks inside "
             "every envelope | mean energy |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in league.ranking:
        energy = "—" if r["mean_energy"] is None else f"{r['mean_energy']:.4g}"
        lines.append(f"| {r['place']} | {r['controller']} | {r['mean_rank']:.2f} | {r['wins']} "
                     f"| {r['tasks_ok']}/{r['tasks']} | {r['tasks_inside']}/{r['tasks']} "
                     f"| {energy} |")
    for task in league.tasks:
        n = len(task.seeds)
        seeds_note = (f"seeds {', '.join(map(str, task.seeds))}" if task.seed_dependent
                      or n > 1 else f"seed {task.seeds[0]} only: the task has no random "
                      "element, every seed gives the same run")
        lines += ["", f"## Task `{task.name}` ({task.path.name})", "",
                  f"{task.description} — {seeds_note}.", ""]
        header = ["controller", "status", *(f"{h} ({u})" for h, u in COLUMNS.values()),
                  "inside every envelope", "task rank"]
        lines.append("| " + " | ".join(header) + " |")
        lines.append("| " + " | ".join("---" for _ in header) + " |")
        for row in task.table:
            inside = "—" if row["inside_fraction"] is None else \
                f"{100 * row['inside_fraction']:.3g} %"
            cells = [row["controller"], _status(row),
                     *(_cell(row["stats"][k]) for k in COLUMNS), inside, f"{row['rank']:.2g}"]
            lines.append("| " + " | ".join(cells) + " |")
        notes = []
        for row in task.table:
            for f in row["failures"]:
                what = f["status"] + (f" ({f['reason']})" if f["reason"] else "")
                detail = "; ".join(f["notes"]) if f["notes"] else ""
                notes.append(f"- {row['controller']}, seed {f['seed']}: {what}"
                             + (f"; {detail}" if detail else ""))
        if notes:
            lines += ["", "Failures and envelope exits:", "", *notes]
    return "\n".join(lines) + "\n"


def csv_table(league: LeagueResult) -> str:
    """One row per (task, controller): counts, mean and std of every column, ranks."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    stat_cols = [f"{k}_{s}" for k in COLUMNS for s in ("mean", "std")]
    w.writerow(["task", "file", "controller", "controller_name", "runs", "ok",
                "inside_fraction", *stat_cols, "task_rank", "overall_place"])
    place = {r["controller"]: r["place"] for r in league.ranking}
    for task in league.tasks:
        for row in task.table:
            cells = []
            for k in COLUMNS:
                for s in ("mean", "std"):
                    v = row["stats"][k][s]
                    cells.append("" if v is None else repr(v))
            w.writerow([task.name, task.path.name, row["controller"], row["controller_name"],
                        row["runs"], row["ok"],
                        "" if row["inside_fraction"] is None else repr(row["inside_fraction"]),
                        *cells, repr(row["rank"]), place.get(row["controller"], "")])
    return buf.getvalue()


def league_dict(league: LeagueResult) -> dict[str, Any]:
    """Everything as plain JSON values."""
    return to_jsonable({
        "directory": str(league.directory), "seeds": league.seeds,
        "tasks": [{"name": t.name, "file": t.path.name, "description": t.description,
                   "seeds": t.seeds, "seed_dependent": t.seed_dependent,
                   "table": t.table, "runs": t.runs} for t in league.tasks],
        "ranking": league.ranking,
    })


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


def write_figure(league: LeagueResult, path: Path) -> Path:
    """Bar charts of mean e_f pos and e_f ang per task and controller (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [r["controller"] for r in league.ranking]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    width = 0.8 / max(1, len(labels))
    x = np.arange(len(league.tasks))
    for ax, key, unit in ((axes[0], "e_f_pos", "m"), (axes[1], "e_f_ang", "rad")):
        for j, label in enumerate(labels):
            vals = []
            for task in league.tasks:
                row = next((r for r in task.table if r["controller"] == label), None)
                m = row["stats"][key]["mean"] if row and row["ok"] == row["runs"] else None
                vals.append(np.nan if m is None else m)
            ax.bar(x + (j - (len(labels) - 1) / 2) * width, vals, width, label=label)
        ax.set_yscale("log")
        ax.set_xticks(x, [t.name for t in league.tasks], rotation=15)
        ax.set_ylabel(f"mean {COLUMNS[key][0]} ({unit})")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    axes[0].legend(fontsize=8, ncols=2)
    fig.suptitle("League: final accuracy e_f (max |e| over the last 5 s); missing bar = "
                 "a run not ok")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_outputs(league: LeagueResult, out: Path, figure: bool = True) -> list[Path]:
    """Write league.json, league.md, league.csv (and league.png) into ``out``."""
    paths = [
        _write_text(out / "league.json", json.dumps(league_dict(league), indent=2,
                                                    allow_nan=False, ensure_ascii=False) + "\n"),
        _write_text(out / "league.md", markdown_report(league)),
        _write_text(out / "league.csv", csv_table(league)),
    ]
    if figure and league.tasks:
        paths.append(write_figure(league, out / "league.png"))
    return paths


# ----------------------------------------------------------------------------- CLI

def add_parser(sub: Any) -> None:
    """Add the ``league`` subcommand to the ``auv-mj`` parser's subparsers."""
    p = sub.add_parser("league", help="every controller on every task of a directory, over seeds")
    p.add_argument("directory", type=Path, help="directory of task scenario files")
    p.add_argument("--seeds", default="0:5",
                   help="seeds: START:STOP (stop excluded), N or N,M,... (default 0:5)")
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
    p.add_argument("--no-figure", action="store_true", help="do not write league.png")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default: runs/league-<time>)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def command(args: Any) -> int:
    """Run ``auv-mj league``; returns the exit status (0 ok, 1 a run not ok; bad input
    raises :class:`ScenarioError` before anything is written)."""
    directory = Path(args.directory)
    try:
        seeds = sweep.parse_seeds(args.seeds)
    except ValueError as exc:
        raise sweep.scenario_error(directory, "--seeds", exc) from None
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    if jobs < 1:
        raise ScenarioError(directory, "--jobs", f"expected a positive count, got {jobs}")
    base = list(args.overrides)
    if args.duration is not None:
        base.append(f"simulation.duration={args.duration!r}")
    wanted = [w.strip() for w in args.controllers.split(",") if w.strip()] \
        if args.controllers else None
    planned = plan_tasks(directory, seeds, base, wanted, args.all_seeds)  # bad input first
    out = args.out or Path("runs") / f"league-{_dt.datetime.now():%Y%m%d-%H%M%S}"
    if out.exists() and not out.is_dir():
        raise ScenarioError(directory, "--out", f"expected a directory, but {out} is a file")
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))

    def done(entry: dict) -> None:
        say(f"  {entry['controller']} seed {entry['seed']}: {entry['status']}"
            + (f" ({entry['reason']})" if entry.get("reason") else ""))

    total = len(planned)

    def task_done(partial: LeagueResult) -> None:
        out.mkdir(parents=True, exist_ok=True)
        final = len(partial.tasks) == total
        write_outputs(partial, out, figure=final and not args.no_figure)
        say(f"task {len(partial.tasks)}/{total} done: {partial.tasks[-1].name}")

    league = run_league(directory, seeds, base_overrides=base, controllers=wanted, jobs=jobs,
                        all_seeds=args.all_seeds, on_result=done, planned=planned,
                        on_task=task_done)
    out.mkdir(parents=True, exist_ok=True)
    if not league.tasks:
        write_outputs(league, out, figure=False)
    say(markdown_report(league))
    say(f"outputs in {out}")
    return 1 if league.any_diverged else 0
