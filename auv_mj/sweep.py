"""Many runs of one scenario: seeds × a grid of overrides × controllers, on a process pool.

A sweep point is one (seed, grid values) combination; every controller entry of the
scenario runs at every point, so controllers are always compared on the same noise
realisations and disturbances. Each run is independent and single-threaded;
the pool uses the ``spawn`` start method so that no MuJoCo or Rerun state is inherited.

Results: one entry per run (the summary entry of :func:`auv_mj.metrics.run_metrics` plus
``seed`` and ``overrides``), and per controller statistics over the points of each
metric (mean, std, min, max), the share of runs ``ok`` and the share inside every envelope.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from auv_mj.metrics import run_metrics, to_jsonable
from auv_mj.results import DOF_NAMES
from auv_mj.scenario import Scenario, ScenarioError, load_scenario
from auv_mj.simulation import prepare, simulate

#: Per-DOF metrics summarised over a sweep.
SWEPT_METRICS = ("e_f", "rms", "rms_paper", "iae", "overshoot", "settling_time")


@dataclass(frozen=True)
class SweepPoint:
    """One combination: a seed and the ``dotted.key=value`` overrides of the grid."""

    index: int
    seed: int
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class SweepJob:
    """Everything a worker process needs to run one controller at one point."""

    scenario_path: str
    base_overrides: tuple[str, ...]
    point: SweepPoint
    controller_index: int
    npz_path: str | None = None


@dataclass
class SweepResult:
    """Every run's summary entry and the per-controller statistics."""

    scenario: str
    runs: list[dict[str, Any]] = field(default_factory=list)

    @property
    def any_diverged(self) -> bool:
        return any(r["status"] != "ok" for r in self.runs)


def parse_seeds(text: str) -> list[int]:
    """``"0:10"`` (start:stop, stop excluded), ``"3"`` or ``"1,4,7"`` -> a list of seeds.

    Raises ``ValueError`` with the expected forms on anything else.
    """
    text = text.strip()
    m = re.fullmatch(r"(\d+):(\d+)", text)
    if m:
        lo, hi = int(m.group(1)), int(m.group(2))
        if hi <= lo:
            raise ValueError(f"expected start < stop in START:STOP, got {text!r}")
        return list(range(lo, hi))
    if re.fullmatch(r"\d+(\s*,\s*\d+)*", text):
        seeds = [int(s) for s in text.split(",")]
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"expected distinct seeds, got {text!r}")
        return seeds
    raise ValueError(f"expected START:STOP, N or N,M,... (non-negative integers), got {text!r}")


def parse_grid(items: Iterable[str]) -> list[tuple[str, list[Any]]]:
    """``["key=[v1, v2]", ...]`` -> ``[(key, [v1, v2]), ...]`` (values read as YAML).

    Raises ``ValueError`` naming the item when it is not ``key=[...]`` with a non-empty list.
    """
    out: list[tuple[str, list[Any]]] = []
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        try:
            values = yaml.safe_load(raw) if sep else None
        except yaml.YAMLError:
            values = None
        if not key or not isinstance(values, list) or not values:
            raise ValueError(f"expected KEY=[V1, V2, ...] (a YAML list), got {item!r}")
        if key == "simulation.seed":
            raise ValueError("sweep seeds with --seeds, not --grid simulation.seed")
        out.append((key, values))
    return out


def _yaml_value(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=10_000).strip().removesuffix(
        "\n...").strip()


def expand_points(seeds: Sequence[int], grid: Sequence[tuple[str, list[Any]]]) -> list[SweepPoint]:
    """The cartesian product of the grid's values, for every seed (grid order, seeds last)."""
    keys = [k for k, _ in grid]
    combos = itertools.product(*(values for _, values in grid)) if grid else [()]
    points = []
    for combo in combos:
        overrides = tuple(f"{k}={_yaml_value(v)}" for k, v in zip(keys, combo, strict=True))
        for seed in seeds:
            points.append(SweepPoint(len(points), int(seed), overrides))
    return points


def point_scenario(path: str | Path, base: Sequence[str], point: SweepPoint) -> Scenario:
    """The scenario of one point (raises :class:`ScenarioError` on bad input)."""
    return load_scenario(path, [*base, *point.overrides, f"simulation.seed={point.seed}"])


def check_points(path: str | Path, base: Sequence[str], points: Sequence[SweepPoint],
                 controller_indices: Sequence[int]) -> None:
    """Validate and prepare every (point, controller) before anything runs or is written."""
    seen: set[tuple[str, ...]] = set()
    for point in points:
        if point.overrides in seen:  # seeds do not change validity
            continue
        seen.add(point.overrides)
        sc = point_scenario(path, base, point)
        tables = sc.reference_table()
        for i in controller_indices:
            prepare(sc, sc.controllers[i], i, tables)


def run_job(job: SweepJob) -> dict[str, Any]:
    """Run one controller at one point (in a worker process); returns its summary entry."""
    sc = point_scenario(job.scenario_path, job.base_overrides, job.point)
    i = job.controller_index
    run = prepare(sc, sc.controllers[i], i)
    result = simulate(sc, run)
    v = run.plant  # per-DOF wrench bounds (the vehicle's limits when B = I)
    entry = run_metrics(result, sc.performance_spec(), v.u_min, v.u_max, gain=v.gain)
    entry["point"] = job.point.index
    entry["seed"] = job.point.seed
    entry["overrides"] = list(job.point.overrides)
    if job.npz_path is not None:
        np.savez(job.npz_path, **result.arrays.trimmed())
    return to_jsonable(entry)


def run_sweep(scenario_path: str | Path, base_overrides: Sequence[str],
              points: Sequence[SweepPoint], controller_indices: Sequence[int], *,
              jobs: int = 1, npz_dir: Path | None = None,
              on_result: Callable[[dict[str, Any]], None] | None = None) -> SweepResult:
    """Run every (point, controller) and collect the entries in a stable order.

    ``jobs`` > 1 uses a ``spawn`` process pool; results do not depend on it (every run is
    seeded by its point alone).
    """
    sc = load_scenario(scenario_path, base_overrides)
    labels = [sc.controllers[i].label for i in controller_indices]
    work = []
    for point in points:
        for i, label in zip(controller_indices, labels, strict=True):
            npz = None if npz_dir is None else str(npz_dir / f"{label}-p{point.index:04d}.npz")
            work.append(SweepJob(str(scenario_path), tuple(base_overrides), point, i, npz))
    entries: list[dict[str, Any]] = []
    if jobs <= 1 or len(work) <= 1:
        for job in work:
            entries.append(run_job(job))
            if on_result:
                on_result(entries[-1])
    else:
        with mp.get_context("spawn").Pool(min(jobs, len(work))) as pool:
            for entry in pool.imap(run_job, work):
                entries.append(entry)
                if on_result:
                    on_result(entry)
    return SweepResult(scenario=str(sc.name), runs=entries)


def _stats(values: list[float | None]) -> dict[str, float | int | None]:
    finite = np.array([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if finite.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    return {"mean": float(finite.mean()), "std": float(finite.std()),
            "min": float(finite.min()), "max": float(finite.max()), "n": int(finite.size)}


def aggregate(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Per controller: runs, share ok, share inside every envelope, per-DOF metric stats.

    A never-settled ``settling_time`` (None) is left out of its statistics; ``n`` counts
    the values that entered.
    """
    by_label: dict[str, list[Mapping[str, Any]]] = {}
    for r in runs:
        by_label.setdefault(r["controller"], []).append(r)
    out: dict[str, Any] = {}
    for label, rs in by_label.items():
        inside = [all(m.get("envelope_inside") for m in r["metrics"].values()) for r in rs]
        out[label] = {
            "runs": len(rs),
            "ok_fraction": sum(r["status"] == "ok" for r in rs) / len(rs),
            "inside_envelope_fraction": sum(inside) / len(rs),
            "metrics": {
                dof: {key: _stats([r["metrics"][dof].get(key) for r in rs])
                      for key in SWEPT_METRICS}
                for dof in DOF_NAMES
            },
        }
    return out


def markdown_summary(scenario: str, points: Sequence[SweepPoint], stats: Mapping[str, Any]) -> str:
    """A Markdown report: e_f mean ± std [min, max] per controller and DOF, and run shares."""
    lines = [f"# Sweep of `{scenario}`: {len(points)} points", ""]
    header = ["Tracking error", *stats]
    lines.append("## e_f (max |e| over the last 5 s): mean ± std [min, max]")
    lines.append("")
    lines.append("| " + " | ".join(header) + " |")
    lines.append("| " + " | ".join("---" for _ in header) + " |")
    for dof in DOF_NAMES:
        cells = [f"{dof}_e"]
        for label in stats:
            s = stats[label]["metrics"][dof]["e_f"]
            cells.append("—" if s["mean"] is None else
                         f"{s['mean']:.4g} ± {s['std']:.2g} [{s['min']:.4g}, {s['max']:.4g}]")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "| controller | runs | ok | inside every envelope |", "| --- | --- | --- | --- |"]
    for label, s in stats.items():
        lines.append(f"| {label} | {s['runs']} | {100 * s['ok_fraction']:.3g} % | "
                     f"{100 * s['inside_envelope_fraction']:.3g} % |")
    return "\n".join(lines) + "\n"


def scenario_error(path: str | Path, key: str, exc: ValueError) -> ScenarioError:
    """A :class:`ScenarioError` for a bad sweep flag."""
    return ScenarioError(path, key, str(exc))
