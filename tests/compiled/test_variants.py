"""The entries compiled per combination (auv_mj.compiled.variants): copies of the generic
kernels' code whose globals keep only the terms and the law a run uses, and that give the
generic kernels' rows bit for bit."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from auv_mj.compiled import loop as L
from auv_mj.compiled import plant as P
from auv_mj.compiled import stepper, variants
from controllers import compiled as C
from controllers.jit import Deferred, enabled

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(not enabled(), reason="compilation is off")


@pytest.mark.parametrize("vehicle_terms, moving_water", [(False, False), (True, False), (False, True)])
def test_a_plant_combination_is_the_generic_code_with_its_terms_switched(vehicle_terms, moving_water):
    e = variants.plant_entries(vehicle_terms, moving_water)
    assert e.key == (vehicle_terms, moving_water)
    for name in ("plant_begin_step", "plant_end_step", "plant_step", "loop_step"):
        copy = getattr(e, name)
        generic = getattr(P, name, None) or getattr(L, name)
        assert isinstance(copy, Deferred) and copy is not generic
        assert copy.py_func.__code__ is generic.py_func.__code__  # the same source and code
        g = copy.py_func.__globals__
        assert g["VEHICLE_TERMS"] is vehicle_terms and g["MOVING_WATER"] is moving_water
        suffix = copy.__qualname__.split("__", 1)[1]
        assert copy.__qualname__ == f"{name}__{suffix}"  # its own entry in numba's cache
    # the callees of a copy are the copies of the same combination
    g = e.loop_step.py_func.__globals__
    for name in ("apply_command", "loop_end_record", "step1", "loop_begin_observe"):
        assert g[name].py_func.__globals__["MOVING_WATER"] is moving_water
    assert g["loop_begin_observe"].py_func.__globals__["plant_begin"] is g["plant_begin"]
    assert variants.plant_entries(vehicle_terms, moving_water) is e  # built once


def test_with_every_term_the_generic_entries_are_used():
    e = variants.plant_entries(True, True, True)
    assert (e.plant_begin_step, e.plant_step, e.loop_step) == (P.plant_begin_step, P.plant_step,
                                                               L.loop_step)
    # without navigation, a copy with its kernels dropped
    assert variants.plant_entries(True, True).loop_step is not L.loop_step


@pytest.mark.parametrize("cid", sorted(variants.LAWS))
def test_a_block_calls_its_one_law(cid):
    block = variants.block_entry(cid, False, True)
    g = block.py_func.__globals__
    assert g["STEP_ROW"] is variants.LAWS[cid][1]
    assert g["loop_step"] is variants.plant_entries(False, True).loop_step
    assert block.__qualname__ == f"law_block__{variants.LAWS[cid][0]}__water"
    assert block.options["nogil"] is True  # a recording sends the last block meanwhile
    # every law the loop knows has its block
    assert {v[1] for v in variants.LAWS.values()} == set(stepper._BUILTIN)
    assert variants.LAWS[L.CTRL_PID][1] is C.pid_step_row


def _rows(scenario: str, label: str, generic: bool, monkeypatch) -> dict:
    import sys

    sys.path.insert(0, str(REPO / "bench"))
    import bench_variants

    # The generic block's own code (every law, chosen at run time) driven from Python: each
    # step calls the generic compiled kernels (the law's row step, the generic loop_step
    # with every plant term), so the float operations are the generic kernels'. Compiling
    # loop_block itself, every law inlined, cost ~27 s of CPU of a first run for this test
    # alone (bench/bench_variants.py compares with it, bit for bit, as it measures).
    monkeypatch.setattr(bench_variants, "_generic",
                        lambda controller, vt, mw: functools.partial(L.loop_block.py_func, controller))
    return bench_variants.run_once(scenario, label, 400, generic)[1]


@pytest.mark.parametrize("scenario, label", [("quick_pid", "pid"), ("bluerov2_current", "pid")])
def test_the_blocks_give_the_generic_rows_bit_for_bit(scenario, label, monkeypatch):
    per, gen = _rows(scenario, label, False, monkeypatch), _rows(scenario, label, True, monkeypatch)
    assert len(per["q"]) == 400
    for key in per:
        assert np.array_equal(per[key], gen[key]), key
