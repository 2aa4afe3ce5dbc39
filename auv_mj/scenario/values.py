"""Scenario values: numbers, angles, integers and vectors as a YAML file writes them.

The parsers raise ``ValueError`` with the message a user sees (the error translation of
:mod:`auv_mj.scenario.errors` puts the file and the dotted key in front of it); the
annotated types below attach them to the fields of :mod:`auv_mj.scenario.schema`, whose
sections all derive from :class:`SpecModel`.

Value rules (YAML 1.1 pitfalls):

- A number written ``1e-3`` is a *string* under YAML 1.1. Every numeric field accepts a
  string holding a plain decimal number (``"1e-3"``, ``" 2.5 "``) and converts it to float
  explicitly (:func:`parse_number`); anything else (``"fast"``, ``"nan"``) is an error.
  Booleans are never numbers (YAML reads ``off``/``no`` as False). Strings of that form
  inside ``controllers[*].params`` are converted the same way
  (:func:`numeric_strings_to_float`).
- ``012`` loads as the integer 10 (octal) before validation can see it: write ``12``.
- Angles (pose angles, constant-reference angles, phases) take radians as plain numbers,
  or strings with a unit suffix: ``"45deg"``, ``"0.5rad"`` (:func:`parse_angle`). Internally
  everything is radians.
"""

from __future__ import annotations

import math
import re
import types
import typing
from collections.abc import Callable, Sequence
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_NUMBER_RE = re.compile(rf"^\s*({_NUMBER})\s*$")
_ANGLE_RE = re.compile(rf"^\s*({_NUMBER})\s*(deg|rad)?\s*$")


def short_repr(value: Any, width: int = 60) -> str:
    """``repr(value)``, cut to ``width`` characters (``...`` at the end) for a message."""
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


# ---------------------------------------------------------------------------------------
# Parsers


def parse_number(value: Any) -> float:
    """A finite float from a number or a numeric string (``"1e-3"`` -> 0.001).

    YAML 1.1 loads ``1e-3`` as a string; it is accepted here on purpose. Booleans, other
    strings and non-finite values raise ``ValueError``.
    """
    if isinstance(value, bool):
        raise ValueError(
            f"expected a number, got the boolean {value!r} (YAML reads yes/no/on/off as booleans)"
        )
    if isinstance(value, int | float | np.integer | np.floating):
        try:
            out = float(value)
        except OverflowError:  # an int beyond 1.8e308
            raise ValueError(f"expected a finite number, got {short_repr(value)}") from None
    elif isinstance(value, str) and (m := _NUMBER_RE.match(value)):
        out = float(m.group(1))
    else:
        raise ValueError(f"expected a number, got {value!r}")
    if not math.isfinite(out):
        raise ValueError(f"expected a finite number, got {value!r}")
    return out


def parse_angle(value: Any) -> float:
    """An angle in radians from a number (radians) or ``"45deg"`` / ``"0.5rad"``."""
    if isinstance(value, str):
        m = _ANGLE_RE.match(value)
        if not m:
            raise ValueError(
                f"expected an angle (a number in rad, or a string like '45deg' or '0.5rad'), "
                f"got {value!r}"
            )
        number = float(m.group(1))
        angle = math.radians(number) if m.group(2) == "deg" else number
        if not math.isfinite(angle):  # '1e400deg': finite after the unit, not before
            raise ValueError(f"expected a finite angle, got {value!r}")
        return angle
    try:
        return parse_number(value)
    except ValueError:
        raise ValueError(
            f"expected an angle (a number in rad, or a string like '45deg'), got {value!r}"
        ) from None


def parse_int(value: Any) -> int:
    """An integer from an int, an integral float or a numeric string; never a boolean."""
    if isinstance(value, bool):
        raise ValueError(
            f"expected an integer, got the boolean {value!r} (YAML reads yes/no/on/off as booleans)"
        )
    if isinstance(value, int | np.integer):
        return int(value)
    number = parse_number(value)
    if number != int(number):
        raise ValueError(f"expected an integer, got {value!r}")
    return int(number)


def parse_rrd_rate(value: Any) -> float | Literal["full"]:
    """A recording rate: a positive number of Hz, or ``"full"`` (every physics step)."""
    if isinstance(value, str) and value.strip().lower() == "full":
        return "full"
    try:
        rate = parse_number(value)
    except ValueError:
        raise ValueError(
            f"expected a positive rate in Hz or 'full' (every step), got {value!r}") from None
    if rate <= 0:
        raise ValueError(f"expected a positive rate in Hz or 'full' (every step), got {value!r}")
    return rate


def as_list(n: int, broadcast: bool = False) -> Callable[[Any], Any]:
    """Before-validator: ``value`` must be a list of ``n`` items (a scalar broadcasts)."""

    def check(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, list | tuple):
            if len(value) != n:
                raise ValueError(f"expected {n} values, got {len(value)}")
            return tuple(value)
        if broadcast and not isinstance(value, dict | str | bool):
            return (value,) * n
        if broadcast and isinstance(value, str) and _NUMBER_RE.match(value):
            return (value,) * n
        what = "a number or a list of" if broadcast else "a list of"
        raise ValueError(f"expected {what} {n} values, got {value!r}")

    return check


def numeric_strings_to_float(value: Any) -> Any:
    """Convert ``"1e-3"``-like strings (YAML 1.1) to floats, recursively."""
    if isinstance(value, str) and _NUMBER_RE.match(value):
        return float(value)
    if isinstance(value, dict):
        return {k: numeric_strings_to_float(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [numeric_strings_to_float(v) for v in value]
    return value


# ---------------------------------------------------------------------------------------
# Annotated types

Float = Annotated[float, BeforeValidator(parse_number)]
PosFloat = Annotated[float, BeforeValidator(parse_number), Field(gt=0)]
NonNegFloat = Annotated[float, BeforeValidator(parse_number), Field(ge=0)]
Angle = Annotated[float, BeforeValidator(parse_angle)]
Int = Annotated[int, BeforeValidator(parse_int)]

Vec2 = Annotated[tuple[Float, Float], BeforeValidator(as_list(2))]
Vec3 = Annotated[tuple[Float, Float, Float], BeforeValidator(as_list(3))]
Angles3 = Annotated[tuple[Angle, Angle, Angle], BeforeValidator(as_list(3))]
Vec6 = Annotated[tuple[Float, Float, Float, Float, Float, Float], BeforeValidator(as_list(6))]
PosVec6 = Annotated[
    tuple[PosFloat, PosFloat, PosFloat, PosFloat, PosFloat, PosFloat],
    BeforeValidator(as_list(6)),
]
NonNegVec6 = Annotated[
    tuple[NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat],
    BeforeValidator(as_list(6)),
]
#: ``[x, y, z, phi, theta, psi]``: m for positions, angles as :func:`parse_angle`.
Pose = Annotated[tuple[Float, Float, Float, Angle, Angle, Angle], BeforeValidator(as_list(6))]

#: MuJoCo's largest state value (``mjMAXVAL``): it resets a qpos or qvel beyond it to the
#: model's initial state (with a warning), so no bound may admit a state past it.
MUJOCO_MAX_STATE = 1e10
BoundFloat = Annotated[float, BeforeValidator(parse_number), Field(gt=0, le=MUJOCO_MAX_STATE)]

#: Largest current speed a scenario may ask for (m/s): beyond any ocean current.
MAX_CURRENT_SPEED = 10.0
SpeedFloat = Annotated[float, BeforeValidator(parse_number), Field(ge=0, le=MAX_CURRENT_SPEED)]
VerticalAngle = Annotated[float, BeforeValidator(parse_angle),
                          Field(ge=-math.pi / 2, le=math.pi / 2)]


class SpecModel(BaseModel):
    """The base of every scenario section: unknown keys are errors.

    A section's ``title`` (a class keyword, ``class VehicleSpec(SpecModel, title="Vehicle")``)
    is the name pydantic's "expected a mapping" message prints (``instance of Vehicle``),
    so the messages name the section as they did before the classes were called ``*Spec``.
    """

    model_config = ConfigDict(extra="forbid")


def unwrap_annotations(tp: Any, meta: Sequence[Any] = ()) -> tuple[Any, list[Any]]:
    """``tp`` without ``Annotated`` and ``Optional``, and the metadata collected on the way
    (validators, ``Field`` constraints), after ``meta``."""
    found = list(meta)
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            args = typing.get_args(tp)
            tp, found = args[0], [*found, *args[1:]]
            continue
        if origin in (Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) == 1:
                tp = args[0]
                continue
        return tp, found
