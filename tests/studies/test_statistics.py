"""The league's statistics against scipy.stats (the oracle) and hand-worked examples.

scipy is only the oracle here: :mod:`auv_mj.studies.distributions`, :mod:`auv_mj.studies.statistics`
and :mod:`auv_mj.studies.ranking` themselves are pure Python + numpy.
Near the centre of the t distribution (|t| < 1e-2, |p - 1/2| < 1e-2) scipy's ``stdtr`` and
``stdtrit`` lose digits (at df = 4, ``t.ppf(0.5 + 1e-7)`` is off by 4e-4 relative), so there
the closed forms of df = 1 (Cauchy) and df = 2 are the oracle instead.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats as st
from hypothesis import given, settings
from hypothesis import strategies as hs

from auv_mj.studies.distributions import normal_ppf, student_t_cdf, student_t_ppf
from auv_mj.studies.ranking import better_from_pairwise, group_sort_key, pareto_front, rank_groups
from auv_mj.studies.statistics import (
    Interval,
    PairedComparison,
    holm,
    mean_interval,
    paired_t_test,
    pairwise,
    proportion_interval,
)

DFS = (1.0, 1.5, 2.0, 2.5, 3.0, 7.3, 19.0, 30.0, 300.0, 1000.0)
RTOL = 1e-12

# ----------------------------------------------------------------------------- Student t


def _t_grid() -> np.ndarray:
    tails = np.geomspace(1e-2, 1e3, 40)
    return np.concatenate([-tails[::-1], np.linspace(-5.0, 5.0, 41), tails])


@pytest.mark.parametrize("df", DFS)
def test_t_cdf_matches_scipy_on_a_grid_including_the_far_tails(df):
    ts = _t_grid()
    ours = np.array([student_t_cdf(t, df) for t in ts])
    # the lower tail down to 1e-300 and below is compared relatively: rtol only
    np.testing.assert_allclose(ours, st.t.cdf(ts, df), rtol=RTOL, atol=0.0)


def test_t_cdf_matches_the_closed_forms_of_df_1_and_2_also_near_zero():
    for t in np.concatenate([-np.geomspace(1e3, 1e-12, 60), [0.0], np.geomspace(1e-12, 1e3, 60)]):
        a = abs(t)
        # lower tails written without cancellation: atan(1/|t|)/pi and 1/(r (r + |t|))
        cauchy_lower = math.atan2(1.0, a) / math.pi
        r = math.sqrt(2.0 + a * a)
        df2_lower = 1.0 / (r * (r + a))
        for df, lower in ((1.0, cauchy_lower), (2.0, df2_lower)):
            expected = lower if t <= 0 else 1.0 - lower
            assert student_t_cdf(t, df) == pytest.approx(expected, rel=RTOL, abs=0.0), (df, t)
            assert student_t_cdf(-a, df) == pytest.approx(lower, rel=RTOL, abs=0.0), (df, t)


def test_t_cdf_limits_and_errors():
    assert student_t_cdf(0.0, 5.0) == 0.5
    assert student_t_cdf(-math.inf, 3.0) == 0.0
    assert student_t_cdf(math.inf, 3.0) == 1.0
    assert student_t_cdf(-1e200, 1.0) == pytest.approx(1.0 / (math.pi * 1e200), rel=1e-12)
    for bad_df in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            student_t_cdf(1.0, bad_df)
    with pytest.raises(ValueError):
        student_t_cdf(math.nan, 3.0)


def _p_grid() -> np.ndarray:
    lower = np.concatenate([np.geomspace(1e-10, 0.49, 50), [0.025, 0.05, 0.1, 0.25, 0.3]])
    return np.concatenate([lower, 1.0 - lower])


@pytest.mark.parametrize("df", DFS)
def test_t_ppf_matches_scipy_on_a_grid_including_the_tails(df):
    ps = _p_grid()
    ours = np.array([student_t_ppf(p, df) for p in ps])
    np.testing.assert_allclose(ours, st.t.ppf(ps, df), rtol=RTOL, atol=0.0)


def test_t_ppf_matches_the_closed_forms_of_df_1_and_2_also_near_the_centre():
    for q_wanted in np.concatenate([np.geomspace(1e-10, 0.5 - 1e-12, 50), [0.5 - 1e-9, 0.5 - 1e-6]]):
        # a q whose complement 1 - q is exact, so both tails test the same quantile; q - 1/2 is
        # exact for q >= 1/4, and below that tan(pi q) of the small angle is well conditioned
        q = 1.0 - (1.0 - float(q_wanted))
        cauchy = -1.0 / math.tan(math.pi * q) if q < 0.25 else math.tan(math.pi * (q - 0.5))
        df2 = (2.0 * q - 1.0) / math.sqrt(2.0 * q * (1.0 - q))
        for df, expected in ((1.0, cauchy), (2.0, df2)):
            assert student_t_ppf(q, df) == pytest.approx(expected, rel=1e-12), (df, q)
            assert student_t_ppf(1.0 - q, df) == pytest.approx(-expected, rel=1e-12), (df, q)


@settings(max_examples=150, deadline=None)
@given(
    p=hs.floats(1e-10, 1.0 - 1e-10),
    df=hs.floats(1.0, 1000.0),
)
def test_t_ppf_inverts_the_cdf(p, df):
    t = student_t_ppf(p, df)
    # compare the smaller tail, through the symmetry, so the check keeps relative precision
    if p <= 0.5:
        assert student_t_cdf(t, df) == pytest.approx(p, rel=1e-12)
    else:
        assert student_t_cdf(-t, df) == pytest.approx(1.0 - p, rel=1e-12)


def test_t_ppf_limits_and_errors():
    assert student_t_ppf(0.5, 4.0) == 0.0
    assert student_t_ppf(0.0, 4.0) == -math.inf
    assert student_t_ppf(1.0, 4.0) == math.inf
    assert student_t_ppf(0.975, 1e6) == pytest.approx(st.norm.ppf(0.975), rel=1e-5)
    for bad_p in (-0.1, 1.1, math.nan):
        with pytest.raises(ValueError):
            student_t_ppf(bad_p, 3.0)


# ----------------------------------------------------------------------------- normal quantile


def test_normal_ppf_matches_scipy():
    lower = np.concatenate([np.geomspace(1e-300, 0.5, 200), np.linspace(0.001, 0.499, 250)])
    ps = np.concatenate([lower, 1.0 - lower[lower > 1e-16]])
    ours = np.array([normal_ppf(p) for p in ps])
    np.testing.assert_allclose(ours, st.norm.ppf(ps), rtol=1e-13, atol=0.0)


def test_normal_ppf_limits_and_errors():
    assert normal_ppf(0.5) == 0.0
    assert normal_ppf(0.0) == -math.inf
    assert normal_ppf(1.0) == math.inf
    # near the centre the quantile keeps its relative precision: x ~ sqrt(2 pi) (p - 1/2)
    assert normal_ppf(0.5 + 2.0**-40) == pytest.approx(math.sqrt(2.0 * math.pi) * 2.0**-40, rel=1e-12)
    for bad_p in (-1e-300, 1.0 + 1e-15, math.nan):
        with pytest.raises(ValueError):
            normal_ppf(bad_p)


# ----------------------------------------------------------------------------- intervals


@pytest.mark.parametrize("n", [2, 3, 5, 30, 200])
@pytest.mark.parametrize("level", [0.8, 0.95, 0.999])
def test_mean_interval_matches_scipy_t_interval(n, level):
    x = np.random.default_rng(n).normal(3.0, 2.0, n)
    mean, sem = x.mean(), st.sem(x)
    low, high = st.t.interval(level, n - 1, loc=mean, scale=sem)
    got = mean_interval(list(x), level)
    assert got.n == n
    assert got.mean == pytest.approx(mean, rel=1e-14)
    assert got.low == pytest.approx(low, rel=1e-12)
    assert got.high == pytest.approx(high, rel=1e-12)


def test_mean_interval_drops_missing_values_and_handles_the_degenerate_sizes():
    x = [1.0, None, 2.0, math.nan, 4.0, math.inf, -math.inf]
    got = mean_interval(x)
    ref = mean_interval([1.0, 2.0, 4.0])
    assert got == ref and got.n == 3
    assert mean_interval([]) == Interval(None, None, None, 0)
    assert mean_interval([None, math.nan]) == Interval(None, None, None, 0)
    assert mean_interval([2.5, None]) == Interval(2.5, None, None, 1)
    # no spread: a zero-width interval, exactly on the value
    assert mean_interval([0.1] * 7) == Interval(0.1, 0.1, 0.1, 7)
    assert mean_interval(np.array([1.0, 3.0])).mean == 2.0
    with pytest.raises(ValueError):
        mean_interval([1.0, 2.0], level=1.0)


@pytest.mark.parametrize("n", [1, 2, 5, 17, 100])
@pytest.mark.parametrize("level", [0.9, 0.95, 0.99])
def test_proportion_interval_matches_scipy_wilson(n, level):
    for k in range(n + 1):
        ci = st.binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
        got = proportion_interval(k, n, level)
        assert got.n == n and got.mean == k / n
        assert got.low == pytest.approx(ci.low, rel=1e-12, abs=1e-15), (k, n)
        assert got.high == pytest.approx(ci.high, rel=1e-12), (k, n)
        assert 0.0 <= got.low <= got.mean <= got.high <= 1.0


def test_proportion_interval_edges():
    assert proportion_interval(0, 0) == Interval(None, None, None, 0)
    assert proportion_interval(0, 10).low == 0.0
    assert proportion_interval(10, 10).high == 1.0
    for k, n in ((-1, 5), (6, 5), (0, -1)):
        with pytest.raises(ValueError):
            proportion_interval(k, n)


# ----------------------------------------------------------------------------- paired t-test


@pytest.mark.parametrize("n", [2, 3, 8, 30, 150])
@pytest.mark.parametrize("level", [0.9, 0.95])
def test_paired_t_test_matches_scipy_ttest_rel(n, level):
    rng = np.random.default_rng(100 + n)
    seed_effect = rng.normal(0.0, 5.0, n)  # shared by both: what the pairing removes
    a = seed_effect + rng.normal(0.3, 1.0, n)
    b = seed_effect + rng.normal(0.0, 1.0, n)
    ref = st.ttest_rel(a, b)
    ci = ref.confidence_interval(level)
    got = paired_t_test(list(a), list(b), level)
    assert isinstance(got, PairedComparison) and got.n == n
    assert got.mean_difference == pytest.approx(np.mean(a - b), rel=1e-13)
    assert got.statistic == pytest.approx(ref.statistic, rel=1e-12)
    assert got.p_value == pytest.approx(ref.pvalue, rel=1e-11)
    assert got.ci_low == pytest.approx(ci.low, rel=1e-12)
    assert got.ci_high == pytest.approx(ci.high, rel=1e-12)


def test_paired_t_test_small_p_values_match_scipy():
    rng = np.random.default_rng(7)
    a = rng.normal(0.0, 1.0, 40)
    b = a - 3.0 + rng.normal(0.0, 0.5, 40)
    ref = st.ttest_rel(a, b)
    got = paired_t_test(a, b)
    assert ref.pvalue < 1e-20
    assert got.p_value == pytest.approx(ref.pvalue, rel=1e-10)


def test_paired_t_test_drops_pairs_with_a_non_finite_member():
    a = [1.0, 2.0, math.nan, 4.0, 5.0, None, 7.5]
    b = [0.5, 2.5, 3.0, math.inf, 4.0, 1.0, 6.0]
    keep = [0, 1, 4, 6]
    ref = st.ttest_rel([a[i] for i in keep], [b[i] for i in keep])
    got = paired_t_test(a, b)
    assert got.n == 4
    assert got.statistic == pytest.approx(ref.statistic, rel=1e-12)
    assert got.p_value == pytest.approx(ref.pvalue, rel=1e-11)
    with pytest.raises(ValueError):
        paired_t_test([1.0, 2.0], [1.0])


def test_paired_t_test_degenerate_cases():
    assert paired_t_test([], []) == PairedComparison(0, None, None, None, None, 1.0)
    assert paired_t_test([3.0, math.nan], [1.0, 2.0]) == PairedComparison(1, 2.0, None, None, None, 1.0)
    same = [0.1, 0.7, -3.0, 1e6]
    assert paired_t_test(same, same) == PairedComparison(4, 0.0, 0.0, 0.0, None, 1.0)
    # a constant nonzero difference: zero spread, the difference is certain on these data
    b = [0.0, 1.0, 2.0]
    assert paired_t_test([x + 0.5 for x in b], b) == PairedComparison(3, 0.5, 0.5, 0.5, None, 0.0)


@settings(max_examples=60, deadline=None)
@given(hs.lists(hs.floats(-1e6, 1e6), min_size=0, max_size=30))
def test_identical_inputs_give_p_exactly_one(xs):
    got = paired_t_test(xs, list(xs))
    assert got.p_value == 1.0
    if got.n >= 2:
        assert got.ci_low == got.ci_high == got.mean_difference == 0.0


@settings(max_examples=60, deadline=None)
@given(
    hs.lists(hs.tuples(hs.floats(-1e3, 1e3), hs.floats(-1e3, 1e3)), min_size=2, max_size=30),
)
def test_paired_t_test_is_antisymmetric(pairs):
    a, b = [p[0] for p in pairs], [p[1] for p in pairs]
    ab, ba = paired_t_test(a, b), paired_t_test(b, a)
    assert ab.p_value == ba.p_value
    assert 0.0 <= ab.p_value <= 1.0
    if ab.statistic is not None:
        assert ab.statistic == -ba.statistic
        assert ab.ci_low <= ab.mean_difference <= ab.ci_high


# ----------------------------------------------------------------------------- Holm


def test_holm_textbook_example():
    # m = 4, sorted 0.005, 0.01, 0.03, 0.04 times 4, 3, 2, 1 -> 0.02, 0.03, 0.06, 0.04,
    # running maximum 0.02, 0.03, 0.06, 0.06; back in the input order:
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02], rel=1e-15)
    assert holm([]) == []
    assert holm([0.3]) == [0.3]
    assert holm([0.6, 0.9]) == [1.0, 1.0]  # capped at 1
    with pytest.raises(ValueError):
        holm([0.1, math.nan])
    with pytest.raises(ValueError):
        holm([1.5])


def _holm_by_definition(ps: list[float]) -> list[float]:
    """``p~_i = min(1, max over p_j <= p_i of p_j * #{k : p_k >= p_j})`` (Holm 1979), O(m^2)."""
    return [min(1.0, max(pj * sum(pk >= pj for pk in ps) for pj in ps if pj <= pi)) for pi in ps]


@settings(max_examples=200, deadline=None)
@given(hs.lists(hs.one_of(hs.floats(0.0, 1.0), hs.sampled_from([0.0, 0.01, 0.05, 1.0])), max_size=12))
def test_holm_matches_a_direct_transcription_of_the_definition(ps):
    got = holm(ps)
    assert got == pytest.approx(_holm_by_definition(ps), rel=1e-15, abs=0.0)
    for p, adj in zip(ps, got, strict=True):
        assert p <= adj <= 1.0
    for i in range(len(ps)):  # monotone in the raw p-values
        for j in range(len(ps)):
            if ps[i] <= ps[j]:
                assert got[i] <= got[j]


# ----------------------------------------------------------------------------- rank groups


def _samples(offsets: dict[str, float], n: int = 20, noise: float = 0.1, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    seed_effect = rng.normal(5.0, 2.0, n)  # the instance's difficulty, common to all entrants
    return {name: list(seed_effect + off + rng.normal(0.0, noise, n)) for name, off in offsets.items()}


def _groups(samples: dict) -> dict[str, str]:
    scores = {name: float(np.mean(xs)) for name, xs in samples.items()}
    return rank_groups(scores, better_from_pairwise(pairwise(samples)))


def test_three_indistinguishable_and_one_clearly_best():
    samples = _samples({"a": 0.0, "b": 0.0, "best": -10.0, "c": 0.0})
    groups = _groups(samples)
    assert groups == {"best": "1", "a": "2-4", "b": "2-4", "c": "2-4"}
    assert next(iter(groups)) == "best"  # ordered by score


def test_a_clearly_worse_entrant_is_its_own_last_group():
    samples = _samples({"a": 0.0, "b": 0.0, "c": 0.0, "worst": 10.0})
    groups = _groups(samples)
    assert groups["worst"] == "4"
    assert {groups[name] for name in "abc"} == {"1-3"}
    assert list(groups)[-1] == "worst"


def test_identical_entrants_share_a_group():
    samples = _samples({"a": 0.0, "b": 3.0, "c": 6.0}, noise=0.5)
    samples["b_copy"] = list(samples["b"])
    groups = _groups(samples)
    assert groups["b"] == groups["b_copy"]
    assert groups["a"] == "1" and groups["c"] == "4" and groups["b"] == "2-3"


def test_without_a_significant_pair_everyone_is_one_to_n():
    names = ["p", "q", "r", "s", "t"]
    groups = rank_groups({n: float(i) for i, n in enumerate(names)}, lambda x, y: False)
    assert groups == dict.fromkeys(names, "1-5")
    assert rank_groups({}, lambda x, y: False) == {}
    assert rank_groups({"solo": 1.0}, lambda x, y: False) == {"solo": "1"}


def test_rank_groups_orders_by_score_with_missing_scores_last_and_rejects_contradictions():
    groups = rank_groups({"x": None, "y": 2.0, "z": math.nan, "w": 1.0}, lambda a, b: False)
    assert list(groups) == ["w", "y", "x", "z"]
    with pytest.raises(ValueError):
        rank_groups({"a": 1.0, "b": 2.0}, lambda a, b: True)


@settings(max_examples=100, deadline=None)
@given(
    hs.lists(hs.integers(0, 6), min_size=1, max_size=8),
    hs.integers(0, 3),
)
def test_rank_groups_properties(levels, gap):
    # "significantly better" = lower by more than the gap: a consistent asymmetric relation
    names = [f"e{i}" for i in range(len(levels))]
    level = dict(zip(names, levels, strict=True))
    groups = rank_groups({n: float(level[n]) for n in names}, lambda x, y: level[x] + gap < level[y])
    for x in names:
        lo, hi = group_sort_key(groups[x])
        assert 1 <= lo <= hi <= len(names)
        for y in names:
            if level[x] == level[y]:
                assert groups[x] == groups[y]
            if level[x] + gap < level[y]:  # better never ranks after
                assert group_sort_key(groups[x]) <= group_sort_key(groups[y])


def test_group_sort_key():
    labels = ["10", "2-4", "1", "2", "1-3"]
    assert sorted(labels, key=group_sort_key) == ["1", "1-3", "2", "2-4", "10"]
    assert group_sort_key("3") == (3, 3)
    for bad in ("", "a", "1-2-3", "-1", "1-"):
        with pytest.raises(ValueError):
            group_sort_key(bad)


# ----------------------------------------------------------------------------- pairwise


def test_pairwise_tests_every_pair_in_order_and_adjusts_by_holm():
    samples = _samples({"a": 0.0, "b": 0.05, "c": 1.0}, n=12, noise=0.3, seed=3)
    comps = pairwise(samples, alpha=0.05)
    assert [(c["a"], c["b"]) for c in comps] == [("a", "b"), ("a", "c"), ("b", "c")]
    assert set(comps[0]) == {
        "a",
        "b",
        "n",
        "mean_difference",
        "ci_low",
        "ci_high",
        "p_value",
        "p_value_raw",
        "significant",
    }
    raw = [c["p_value_raw"] for c in comps]
    assert [c["p_value"] for c in comps] == holm(raw)
    for c in comps:
        ref = st.ttest_rel(samples[c["a"]], samples[c["b"]])
        assert c["p_value_raw"] == pytest.approx(ref.pvalue, rel=1e-11)
        assert c["mean_difference"] == pytest.approx(np.mean(np.subtract(samples[c["a"]], samples[c["b"]])))
        assert c["significant"] == (c["p_value"] < 0.05)
        assert c["n"] == 12
    better = better_from_pairwise(comps)
    assert better("a", "c") and better("b", "c")
    assert not better("c", "a") and not better("a", "a")
    with pytest.raises(ValueError):
        pairwise({"a": [1.0, 2.0], "b": [1.0]})


def test_better_from_pairwise_uses_the_sign_and_the_significance():
    comps = [
        {"a": "x", "b": "y", "mean_difference": 2.0, "significant": True},
        {"a": "x", "b": "z", "mean_difference": -1.0, "significant": True},
        {"a": "y", "b": "z", "mean_difference": -5.0, "significant": False},
        {"a": "w", "b": "z", "mean_difference": None, "significant": False},
    ]
    better = better_from_pairwise(comps)
    assert better("y", "x") and not better("x", "y")
    assert better("x", "z") and not better("z", "x")
    assert not better("y", "z") and not better("z", "y")
    assert not better("w", "z")


# ----------------------------------------------------------------------------- Pareto front


def test_pareto_front_hand_example():
    points = {
        "fast_rough": (1.0, 9.0),
        "balanced": (4.0, 4.0),
        "dominated": (5.0, 5.0),  # by balanced
        "slow_smooth": (9.0, 1.0),
        "tie_a": (2.0, 7.0),
        "tie_b": (2.0, 7.0),  # equal points do not dominate each other
        "edge": (4.0, 6.0),  # by balanced: equal in one, worse in the other
        "missing": (None, 0.0),
        "nan": (math.nan, -1.0),
        "inf": (0.0, math.inf),
    }
    assert pareto_front(points) == ["fast_rough", "balanced", "slow_smooth", "tie_a", "tie_b"]
    assert pareto_front({}) == []
    assert pareto_front({"only": (3.0, 3.0)}) == ["only"]
