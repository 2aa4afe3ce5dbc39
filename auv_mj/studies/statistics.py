"""Statistics of the league: confidence intervals, paired tests and their multiplicity.

The league compares controllers ("entrants") on tasks over evaluation seeds. Runs are
*paired* by seed: the same seed is the same randomised instance (initial state, currents,
sensor noise) for every entrant, so two entrants are compared through the per-seed
differences of their scores rather than through two independent samples.

Everything here is pure Python on top of ``math`` and numpy, so the league carries no
run-time dependency on scipy; the tests use ``scipy.stats`` as the oracle of every number.
Results are plain Python values (``float``, ``int``, ``bool``, ``None``) ready for JSON: a
figure that cannot be computed is ``None``, never NaN or inf. The distributions are in
:mod:`auv_mj.studies.distributions`, the rank groups and Pareto fronts drawn from these
comparisons in :mod:`auv_mj.studies.ranking`.

=============================  ===========================================================
function                       what it computes
=============================  ===========================================================
:func:`mean_interval`          Student-t confidence interval of a mean
:func:`proportion_interval`    Wilson score interval of a share
:func:`paired_t_test`          two-sided paired t-test and interval of the mean difference
:func:`holm`                   Holm-Bonferroni step-down adjusted p-values
:func:`pairwise`               every pair of entrants, paired t-tests, Holm-adjusted
=============================  ===========================================================

References
----------
.. [Wilson] E. B. Wilson, "Probable inference, the law of succession, and statistical
   inference", J. Am. Stat. Assoc. 22 (1927) 209-212; R. G. Newcombe, "Two-sided
   confidence intervals for the single proportion", Stat. Med. 17 (1998) 857-872.
.. [Student] Student, "The probable error of a mean", Biometrika 6 (1908) 1-25.
.. [Holm] S. Holm, "A simple sequentially rejective multiple test procedure", Scand. J.
   Statist. 6 (1979) 65-70; S. P. Wright, "Adjusted p-values for simultaneous
   inference", Biometrics 48 (1992) 1005-1013.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_mj.studies.distributions import normal_ppf, student_t_ppf, student_t_two_sided_p

__all__ = ["Interval", "PairedComparison", "holm", "mean_interval", "paired_t_test", "pairwise",
           "proportion_interval"]


def _check_level(level: float) -> float:
    level = float(level)
    if not 0.0 < level < 1.0:
        raise ValueError(f"confidence level must be in (0, 1), got {level}")
    return level


# ----------------------------------------------------------------------------- intervals


@dataclass(frozen=True)
class Interval:
    """A point estimate with a two-sided confidence interval.

    Attributes
    ----------
    mean : float or None
        The estimate; ``None`` without data.
    low, high : float or None
        The bounds; ``None`` when the data cannot give a spread (fewer than two values).
    n : int
        Number of observations used.
    """

    mean: float | None
    low: float | None
    high: float | None
    n: int


def _finite(values: Iterable[float | None]) -> list[float]:
    """The finite values as floats (None, NaN and infinities dropped)."""
    out = []
    for v in values:
        if v is None:
            continue
        f = float(v)
        if math.isfinite(f):
            out.append(f)
    return out


def _mean_std(xs: Sequence[float]) -> tuple[float, float, float]:
    """``(mean, std, mean / std)`` of at least two unequal finite values, ``std`` with ``ddof = 1``.

    The values are first scaled by a power of two ``2^e`` just above their largest magnitude
    (exact in floating point), so neither the sum of values near 1e308 overflows nor the
    spread of subnormal ones underflows to 0; the ratio (the t statistic over ``sqrt(n)``)
    is taken in the scaled units, where it stays finite.
    """
    arr = np.asarray(xs, dtype=float)
    _, e = math.frexp(float(np.max(np.abs(arr))))
    scaled = np.ldexp(arr, -e)
    mean_s = float(scaled.mean())
    std_s = float(scaled.std(ddof=1))  # > 0: the values are not all equal
    return math.ldexp(mean_s, e), math.ldexp(std_s, e), mean_s / std_s


def mean_interval(values: Iterable[float | None], level: float = 0.95) -> Interval:
    """Student-t confidence interval of the mean ([Student]).

    ``mean +- t_{(1+level)/2, n-1} s / sqrt(n)``, ``s`` the sample standard deviation
    (``ddof = 1``), over the finite values (``None``, NaN and inf dropped: a diverged run's
    figure is no observation).

    Parameters
    ----------
    values : iterable of float or None
        The observations.
    level : float
        Confidence level in (0, 1).

    Returns
    -------
    Interval
        ``n = 0``: every field ``None``; ``n = 1``: the mean, ``low = high = None`` (no
        spread to estimate); all values equal: ``low = high = mean``.
    """
    level = _check_level(level)
    xs = _finite(values)
    n = len(xs)
    if n == 0:
        return Interval(None, None, None, 0)
    if n == 1:
        return Interval(xs[0], None, None, 1)
    if max(xs) == min(xs):
        # exact: a rounded mean and a ~1e-17 spread would fake a sliver of an interval
        return Interval(xs[0], xs[0], xs[0], n)
    mean, std, _ = _mean_std(xs)
    half = student_t_ppf(0.5 + 0.5 * level, n - 1) * std / math.sqrt(n)
    return Interval(mean, mean - half, mean + half, n)


def proportion_interval(k: int, n: int, level: float = 0.95) -> Interval:
    """Wilson score interval of a share ``k / n`` ([Wilson]).

    With ``z = Phi^-1((1 + level) / 2)`` and ``p = k / n``:
    ``(2 n p + z^2 +- z sqrt(z^2 + 4 n p (1 - p))) / (2 (n + z^2))`` (Newcombe's method 3,
    no continuity correction); the bound at ``k = 0`` is exactly 0 and at ``k = n`` exactly 1.
    Unlike the normal (Wald) interval it stays inside [0, 1] and does not collapse at
    ``k = 0`` or ``k = n``, which is the common case of "share of runs inside the envelope".

    Parameters
    ----------
    k : int
        Successes, ``0 <= k <= n``.
    n : int
        Trials, ``>= 0``.
    level : float
        Confidence level in (0, 1).

    Returns
    -------
    Interval
        ``mean = k / n``; ``n = 0``: every field ``None``.

    Raises
    ------
    ValueError
        ``n < 0`` or ``k`` outside [0, n].
    """
    level = _check_level(level)
    k, n = int(k), int(n)
    if n < 0 or not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return Interval(None, None, None, 0)
    z = normal_ppf(0.5 + 0.5 * level)
    p = k / n
    z2 = z * z
    denom = 2.0 * (n + z2)
    center = (2.0 * n * p + z2) / denom
    delta = z / denom * math.sqrt(4.0 * n * p * (1.0 - p) + z2)
    low = 0.0 if k == 0 else center - delta
    high = 1.0 if k == n else center + delta
    return Interval(p, low, high, n)


# ----------------------------------------------------------------------------- paired test


@dataclass(frozen=True)
class PairedComparison:
    """Result of :func:`paired_t_test` of two entrants' paired scores.

    Attributes
    ----------
    n : int
        Number of pairs used (both members finite).
    mean_difference : float or None
        ``mean(a - b)``; ``None`` without pairs.
    ci_low, ci_high : float or None
        Confidence interval of the mean difference; ``None`` with fewer than two pairs.
    statistic : float or None
        The t statistic; ``None`` where it is undefined (fewer than two pairs, or all
        differences equal so the spread is zero).
    p_value : float
        Two-sided p-value in [0, 1].
    """

    n: int
    mean_difference: float | None
    ci_low: float | None
    ci_high: float | None
    statistic: float | None
    p_value: float


def paired_t_test(
    a: Sequence[float | None], b: Sequence[float | None], level: float = 0.95
) -> PairedComparison:
    """Two-sided paired Student t-test of ``mean(a - b) = 0`` ([Student]).

    With ``d_i = a_i - b_i`` over the ``n`` pairs whose members are both finite (a pair with
    a missing or non-finite member is dropped, since the other entrant's run on that seed
    has nothing to be compared with; so is one whose difference overflows),
    ``t = mean(d) / (s_d / sqrt(n))``, ``s_d`` the sample standard deviation (``ddof = 1``),
    ``p = P(|T_{n-1}| >= |t|)`` and the interval ``mean(d) +- t_{(1+level)/2, n-1} s_d / sqrt(n)``
    (as ``scipy.stats.ttest_rel``).

    Degenerate cases, where the t statistic is undefined:

    * ``n < 2``: no spread, the entrants cannot be separated: ``p = 1``, interval and
      statistic ``None`` (``mean_difference`` is the single difference for ``n = 1``);
    * every difference equal to 0 (e.g. two identical inputs): ``p = 1`` exactly,
      interval ``[0, 0]``;
    * every difference equal to ``d != 0`` (zero spread): the difference is certain on
      these data, ``p = 0``, interval ``[d, d]``.

    Parameters
    ----------
    a, b : sequence of float or None
        Paired scores (same length, paired by index: same seed).
    level : float
        Confidence level of the interval, in (0, 1).

    Returns
    -------
    PairedComparison

    Raises
    ------
    ValueError
        ``a`` and ``b`` of different lengths, or ``level`` outside (0, 1).
    """
    level = _check_level(level)
    if len(a) != len(b):
        raise ValueError(f"paired samples need equal lengths, got {len(a)} and {len(b)}")
    diffs = []
    for x, y in zip(a, b, strict=True):
        if x is None or y is None:
            continue
        fx, fy = float(x), float(y)
        # an overflowing difference of finite members is dropped like a non-finite member
        if math.isfinite(fx) and math.isfinite(fy) and math.isfinite(fx - fy):
            diffs.append(fx - fy)
    n = len(diffs)
    if n == 0:
        return PairedComparison(0, None, None, None, None, 1.0)
    if n == 1:
        return PairedComparison(1, diffs[0], None, None, None, 1.0)
    if max(diffs) == min(diffs):
        # tested on exact equality, not on a computed std: a rounded mean would leave a
        # ~1e-17 spread and a huge but finite t for identical inputs
        d = diffs[0]
        return PairedComparison(n, d, d, d, None, 1.0 if d == 0.0 else 0.0)
    mean, std, ratio = _mean_std(diffs)
    t = ratio * math.sqrt(n)
    half = student_t_ppf(0.5 + 0.5 * level, n - 1) * std / math.sqrt(n)
    return PairedComparison(n, mean, mean - half, mean + half, t, student_t_two_sided_p(t, n - 1))


# ----------------------------------------------------------------------------- multiplicity


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm-Bonferroni step-down adjusted p-values, in the input order ([Holm]).

    With the ``m`` p-values sorted ascending, ``p_(1) <= ... <= p_(m)``, the adjusted value
    is ``p~_(i) = min(1, max_{j <= i} (m - j + 1) p_(j))`` (Wright 1992): rejecting the
    hypotheses with ``p~ < alpha`` is Holm's procedure at family-wise error rate ``alpha``.
    The adjusted values are monotone in the raw ones, ``>=`` them, and tied raw values get
    tied adjusted values.

    Parameters
    ----------
    p_values : sequence of float
        Raw p-values in [0, 1].

    Returns
    -------
    list of float
        The adjusted p-values, in the order of ``p_values`` (empty for no input).

    Raises
    ------
    ValueError
        A p-value outside [0, 1] or NaN.
    """
    ps = [float(p) for p in p_values]
    for p in ps:
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"p-values must be in [0, 1], got {p}")
    m = len(ps)
    order = sorted(range(m), key=ps.__getitem__)
    adjusted = [0.0] * m
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * ps[i]))
        adjusted[i] = running
    return adjusted


def pairwise(
    samples: Mapping[str, Sequence[float | None]], alpha: float = 0.05, level: float = 0.95
) -> list[dict[str, Any]]:
    """Paired t-tests of every pair of entrants, Holm-adjusted over the pairs of the call.

    Every unordered pair ``(a, b)``, ``a`` before ``b`` in the mapping's order, is tested
    with :func:`paired_t_test` on ``samples[a]`` and ``samples[b]`` (paired by index: the
    same seed), and the ``K (K - 1) / 2`` raw p-values are adjusted together by
    :func:`holm`, so "significant" controls the family-wise error rate of all the
    comparisons at ``alpha``.

    Parameters
    ----------
    samples : mapping of str to sequence of float or None
        Each entrant's scores over the seeds; all of the same length.
    alpha : float
        Family-wise significance level, in (0, 1].
    level : float
        Confidence level of each pair's interval of the mean difference (not adjusted).

    Returns
    -------
    list of dict
        One per pair, in the order ``(0, 1), (0, 2), ..., (1, 2), ...``, with keys ``a``,
        ``b``, ``n``, ``mean_difference`` (of ``a - b``), ``ci_low``, ``ci_high``,
        ``p_value`` (Holm-adjusted), ``p_value_raw`` and ``significant``
        (adjusted ``p_value < alpha``).

    Raises
    ------
    ValueError
        Samples of different lengths, or ``alpha`` outside (0, 1].
    """
    alpha = float(alpha)
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"alpha must be in (0, 1], got {alpha}")
    names = list(samples)
    lengths = {len(samples[name]) for name in names}
    if len(lengths) > 1:
        raise ValueError(f"paired samples need equal lengths, got {sorted(lengths)}")
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]
    tests = [paired_t_test(samples[a], samples[b], level) for a, b in pairs]
    adjusted = holm([res.p_value for res in tests])
    return [
        {
            "a": a,
            "b": b,
            "n": res.n,
            "mean_difference": res.mean_difference,
            "ci_low": res.ci_low,
            "ci_high": res.ci_high,
            "p_value": p_adj,
            "p_value_raw": res.p_value,
            "significant": p_adj < alpha,
        }
        for (a, b), res, p_adj in zip(pairs, tests, adjusted, strict=True)
    ]
