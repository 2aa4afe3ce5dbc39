"""A tuning search space: the ``--space`` syntax of ``auv-mj tune`` and of ``controllers[i].tune.space``.

``params.kp=[1, 50, log]`` searches the controller parameter ``kp`` between 1 and 50 on a
log scale; the flags are ``log``, ``int`` (an integer range) and ``scale`` (a factor on
the values written in the entry). The scenario schema checks a ``tune.space`` with
:func:`parse_space`; :mod:`auv_mj.studies.tune` searches the dimensions it returns.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import yaml

from auv_mj import limits
from auv_mj.scenario.values import parse_number


@dataclass(frozen=True)
class SearchDim:
    """One searched parameter: ``key`` inside the controller entry (``params.NAME``)."""

    key: str
    low: float
    high: float
    log: bool = False
    integer: bool = False
    #: a factor on the entry's written value (``written``, bound by
    #: :func:`auv_mj.studies.tune.bind_scales`)
    scale: bool = False
    written: float | tuple[float, ...] | None = None

    @property
    def name(self) -> str:
        """The parameter's name (``kp`` for ``params.kp``, ``kp_scale`` for a scale
        dimension), as trials and ``best`` list it."""
        name = self.key.removeprefix("params.")
        return f"{name}_scale" if self.scale else name

    def value(self, sampled: float) -> Any:
        """The parameter value a trial sets: ``sampled``, or the written value times it."""
        if not self.scale:
            return sampled
        if self.written is None:
            raise ValueError(f"{self.key}: a scale dimension needs the entry's written value "
                             "(bind_scales)")
        if isinstance(self.written, tuple):
            return [float(sampled) * w for w in self.written]
        return float(sampled) * self.written

    def as_dict(self) -> dict[str, Any]:
        out = {"key": self.key, "low": self.low, "high": self.high, "log": self.log,
               "int": self.integer}
        if self.scale:
            out.update(scale=True, written=self.written)
        return out


def parse_space(items: Iterable[str]) -> list[SearchDim]:
    """``["params.kp=[1, 50, log]", "params.ki=[0, 5]", "params.n=[2, 8, int]"]`` -> dims
    (flag ``scale``: a factor on the entry's written value, see
    :func:`auv_mj.studies.tune.bind_scales`).

    Raises ``ValueError`` naming the item: not ``params.NAME=[LOW, HIGH(, log|int)...]``,
    non-numeric or non-finite bounds, an empty range (``LOW >= HIGH``), ``log`` with
    ``LOW <= 0``, or a parameter given twice.
    """
    dims: list[SearchDim] = []
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        form = "expected params.NAME=[LOW, HIGH] with optional flags log, int, scale"
        try:  # the scenario files' limits: no nesting or alias bomb
            values = limits.load_yaml(raw) if sep else None
        except limits.YAMLLimitError as exc:
            raise ValueError(f"{form}, got a value that is not valid YAML: {exc.problem}") from None
        except yaml.YAMLError:
            values = None
        if (not key.startswith("params.") or len(key.split(".")) != 2 or not key[7:]
                or not isinstance(values, list) or len(values) < 2):
            raise ValueError(f"{form}, got {item!r}")
        low, high, *flags = values
        # YAML 1.1 reads 1e-3 as a string: accepted as a number, as in scenario files
        low, high = (_number(v) for v in (low, high))
        bad_flags = [f for f in flags if not isinstance(f, str) or f not in ("log", "int", "scale")]
        if bad_flags:
            raise ValueError(f"{item!r}: unknown flag(s) {bad_flags}; expected log, int, scale")
        if "int" in flags and "scale" in flags:
            raise ValueError(f"{item!r}: a scale factor cannot be an int range")
        if not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                   for v in (low, high)):
            raise ValueError(f"{item!r}: expected finite numbers LOW and HIGH")
        if not low < high:
            raise ValueError(f"{item!r}: empty range, expected LOW < HIGH")
        if "log" in flags and low <= 0:
            raise ValueError(f"{item!r}: a log range needs LOW > 0")
        if "int" in flags and (int(low) != low or int(high) != high):
            raise ValueError(f"{item!r}: an int range needs integer bounds")
        if any(d.key == key for d in dims):  # noqa: B023 - evaluated at once
            raise ValueError(f"{key} is searched twice")
        dims.append(SearchDim(key, float(low), float(high), "log" in flags, "int" in flags,
                              "scale" in flags))
    if not dims:
        raise ValueError("expected at least one --space params.NAME=[LOW, HIGH]")
    return dims


def _number(value: Any) -> Any:
    """``value`` as a float if it is a number or a numeric string, else as it is (refused
    below with the expected form)."""
    if isinstance(value, str):
        try:
            return parse_number(value)
        except ValueError:
            return value
    return value
