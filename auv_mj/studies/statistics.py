"""Statistics of the league: intervals, paired tests, multiplicity, rank groups, Pareto fronts.

The league compares controllers ("entrants") on tasks over evaluation seeds. Runs are
*paired* by seed: the same seed is the same randomised instance (initial state, currents,
sensor noise) for every entrant, so two entrants are compared through the per-seed
differences of their scores rather than through two independent samples.

Everything here is pure Python on top of ``math`` and numpy, so the league carries no
run-time dependency on scipy; the tests use ``scipy.stats`` as the oracle of every number.
Results are plain Python values (``float``, ``int``, ``bool``, ``None``) ready for JSON: a
figure that cannot be computed is ``None``, never NaN or inf.

=============================  ===========================================================
function                       what it computes
=============================  ===========================================================
:func:`student_t_cdf`          Student-t CDF through the regularized incomplete beta
:func:`student_t_ppf`          its inverse (safeguarded Newton on the CDF)
:func:`normal_ppf`             standard normal quantile (Acklam + one Halley step)
:func:`mean_interval`          Student-t confidence interval of a mean
:func:`proportion_interval`    Wilson score interval of a share
:func:`paired_t_test`          two-sided paired t-test and interval of the mean difference
:func:`holm`                   Holm-Bonferroni step-down adjusted p-values
:func:`pairwise`               every pair of entrants, paired t-tests, Holm-adjusted
:func:`better_from_pairwise`   the "significantly better" relation of those comparisons
:func:`rank_groups`            rank intervals ("1", "2-4") from that relation
:func:`pareto_front`           the non-dominated entrants of two lower-is-better scores
=============================  ===========================================================

References
----------
.. [NR] W. H. Press, S. A. Teukolsky, W. T. Vetterling, B. P. Flannery, *Numerical
   Recipes in C*, 2nd ed., Cambridge University Press, 1992: §5.2 (modified Lentz
   method), §6.1 (beta function), §6.4 (incomplete beta function, Student's distribution).
.. [AS] M. Abramowitz, I. A. Stegun, *Handbook of Mathematical Functions*, 1964:
   6.1.41-6.1.42 (Stirling series), 26.7.1 and 26.7.5 (Student's t and the
   Cornish-Fisher expansion of its quantile).
.. [Acklam] P. J. Acklam, "An algorithm for computing the inverse normal cumulative
   distribution function", 2003 (rational approximation, relative error 1.15e-9).
.. [Wilson] E. B. Wilson, "Probable inference, the law of succession, and statistical
   inference", J. Am. Stat. Assoc. 22 (1927) 209-212; R. G. Newcombe, "Two-sided
   confidence intervals for the single proportion", Stat. Med. 17 (1998) 857-872.
.. [Student] Student, "The probable error of a mean", Biometrika 6 (1908) 1-25.
.. [Holm] S. Holm, "A simple sequentially rejective multiple test procedure", Scand. J.
   Statist. 6 (1979) 65-70; S. P. Wright, "Adjusted p-values for simultaneous
   inference", Biometrics 48 (1992) 1005-1013.
.. [KWW] M. Klein, T. Wright, J. Wieczorek, "A joint confidence region for an overall
   ranking of populations", J. R. Stat. Soc. C 69 (2020) 589-606.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "Interval",
    "PairedComparison",
    "better_from_pairwise",
    "group_sort_key",
    "holm",
    "mean_interval",
    "normal_ppf",
    "pairwise",
    "paired_t_test",
    "pareto_front",
    "proportion_interval",
    "rank_groups",
    "student_t_cdf",
    "student_t_ppf",
]

# ----------------------------------------------------------------------------- special functions

#: Relative convergence threshold of the continued fraction (a few ulps: the terms beyond
#: it no longer change the double result).
_CF_EPS = 1e-16
#: Guard of the modified Lentz method against a zero denominator ([NR] §5.2).
_CF_TINY = 1e-300
#: Cap on the continued-fraction iterations; it needs O(sqrt(max(a, b))) of them ([NR]
#: §6.4), about 30 for df = 1000, so the cap is only reached on a malfunction.
_CF_MAXIT = 100_000
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
#: Below this argument the Stirling remainder is taken from ``math.lgamma`` (whose values
#: are small there, so its absolute error is tiny); above it from its asymptotic series.
_STIRLING_MIN = 10.0
#: ``B_2k / (2k (2k - 1))`` of the Stirling series in powers of ``1/x^2``, highest first.
_STIRLING_COEFFS = (
    1.0 / 156.0,
    -691.0 / 360360.0,
    1.0 / 1188.0,
    -1.0 / 1680.0,
    1.0 / 1260.0,
    -1.0 / 360.0,
    1.0 / 12.0,
)


def _poly(coeffs: Sequence[float], x: float) -> float:
    """Horner's rule, highest power first."""
    acc = 0.0
    for c in coeffs:
        acc = acc * x + c
    return acc


def _stirling_remainder(x: float) -> float:
    """``delta(x) = lgamma(x) - [(x - 1/2) log x - x + log(2 pi) / 2]`` ([AS] 6.1.41).

    For ``x >= 10`` the asymptotic series ``1/(12x) - 1/(360x^3) + ...`` (Bernoulli
    numbers, [AS] 6.1.41) to 7 terms: the first omitted term is below 1e-17 relative.
    Taking the remainder separately is what lets :func:`_log_beta` cancel the large
    ``x log x`` parts exactly instead of subtracting three lgamma values of ~1e3.
    """
    if x < _STIRLING_MIN:
        return math.lgamma(x) - ((x - 0.5) * math.log(x) - x + _HALF_LOG_2PI)
    r = 1.0 / x
    return r * _poly(_STIRLING_COEFFS, r * r)


def _log_beta(a: float, b: float) -> float:
    """``log B(a, b) = lgamma(a) + lgamma(b) - lgamma(a + b)`` for ``a, b > 0`` ([NR] §6.1).

    With the larger argument ``a >= 10`` the Stirling parts are combined analytically,

    ``lgamma(a) - lgamma(a + b) = -(a - 1/2) log1p(b/a) - b log(a + b) + b + delta(a) - delta(a + b)``

    (and likewise for ``lgamma(b)`` when ``b >= 10`` too), because the direct difference of
    lgamma values of size ``a log a`` loses ~1e-13 relative in the incomplete beta's prefactor
    at df ~ 1000.
    """
    if a < b:
        a, b = b, a
    if a < _STIRLING_MIN:
        return math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)
    s = a + b
    corr = _stirling_remainder(a) - _stirling_remainder(s)
    if b < _STIRLING_MIN:
        return math.lgamma(b) - (a - 0.5) * math.log1p(b / a) - b * math.log(s) + b + corr
    return (
        _HALF_LOG_2PI
        - 0.5 * math.log(s)
        + (b - 0.5) * math.log(b / s)
        - (a - 0.5) * math.log1p(b / a)
        + _stirling_remainder(b)
        + corr
    )


def _beta_cf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta by the modified Lentz method ([NR] §6.4, §5.2).

    ``I_x(a, b) = x^a (1 - x)^b / (a B(a, b)) * 1 / (1 + d_1 / (1 + d_2 / (1 + ...)))`` with
    ``d_{2m+1} = -(a + m)(a + b + m) x / ((a + 2m)(a + 2m + 1))`` and
    ``d_{2m} = m (b - m) x / ((a + 2m - 1)(a + 2m))``; this returns the fraction
    ``1 / (1 + d_1 / ...)``. It converges quickly for ``x < (a + 1) / (a + b + 2)``.
    """
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c = 1.0
    d = 1.0 - qab * x / qap
    if abs(d) < _CF_TINY:
        d = _CF_TINY
    d = 1.0 / d
    h = d
    for m in range(1, _CF_MAXIT + 1):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))  # even step d_2m
        d = 1.0 + aa * d
        if abs(d) < _CF_TINY:
            d = _CF_TINY
        c = 1.0 + aa / c
        if abs(c) < _CF_TINY:
            c = _CF_TINY
        d = 1.0 / d
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))  # odd step d_2m+1
        d = 1.0 + aa * d
        if abs(d) < _CF_TINY:
            d = _CF_TINY
        c = 1.0 + aa / c
        if abs(c) < _CF_TINY:
            c = _CF_TINY
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) <= _CF_EPS:
            return h
    raise ArithmeticError(f"incomplete beta continued fraction did not converge (a={a}, b={b}, x={x})")


def _betainc_pair(a: float, b: float, x: float, y: float, log_x: float, log_y: float) -> tuple[float, float]:
    """``(I_x(a, b), 1 - I_x(a, b))``, each to full relative precision when it is the smaller.

    ``y = 1 - x`` and the logs of both are passed by the caller, computed without
    cancellation (the t distribution has them in closed form), so a tail near ``x = 1``
    keeps its digits and a prefactor ``x^a`` below the smallest double still counts. The
    continued fraction is evaluated on whichever side converges ([NR] §6.4, symmetry
    ``I_x(a, b) = 1 - I_{1-x}(b, a)``) and the other value is its complement.
    """
    if log_x == -math.inf:
        return 0.0, 1.0
    if log_y == -math.inf:
        return 1.0, 0.0
    front = math.exp(a * log_x + b * log_y - _log_beta(a, b))
    if x < (a + 1.0) / (a + b + 2.0):
        small = front * _beta_cf(a, b, x) / a
        return small, 1.0 - small
    small = front * _beta_cf(b, a, y) / b
    return 1.0 - small, small


def _check_df(df: float) -> float:
    df = float(df)
    if not (df > 0.0 and math.isfinite(df)):
        raise ValueError(f"degrees of freedom must be finite and > 0, got {df}")
    return df


def _t_tails(t: float, df: float) -> tuple[float, float]:
    """``(I, J)`` with ``I = P(|T| > |t|)`` (two-sided tail) and ``J = 1 - I = P(|T| < |t|)``.

    [NR] eq. 6.4.9, [AS] 26.7.1: ``A(t | df) = 1 - I_x(df/2, 1/2)`` with
    ``x = df / (df + t^2)``; here ``x = 1 / (1 + r^2)`` and ``1 - x = r^2 / (1 + r^2)``,
    ``r = t / sqrt(df)``, so neither side is formed by a cancelling subtraction.
    """
    if math.isinf(t):
        return 0.0, 1.0
    if t == 0.0:
        return 1.0, 0.0
    log_r = math.log(abs(t)) - 0.5 * math.log(df)
    if log_r > 345.0:  # r^2 > 1e300 would overflow, x = 1/r^2 underflow, but not their logs
        return _betainc_pair(0.5 * df, 0.5, math.exp(-2.0 * log_r), 1.0, -2.0 * log_r, 0.0)
    r = abs(t) / math.sqrt(df)
    r2 = r * r
    log_x = -math.log1p(r2)
    log_y = log_x + math.log(r2) if r2 < 1.0 else -math.log1p(1.0 / r2)
    return _betainc_pair(0.5 * df, 0.5, 1.0 / (1.0 + r2), r2 / (1.0 + r2), log_x, log_y)


def _t_log_pdf(t: float, df: float) -> float:
    """``log f(t) = lgamma((df+1)/2) - lgamma(df/2) - log(df pi)/2 - (df+1)/2 log(1 + t^2/df)``."""
    log_r = math.log(abs(t)) - 0.5 * math.log(df) if t != 0.0 else -math.inf
    log1p_r2 = 2.0 * log_r if log_r > 345.0 else math.log1p(math.exp(2.0 * log_r))
    return (
        -_log_beta(0.5 * df, 0.5) - 0.5 * math.log(df) - 0.5 * (df + 1.0) * log1p_r2
    )  # 1/B(df/2, 1/2) = Gamma((df+1)/2) / (Gamma(df/2) sqrt(pi))


def student_t_cdf(t: float, df: float) -> float:
    """CDF ``P(T <= t)`` of Student's t distribution with ``df`` degrees of freedom.

    ``P(T <= t) = I_x(df/2, 1/2) / 2`` for ``t < 0`` and ``1 - I_x(df/2, 1/2) / 2`` for
    ``t >= 0``, ``x = df / (df + t^2)`` ([NR] eq. 6.4.9, [AS] 26.7.1), with the regularized
    incomplete beta ``I_x`` by its continued fraction ([NR] §6.4) and ``log B`` by
    ``math.lgamma`` with Stirling cancellation (:func:`_log_beta`).

    Parameters
    ----------
    t : float
        The point; ``+-inf`` give 1 and 0.
    df : float
        Degrees of freedom, finite and > 0 (need not be an integer).

    Returns
    -------
    float
        The probability, to ~2e-13 relative over df in [1, 1000] and |t| <= 1e3 (the lower
        tail keeps its relative precision down to the smallest double). Beyond df ~ 1e4 the
        continued fraction at ``x`` near 1 slowly loses digits: ~1e-11 at df = 1e5, ~1e-10 at
        df = 1e6.

    Raises
    ------
    ValueError
        ``df`` not finite and positive, or ``t`` NaN.
    """
    df = _check_df(df)
    t = float(t)
    if math.isnan(t):
        raise ValueError("t is NaN")
    if t == 0.0:
        return 0.5
    two_tail, inner = _t_tails(t, df)
    return 0.5 * two_tail if t < 0.0 else 0.5 + 0.5 * inner


def _t_two_sided_p(t: float, df: float) -> float:
    """``P(|T| >= |t|)``, the two-sided p-value of a t statistic (no ``2 * (1 - cdf)`` cancellation)."""
    return min(1.0, _t_tails(t, df)[0])


#: Newton steps of :func:`student_t_ppf` stop when the step in ``log|t|`` is below this
#: (a relative change of the quantile of ~4 ulps).
_PPF_STEP_TOL = 1e-15
_PPF_MAXIT = 200
#: ``log`` of the largest double: a quantile beyond ``-exp(_S_MAX)`` is ``-inf``.
_S_MAX = math.log(1.7976931348623157e308)


def _t_ppf_lower(q: float, df: float) -> float:
    """The quantile ``t < 0`` with ``P(T <= t) = q``, ``0 < q < 1/2``.

    Newton's method in ``s = log(-t)`` on the log of whichever probability is small at the
    root: the lower tail ``L(t) = P(T <= t)`` when ``q <= 1/4``, else the central part
    ``C(t) = 1/2 - L(t)`` (target ``1/2 - q``, exact in floating point for q in [1/4, 1/2]).
    Both logs are nearly linear in ``s`` (``L ~ |t|^-df`` in the tail, ``C ~ f(0) |t|`` near
    the centre), so Newton converges in a handful of steps from any guess; a bracket in ``s``
    is kept and a step leaving it is replaced by bisection, so it cannot diverge.

    The bracket starts from two bounds: the normal quantile ``|z_q| <= |t_q|`` (t is more
    dispersed than the normal) and the tail bound ``|t_q| <= (k df^((df-1)/2) / q)^(1/df)``,
    ``k = 1 / (sqrt(df) B(df/2, 1/2))``, from ``f(t) <= k (t^2/df)^(-(df+1)/2)``; both are
    checked and widened if rounding defeats them. The first point is the Cornish-Fisher
    expansion ([AS] 26.7.5), or the closed-form quantile for df = 1 and 2.
    """
    use_tail = q <= 0.25
    log_target = math.log(q) if use_tail else math.log(0.5 - q)

    def residual(s: float) -> tuple[float, float]:
        """``(g, dg/ds)``: g decreasing in s for the tail, increasing for the centre."""
        t = -math.exp(s)
        two_tail, inner = _t_tails(t, df)
        prob = 0.5 * two_tail if use_tail else 0.5 * inner
        if prob <= 0.0:  # underflow far out in the tail: only the sign matters
            return -math.inf, 0.0
        # d/ds log L = f(t) t / L and d/ds log C = -f(t) t / C, t = -e^s
        dlog = math.exp(_t_log_pdf(t, df) + s - math.log(prob))
        return math.log(prob) - log_target, (-dlog if use_tail else dlog)

    def increasing_in_s(g: float) -> float:
        """The residual oriented to increase with s (the tail residual decreases)."""
        return -g if use_tail else g

    z = -normal_ppf(q)  # |z_q| > 0
    log_k = -_log_beta(0.5 * df, 0.5) - 0.5 * math.log(df)
    s_tail = (log_k + 0.5 * (df - 1.0) * math.log(df) - math.log(q)) / df
    s_lo, s_hi = math.log(z) - 1e-3, min(max(s_tail, math.log(z)) + 1e-3, _S_MAX)
    step = 1.0
    while increasing_in_s(residual(s_lo)[0]) > 0.0:
        s_lo -= step
        step *= 2.0
    step = 1.0
    while increasing_in_s(residual(s_hi)[0]) < 0.0:
        if s_hi >= _S_MAX:  # the quantile is beyond the largest double (df << 1, tiny q)
            return -math.inf
        s_hi = min(s_hi + step, _S_MAX)
        step *= 2.0

    if df == 1.0:
        guess = 1.0 / math.tan(math.pi * q)
    elif df == 2.0:
        guess = (1.0 - 2.0 * q) / math.sqrt(2.0 * q * (1.0 - q))
    else:
        z2 = z * z
        g1 = (z2 + 1.0) * z / 4.0
        g2 = ((5.0 * z2 + 16.0) * z2 + 3.0) * z / 96.0
        g3 = (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) * z / 384.0
        g4 = ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) * z / 92160.0
        guess = z + (g1 + (g2 + (g3 + g4 / df) / df) / df) / df
    s = math.log(guess) if guess > 0.0 else 0.5 * (s_lo + s_hi)
    if not s_lo < s < s_hi:
        s = 0.5 * (s_lo + s_hi)

    for _ in range(_PPF_MAXIT):
        g, dg = residual(s)
        gi = increasing_in_s(g)
        if gi == 0.0:
            break
        if gi < 0.0:
            s_lo = s
        else:
            s_hi = s
        step_ok = math.isfinite(g) and dg != 0.0
        s_new = s - g / dg if step_ok else 0.5 * (s_lo + s_hi)
        if not s_lo < s_new < s_hi:
            s_new = 0.5 * (s_lo + s_hi)
        if abs(s_new - s) <= _PPF_STEP_TOL or s_new in (s_lo, s_hi):
            s = s_new
            break
        s = s_new
    return -math.exp(s)


def student_t_ppf(p: float, df: float) -> float:
    """Quantile ``t`` with ``P(T <= t) = p`` of Student's t distribution.

    Solved on :func:`student_t_cdf` by a safeguarded Newton iteration (see
    :func:`_t_ppf_lower`); ``p > 1/2`` by the symmetry ``t_p = -t_{1-p}`` (``1 - p`` is exact
    in floating point there).

    Parameters
    ----------
    p : float
        Probability in [0, 1]; 0 and 1 give ``-inf`` and ``inf``.
    df : float
        Degrees of freedom, finite and > 0.

    Returns
    -------
    float
        The quantile, to ~1e-13 relative for df in [1, 1000], p in [1e-10, 1 - 1e-10];
        ``-inf`` or ``inf`` when it lies beyond the largest double (df well below 1, tiny p).

    Raises
    ------
    ValueError
        ``p`` outside [0, 1] or NaN, or ``df`` not finite and positive.
    """
    df = _check_df(df)
    p = float(p)
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"p must be in [0, 1], got {p}")
    if p == 0.0:
        return -math.inf
    if p == 1.0:
        return math.inf
    if p == 0.5:
        return 0.0
    if p > 0.5:
        return -_t_ppf_lower(1.0 - p, df)
    return _t_ppf_lower(p, df)


# Acklam's rational approximation (numerator a, c; denominator b, d), [Acklam]
_ACKLAM_A = (
    -3.969683028665376e01,
    2.209460984245205e02,
    -2.759285104469687e02,
    1.383577518672690e02,
    -3.066479806614716e01,
    2.506628277459239e00,
)
_ACKLAM_B = (
    -5.447609879822406e01,
    1.615858368580409e02,
    -1.556989798598866e02,
    6.680131188771972e01,
    -1.328068155288572e01,
)
_ACKLAM_C = (
    -7.784894002430293e-03,
    -3.223964580411365e-01,
    -2.400758277161838e00,
    -2.549671010266260e00,
    4.374664141464968e00,
    2.938163982698783e00,
)
_ACKLAM_D = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)
_ACKLAM_P_LOW = 0.02425
_SQRT2 = math.sqrt(2.0)
_SQRT2PI = math.sqrt(2.0 * math.pi)


def normal_ppf(p: float) -> float:
    """Standard normal quantile ``Phi^-1(p)``.

    Acklam's rational approximation ([Acklam]; relative error 1.15e-9), central for
    ``0.02425 <= p <= 1/2`` in ``q = p - 1/2``, in ``sqrt(-2 log p)`` below, then one Halley
    step on ``e = Phi(x) - p``: ``u = e sqrt(2 pi) exp(x^2 / 2)``, ``x <- x - u / (1 + x u / 2)``
    (cubic convergence: one step reaches the accuracy of ``math.erfc``). The residual uses
    ``Phi(x) = erfc(-x / sqrt 2) / 2`` in the tail and ``Phi(x) - 1/2 = erf(x / sqrt 2) / 2``
    against the exact ``p - 1/2`` in the centre, so a quantile near 0 keeps its relative
    precision. ``p > 1/2`` by the symmetry ``Phi^-1(p) = -Phi^-1(1 - p)``.

    Parameters
    ----------
    p : float
        Probability in [0, 1]; 0 and 1 give ``-inf`` and ``inf``.

    Returns
    -------
    float
        The quantile, ~1e-15 relative.

    Raises
    ------
    ValueError
        ``p`` outside [0, 1] or NaN.
    """
    p = float(p)
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"p must be in [0, 1], got {p}")
    if p == 0.0:
        return -math.inf
    if p == 1.0:
        return math.inf
    if p == 0.5:
        return 0.0
    if p > 0.5:
        return -normal_ppf(1.0 - p)  # 1 - p is exact for p in [1/2, 1]
    if p < _ACKLAM_P_LOW:
        r = math.sqrt(-2.0 * math.log(p))
        x = _poly(_ACKLAM_C, r) / (_poly(_ACKLAM_D, r) * r + 1.0)
        e = 0.5 * math.erfc(-x / _SQRT2) - p
    else:
        q = p - 0.5
        r = q * q
        x = _poly(_ACKLAM_A, r) * q / (_poly(_ACKLAM_B, r) * r + 1.0)
        e = 0.5 * math.erf(x / _SQRT2) - q
    u = e * _SQRT2PI * math.exp(0.5 * x * x)
    return x - u / (1.0 + 0.5 * x * u)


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
    return PairedComparison(n, mean, mean - half, mean + half, t, _t_two_sided_p(t, n - 1))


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


def better_from_pairwise(comparisons: Iterable[Mapping[str, Any]]) -> Callable[[str, str], bool]:
    """The relation "x is significantly better than y" of :func:`pairwise`'s comparisons.

    Scores are lower-is-better, so for a comparison of ``a`` with ``b``: ``a`` is better
    than ``b`` when it is significant and ``mean_difference < 0``, ``b`` better than ``a``
    when significant and ``mean_difference > 0``. Pairs not compared are never better.

    Parameters
    ----------
    comparisons : iterable of mapping
        Dicts with keys ``a``, ``b``, ``mean_difference`` and ``significant``.

    Returns
    -------
    callable
        ``better(x, y) -> bool``, for :func:`rank_groups`.
    """
    wins: set[tuple[str, str]] = set()
    for comp in comparisons:
        md = comp["mean_difference"]
        if not comp["significant"] or md is None:
            continue
        if md < 0.0:
            wins.add((comp["a"], comp["b"]))
        elif md > 0.0:
            wins.add((comp["b"], comp["a"]))

    def better(x: str, y: str) -> bool:
        return (x, y) in wins

    return better


# ----------------------------------------------------------------------------- ranks


def rank_groups(scores: Mapping[str, float | None], better: Callable[[str, str], bool]) -> dict[str, str]:
    """Rank group of each entrant: the ranks it could take given the significant differences.

    For entrant ``e`` of ``K``: ``rank_lo = 1 + #{x : better(x, e)}`` and
    ``rank_hi = K - #{x : better(e, x)}`` (the rank interval of [KWW] from pairwise
    comparisons): only the entrants shown to be better can certainly rank before it, and
    only those shown worse certainly after. The label is ``"3"`` when ``rank_lo == rank_hi``,
    else ``"2-4"``.

    Properties: entrants with the same relations to everyone (e.g. identical scores)
    always share a group, whatever their point scores; with no significant pair every
    entrant is ``"1-K"``; an entrant significantly better than all others is ``"1"``.

    Parameters
    ----------
    scores : mapping of str to float or None
        Each entrant's point score (lower is better). It orders the result only; the
        groups come from ``better`` alone.
    better : callable
        ``better(x, y)``: ``x`` is significantly better than ``y`` (e.g.
        :func:`better_from_pairwise`). It must be asymmetric; it is not called with
        ``x == y``.

    Returns
    -------
    dict of str to str
        ``{entrant: label}``, ordered by score (ties and ``None``/NaN last, keeping the
        input order among equals).

    Raises
    ------
    ValueError
        ``better`` holds both ways for a pair.
    """
    names = list(scores)
    k = len(names)
    above = dict.fromkeys(names, 0)  # entrants significantly better than the key
    below = dict.fromkeys(names, 0)  # entrants significantly worse than the key
    for i, x in enumerate(names):
        for y in names[i + 1 :]:
            xy, yx = bool(better(x, y)), bool(better(y, x))
            if xy and yx:
                raise ValueError(f"better() holds both ways for {x!r} and {y!r}")
            if xy:
                below[x] += 1
                above[y] += 1
            elif yx:
                below[y] += 1
                above[x] += 1

    def order_key(item: tuple[int, str]) -> tuple[bool, float, int]:
        idx, name = item
        s = scores[name]
        missing = s is None or not math.isfinite(float(s))
        return (missing, 0.0 if missing else float(s), idx)

    groups = {}
    for _, name in sorted(enumerate(names), key=order_key):
        lo, hi = 1 + above[name], k - below[name]
        groups[name] = str(lo) if lo == hi else f"{lo}-{hi}"
    return groups


def group_sort_key(label: str) -> tuple[int, int]:
    """Sort key of a rank-group label: ``"3" -> (3, 3)``, ``"2-4" -> (2, 4)``.

    Sorting by it puts the groups in order of their best rank, then of their worst, so
    ``"1" < "1-3" < "2" < "2-4" < "10"`` (a plain string sort would put ``"10"`` first).

    Raises
    ------
    ValueError
        ``label`` is not ``"<int>"`` or ``"<int>-<int>"``.
    """
    parts = label.split("-")
    if len(parts) not in (1, 2) or not all(part.isdigit() for part in parts):
        raise ValueError(f"not a rank-group label: {label!r}")
    lo, hi = int(parts[0]), int(parts[-1])
    return lo, hi


def pareto_front(points: Mapping[str, tuple[float | None, float | None]]) -> list[str]:
    """Labels of the points not dominated by any other (both coordinates lower is better).

    ``p`` dominates ``q`` when ``p_i <= q_i`` in both coordinates and ``p_i < q_i`` in at
    least one; equal points do not dominate each other, so both stay on the front. A point
    with a ``None`` or non-finite coordinate (an entrant without that figure) is never on
    the front and dominates nothing.

    Parameters
    ----------
    points : mapping of str to (float or None, float or None)
        Each entrant's two scores.

    Returns
    -------
    list of str
        The front, in the mapping's order.
    """
    finite: dict[str, tuple[float, float]] = {}
    for name, (x, y) in points.items():
        if x is None or y is None:
            continue
        fx, fy = float(x), float(y)
        if math.isfinite(fx) and math.isfinite(fy):
            finite[name] = (fx, fy)

    def dominates(p: tuple[float, float], q: tuple[float, float]) -> bool:
        return p[0] <= q[0] and p[1] <= q[1] and (p[0] < q[0] or p[1] < q[1])

    return [name for name, q in finite.items() if not any(dominates(p, q) for p in finite.values())]
