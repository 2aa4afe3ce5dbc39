"""The per-scenario rows of ``bench/bench_loop.py`` on one tiny case, so that the bench
(run by hand, not by the suite) cannot silently rot as the loop's API moves."""

from __future__ import annotations

import functools
import importlib.util
import math
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_loop.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_loop", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_loop"] = module  # dataclasses look their module up by name
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop("bench_loop", None)


def test_cases_cover_every_shipped_scenario_and_the_storm(bench):
    root = BENCH.parents[1]
    names = {c.name for c in bench.shipped_cases()}
    shipped = {p.stem for p in (root / "scenarios").glob("*.yaml")}
    shipped |= {f"league/{p.stem}" for p in (root / "scenarios/league").glob("*.yaml")}
    assert names == shipped | {"storm"}
    assert [c.name for c in bench.shipped_cases("league/1*, storm")] == [
        "league/10_paper_nominal", "storm"]
    assert bench.shipped_cases("none") == []
    (storm,) = bench.shipped_cases("storm:pid,storm:ppc*")
    assert storm.controllers == ("pid", "ppc*")


def test_scenario_row_of_a_tiny_storm(bench):
    # the storm: the case with the most parts (thrusters, every kind of water, noise)
    (case,) = bench.shipped_cases("storm:pid")
    rows = bench.measure_scenarios([case], steps=200, repeats=1)
    assert [r["controller"] for r in rows] == ["pid"]
    for row in rows:
        assert set(row) == {"case", "scenario", "overrides", "controller", "model", "steps",
                            "status", "bare_mj_step", "steps_per_second", "ratio_to_bare",
                            "compiled", "not_compiled_reason", "controller_in_block", "path"}
        assert row["case"] == "storm" and row["model"] == "bluerov2_heavy"
        assert row["scenario"] == "scenarios/bluerov2_heavy_helix.yaml"
        assert row["steps"] == 200 and row["status"] == "ok"
        assert row["steps_per_second"] > 0 and row["bare_mj_step"]["steps_per_second"] > 0
        assert math.isfinite(row["ratio_to_bare"]) and row["ratio_to_bare"] > 0
        assert row["compiled"] == (row["not_compiled_reason"] is None)
        assert isinstance(row["controller_in_block"], bool) and row["path"]


def test_bench_variants_compares_the_two_kernels_on_a_tiny_case(capsys, monkeypatch):
    path = BENCH.with_name("bench_variants.py")
    spec = importlib.util.spec_from_file_location("bench_variants", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # the generic block's code driven from Python over the generic compiled kernels (as in
    # tests/compiled/test_variants.py): compiling loop_block with every law inlined, which
    # nothing but this bench runs, cost ~30 s of CPU of a first run
    from auv_mj.compiled import loop as L

    monkeypatch.setattr(module, "_generic", lambda controller, vt, mw: functools.partial(
        L.loop_block.py_func, controller))
    module.main(["--steps", "300", "--repeats", "1", "--cases", "quick_pid:pid"])
    (line,) = capsys.readouterr().out.splitlines()
    assert line.startswith("quick_pid:pid: per combination ") and "rows bit-identical" in line
