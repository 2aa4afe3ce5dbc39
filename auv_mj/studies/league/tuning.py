"""The league's tuning step: every entrant with a search space tuned on the same budget."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from auv_mj import limits
from auv_mj.outputs.atomic import atomic_write
from auv_mj.run.metrics import to_jsonable
from auv_mj.scenario.search_space import parse_space
from auv_mj.studies import sweep
from auv_mj.studies.league.protocol import TUNE_BATCH, TUNING_FORMAT, Entrant, Protocol, TaskResult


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
        # a regular file within the scenario bound: never a FIFO, a device or a huge file
        record = (json.loads(limits.read_limited_text(path))
                  if path.is_file() and not path.is_symlink() else None)
    except (OSError, ValueError, RecursionError):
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
        dims = tune.bind_scales(task.path, base, e.index, parse_space(e.space or []))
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
            atomic_write(path, json.dumps(record, indent=2, allow_nan=False) + "\n")
        records[e.label] = {**record, "cached": False}
    return records


def twin_entrants(task: TaskResult, base: Sequence[str]) -> dict[str, Entrant]:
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
