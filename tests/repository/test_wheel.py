"""The wheel carries its vehicles: built, installed in a fresh venv, run from another folder.

The vehicles (``models/<name>/``) and the bundled scenarios (``scenarios/``) stay at the
repository's top level and are package data (``auv_mj.models``, ``auv_mj.scenarios``):
after a non-editable install, ``auv-mj list`` shows them from any folder and
``auv-mj run paper_nominal`` runs a bundled scenario by name. The fresh venv takes its
dependencies from this interpreter's site-packages (a ``.pth`` file, added after the
install so that pip never sees them), but ``auv_mj`` and ``controllers`` only from the
wheel: the editable finder of a development install must not leak in.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import venv
import zipfile
from pathlib import Path

import pytest

from auv_mj import bundled

ROOT = Path(__file__).resolve().parents[2]
SETUPTOOLS = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
#: Bundled data by folder; the ``.py`` files there only make the folders importable packages.
DATA = {"models": ROOT / "models", "scenarios": ROOT / "scenarios", "policies": ROOT / "policies"}


def _data_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.suffix not in (".py", ".pyc"))


def test_every_package_of_the_tree_is_listed_for_the_wheel():
    """pyproject.toml lists its packages (three are mapped from the top level): none forgotten."""
    on_disk = {".".join(p.parent.relative_to(ROOT).parts)
               for top in ("auv_mj", "controllers") for p in (ROOT / top).rglob("__init__.py")}
    mapped = {name: ROOT / folder for name, folder in SETUPTOOLS["package-dir"].items()}
    assert mapped == {f"auv_mj.{name}": folder for name, folder in DATA.items()}
    listed = set(SETUPTOOLS["packages"])
    missing, stale = sorted(on_disk - listed), sorted(listed - on_disk - set(mapped))
    assert not missing, f"add {missing} to [tool.setuptools] packages in pyproject.toml"
    assert not stale, f"{stale} in [tool.setuptools] packages has no folder with __init__.py"


def test_one_folder_per_vehicle_with_its_readme():
    folders = sorted(d for d in DATA["models"].iterdir() if d.is_dir() and d.name != "__pycache__")
    assert [d.name for d in folders] == [name for name, _ in bundled.vehicles()]
    for d in folders:
        assert (d / f"{d.name}.xml").is_file(), f"models/{d.name}/ has no {d.name}.xml"
        readme = (d / "README.md").read_text(encoding="utf-8")
        assert readme.startswith(f"# `{d.name}`"), f"models/{d.name}/README.md names another vehicle"
    assert {p.suffix for p in _data_files(DATA["models"])} == {".xml", ".md"}


def test_every_bundled_scenario_runs_by_the_name_list_shows():
    """``auv-mj list`` prints a scenario's ``name``; it must be the file's stem, the name to type."""
    from auv_mj.scenario.loader import list_scenarios

    rows = list_scenarios(bundled.SCENARIOS_DIR)
    assert rows and all(path.stem == name for name, _, path in rows)
    assert all(bundled.scenario_file(name) == path for name, _, path in rows)


def test_a_file_in_the_working_directory_wins_over_a_bundled_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    nominal = bundled.SCENARIOS_DIR / "paper_nominal.yaml"
    assert bundled.scenario_file("paper_nominal") == nominal
    assert bundled.scenario_file("paper_nominal.yaml") == nominal
    (tmp_path / "paper_nominal.yaml").write_text("name: mine\n", encoding="utf-8")
    assert bundled.scenario_file("paper_nominal.yaml") == Path("paper_nominal.yaml")
    # a name no file and no bundled scenario has, or any path with a folder, is left as given
    # (the loader reports it missing)
    for text in ("no_such_scenario", "sub/paper_nominal", "paper_nominal.txt"):
        assert bundled.scenario_file(text) == Path(text)


def _run(args: list, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    # A fresh install compiles every numba kernel on its first run (minutes on two cores);
    # what is tested here is what the wheel carries, so the run takes the numpy path (the
    # compiled one is tested against it elsewhere, on the same files).
    env.update(MUJOCO_GL="disable", AUV_MJ_NO_JIT="1")
    return subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


def _checked(args: list, cwd: Path, what: str) -> subprocess.CompletedProcess:
    proc = _run(args, cwd)
    assert proc.returncode == 0, f"{what} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built by pip from a copy of the packaged sources (no stale build/ folder)."""
    src = tmp_path_factory.mktemp("src")
    tops = {p.split(".")[0] for p in SETUPTOOLS["packages"]} | set(SETUPTOOLS["package-dir"].values())
    for name in sorted(tops):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        (src / name).write_bytes((ROOT / name).read_bytes())
    out = tmp_path_factory.mktemp("wheel")
    _checked([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", out, src], src,
             "building the wheel (pip fetches setuptools and wheel for its isolated build)")
    wheels = list(out.glob("auv_mj-*.whl"))
    assert len(wheels) == 1, f"expected one auv_mj wheel, got {wheels}"
    return wheels[0]


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh venv with the wheel installed; its ``bin`` folder."""
    env_dir = tmp_path_factory.mktemp("venv")
    venv.create(env_dir, with_pip=False, symlinks=True)
    python = env_dir / "bin" / "python"
    _checked([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
              "--quiet", wheel], env_dir, "installing the wheel into a fresh venv")
    site = _checked([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                    env_dir, "asking the fresh venv for its site-packages").stdout.strip()
    # the dependencies of this interpreter, after the venv's own site-packages
    (Path(site) / "_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return env_dir / "bin"


def test_the_wheel_holds_every_vehicle_and_scenario(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for package, folder in DATA.items():
        for path in _data_files(folder):
            member = f"auv_mj/{package}/{path.relative_to(folder).as_posix()}"
            assert member in names, f"{member} is not in the wheel"


def test_installed_wheel_lists_and_runs_a_bundled_scenario_from_another_folder(installed, tmp_path):
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    where = _checked([installed / "python", "-c", "import auv_mj, controllers; "
                      "print(auv_mj.__file__); print(controllers.__file__)"], cwd, "importing auv_mj")
    env_dir = installed.parent.resolve()
    for line in where.stdout.split():
        assert Path(line).resolve().is_relative_to(env_dir), f"imported from outside the venv: {line}"

    listing = _checked([installed / "auv-mj", "list"], cwd, "auv-mj list").stdout
    for name, _ in bundled.vehicles():
        assert f"  {name} " in listing, f"vehicle {name} missing from auv-mj list:\n{listing}"
    for path in [*bundled.SCENARIOS_DIR.glob("*.yaml"), *bundled.LEAGUE_DIR.glob("*.yaml")]:
        assert f"[{path.name}]" in listing, f"scenario {path.name} missing from auv-mj list"
    assert "cannot read" not in listing

    out = tmp_path / "out"
    _checked([installed / "auv-mj", "run", "paper_nominal", "--duration", "0.5", "--no-rrd",
              "--quiet", "--out", out], cwd, "auv-mj run paper_nominal")
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert [r["status"] for r in summary["runs"]] == ["ok", "ok"]
    # the league task with the shipped policy finds its .npz in the installed package data
    league = _checked([installed / "python", "-c", "from auv_mj import bundled; "
                       "print(bundled.LEAGUE_DIR / '10_paper_nominal.yaml')"], cwd, "the league folder")
    _checked([installed / "auv-mj", "validate", league.stdout.strip()], cwd,
             "auv-mj validate of the league task with the shipped policy")
    assert list(cwd.iterdir()) == []
