"""Many runs of one scenario: seeds × a grid of overrides × controllers, and their statistics.

A sweep point is one (seed, grid values) combination; every controller entry of the
scenario runs at every point, so controllers are always compared on the same noise
realisations and disturbances. A run is a pure function of its :class:`RunJob` (resolved
scenario with its one controller entry, seed, overrides): it executes on any backend of
:mod:`auv_mj.studies.backends` (``spawn`` processes, so no MuJoCo or Rerun state is inherited, or
Ray) with the same result, bit for bit.

Every finished run is stored as it arrives in a :class:`RunCache` (one JSON per run, named
by :func:`run_key`), so an interrupted sweep resumes where it stopped. A run whose worker
raised, died or timed out is an entry with status ``failed`` and the reason.

Results: one entry per run (the summary entry of :func:`auv_mj.run.metrics.run_metrics` plus
``point``, ``seed`` and ``overrides``), and per controller statistics over the points of
each metric (mean, std, min, max), the share of runs ``ok``, the number failed and the
share inside every envelope.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import itertools
import json
import math
import pickle
import re
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from auv_mj import bundled, limits
from auv_mj.outputs.atomic import atomic_path
from auv_mj.outputs.report import write_summary
from auv_mj.run.assembly import check_run_memory, prepare, vehicle_overrides
from auv_mj.run.metrics import dof_metrics, run_metrics, to_jsonable
from auv_mj.run.results import DOF_NAMES
from auv_mj.run.task import performance_spec, reference_table
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import apply_overrides, load_scenario, scenario_data, scenario_from_dict
from auv_mj.scenario.schema import Scenario

#: Per-DOF metrics summarised over a sweep.
SWEPT_METRICS = ("e_f", "rms", "rms_paper", "iae", "overshoot", "settling_time")
#: Status of a run that produced no result (its worker raised, died or timed out).
FAILED = "failed"
#: Entry keys that differ between two executions of the same run (kept in the cache only).
VOLATILE_KEYS = ("wall_time_s", "steps_per_second", "realtime_factor")
#: Version of a run's identity; bump it when a change makes old cached results wrong.
RUN_FORMAT = 1
#: Compiled vehicles a worker process keeps (the most recently used), by model file and
#: overrides: every run of a sweep point set usually shares one.
WORKER_VEHICLES = 8

_worker_vehicles: OrderedDict[tuple[Any, ...], dict[bool, Any]] = OrderedDict()


@dataclass(frozen=True)
class SweepPoint:
    """One combination: a seed and the ``dotted.key=value`` overrides of the grid."""

    index: int
    seed: int
    overrides: tuple[str, ...] = ()


@dataclass(frozen=True)
class RunJob:
    """One controller entry at one point, self-contained so that it can run anywhere.

    ``scenario`` is the resolved mapping (file, base overrides, the point's overrides and
    seed applied; ``controllers`` reduced to this entry, its label explicit; ``name`` and a
    portable ``vehicle.model`` filled in), so a worker needs neither the file nor our
    filesystem. ``key`` identifies the run in the result cache (:func:`run_key`).
    """

    key: str
    source: str
    scenario: dict[str, Any]
    label: str
    point: SweepPoint
    keep_arrays: bool = False


@dataclass
class SweepResult:
    """Every run's summary entry and the per-controller statistics."""

    scenario: str
    runs: list[dict[str, Any]] = field(default_factory=list)
    executed: int = 0
    """How many runs were executed (the others came from the cache)."""

    @property
    def any_diverged(self) -> bool:
        return any(r["status"] != "ok" for r in self.runs)


def __getattr__(name: str) -> Any:
    """``simulate``, imported on first use: the driver of a sweep never steps a run."""
    if name == "simulate":
        from auv_mj.run.loop import simulate

        globals()[name] = simulate
        return simulate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
        check_run_count(hi - lo, "seeds")  # before building the list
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
            values = limits.load_yaml(raw) if sep else None
        except yaml.YAMLError:
            values = None
        if not key or not isinstance(values, list) or not values:
            raise ValueError(f"expected KEY=[V1, V2, ...] (a YAML list), got {item!r}")
        if key == "simulation.seed":
            raise ValueError("sweep seeds with --seeds, not --grid simulation.seed")
        if key in (k for k, _ in out):
            raise ValueError(f"expected each key once, got {key!r} twice (join the lists)")
        out.append((key, values))
    return out


def check_run_count(n: int, what: str = "runs") -> None:
    """Refuse more than :data:`auv_mj.limits.MAX_SWEEP_RUNS` (an exact integer count)."""
    if n > limits.MAX_SWEEP_RUNS:
        raise ValueError(f"expected at most {limits.MAX_SWEEP_RUNS:,} {what} in a sweep, "
                         f"got {n:,}")


def _yaml_value(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=10_000).strip().removesuffix(
        "\n...").strip()


def expand_points(seeds: Sequence[int], grid: Sequence[tuple[str, list[Any]]]) -> list[SweepPoint]:
    """The cartesian product of the grid's values, for every seed (grid order, seeds last)."""
    keys = [k for k, _ in grid]
    check_run_count(len(seeds) * math.prod(len(values) for _, values in grid), "points")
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
                 controller_indices: Sequence[int], jobs: int = 1) -> None:
    """Validate and prepare every (point, controller) before anything runs or is written.

    ``base`` is known to be valid, so a malformed override here comes from the grid (key
    ``--grid``); ``jobs`` runs at once must fit in memory. Without ``randomize`` the seed
    changes no value, so each distinct set of overrides is checked once; with it every
    point is.
    """
    seen: set[tuple[str, ...]] = set()
    randomized: set[tuple[str, ...]] = set()  # override sets whose scenario draws per seed
    for point in points:
        first = point.overrides not in seen
        if not first and point.overrides not in randomized:
            continue  # no randomize: the seed changes no value, hence not the validity
        seen.add(point.overrides)
        try:
            sc = point_scenario(path, base, point)
        except ScenarioError as exc:
            if exc.key != "--set":
                raise
            raise ScenarioError(exc.file, "--grid", exc.expected) from None
        if first and sc.randomize is not None:
            randomized.add(point.overrides)
        check_run_memory(sc, processes=max(1, jobs))  # a drawn duration or dt changes it
        tables = reference_table(sc)
        # At a later seed of a randomized scenario every controller is prepared again (the
        # drawn pose, envelope or params can fail one controller's checks and not
        # another's), but the drawn vehicle is compiled once for all of them (compiling is
        # about half of prepare()'s 0.1-1 s per controller).
        vehicles: dict[bool, Any] | None = None if first else {}
        for i in controller_indices:
            prepare(sc, sc.controllers[i], i, tables, reference_markers=False, vehicles=vehicles)


def portable_data(path: str | Path, base: Sequence[str]) -> dict[str, Any]:
    """The scenario file's mapping with ``base`` applied, readable without the file.

    The name is made explicit (it defaults to the file's stem) and ``vehicle.model`` becomes
    a bundled model's name or an absolute path (a relative one means nothing elsewhere).
    """
    sc = load_scenario(path, base)
    data = scenario_data(path, base)
    data["name"] = sc.name
    vehicle = dict(data.get("vehicle") or {})
    model = sc.model_path
    vehicle["model"] = bundled.vehicle_name(model) or str(model)
    data["vehicle"] = vehicle
    return data


def run_key(scenario: Mapping[str, Any], seed: int, overrides: Sequence[str]) -> str:
    """Hash of a run: its resolved scenario (with its one controller entry), seed, overrides.

    SHA-256 of canonical JSON (sorted keys), 24 hex digits; the free-text ``description``
    is left out (it changes no result).
    """
    content = {k: v for k, v in scenario.items() if k != "description"}
    text = json.dumps({"format": RUN_FORMAT, "scenario": content, "seed": int(seed),
                       "overrides": list(overrides)}, sort_keys=True, default=str,
                      separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:24]


def plan_runs(path: str | Path, base: Sequence[str], points: Sequence[SweepPoint],
              controller_indices: Sequence[int], keep_arrays: bool = False) -> list[RunJob]:
    """Every (point, controller) as a :class:`RunJob`, points outer, controllers inner."""
    data = portable_data(path, base)
    jobs = []
    for point in points:
        pdata = apply_overrides(data, [*point.overrides, f"simulation.seed={point.seed}"], path)
        for i in controller_indices:
            entry = dict(pdata["controllers"][i])
            entry["label"] = entry.get("label") or entry.get("name")  # the default label
            scenario = {**pdata, "controllers": [entry]}
            jobs.append(RunJob(run_key(scenario, point.seed, point.overrides), str(path),
                               scenario, str(entry["label"]), point, keep_arrays))
    return jobs


def execute_run(job: RunJob) -> dict[str, Any]:
    """Run one job (in a worker): ``{"entry": summary entry, "arrays": dict or None}``.

    The entry is :func:`auv_mj.run.metrics.run_metrics`'s plus ``point``, ``seed`` and
    ``overrides``; ``arrays`` are the run's trimmed arrays when ``job.keep_arrays``.
    """
    from auv_mj.run.loop import simulate  # the loop (and Rerun, by its imports): workers only

    sc = scenario_from_dict(job.scenario, source=job.source)
    run = prepare(sc, sc.controllers[0], 0, reference_markers=False,  # nothing is drawn
                  vehicles=worker_vehicles(sc))
    result = simulate(sc, run)
    v = run.plant  # per-DOF wrench bounds (the vehicle's limits when B = I)
    entry = run_metrics(result, performance_spec(sc), v.u_min, v.u_max, gain=v.gain,
                        thrusters=v.thrusters)
    entry["point"] = job.point.index
    entry["seed"] = job.point.seed
    entry["overrides"] = list(job.point.overrides)
    if sc.randomize is not None:  # without the section the entry is unchanged, bit for bit
        entry["randomized"] = sc.randomized
    arrays = result.arrays.trimmed() if job.keep_arrays else None
    return {"entry": to_jsonable(entry), "arrays": arrays}


#: What :func:`execute_run` imports on its first call: a worker imports it before it takes
#: its first run (:func:`auv_mj.studies.backends.preload_modules`).
execute_run.worker_imports = ("auv_mj.run.loop",)  # type: ignore[attr-defined]


def worker_vehicles(sc: Scenario) -> dict[bool, Any]:
    """This process's cache of ``sc``'s compiled vehicle, for :func:`auv_mj.run.assembly.prepare`.

    Building the vehicle (parsing the MJCF, applying the overrides, serialising and
    compiling it) took 40-50 ms of a 10 s run's ~0.2 s in a worker, the same for every run
    of a sweep without vehicle overrides in its grid; :meth:`auv_mj.physics.vehicle.Vehicle.copy` of
    the compiled one is bit-identical (the runs of ``compare`` share one the same way). The
    key is the model file (path, modification time and size) and the overrides, pickled
    (exact floats: a randomised or gridded coefficient never hits another's vehicle).
    """
    path = sc.model_path
    try:
        st = path.stat()
        stamp: tuple[int, int] | None = (st.st_mtime_ns, st.st_size)
    except OSError:
        stamp = None  # Vehicle() reports the missing file
    key = (str(path), stamp, pickle.dumps(vehicle_overrides(sc), protocol=pickle.HIGHEST_PROTOCOL))
    cache = _worker_vehicles
    if key in cache:
        cache.move_to_end(key)
    else:
        cache[key] = {}
        while len(cache) > WORKER_VEHICLES:
            cache.popitem(last=False)
    return cache[key]


def failed_entry(job: RunJob, reason: str) -> dict[str, Any]:
    """The summary entry of a run that produced nothing: status ``failed``, no metrics."""
    controller = job.scenario["controllers"][0]
    none = dof_metrics(np.zeros(0), np.zeros((0, 6)), np.zeros((0, 6)), np.zeros((0, 6)))
    return {"controller": job.label, "controller_name": controller.get("name"),
            "status": FAILED, "reason": reason, "steps": 0, "wall_time_s": None,
            "time_final": None, "metrics": none, "notes": [], "point": job.point.index,
            "seed": job.point.seed, "overrides": list(job.point.overrides)}


def _code_version() -> str:
    """What wrote a cached record: the package version and :data:`RUN_FORMAT`."""
    from auv_mj import __version__

    return f"{__version__}/{RUN_FORMAT}"


class RunCache:
    """One small JSON file per finished run, ``<directory>/<key>.json``, written on arrival.

    A record holds the run's entry (with its wall time), what it ran (scenario name,
    controller, seed, overrides), when it finished and on which backend. Failed runs are
    recorded too, but :meth:`load` does not return them, so a resumed sweep retries them.
    """

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.json"

    def load(self, key: str, job: RunJob | None = None) -> dict[str, Any] | None:
        """The stored entry of a finished (not failed) run, or ``None``.

        A record counts as missing (the run is redone) unless it is a regular file within
        the scenario-file bound (a FIFO or a link to ``/dev/zero`` is never read), parses,
        and matches ``job``: the key, scenario name, controller label, seed, overrides and
        the code version that wrote it, with an entry of the same controller and seed (a
        record copied over another run's name is not that run's result).
        """
        path = self.path(key)
        try:
            if path.is_symlink():
                return None  # this cache writes no links: one planted here is not a record
            record = json.loads(limits.read_limited_text(path))
        except (OSError, ValueError, RecursionError):
            return None
        entry = record.get("entry") if isinstance(record, dict) else None
        if not isinstance(entry, dict) or entry.get("status") == FAILED:
            return None
        if not isinstance(entry.get("metrics"), dict) or not isinstance(entry.get("status"), str):
            return None
        if job is not None:
            expected = {"key": key, "scenario": job.scenario.get("name"),
                        "controller": job.label, "seed": job.point.seed,
                        "overrides": list(job.point.overrides), "code": _code_version()}
            if any(record.get(k) != v for k, v in expected.items()):
                return None
            if entry.get("controller") != job.label or entry.get("seed") != job.point.seed:
                return None
        return entry

    def store(self, job: RunJob, entry: Mapping[str, Any], backend: str) -> Path:
        """Write the record of ``job`` atomically."""
        record = {"key": job.key, "scenario": job.scenario.get("name"),
                  "controller": job.label, "seed": job.point.seed,
                  "overrides": list(job.point.overrides), "code": _code_version(),
                  "backend": backend,
                  "finished_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds"),
                  "entry": entry}
        return write_summary(self.path(job.key), record)


def sweep_entry(entry: Mapping[str, Any]) -> dict[str, Any]:
    """A run's entry as ``sweep.json`` holds it: without the (varying) wall time, so that a
    sweep's file does not depend on the backend, the workers or an interruption."""
    return {k: v for k, v in entry.items() if k not in VOLATILE_KEYS}


def stepping_paths(runs: Iterable[Mapping[str, Any]]) -> list[str]:
    """The distinct stepping paths of ``runs`` (their ``stepping``: ``"compiled"`` or
    ``"python: <reason>"``), sorted: what ``sweep.json``, ``tune.json`` and ``league.json``
    say at their top level, since the two paths agree to the last bit only where
    docs/performance.md says (a result names the path that produced it)."""
    return sorted({str(r.get("stepping") or "unknown") for r in runs if isinstance(r, Mapping)})


def run_sweep(jobs: Sequence[RunJob], backend: Any, *, cache: RunCache | None = None,
              resume: bool = False, npz_dir: Path | None = None,
              on_result: Callable[[dict[str, Any], bool], None] | None = None) -> SweepResult:
    """Run every job on ``backend`` (see :mod:`auv_mj.studies.backends`) and collect the entries.

    With ``cache`` every finished run is stored as it arrives; with ``resume`` too, runs
    already in the cache are not run again. ``on_result(entry, from_cache)`` is called for
    each. Entries come back in job order, whatever the completion order, each as
    :func:`sweep_entry` gives it. A ``KeyboardInterrupt`` propagates after the workers are
    stopped; what finished before it is in the cache.
    """
    entries: list[dict[str, Any] | None] = [None] * len(jobs)
    todo = []
    for n, job in enumerate(jobs):
        cached = cache.load(job.key, job) if (cache is not None and resume) else None
        if cached is not None:
            entries[n] = cached
            if on_result:
                on_result(cached, True)
        else:
            todo.append(n)
    name = str(jobs[0].scenario.get("name")) if jobs else ""
    executed = 0
    try:
        for k, result, failure in backend.run(execute_run, [jobs[n] for n in todo]):
            job = jobs[todo[k]]
            if failure is None:
                entry = result["entry"]
                if npz_dir is not None and result["arrays"] is not None:
                    _save_arrays(npz_dir / f"{job.label}-p{job.point.index:04d}.npz",
                                 result["arrays"])
            else:
                entry = failed_entry(job, failure)
            if cache is not None:
                cache.store(job, entry, backend.name)
            entries[todo[k]] = entry
            executed += 1
            if on_result:
                on_result(entry, False)
    except KeyboardInterrupt:
        # what finished is kept: the caller writes it, marked "interrupted"
        raise SweepInterrupted(SweepResult(
            scenario=name, runs=[sweep_entry(e) for e in entries if e is not None],
            executed=executed), [jobs[n] for n in range(len(jobs)) if entries[n] is None]
        ) from None
    return SweepResult(scenario=name, runs=[sweep_entry(e) for e in entries if e is not None],
                       executed=len(todo))


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM during :func:`run_sweep`: ``result`` holds the runs finished (in
    job order), ``not_done`` the jobs that were not."""

    def __init__(self, result: SweepResult, not_done: Sequence[RunJob]) -> None:
        super().__init__()
        self.result = result
        self.not_done = list(not_done)


def _save_arrays(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    with atomic_path(path, suffix=".npz") as tmp:  # np.savez appends .npz to other names
        np.savez(tmp, **arrays)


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
            "failed_runs": sum(r["status"] == FAILED for r in rs),
            "inside_envelope_fraction": sum(inside) / len(rs),
            "metrics": {
                dof: {key: _stats([r["metrics"][dof].get(key) for r in rs])
                      for key in SWEPT_METRICS}
                for dof in DOF_NAMES
            },
        }
    return out


def markdown_summary(scenario: str, points: Sequence[SweepPoint], stats: Mapping[str, Any],
                     runs: Sequence[Mapping[str, Any]] | None = None) -> str:
    """A Markdown report: e_f mean ± std [min, max] per controller and DOF, run shares, and
    the failed ones among ``runs`` with their reasons."""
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
    failed = [r for r in runs if r["status"] == FAILED] if runs else []
    if failed:
        lines += ["", f"## Failed runs ({len(failed)})", ""]
        lines += [f"- {r['controller']}, seed {r['seed']}"
                  + (f", {'; '.join(r['overrides'])}" if r["overrides"] else "")
                  + f": {r['reason']}" for r in failed]
    return "\n".join(lines) + "\n"


def scenario_error(path: str | Path, key: str, exc: ValueError) -> ScenarioError:
    """A :class:`ScenarioError` for a bad sweep flag."""
    return ScenarioError(path, key, str(exc))
