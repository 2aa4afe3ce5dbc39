"""The scenario key ``randomize:``: values drawn afresh for every seed (domain randomisation).

A scenario file may map dotted keys (the keys ``--set`` takes: ``initial.pose.0``,
``vehicle.hydrodynamics.mass_matrix.2``, ``disturbances.dynamic.waves.1.phase``,
``controllers.0.params.kp.1``) to exactly one distribution each::

    randomize:
      initial.pose.0: {offset: [-0.5, 0.5]}                     # file's x + U[-0.5, 0.5) m
      initial.pose.5: {uniform: ["-30deg", "30deg"]}            # U[-30°, 30°), in rad
      vehicle.hydrodynamics.mass_matrix.0: {scale: [0.8, 1.2]}  # file's value x U[0.8, 1.2)
      disturbances.dynamic.waves.1.phase: {normal: [0, "10deg"]}  # N(0, (10°)^2), in rad

Distributions (bounds are finite numbers, numeric strings such as ``"1e-3"`` or angles
such as ``"10deg"``, read with :func:`auv_mj.scenario.values.parse_angle`):

- ``uniform: [lo, hi]``: a uniform draw in ``[lo, hi)``, ``lo <= hi``;
- ``normal: [mean, std]``: a normal draw, ``std >= 0``;
- ``offset: [lo, hi]``: the value written at the key plus a uniform draw in ``[lo, hi)``;
- ``scale: [lo, hi]``: the value written at the key times a uniform draw in ``[lo, hi)``.

``offset`` and ``scale`` need a number written at the key (an angle string where the
schema takes an angle, converted to radians). A key must name a number of the schema (or
lie inside ``controllers.<i>.params``); ``name``, ``description``, ``simulation.seed`` and
keys inside ``randomize`` itself cannot be randomized. An empty ``randomize: {}`` draws
nothing and is the same as no section.

Semantics: :func:`auv_mj.scenario.loader.scenario_from_dict` applies the draws to the raw mapping
after the ``--set`` overrides and before validation (:func:`apply_randomize`), so the drawn
values are validated like written ones, and every command that loads a scenario (run,
compare, sweep, tune, league) draws the same values for the same seed. The seed is the
scenario's ``simulation.seed``; each key draws from its own named stream
``RandomStreams(seed).stream("randomize:<key>")`` (:class:`auv_mj.streams.RandomStreams`),
so adding a key changes no other key's draw, and the run's other streams (``pose_noise``,
``current``, ``sea_state``) are untouched. The written value is a plain float (for
``offset``/``scale`` the final value). A drawn value the schema refuses is reported at its
key with the draw (:func:`explain_refusal`)::

    x.yaml: vehicle.hydrodynamics.mass_matrix.0: randomize drew -3.2, which is refused: ...

The validated scenario keeps the spec (``Scenario.randomize``) and the drawn values
(``Scenario.randomized``); summary entries of a scenario with draws hold them under
``"randomized"``.
"""

from __future__ import annotations

import math
import re
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Union

from pydantic import BaseModel

from auv_mj import limits
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.schema import Scenario
from auv_mj.scenario.values import (
    parse_angle,
    parse_int,
    parse_number,
    short_repr,
    unwrap_annotations,
)
from auv_mj.streams import RandomStreams

Kind = Literal["uniform", "normal", "offset", "scale"]
#: The distributions, and how their two parameters are written.
KINDS: dict[str, str] = {"uniform": "[lo, hi]", "normal": "[mean, std]",
                         "offset": "[lo, hi]", "scale": "[lo, hi]"}
#: Keys that cannot be randomized: the seed the draws come from, and the free-text labels.
FORBIDDEN_KEYS = frozenset({"simulation.seed", "name", "description"})
_INDEX_RE = re.compile(r"^(0|[1-9]\d*)$")  # canonical: one spelling per item, one stream


class RandomizeError(ValueError):
    """A problem with the ``randomize`` entry ``key`` (``""``: the section as a whole)."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(message)


@dataclass(frozen=True)
class Distribution:
    """One entry of ``randomize``: the dotted ``key`` and its distribution.

    Attributes
    ----------
    key : str
        Dotted key of the randomized value (also names its stream, ``randomize:<key>``).
    kind : {"uniform", "normal", "offset", "scale"}
        The distribution.
    a, b : float
        ``lo, hi`` (uniform, offset, scale) or ``mean, std`` (normal), in SI units
        (angles in rad).
    angle : bool
        Whether the schema reads the key as an angle (a written ``"10deg"`` is then read
        for ``offset``/``scale``).
    """

    key: str
    kind: Kind
    a: float
    b: float
    angle: bool = False

    @property
    def parts(self) -> tuple[str, ...]:
        return tuple(self.key.split("."))


def stream_name(key: str) -> str:
    """Name of the random stream of a randomized key: ``randomize:<key>``."""
    return f"randomize:{key}"


# ---------------------------------------------------------------------------------------
# The spec


def parse_spec(spec: Any) -> list[Distribution]:
    """The distributions of a ``randomize`` mapping, in file order.

    Parameters
    ----------
    spec : mapping or None
        ``{dotted.key: {kind: [a, b]}}`` as written; ``None`` or ``{}``: no draws.

    Raises
    ------
    RandomizeError
        Naming the entry: not a mapping, not exactly one known distribution, bounds that are
        not two finite numbers, ``lo > hi``, ``std < 0``, a forbidden key, or a key that is
        not a number of the scenario schema.
    """
    if spec is None:
        return []
    if not isinstance(spec, dict):
        raise RandomizeError("", "expected a mapping of dotted keys to distributions "
                                 "(e.g. initial.pose.0: {offset: [-0.5, 0.5]}), "
                                 f"got {short_repr(spec)}")
    return [_parse_entry(key, value) for key, value in spec.items()]


def normalized_spec(spec: Any) -> dict[str, dict[str, tuple[float, float]]] | None:
    """``spec`` checked by :func:`parse_spec`, bounds as floats (rad); ``None`` when empty.

    This is what ``Scenario.randomize`` holds; an empty section becomes ``None`` so that it
    is the same as no section everywhere (summaries, seed dependence).
    """
    dists = parse_spec(spec)
    return {d.key: {d.kind: (d.a, d.b)} for d in dists} or None


def _parse_entry(key: Any, value: Any) -> Distribution:
    if not isinstance(key, str):
        raise RandomizeError(str(key), f"expected a dotted key (a string), got {short_repr(key)}")
    try:  # the key is printed in errors and summaries
        limits.check_text(key, "dotted key", limits.MAX_NAME_LENGTH * 4)
    except ValueError as exc:
        raise RandomizeError("", str(exc)) from None
    parts = key.split(".")
    if not key or any(not p or p != p.strip() for p in parts):
        raise RandomizeError(key, "expected a dotted key like initial.pose.0, without empty "
                                  "parts or spaces")
    if len(parts) > limits.MAX_YAML_DEPTH:
        raise RandomizeError(key, f"expected a key of at most {limits.MAX_YAML_DEPTH} parts, "
                                  f"got {len(parts)}")
    if key in FORBIDDEN_KEYS or parts[0] == "randomize":
        why = ("the draws come from it" if key == "simulation.seed"
               else "it would randomize the draws themselves" if parts[0] == "randomize"
               else "it is a label, not a number")
        raise RandomizeError(key, f"expected a key that may be randomized; {key} may not ({why})")
    forms = ", ".join(f"{{{k}: {f}}}" for k, f in KINDS.items())
    if not isinstance(value, dict):
        raise RandomizeError(key, f"expected one distribution ({forms}), got {short_repr(value)}")
    if len(value) != 1:
        names = ", ".join(str(k) for k in value) or "none"
        raise RandomizeError(key, f"expected exactly one distribution ({forms}), got "
                                  f"{len(value)}: {names}")
    ((kind, bounds),) = value.items()
    if kind not in KINDS:
        raise RandomizeError(key, f"unknown distribution {short_repr(kind)}; expected one of: "
                                  f"{', '.join(KINDS)}")
    form = f"{kind}: {KINDS[kind]}"
    if not isinstance(bounds, list | tuple) or len(bounds) != 2:
        raise RandomizeError(key, f"expected {form} (two values), got {short_repr(bounds)}")
    try:
        a, b = (parse_angle(v) for v in bounds)
    except ValueError:
        raise RandomizeError(key, f"expected {form} of two finite numbers (or angles like "
                                  f"'10deg'), got {short_repr(list(bounds))}") from None
    if kind == "normal":
        if b < 0:
            raise RandomizeError(key, f"expected std >= 0 in {form}, got {short_repr(list(bounds))}")
    elif a > b:
        raise RandomizeError(key, f"expected lo <= hi in {form}, got {short_repr(list(bounds))}")
    elif not math.isfinite(b - a):  # numpy's uniform draws lo + (hi - lo) u
        raise RandomizeError(key, f"expected a finite width hi - lo in {form}, got "
                                  f"{short_repr(list(bounds))}")
    angle = _check_schema_key(key, parts)
    return Distribution(key, kind, a, b, angle)


def _models(tp: Any) -> list[type[BaseModel]]:
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    if typing.get_origin(tp) in (Union, types.UnionType):  # the reference variants
        return [a for a in typing.get_args(tp) if isinstance(a, type) and issubclass(a, BaseModel)]
    return []


def _holds_number(tp: Any) -> bool:
    if tp is Any or tp in (float, int):
        return True
    origin = typing.get_origin(tp)
    if origin is tuple:  # a whole vector: only a broadcasting one takes a number
        return True
    if origin in (Union, types.UnionType):
        return any(_holds_number(unwrap_annotations(a, [])[0]) for a in typing.get_args(tp))
    return False


def _check_schema_key(key: str, parts: Sequence[str]) -> bool:
    """Refuse a key that is not a number of the scenario schema; whether it is an angle.

    Below ``controllers.<i>.params`` (free keyword parameters) every key is accepted; the
    value there is checked by the controller.
    """
    tp: Any = Scenario
    meta: list[Any] = []
    for depth, part in enumerate(parts):
        here = ".".join(parts[:depth]) or "the top level"
        tp, meta = unwrap_annotations(tp, meta)
        if tp is Any or typing.get_origin(tp) is dict:
            return False
        models = _models(tp)
        if models:
            owners = [m for m in models if part in m.model_fields]
            if not owners:
                known = list(dict.fromkeys(f for m in models for f in m.model_fields))
                raise RandomizeError(key, f"expected a scenario key: {here} has no key {part!r} "
                                          f"(expected one of: {', '.join(known)})")
            info = owners[0].model_fields[part]
            tp, meta = info.annotation, list(info.metadata)
            continue
        origin = typing.get_origin(tp)
        if origin in (list, tuple):
            args = typing.get_args(tp)
            n = None if origin is list or args[-1] is Ellipsis else len(args)
            if not _INDEX_RE.match(part) or (n is not None and int(part) >= n):
                span = "0, 1, ..." if n is None else f"0..{n - 1}"
                raise RandomizeError(key, f"expected a list index ({span}) after {here}, "
                                          f"got {part!r}")
            tp, meta = (args[0] if n is None else args[int(part)]), []
            continue
        raise RandomizeError(key, f"expected a scenario key: {here} holds a value, not a "
                                  "section or a list")
    tp, meta = unwrap_annotations(tp, meta)
    if not _holds_number(tp):
        what = "a section" if _models(tp) else "a list" if typing.get_origin(tp) is list else (
            "a mapping" if typing.get_origin(tp) is dict else "text")
        raise RandomizeError(key, f"expected a key holding a number, {key} holds {what}")
    return any(getattr(m, "func", None) is parse_angle for m in meta)


# ---------------------------------------------------------------------------------------
# Drawing and applying


def draw(dist: Distribution, seed: int, base: float | None = None) -> float:
    """The final value of ``dist`` for ``seed`` (a Python float).

    Parameters
    ----------
    dist : the distribution.
    seed : ``simulation.seed``; the draw is the first of the stream ``randomize:<key>``.
    base : the value written at the key (SI units, rad); required by ``offset``/``scale``.

    Returns
    -------
    float
        ``uniform``/``normal``: the draw; ``offset``: ``base + u``; ``scale``: ``base * u``.
    """
    rng = RandomStreams(seed).stream(stream_name(dist.key))
    if dist.kind == "normal":
        x = float(rng.normal(dist.a, dist.b))
    else:
        x = float(rng.uniform(dist.a, dist.b))
    if dist.kind in ("offset", "scale"):
        if base is None:
            raise ValueError(f"{dist.kind} needs the value written at {dist.key}")
        x = base + x if dist.kind == "offset" else base * x
    return x


def spec_seed(data: Mapping[str, Any]) -> int | None:
    """The raw mapping's ``simulation.seed`` (default 0), or None when it is not valid."""
    sim = data.get("simulation")
    if not isinstance(sim, dict):
        return None  # validation reports the section; nothing to draw into
    try:
        seed = parse_int(sim.get("seed", 0))
    except ValueError:
        return None
    return seed if seed >= 0 else None


def apply_randomize(data: dict[str, Any], file: str | Path = "<dict>") -> dict[str, float]:
    """Draw every ``randomize`` entry of the raw mapping ``data`` and write it in place.

    Parameters
    ----------
    data : the raw scenario mapping (after overrides); modified in place.
    file : the scenario file, for errors.

    Returns
    -------
    dict
        ``{dotted key: written value}`` in file order; ``{}`` without draws, or when
        ``simulation.seed`` is not valid (validation then reports it).

    Raises
    ------
    ScenarioError
        At ``randomize.<key>``: a malformed entry (:func:`parse_spec`), a path that the file
        cannot hold (an index beyond a list, a key inside a number), ``offset``/``scale``
        without a number written at the key, or a non-finite draw.
    """
    try:
        dists = parse_spec(data.get("randomize"))
        seed = spec_seed(data) if dists else None
        if seed is None:
            return {}
        out: dict[str, float] = {}
        for dist in dists:
            node, where = _locate(data, dist)
            base = _base(node, where, dist) if dist.kind in ("offset", "scale") else None
            value = draw(dist, seed, base)
            if not math.isfinite(value):
                raise RandomizeError(dist.key, f"expected a finite draw, got {value} (narrow "
                                               f"the {dist.kind} bounds)")
            node[where] = value
            out[dist.key] = value
    except RandomizeError as exc:
        raise ScenarioError(file, ".".join(filter(None, ("randomize", exc.key))),
                            str(exc)) from None
    return out


def _locate(data: dict[str, Any], dist: Distribution) -> tuple[Any, Any]:
    """The container and key (or index) of ``dist.key`` in ``data``.

    ``uniform``/``normal`` create missing mappings on the way, as ``--set`` does (a missing
    list cannot be made up); ``offset``/``scale`` need the whole path written.
    """
    key, parts = dist.key, dist.parts
    create = dist.kind in ("uniform", "normal")
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, dict):
            slot: Any = part
            if last:
                return node, slot
            child = node.get(part)
        elif isinstance(node, list):
            if not _INDEX_RE.match(part) or int(part) >= len(node):
                span = f"0..{len(node) - 1}" if node else "none: the list is empty"
                raise RandomizeError(key, f"expected a list index at {where} ({span}), "
                                          f"got {part!r}")
            slot = int(part)
            if last:
                return node, slot
            child = node[slot]
        else:
            holder = ".".join(parts[:depth])
            raise RandomizeError(key, f"cannot set a key inside {holder}, which holds "
                                      f"{short_repr(node)}, not a mapping or a list")
        if child is None:
            if not create:
                raise _missing(dist)
            if _INDEX_RE.match(parts[depth + 1]):
                raise RandomizeError(key, f"expected a list written at {where} (randomize draws "
                                          "one of its items), found none")
            child = node[slot] = {}  # as --set: a missing section (or null) is created
        node = child
    raise AssertionError("unreachable: a key has at least one part")


def _missing(dist: Distribution) -> RandomizeError:
    return RandomizeError(dist.key, f"expected a number written at {dist.key} ({dist.kind} "
                                    "changes the file's value), found none")


def _base(node: Any, where: Any, dist: Distribution) -> float:
    if isinstance(node, dict) and node.get(where) is None:
        raise _missing(dist)
    value = node[where]
    try:
        return parse_angle(value) if dist.angle else parse_number(value)
    except ValueError:
        what = "a number (or an angle like '10deg')" if dist.angle else "a number"
        raise RandomizeError(dist.key, f"expected {what} written at {dist.key} for "
                                       f"{dist.kind}, got {short_repr(value)}") from None


# ---------------------------------------------------------------------------------------
# Refusals


def explain_refusal(error: ScenarioError, drawn: Mapping[str, float]) -> ScenarioError:
    """``error`` (from validation) with every message at a drawn key naming the draw.

    An error at a drawn key reads ``randomize drew V, which is refused: ...``; one at a list
    or section holding drawn keys names them (``randomize drew K = V, ...``); one at a
    sibling of a drawn key (e.g. ``simulation.duration`` when ``simulation.dt`` was drawn)
    ends with the draws of that section.
    """
    if not drawn:
        return error
    errors = [(key, _explained(key, message, drawn)) for key, message in error.errors]
    return ScenarioError(error.file, errors[0][0], errors[0][1], errors, error.line)


def _explained(key: str, message: str, drawn: Mapping[str, float]) -> str:
    if key in drawn:
        return f"randomize drew {drawn[key]:.6g}, which is refused: {message}"
    inner = [k for k in drawn if k.startswith(key + ".")]
    if inner:
        values = ", ".join(f"{k} = {drawn[k]:.6g}" for k in inner)
        return f"randomize drew {values}, which is refused: {message}"
    parent = key.rpartition(".")[0]
    near = [k for k in drawn if parent and k.startswith(parent + ".")]
    if near:
        return message + " (randomize drew " + ", ".join(f"{k} = {drawn[k]:.6g}"
                                                         for k in near) + ")"
    return message
