"""The hypothesis fuzz of the surfaces added after the scenario files: ``tune --space``,
the league's label check, ``plot``'s summaries and ``--resume``'s records.

Each property: whatever the input, the code answers with its own refusal (``ValueError``
for a space, :class:`PlotError` for a plot input, a missing record for the cache, a
``ScenarioError`` for a league), never another exception. The profiles are those of
``tests/scenario/test_fuzz_scenarios.py`` (``HYPOTHESIS_PROFILE=fuzz`` for a long run).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auv_mj.outputs.plot_inputs import PlotError, read_json, run_file
from auv_mj.scenario.search_space import parse_space
from auv_mj.studies.sweep import RunCache, RunJob, SweepPoint

QUICK_DATA = yaml.safe_load(
    (Path(__file__).resolve().parents[2] / "scenarios" / "quick_pid.yaml").read_text())
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "hostile-ci")
EXAMPLES = 3000 if PROFILE == "fuzz" else 60
FUZZ = settings(max_examples=EXAMPLES, derandomize=PROFILE != "fuzz", database=None,
                deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                      HealthCheck.too_slow])

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=12),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(
        st.sampled_from(["runs", "controller", "entry", "status", "metrics", "key", "seed",
                         "scenario", "overrides", "code", "x", "e_f", "performance"]),
        children, max_size=5),
    max_leaves=20)

space_atoms = st.sampled_from(["1", "2", "1e-3", "-1", "0", "nan", ".inf", "log", "int", "scale",
                               "x", "[", "]", ",", "&a", "*a", "[1, 2]", "{a: 1}", "'s'", "~"])


@FUZZ
@given(key=st.sampled_from(["params.kp", "params.", "kp", "params.a.b", ""]),
       atoms=st.lists(space_atoms, max_size=8))
def test_space_is_parsed_or_refused_with_a_value_error(key, atoms):
    item = f"{key}=[{' '.join(atoms)}]"
    try:
        dims = parse_space([item])
    except ValueError as exc:
        assert len(str(exc)) < 5000
    else:
        assert all(d.low < d.high for d in dims)


@FUZZ
@given(record=json_values)
def test_a_resume_record_is_reused_only_when_it_matches(record, tmp_path):
    cache = RunCache(tmp_path)
    job = RunJob("k" * 24, "s.yaml", {"name": "s", "controllers": [{"name": "pid"}]}, "pid",
                 SweepPoint(0, 0))
    cache.path(job.key).write_text(json.dumps(record), encoding="utf-8")
    assert cache.load(job.key, job) is None  # no fuzzed record carries the code version


@FUZZ
@given(summary=json_values)
def test_a_plot_summary_is_read_or_refused(summary, tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir(exist_ok=True)
    (run_dir / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    try:
        data = read_json(run_dir, "summary.json")
    except PlotError:
        return
    for i, entry in enumerate(data["runs"]):
        try:
            path = run_file(run_dir, entry["controller"], i)
        except PlotError:
            continue
        assert path.resolve().is_relative_to(run_dir.resolve())


@pytest.mark.parametrize("label", ["../x", "/etc/passwd", "a/b", ".hidden", "", "a" * 65])
def test_labels_that_leave_run_dir_are_refused(label, tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({"runs": [{"controller": label}]}))
    data = read_json(tmp_path, "summary.json")
    with pytest.raises(PlotError, match="expected a label"):
        run_file(tmp_path, data["runs"][0]["controller"], 0)


@FUZZ
@given(names=st.lists(st.tuples(st.sampled_from(["a", "b", "c"]),
                                st.sampled_from(["pid", "openloop"])), min_size=1, max_size=5))
def test_league_labels_mean_one_controller(names, tmp_path):
    from auv_mj.scenario.errors import ScenarioError
    from auv_mj.scenario.loader import scenario_from_dict
    from auv_mj.studies.league.tasks import check_league_labels

    loaded = []
    for n, (label, name) in enumerate(names):
        sc = scenario_from_dict({**QUICK_DATA, "name": f"t{n}",
                                 "controllers": [{"name": name, "label": label}]})
        loaded.append((Path(f"{n}.yaml"), sc, [0]))
    consistent = all(len({nm for lb, nm in names if lb == label}) == 1 for label, _ in names)
    if consistent:
        check_league_labels(loaded)
    else:
        with pytest.raises(ScenarioError, match="expected one controller per label"):
            check_league_labels(loaded)
