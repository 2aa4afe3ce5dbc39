"""Fuzzing the bad-input contract: mutants of the shipped scenario files.

Property: a mutant of a shipped scenario either loads to a valid :class:`Scenario` whose
preparation (``auv-mj validate``: every controller built, reset and checked) succeeds, or
is refused with a :class:`ScenarioError` naming a dotted key; never any other exception.

Each example applies one to three mutations to a shipped file: type swaps, sign flips,
scaling by 1e±12 and 1e±300, NaN/inf as numbers and as angle strings, deleted and added
keys, list length changes, booleans. The mutant goes to the loader
(:func:`scenario_from_dict`) and, written back as YAML, to ``validate`` in-process
(:func:`auv_mj.cli.main`), which must agree with the loader.

Profiles: ``hostile-ci`` (the default) is derandomized with no example database, so CI
always runs the same examples; ``HYPOTHESIS_PROFILE=fuzz`` runs thousands of random ones
(minutes), e.g.::

    HYPOTHESIS_PROFILE=fuzz .venv/bin/python -m pytest -q tests/scenario/test_fuzz_scenarios.py

Durations are first capped at 2 s (before mutating): the preparation tabulates the
reference over the whole run, which would otherwise dominate an example (the virtual
reference vehicle is integrated step by step). ``FUZZ_EXAMPLES=N`` sets the number of
examples of the fuzz profile (default 3000).
"""

from __future__ import annotations

import copy
import math
import os
import re
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from auv_mj.cli import EXIT_BAD_INPUT, EXIT_OK, main
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import scenario_from_dict

# degenerate but accepted inputs (a tiny envelope) make controllers divide by ~0 at reset
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

REPO = Path(__file__).resolve().parents[2]
SCENARIO_DIR = REPO / "scenarios"
SHIPPED = {p.name: yaml.safe_load(p.read_text(encoding="utf-8"))
           for p in sorted(SCENARIO_DIR.glob("*.yaml"))}

settings.register_profile(
    "hostile-ci", max_examples=40, derandomize=True, database=None, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                           HealthCheck.function_scoped_fixture], print_blob=True)
settings.register_profile(
    "fuzz", max_examples=int(os.environ.get("FUZZ_EXAMPLES", "3000")), deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                           HealthCheck.function_scoped_fixture], print_blob=True)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "hostile-ci")
if PROFILE not in ("hostile-ci", "fuzz"):
    PROFILE = "hostile-ci"
DURATION_CAP = 2.0

#: A dotted key (``simulation.dt``, ``controllers.1.params.k3``) or one of the loader's
#: non-key places (the file itself, the top level, a YAML line, a malformed --set).
DOTTED_KEY = re.compile(
    r"^(<file>|<top level>|<yaml>|line \d+|--set|[A-Za-z_]\w*(\.[A-Za-z0-9_\-]+)*)$")

ODD_VALUES = ["fast", "", [1, 2, 3], [], {"a": 1}, {}, None, 7, -1, 0, 0.5, "1e-3", "45deg",
              10**30, -(10**30), 2**63, "0x10"]
NON_FINITE = [math.nan, math.inf, -math.inf, "nan", "inf", "-inf", "1e400", "1e400deg",
              "-1e999deg", "nanrad", "infdeg"]
SCALES = [1e-300, 1e-12, 1e12, 1e300]
ADDED_KEYS = ["bogus", "rate", "seed", "label", "phase", "frequency", "params", "type",
              "name", "waves", "limits", "mass_matrix", "Nh", "k3", "self", "omega", "model"]
_NUMBER_UNIT = re.compile(r"^\s*([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*(deg|rad)?\s*$")


# ----------------------------------------------------------------------------- mutations

def _paths(node: Any, here: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys and indices) in a YAML tree, the root included."""
    out = [here]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*here, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*here, i))
    return out


def _get(root: Any, path: tuple) -> Any:
    for p in path:
        root = root[p]
    return root


def _set(root: Any, path: tuple, value: Any) -> Any:
    if not path:
        return value
    _get(root, path[:-1])[path[-1]] = value
    return root


def _map_numbers(value: Any, fn) -> Any:
    """Apply ``fn`` to every number (and numeric or angle string) in ``value``."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        try:
            return fn(value)
        except OverflowError:
            return math.inf
    if isinstance(value, str) and (m := _NUMBER_UNIT.match(value)):
        return f"{fn(float(m.group(1)))!r}{m.group(2) or ''}"
    if isinstance(value, list):
        return [_map_numbers(v, fn) for v in value]
    if isinstance(value, dict):
        return {k: _map_numbers(v, fn) for k, v in value.items()}
    return value


@st.composite
def mutants(draw) -> tuple[str, dict]:
    """(shipped file name, mutated mapping)."""
    name = draw(st.sampled_from(sorted(SHIPPED)))
    data = copy.deepcopy(SHIPPED[name])
    sim = data["simulation"]
    sim["duration"] = min(float(sim["duration"]), DURATION_CAP)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(_paths(data)))
        target = _get(data, path)
        kind = draw(st.sampled_from(["type", "sign", "scale", "nonfinite", "delete", "add",
                                     "length", "bool"]))
        if kind == "type":
            data = _set(data, path, copy.deepcopy(draw(st.sampled_from(ODD_VALUES))))
        elif kind == "sign":
            data = _set(data, path, _map_numbers(target, lambda x: -x))
        elif kind == "scale":
            factor = draw(st.sampled_from(SCALES))
            data = _set(data, path, _map_numbers(target, lambda x, f=factor: x * f))
        elif kind == "nonfinite":
            data = _set(data, path, draw(st.sampled_from(NON_FINITE)))
        elif kind == "delete" and path:
            del _get(data, path[:-1])[path[-1]]
        elif kind == "add" and isinstance(target, dict):
            key = draw(st.sampled_from(ADDED_KEYS))
            target[key] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES + NON_FINITE)))
        elif kind == "length" and isinstance(target, list):
            if target and draw(st.booleans()):
                target.pop()
            else:
                target.append(copy.deepcopy(target[-1]) if target else 1.0)
        elif kind == "length":
            data = _set(data, path, [copy.deepcopy(target)] * draw(st.integers(0, 7)))
        elif kind == "bool":
            data = _set(data, path, draw(st.booleans()))
    return name, data


def _one_point(name: str, path: tuple, value: Any) -> tuple[str, dict]:
    """A shipped file with one value replaced (the issue's one-point mutants)."""
    data = copy.deepcopy(SHIPPED[name])
    data["simulation"]["duration"] = min(float(data["simulation"]["duration"]), DURATION_CAP)
    return name, _set(data, path, value)


#: Mutants that once crashed, always run first (the issue's examples).
REGRESSIONS = [
    _one_point("quick_pid.yaml", ("initial", "pose", 5), "1e400deg"),
    _one_point("paper_nominal.yaml", ("disturbances", "kinematic", "frequency"), 1.0e308),
    _one_point("paper_nominal_virtual_reference.yaml", ("reference", "initial", 5), "1e400deg"),
    _one_point("quick_pid.yaml", ("controllers", 0, "label"), "world"),
    _one_point("quick_pid.yaml", ("controllers", 1, "label"), "x" * 300),
    _one_point("paper_nominal.yaml", ("simulation", "duration"), 1.0e308),
    _one_point("paper_nominal.yaml", ("simulation", "dt"), 1.0e-300),
    _one_point("paper_noise.yaml", ("sensors", "rate"), 1.0e-320),
    _one_point("paper_nominal.yaml", ("controllers", 0, "params"), {"Nh": 10**12}),
    _one_point("paper_nominal.yaml", ("controllers", 0, "params"), {"k3": False}),
    _one_point("quick_pid.yaml", ("controllers", 0, "params"), {"self": 1}),
    _one_point("quick_pid.yaml", ("vehicle", "hydrodynamics"),
               {"mass_matrix": [25, 1e-30, 30, 22.5, 22.5, 15]}),
    _one_point("paper_nominal.yaml", ("performance", "rate"), [1e300] * 6),
]


# ----------------------------------------------------------------------------- property

def _with_regressions(test):
    for case in reversed(REGRESSIONS):
        test = example(case)(test)
    return test


@settings(settings.get_profile(PROFILE))
@_with_regressions
@given(mutants())
def test_mutant_is_valid_and_prepares_or_is_refused_with_a_dotted_key(tmp_path_factory, case):
    name, data = case
    # the loader
    try:
        scenario_from_dict(data, source=SCENARIO_DIR / name, base_dir=SCENARIO_DIR)
        loader_error = None
    except ScenarioError as exc:
        loader_error = exc
        assert DOTTED_KEY.match(exc.key), f"not a dotted key: {exc.key!r} ({exc})"
    # validate, in-process, on the mutant written as a file beside the shipped models' path
    d = tmp_path_factory.mktemp("mutant")
    path = d / name
    path.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True), encoding="utf-8")
    import io
    from contextlib import redirect_stderr, redirect_stdout

    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        status = main(["validate", str(path), "--quiet"])
    text = err.getvalue()
    assert status in (EXIT_OK, EXIT_BAD_INPUT), text  # 3 would be an internal error
    assert "Traceback" not in text
    if loader_error is not None:
        assert status == EXIT_BAD_INPUT
        assert f": {loader_error.key}: " in text, (loader_error, text)
    elif status == EXIT_BAD_INPUT:  # refused at preparation: still one keyed message
        first = text.removeprefix("error: ").split("\n")[0]
        key = first.split(": ")[1] if first.count(": ") >= 2 else ""
        assert DOTTED_KEY.match(key), text
    assert list(d.iterdir()) == [path]  # validate writes nothing


def test_the_shipped_scenarios_are_what_is_mutated():
    assert len(SHIPPED) >= 6 and all(isinstance(v, dict) for v in SHIPPED.values())


@pytest.mark.parametrize("value", NON_FINITE)
def test_non_finite_values_are_refused_with_their_key(value):
    data = copy.deepcopy(SHIPPED["quick_pid.yaml"])
    data["initial"]["pose"][5] = value
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, source=SCENARIO_DIR / "quick_pid.yaml", base_dir=SCENARIO_DIR)
    assert info.value.key == "initial.pose.5"
