"""``AUV_MJ_STARTUP_LOG``: the time from process start to the first step, on stderr."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from auv_mj.run import startup
from auv_mj.run.startup import ENV, LINE_PREFIX, parse_line, process_age

REPO = Path(__file__).resolve().parents[2]
CLI = Path(sys.executable).with_name("auv-mj")


def test_process_age_is_the_time_since_the_process_started():
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", "import time; time.sleep(0.3); "
                          "from auv_mj.run.startup import process_age; print(process_age())"],
                         capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    age = float(out.stdout)
    # the kernel counts in 10 ms ticks; the child slept 0.3 s before asking
    assert 0.3 - 0.02 <= age <= wall + 0.02
    assert process_age() > 0.0


def test_parse_line():
    assert parse_line(f"x\n{LINE_PREFIX}2.41 s after process start (CPU 2.30 s)\n") \
        == (2.41, 2.30)
    assert parse_line("nothing here") is None


def test_compare_prints_one_startup_line(tmp_path):
    env = {**os.environ, ENV: "1"}
    t0 = time.perf_counter()
    on = subprocess.run([str(CLI), "compare", "scenarios/paper_nominal.yaml", "--duration",
                         "0.005", "--no-rrd", "--quiet", "--out", str(tmp_path / "on")],
                        cwd=REPO, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    assert on.returncode == 0, on.stderr
    assert on.stderr.count(LINE_PREFIX) == 1, on.stderr  # two runs, one line per process
    age, cpu = parse_line(on.stderr)
    assert 0.0 < age <= wall + 0.02 and cpu > 0.0


def test_the_line_only_when_asked_and_once(monkeypatch, capsys):
    monkeypatch.setattr(startup, "_done", False)
    monkeypatch.delenv(ENV, raising=False)
    startup.first_step()
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(startup, "_done", False)
    monkeypatch.setenv(ENV, "1")
    startup.first_step()
    startup.first_step()
    assert capsys.readouterr().err.count(LINE_PREFIX) == 1


# ------------------------------------------------------------------ imports a command pays for

#: Libraries a command must not import unless it uses them (issue 22, item 4).
HEAVY = ("rerun", "matplotlib", "optuna", "ray", "scipy.linalg", "numba.np.arraymath")


def _modules_after(code: str) -> set[str]:
    """The heavy modules of :data:`HEAVY` loaded after ``code`` ran in a fresh interpreter."""
    probe = (f"import sys\n{code}\n"
             f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True,
                         text=True, check=True)
    return set(out.stdout.split())


def test_importing_the_cli_sweep_and_league_loads_no_heavy_library():
    assert _modules_after("import auv_mj.cli, auv_mj.cli.parser, auv_mj.cli.run, auv_mj.cli.sweep, "
                          "auv_mj.cli.tune, auv_mj.cli.league, auv_mj.cli.plot, auv_mj.cli.listing, "
                          "auv_mj.studies.sweep, auv_mj.studies.league.runner, "
                          "auv_mj.studies.tune, "
                          "auv_mj.studies.backends, auv_mj.outputs.report, auv_mj.run.metrics") == set()


def test_validate_imports_no_recording_and_starts_no_compiler():
    # (numba is not even imported: test_validate_does_not_import_numba)
    code = ("from auv_mj.cli import main\n"
            "assert main(['validate', 'scenarios/paper_nominal.yaml', '--quiet']) == 0")
    assert _modules_after(code) == set()


def _loaded(code: str, names: tuple[str, ...]) -> set[str]:
    """Which of ``names`` are in ``sys.modules`` after ``code`` ran in a fresh interpreter."""
    probe = f"import sys\n{code}\nprint(' '.join(m for m in {names!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True,
                         text=True, check=True, env={**os.environ, "AUV_MJ_NO_JIT": ""})
    return set(out.stdout.split())


def test_validate_does_not_import_numba():
    # the kernels' modules are imported (the plant's twin is built), numba is not: each
    # kernel is made at its first use (controllers.jit.Deferred)
    code = ("from auv_mj.cli import main\n"
            "assert main(['validate', 'scenarios/paper_nominal.yaml', '--quiet']) == 0\n"
            "import auv_mj.compiled.loop, auv_mj.compiled.variants")
    assert _loaded(code, ("numba", "llvmlite", "scipy", "auv_mj.compiled.loop")) \
        == {"auv_mj.compiled.loop"}


def test_importing_every_kernel_module_does_not_import_numba():
    code = ("import auv_mj.compiled, auv_mj.compiled.stepper, auv_mj.compiled.variants, "
            "auv_mj.compiled.thrusters, auv_mj.compiled.water, controllers.compiled, "
            "controllers.elhaki2020, controllers.pid, controllers.fbl, controllers.kinematics")
    assert _loaded(code, ("numba", "llvmlite")) == set()


def test_a_kernel_is_made_on_first_use_and_types_its_deferred_callees():
    code = ("import numpy as np\nfrom controllers.compiled import views\n"
            "assert 'numba' not in sys.modules\n"
            "A = np.arange(36.0).reshape(6, 6); b = np.arange(6.0); out = np.zeros(6)\n"
            "views.matvec(A, b, out)\nassert (out == A @ b).all()\n"
            "from controllers.jit import dispatcher\n"
            "assert type(dispatcher(views.matvec)).__name__ == 'CPUDispatcher'\n")
    assert _loaded(code, ("numba",)) == {"numba"}


def test_a_no_rrd_run_imports_no_recording_blueprint():
    code = ("import tempfile\nfrom auv_mj.cli import main\n"
            "out = tempfile.mkdtemp()\n"
            "assert main(['run', 'scenarios/quick_pid.yaml', '--duration', '0.01', '--no-rrd',"
            " '--quiet', '--out', out + '/o']) == 0")
    # (auv_mj.run.loop imports the recording module for its type hints; the blueprint
    # and the plans are only built for a recording)
    assert not {"matplotlib", "optuna", "ray"} & _modules_after(code)


def test_the_lazy_names_of_the_cli_and_sweep_are_the_modules_ones():
    import auv_mj.cli.run as cli
    import auv_mj.studies.sweep as sweep
    from auv_mj.outputs.recording import file as recording
    from auv_mj.outputs.recording import layout as blueprint
    from auv_mj.run import loop as simulation

    assert cli.simulate is simulation.simulate and cli.progress_bar is simulation.progress_bar
    assert cli.Recording is recording.Recording and cli.plan_of is blueprint.plan_of
    assert cli.make_recording_id is recording.make_recording_id
    assert sweep.simulate is simulation.simulate and sweep.prepare is simulation.prepare
    try:
        cli.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("expected an AttributeError")


def test_the_first_command_check_takes_the_numpy_step_and_leaves_the_flag():
    from auv_mj.run.assembly import prepare
    from auv_mj.scenario.loader import load_scenario

    sc = load_scenario(REPO / "scenarios" / "paper_nominal.yaml", ["simulation.duration=0.01"])
    for i, entry in enumerate(sc.controllers):
        run = prepare(sc, entry, i, reference_markers=False)
        assert run.controller.compiled is True  # the loop still runs the compiled step


# ------------------------------------------------------------------ sweeps: per-worker caches

def _entries(jobs, fresh_vehicle_each_run: bool) -> list[dict]:
    from auv_mj.studies import sweep

    out = []
    sweep._worker_vehicles.clear()
    for job in jobs:
        if fresh_vehicle_each_run:
            sweep._worker_vehicles.clear()
        out.append(sweep.sweep_entry(sweep.execute_run(job)["entry"]))
    return out


def test_a_workers_cached_vehicle_changes_no_entry():
    from auv_mj.studies import sweep

    grid = sweep.parse_grid(["vehicle.actuators.limits=[[-80, 80], [-60, 60]]"])
    points = sweep.expand_points([0, 1], grid)
    jobs = sweep.plan_runs(REPO / "scenarios" / "paper_nominal.yaml",
                           ["simulation.duration=0.3"], points, [0, 1])
    cached = _entries(jobs, fresh_vehicle_each_run=False)
    assert len(sweep._worker_vehicles) == 2  # one per distinct set of vehicle overrides
    fresh = _entries(jobs, fresh_vehicle_each_run=True)
    assert cached == fresh
    # the limits of the grid reached the runs: the two vehicles were not mixed up
    by_limits = {e["overrides"][0]: e["max_abs_command"] for e in cached}
    assert len(by_limits) == 2


def test_the_worker_cache_keeps_a_bounded_number_of_vehicles():
    from auv_mj.scenario.loader import load_scenario
    from auv_mj.studies import sweep

    sweep._worker_vehicles.clear()
    path = REPO / "scenarios" / "paper_nominal.yaml"
    for k in range(sweep.WORKER_VEHICLES + 3):
        sc = load_scenario(path, [f"vehicle.actuators.limits=[-{80 + k}, {80 + k}]"])
        sweep.worker_vehicles(sc)
    assert len(sweep._worker_vehicles) == sweep.WORKER_VEHICLES
    again = sweep.worker_vehicles(load_scenario(path, ["vehicle.actuators.limits=[-90, 90]"]))
    assert again is sweep.worker_vehicles(
        load_scenario(path, ["vehicle.actuators.limits=[-90.0, 90.0]"]))
    sweep._worker_vehicles.clear()


def test_closing_a_prestarted_backend_does_not_wait_for_its_workers():
    from auv_mj.studies import sweep
    from auv_mj.studies.backends import ProcessBackend

    backend = ProcessBackend(workers=2)
    backend.prestart(sweep.execute_run, 5)
    assert len(backend._pool) == 2
    t0 = time.perf_counter()
    backend.close()  # the workers are still importing: killed, not joined for 5 s
    assert time.perf_counter() - t0 < 2.0 and backend._pool == []
