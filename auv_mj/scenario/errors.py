"""Scenario errors: :class:`ScenarioError`, and pydantic's errors translated into it.

Every problem of a scenario is reported as one line naming the file, the dotted key and
what was expected there::

    scenarios/x.yaml: simulation.dt: expected a number, got 'fast'

:func:`to_scenario_error` turns a pydantic ``ValidationError`` into that form: it walks
the error's location through the schema (so that the tags of the reference union do not
appear in the key, and an unknown key lists the known ones). A model validator points at
one of its own keys by raising :class:`KeyedValueError`.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Union

from pydantic import BaseModel, ValidationError

from auv_mj.scenario.values import short_repr, unwrap_annotations


class ScenarioError(Exception):
    """A scenario file (or dict, or ``--set`` override) is invalid.

    Attributes
    ----------
    file : str
        The scenario file (or ``"<dict>"``).
    key : str
        Dotted key of the first problem (``simulation.dt``, ``controllers.1.name``), or
        ``"--set"`` for a malformed override, ``"line N"`` for a YAML syntax error.
    expected : str
        What was expected there (the message of the first problem).
    errors : list of (key, message)
        Every problem found; ``str()`` prints one ``"<file>: <key>: <message>"`` line each.
    line : int or None
        1-based line of a YAML syntax error.
    """

    def __init__(
        self, file: str | Path, key: str, expected: str,
        errors: Sequence[tuple[str, str]] | None = None, line: int | None = None,
    ) -> None:
        self.file = str(file)
        self.key = key
        self.expected = expected
        self.errors = list(errors) if errors else [(key, expected)]
        self.line = line
        super().__init__(str(self))

    def __str__(self) -> str:
        return "\n".join(f"{self.file}: {k}: {m}" for k, m in self.errors)

    def __reduce__(self) -> tuple[Any, ...]:  # picklable across process pools
        return (type(self), (self.file, self.key, self.expected, self.errors, self.line))


class KeyedValueError(ValueError):
    """Raised by a model validator to point at a sub-key of the model being validated."""

    def __init__(self, sub_key: Sequence[str | int], message: str) -> None:
        self.sub_key = tuple(sub_key)
        super().__init__(message)


# ---------------------------------------------------------------------------------------
# Translation


def _unwrap(tp: Any) -> Any:
    return unwrap_annotations(tp)[0]


def _walk(loc: Sequence[str | int], root: type[BaseModel]) -> tuple[list[str], Any]:
    """Dotted-key parts for a pydantic ``loc`` (tags of unions dropped) and the final type."""
    tp: Any = root
    parts: list[str] = []
    for comp in loc:
        tp = _unwrap(tp) if tp is not None else None
        if isinstance(tp, type) and issubclass(tp, BaseModel) and comp in tp.model_fields:
            tp = tp.model_fields[comp].annotation
        elif typing.get_origin(tp) in (list, tuple) and isinstance(comp, int):
            args = typing.get_args(tp)
            tp = args[0] if typing.get_origin(tp) is list or args[-1] is Ellipsis else (
                args[comp] if comp < len(args) else None)
        elif typing.get_origin(tp) in (Union, types.UnionType) and isinstance(comp, str):
            match = [a for a in typing.get_args(tp) if isinstance(a, type)
                     and issubclass(a, BaseModel) and "type" in a.model_fields
                     and typing.get_args(a.model_fields["type"].annotation) == (comp,)]
            if match:
                tp = match[0]
                continue  # a discriminator tag: not part of the user's key
            tp = None
        else:
            tp = None
        parts.append(str(comp))
    return parts, (_unwrap(tp) if tp is not None else None)


def _message(err: dict[str, Any], known: list[str] | None, tp: Any) -> str:
    kind = err["type"]
    if kind == "missing":
        return "required key is missing"
    if kind == "extra_forbidden":
        if known:
            return f"unknown key; expected one of: {', '.join(known)}"
        return "unknown key"
    if kind == "value_error":
        return str(err["ctx"]["error"])
    if kind == "union_tag_invalid":
        return (f"expected one of {err['ctx']['expected_tags']}, "
                f"got {short_repr(err['ctx']['tag'])}")
    if kind == "union_tag_not_found":
        return "required key `type` is missing"
    msg = err["msg"]
    if kind == "model_type" and isinstance(tp, type) and issubclass(tp, BaseModel):
        # pydantic names the class ("instance of VehicleSpec"): print the section's title
        title = tp.model_config.get("title")
        if title:
            msg = msg.replace(f"instance of {tp.__name__}", f"instance of {title}")
    if "input" in err:
        msg = f"{msg}, got {short_repr(err['input'])}"
    return msg


def to_scenario_error(
    exc: ValidationError, file: str | Path, root: type[BaseModel],
    prefix: Sequence[str | int] = (),
) -> ScenarioError:
    """``exc`` as a :class:`ScenarioError` on ``file``, one ``(dotted key, message)`` per error.

    Parameters
    ----------
    exc : the errors of validating ``root`` (or the part of it at ``prefix``).
    file : the scenario file, for the messages.
    root : the schema the locations are walked through (the top-level scenario model).
    prefix : the location of the validated part inside ``root`` (``("reference",)`` when
        a ``reference`` mapping is validated alone).
    """
    errors: list[tuple[str, str]] = []
    for err in exc.errors():
        loc = tuple(prefix) + tuple(err["loc"])
        ctx_error = err.get("ctx", {}).get("error")
        if isinstance(ctx_error, KeyedValueError):
            loc = loc + ctx_error.sub_key
        if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
            loc = loc + ("type",)
        parts, tp = _walk(loc, root)
        known = None
        if err["type"] == "extra_forbidden":
            _, parent = _walk(loc[:-1], root)
            if isinstance(parent, type) and issubclass(parent, BaseModel):
                known = list(parent.model_fields)
        key = ".".join(parts) or "<top level>"
        errors.append((key, _message(err, known, tp)))
    first_key, first_msg = errors[0]
    return ScenarioError(file, first_key, first_msg, errors)
