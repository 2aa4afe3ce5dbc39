"""Which controller entries of a scenario a ``--controller``/``--controllers`` value names.

A wanted name is an entry's label, else the registry name of every entry that has it. A
name that matches no entry is bad input: :func:`select_controllers` refuses it for one
scenario; a league (many scenarios) refuses a name no task has, with the unmatched names
of :func:`match_controllers`.
"""

from __future__ import annotations

from collections.abc import Sequence

from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.schema import Scenario


def match_controllers(scenario: Scenario,
                      wanted: Sequence[str] | None) -> tuple[list[int], list[str]]:
    """The entry indices ``wanted`` names (each once, in the order of ``wanted``) and the
    names of ``wanted`` that match no entry. No ``wanted`` (``None`` or empty): every entry."""
    if not wanted:
        return list(range(len(scenario.controllers))), []
    labels = scenario.controller_labels()
    out: list[int] = []
    unknown: list[str] = []
    for w in wanted:
        hits = [i for i, label in enumerate(labels) if label == w]
        hits = hits or [i for i, c in enumerate(scenario.controllers) if c.name == w]
        if not hits:
            unknown.append(w)
        out.extend(h for h in hits if h not in out)
    return out, unknown


def select_controllers(scenario: Scenario, wanted: Sequence[str] | None, flag: str) -> list[int]:
    """The entry indices ``wanted`` names (see :func:`match_controllers`).

    Raises :class:`ScenarioError` (key ``flag``) naming the first name that matches no
    entry, and the labels it could have been.
    """
    indices, unknown = match_controllers(scenario, wanted)
    if unknown:
        known = ", ".join(scenario.controller_labels())
        raise ScenarioError(scenario.source, flag,
                            f"no controller entry {unknown[0]!r} in this scenario; expected one "
                            f"of: {known}")
    return indices
