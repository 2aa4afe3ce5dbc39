"""Scenario files: YAML -> a validated :class:`~auv_mj.scenario.schema.Scenario`.

The file is read with :func:`auv_mj.limits.load_yaml` (``yaml.safe_load`` within the input
limits), the ``--set`` overrides are applied to the raw mapping, then the draws of its
``randomize`` section (:mod:`auv_mj.scenario.randomize`), and the result is validated once
against the schema; the vehicle model it names is resolved to a file. Every problem is a
:class:`~auv_mj.scenario.errors.ScenarioError` naming the file and the dotted key.

Use :func:`load_scenario` (files, with ``--set`` overrides) or :func:`scenario_from_dict`;
:func:`list_scenarios` lists a folder. ``python -m auv_mj.scenario.loader FILE...``
validates files standalone.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from auv_mj import bundled, limits
from auv_mj.scenario import randomize
from auv_mj.scenario.errors import ScenarioError, to_scenario_error
from auv_mj.scenario.schema import Scenario


def _read_yaml(path: Path) -> Any:
    try:
        text = limits.read_limited_text(path)
    except FileNotFoundError:
        raise ScenarioError(path, "<file>", "file not found") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ScenarioError(path, "<file>", f"cannot read the file: {exc}") from None
    try:
        return limits.load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc)
        where = f" (line {line}, column {mark.column + 1})" if mark is not None else ""
        key = f"line {line}" if line is not None else "<yaml>"
        raise ScenarioError(
            path, key, f"invalid YAML: {problem}{where}", line=line
        ) from None


def _apply_override(data: dict[str, Any], text: str, file: str | Path) -> None:
    """Apply one ``dotted.key=value`` override in place (``value`` read as YAML)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not sep or not key or any(not p.strip() for p in parts):
        raise ScenarioError(
            file, "--set", f"expected dotted.key=value (e.g. simulation.duration=5), got {text!r}"
        )
    if len(parts) > limits.MAX_YAML_DEPTH:
        raise ScenarioError(file, "--set", f"expected a key of at most {limits.MAX_YAML_DEPTH} "
                                           f"parts, got {len(parts)}")
    try:
        value = limits.load_yaml(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ScenarioError(file, "--set", f"{key}: value is not valid YAML: {exc}") from None
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, dict):
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        elif isinstance(node, list):
            if not re.fullmatch(r"-?\d+", part) or not -len(node) <= int(part) < len(node):
                raise ScenarioError(
                    file, "--set",
                    f"{where}: expected a list index in 0..{len(node) - 1}, got {part!r}",
                )
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
        else:
            raise ScenarioError(
                file, "--set",
                f"{where}: cannot set a key inside {'.'.join(parts[:depth])!r}, "
                f"which holds {node!r}, not a mapping or list",
            )


def _resolve_model(value: str, base: Path, file: str | Path) -> Path:
    tried: list[Path] = []
    if not any(sep in value for sep in ("/", "\\")) and not value.endswith(".xml"):
        tried.append(bundled.vehicle_file(value))
    try:
        p = Path(value).expanduser()
    except RuntimeError:  # '~nosuchuser/...': no home directory to expand
        p = Path(value)
    tried.append(p if p.is_absolute() else base.resolve() / p)
    for candidate in tried:
        if candidate.is_file():
            size = candidate.stat().st_size
            if size > limits.MAX_MODEL_BYTES:
                raise ScenarioError(file, "vehicle.model",
                                    f"expected an MJCF file of at most {limits.MAX_MODEL_BYTES} "
                                    f"bytes, {candidate} has {size}")
            return candidate.resolve()
    names = ", ".join(str(c) for c in tried)
    raise ScenarioError(
        file, "vehicle.model",
        f"model {value!r} not found; expected an MJCF file, tried: {names}",
    )


def scenario_from_dict(
    data: Any, source: str | Path = "<dict>", overrides: Sequence[str] = (),
    base_dir: Path | None = None,
) -> Scenario:
    """Validate a raw mapping (as loaded from YAML) into a :class:`Scenario`.

    ``overrides`` are applied first (see :func:`load_scenario`), then the draws of a
    ``randomize`` section (:mod:`auv_mj.scenario.randomize`). A relative
    ``vehicle.model`` path is resolved against ``base_dir`` (default: the directory of
    ``source`` when it is a file, else the current directory).
    """
    if not isinstance(data, dict):
        raise ScenarioError(
            source, "<top level>",
            f"expected a mapping of scenario sections, got {type(data).__name__}",
        )
    try:
        data = _deep_copy(data)
    except ValueError as exc:  # a recursive or exponentially shared mapping (Python API)
        raise ScenarioError(source, "<top level>", str(exc)) from None
    for text in overrides:
        _apply_override(data, text, source)
    drawn = randomize.apply_randomize(data, source)  # before validation: draws are checked too
    if "randomize" in data:  # valid: apply_randomize refuses a malformed section
        data["randomize"] = randomize.normalized_spec(data["randomize"])
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise randomize.explain_refusal(to_scenario_error(exc, source, Scenario), drawn) from None
    src = Path(source)
    if base_dir is None:
        base_dir = src.parent if src.is_file() else Path.cwd()
    scenario.set_origin(src.resolve() if src.is_file() else src,
                        _resolve_model(scenario.vehicle.model, base_dir, source), drawn)
    if scenario.name is None:
        scenario.name = src.stem if src.is_file() else "scenario"
    return scenario


def _deep_copy(value: Any, depth: int = 0, count: list[int] | None = None) -> Any:
    # bounded like a YAML document (limits.MAX_YAML_DEPTH, MAX_YAML_NODES), so a recursive
    # or exponentially shared mapping given to scenario_from_dict is refused, not expanded
    count = [0] if count is None else count
    count[0] += 1
    if depth > limits.MAX_YAML_DEPTH or count[0] > limits.MAX_YAML_NODES:
        raise ValueError(f"expected a mapping nested at most {limits.MAX_YAML_DEPTH} levels "
                         f"with at most {limits.MAX_YAML_NODES} values (recursive?)")
    if isinstance(value, dict):
        return {k: _deep_copy(v, depth + 1, count) for k, v in value.items()}
    if isinstance(value, list):
        return [_deep_copy(v, depth + 1, count) for v in value]
    return value


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read, override, validate a scenario file; resolve its vehicle model.

    Parameters
    ----------
    path : scenario YAML file.
    overrides : ``"dotted.key=value"`` strings (the CLI's ``--set``), applied to the raw
        mapping before validation; ``value`` is parsed with ``yaml.safe_load`` (so ``5`` is
        a number, ``[1, 2]`` a list); list items are addressed by index
        (``controllers.0.params.k3=2``); missing mappings on the way are created.

    Raises
    ------
    ScenarioError
        For a missing or unreadable file, a YAML syntax error (with its line), a malformed
        override (key ``--set``), any schema violation, or a missing model file.
    """
    path = Path(path)
    data = _read_yaml(path)
    return scenario_from_dict(data, source=path, overrides=overrides, base_dir=path.parent)


def scenario_data(path: str | Path, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The raw mapping of a scenario file with ``overrides`` applied, not yet validated.

    The content :func:`load_scenario` validates: :func:`scenario_from_dict` of it gives the
    same scenario without the file (e.g. on another machine), provided ``vehicle.model``
    names a model the reader can resolve. Raises :class:`ScenarioError` like
    :func:`load_scenario` for an unreadable file or a malformed override.
    """
    path = Path(path)
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise ScenarioError(
            path, "<top level>",
            f"expected a mapping of scenario sections, got {type(data).__name__}",
        )
    return apply_overrides(data, overrides, path)


def apply_overrides(data: dict[str, Any], overrides: Sequence[str],
                    file: str | Path = "<dict>") -> dict[str, Any]:
    """A deep copy of a raw scenario mapping with ``dotted.key=value`` overrides applied."""
    data = _deep_copy(data)
    for text in overrides:
        _apply_override(data, text, file)
    return data


def list_scenarios(directory: str | Path) -> list[tuple[str, str, Path]]:
    """``(name, description, path)`` of every ``*.yaml``/``*.yml`` file, sorted by name.

    Files are only read, not validated; an unreadable file is listed with its error as the
    description.
    """
    out: list[tuple[str, str, Path]] = []
    paths: Iterable[Path] = sorted(
        p for p in Path(directory).iterdir() if p.suffix in (".yaml", ".yml") and p.is_file()
    )
    for p in paths:
        try:
            data = _read_yaml(p)
        except ScenarioError as exc:
            out.append((p.stem, f"(invalid: {exc.expected})", p))
            continue
        if not isinstance(data, dict):
            out.append((p.stem, "(invalid: not a mapping)", p))
            continue
        name = data.get("name") or p.stem
        out.append((str(name), str(data.get("description") or "").strip(), p))
    return sorted(out, key=lambda row: row[0])


def main(argv: Sequence[str] | None = None) -> int:
    """Validate scenario files: ``python -m auv_mj.scenario.loader FILE...``; exit status 1 on error."""
    status = 0
    for arg in sys.argv[1:] if argv is None else argv:
        try:
            sc = load_scenario(arg)
        except ScenarioError as exc:
            print(exc, file=sys.stderr)
            status = 1
        else:
            print(f"{arg}: ok ({sc.name}: {len(sc.controllers)} controller(s), "
                  f"{sc.simulation.n_steps} steps)")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
