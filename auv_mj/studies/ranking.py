"""Rank groups and Pareto fronts of the league, from its pairwise comparisons.

=============================  ===========================================================
function                       what it computes
=============================  ===========================================================
:func:`better_from_pairwise`   the "significantly better" relation of the comparisons of
                               :func:`auv_mj.studies.statistics.pairwise`
:func:`rank_groups`            rank intervals ("1", "2-4") from that relation
:func:`group_sort_key`         the order of those groups
:func:`pareto_front`           the non-dominated entrants of two lower-is-better scores
=============================  ===========================================================

References
----------
.. [KWW] M. Klein, T. Wright, J. Wieczorek, "A joint confidence region for an overall
   ranking of populations", J. R. Stat. Soc. C 69 (2020) 589-606.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["better_from_pairwise", "group_sort_key", "pareto_front", "rank_groups"]


def better_from_pairwise(comparisons: Iterable[Mapping[str, Any]]) -> Callable[[str, str], bool]:
    """The relation "x is significantly better than y" of the comparisons of
    :func:`auv_mj.studies.statistics.pairwise`.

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
