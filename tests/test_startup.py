"""``AUV_MJ_STARTUP_LOG``: the time from process start to the first step, on stderr."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from auv_mj import startup
from auv_mj.startup import ENV, LINE_PREFIX, parse_line, process_age

REPO = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).with_name("auv-mj")


def test_process_age_is_the_time_since_the_process_started():
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", "import time; time.sleep(0.3); "
                          "from auv_mj.startup import process_age; print(process_age())"],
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
