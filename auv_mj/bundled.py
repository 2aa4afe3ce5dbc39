"""Where the shipped vehicles and scenarios are, in any install.

One job: name the folders of the bundled vehicles (``models/<name>/<name>.xml``, one folder
per vehicle with its ``README.md``) and scenarios (``scenarios/*.yaml``, the league tasks in
``scenarios/league/``), and look a vehicle or a scenario up by name. Both folders stay at
the repository's top level and are mapped into this package as ``auv_mj.models`` and
``auv_mj.scenarios`` (``package-dir`` in ``pyproject.toml``), so they are found through the
import system in every install: the repository's folders in an editable install, the
package data of the wheel in a normal one. No path is computed from this file's location.

A leaf like :mod:`auv_mj.limits`: it imports nothing of ``auv_mj`` but the two data
packages.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

#: Suffixes a scenario file may have (``auv-mj run paper_nominal.yaml`` names a bundled one too).
SCENARIO_SUFFIXES = (".yaml", ".yml")


def _package_folder(package: str) -> Path:
    """The folder a data package is imported from (a real directory: wheels install unzipped)."""
    try:
        return Path(str(resources.files(package))).resolve()
    except ModuleNotFoundError as exc:  # an editable install older than the mapping
        raise ModuleNotFoundError(
            f"{package} is not installed: reinstall auv-mj (`pip install -e .` or `make setup`) "
            "so that the bundled vehicles and scenarios are package data", name=package) from exc


#: The bundled vehicles: ``models/<name>/<name>.xml`` and ``models/<name>/README.md``.
MODELS_DIR = _package_folder("auv_mj.models")
#: The bundled scenarios, ``scenarios/<name>.yaml``.
SCENARIOS_DIR = _package_folder("auv_mj.scenarios")
#: The league's task files (``auv-mj league`` of this folder).
LEAGUE_DIR = SCENARIOS_DIR / "league"


def vehicle_file(name: str) -> Path:
    """The file a bundled vehicle ``name`` has (``models/<name>/<name>.xml``), existing or not.

    Callers check ``is_file()`` and name this path among the ones they tried.
    """
    return MODELS_DIR / name / f"{name}.xml"


def vehicles() -> list[tuple[str, Path]]:
    """Every bundled vehicle, ``(name, file)`` pairs sorted by name."""
    return [(d.name, vehicle_file(d.name)) for d in sorted(MODELS_DIR.iterdir())
            if vehicle_file(d.name).is_file()]


def vehicle_name(path: Path) -> str | None:
    """The name of a bundled vehicle whose file is ``path``, or None for any other file."""
    path = Path(path).resolve()
    name = path.stem
    return name if vehicle_file(name).resolve() == path else None


def scenario_file(text: str | Path) -> Path:
    """What a scenario argument names: a file, else a bundled scenario of that name.

    ``text`` is returned unchanged (as a ``Path``) when it is an existing file, or when it is
    not a bare name (it has a folder part, or a suffix other than ``.yaml``/``.yml``), or when
    no bundled scenario has that name: the loader then reports the missing file as given.
    Otherwise (``paper_nominal`` or ``paper_nominal.yaml``, no such file in the working
    directory) it is ``scenarios/<name>.yaml``.
    """
    path = Path(text)
    if path.is_file() or len(path.parts) != 1 or path.suffix not in ("", *SCENARIO_SUFFIXES):
        return path
    for suffix in SCENARIO_SUFFIXES:
        bundled = SCENARIOS_DIR / f"{path.stem if path.suffix else path.name}{suffix}"
        if bundled.is_file():
            return bundled
    return path
