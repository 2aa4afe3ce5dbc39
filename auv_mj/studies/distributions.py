"""The distributions the league's statistics need: Student's t and the normal quantile.

Pure Python on top of ``math`` (no scipy at run time; the tests use ``scipy.stats`` as the
oracle of every number).

===============================  =========================================================
function                         what it computes
===============================  =========================================================
:func:`student_t_cdf`            Student-t CDF through the regularized incomplete beta
:func:`student_t_ppf`            its inverse (safeguarded Newton on the CDF)
:func:`student_t_two_sided_p`    the two-sided p-value ``P(|T| >= |t|)``
:func:`normal_ppf`               standard normal quantile (Acklam + one Halley step)
===============================  =========================================================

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
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["normal_ppf", "student_t_cdf", "student_t_ppf", "student_t_two_sided_p"]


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


def student_t_two_sided_p(t: float, df: float) -> float:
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
