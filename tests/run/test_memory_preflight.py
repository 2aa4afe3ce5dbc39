"""The memory preflight (auv_mj.limits.available_memory, auv_mj.run.assembly.check_run_memory):
each source of the figure, and each fallback, taken in turn.

``available_memory`` is the least of ``$AUV_MJ_MAX_MEMORY``, MemAvailable of /proc/meminfo
(else, when neither gave a figure, the free pages of ``sysconf``), the cgroup v2 headroom
``memory.max - memory.current`` and the soft address-space limit (RLIMIT_AS). The sources
are replaced here by readings the test sets, so that each one is the least in turn and the
expected figure is worked out by hand; one test sets a real RLIMIT_AS in a child process and
reads the figure off the command line's refusal.
"""

from __future__ import annotations

import io
import os
import re
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from auv_mj import limits
from auv_mj.cli import EXIT_BAD_INPUT
from auv_mj.run.assembly import check_run_memory, run_memory_bytes
from auv_mj.scenario.errors import ScenarioError
from auv_mj.scenario.loader import load_scenario


@pytest.fixture(autouse=True)
def _no_compiled_stack_reserve(monkeypatch):
    """The figures below are exact: without the reserve for a numba not yet imported (its
    own test is test_address_space_reserves_the_compiled_stack_not_yet_loaded)."""
    monkeypatch.setattr(limits, "COMPILED_STACK_RESERVE", 0)


def test_address_space_reserves_the_compiled_stack_not_yet_loaded(monkeypatch):
    """numba maps ~350 MiB when a kernel is first used, after the preflight: reserved then."""
    monkeypatch.setattr(limits, "COMPILED_STACK_RESERVE", 768 * 2**20)
    monkeypatch.setattr(limits, "mapped_memory", lambda: 2**30)
    monkeypatch.setattr(resource, "getrlimit", lambda which: (4 * 2**30, 4 * 2**30)
                        if which == resource.RLIMIT_AS else (resource.RLIM_INFINITY,) * 2)
    monkeypatch.delenv("AUV_MJ_NO_JIT", raising=False)
    monkeypatch.delitem(sys.modules, "numba", raising=False)
    assert limits.available_memory() <= 3 * 2**30 - 768 * 2**20
    monkeypatch.setitem(sys.modules, "numba", object())  # loaded: nothing more to reserve
    assert limits.available_memory() <= 3 * 2**30

GiB = 2**30
REPO = Path(__file__).resolve().parents[2]
QUICK = REPO / "scenarios" / "quick_pid.yaml"
CGROUP_MAX, CGROUP_CURRENT = "/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"


class Sources:
    """The readings ``available_memory`` takes, as the test sets them (None: unreadable)."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch, *, cap: str | None = None,
                 mem_available_kib: int | None = None, sysconf_pages: int | None = None,
                 page_size: int = 4096, cgroup: tuple[str, str] | None = None,
                 rlimit_as: int | None = None, mapped_kib: int = 0) -> None:
        if cap is None:
            monkeypatch.delenv(limits.MEMORY_ENV, raising=False)
        else:
            monkeypatch.setenv(limits.MEMORY_ENV, cap)
        self.calls: list[str] = []
        calls = self.calls

        def fake_open(path, *args, **kwargs):
            if path == "/proc/self/status":  # what the process has mapped (VmSize)
                calls.append("status")
                return io.StringIO(f"Name:\tpython\nVmPeak:\t99999999 kB\nVmSize:\t{mapped_kib} kB\n")
            assert path == "/proc/meminfo", path
            calls.append("meminfo")
            if mem_available_kib is None:
                raise PermissionError(path)
            return io.StringIO(f"MemTotal:       99999999 kB\nMemFree:        1 kB\n"
                               f"MemAvailable:   {mem_available_kib} kB\n")

        files = {} if cgroup is None else {CGROUP_MAX: cgroup[0], CGROUP_CURRENT: cgroup[1]}

        class FakePath:
            def __init__(self, path: str) -> None:
                self.path = path

            def read_text(self, *args, **kwargs) -> str:
                calls.append("cgroup")
                if self.path not in files:
                    raise FileNotFoundError(self.path)
                return files[self.path] + "\n"

        def fake_sysconf(name: str) -> int:
            calls.append(f"sysconf {name}")
            if sysconf_pages is None:
                raise ValueError(name)
            return {"SC_AVPHYS_PAGES": sysconf_pages, "SC_PAGE_SIZE": page_size}[name]

        def fake_getrlimit(which: int) -> tuple[int, int]:
            assert which == resource.RLIMIT_AS
            calls.append("rlimit")
            soft = resource.RLIM_INFINITY if rlimit_as is None else rlimit_as
            return soft, resource.RLIM_INFINITY

        monkeypatch.setattr(limits, "open", fake_open, raising=False)
        monkeypatch.setattr(limits, "Path", FakePath)
        monkeypatch.setattr(os, "sysconf", fake_sysconf)
        monkeypatch.setattr(resource, "getrlimit", fake_getrlimit)


# -- each source, the least in turn -----------------------------------------------------------

@pytest.mark.parametrize("least, expected", [
    ("cap", 1 * GiB),
    ("meminfo", 3 * GiB),
    ("cgroup", 2 * GiB + 512 * 2**20),
    ("rlimit", 1536 * 2**20),
])
def test_available_memory_is_the_least_of_the_sources(monkeypatch, least, expected):
    plenty = 64 * GiB
    Sources(monkeypatch,
            cap="1G" if least == "cap" else "64G",
            mem_available_kib=(3 * GiB if least == "meminfo" else plenty) // 1024,
            # headroom 2.5 GiB: 6 GiB allowed, 3.5 GiB in use
            cgroup=(str(6 * GiB), str(3 * GiB + 512 * 2**20)) if least == "cgroup" else None,
            rlimit_as=1536 * 2**20 if least == "rlimit" else None)
    assert limits.available_memory() == expected


def test_free_pages_are_the_fallback_when_meminfo_is_unreadable(monkeypatch):
    src = Sources(monkeypatch, mem_available_kib=None, sysconf_pages=300_000, page_size=4096)
    assert limits.available_memory() == 300_000 * 4096  # 1.14 GiB
    assert "sysconf SC_AVPHYS_PAGES" in src.calls


def test_free_pages_are_not_read_when_a_cap_gives_a_figure(monkeypatch):
    src = Sources(monkeypatch, cap="512M", mem_available_kib=None, sysconf_pages=1)
    assert limits.available_memory() == 512 * 2**20
    assert not [c for c in src.calls if c.startswith("sysconf")]


@pytest.mark.parametrize("cgroup, expected", [
    (("max", str(1 * GiB)), 8 * GiB),                  # no limit: MemAvailable
    ((str(4 * GiB), str(1 * GiB)), 3 * GiB),           # the headroom
    ((str(1 * GiB), str(1 * GiB + 4096)), 0),          # over its limit already: nothing left
    (("4G", str(1 * GiB)), 8 * GiB),                   # unreadable figures are ignored
    (None, 8 * GiB),                                   # no cgroup v2 files
])
def test_cgroup_headroom(monkeypatch, cgroup, expected):
    src = Sources(monkeypatch, mem_available_kib=8 * GiB // 1024, cgroup=cgroup)
    assert limits.available_memory() == expected
    assert "cgroup" in src.calls


@pytest.mark.parametrize("soft, expected", [(None, 8 * GiB), (3 * GiB, 3 * GiB), (16 * GiB, 8 * GiB)])
def test_address_space_limit(monkeypatch, soft, expected):
    src = Sources(monkeypatch, mem_available_kib=8 * GiB // 1024, rlimit_as=soft)
    assert limits.available_memory() == expected
    assert "rlimit" in src.calls


def test_address_space_limit_counts_less_what_is_mapped(monkeypatch):
    """``ulimit -v 3500000`` with 2 GiB mapped leaves 1.34 GiB, not 3.34 GiB."""
    src = Sources(monkeypatch, mem_available_kib=8 * GiB // 1024, rlimit_as=3_500_000 * 1024,
                  mapped_kib=2 * GiB // 1024)
    assert limits.available_memory() == 3_500_000 * 1024 - 2 * GiB
    assert "status" in src.calls


def test_no_readable_source_means_unknown_and_any_size_is_accepted(monkeypatch):
    Sources(monkeypatch, mem_available_kib=None, sysconf_pages=None)
    assert limits.available_memory() is None
    limits.check_memory(10**18, "a huge run")  # unknown: not refused


# -- the preflight of a run on each fallback --------------------------------------------------

@pytest.fixture(scope="module")
def long_quick():
    """quick_pid (pid and openloop) for 3000 s: 3,000,000 steps, some GiB for two runs."""
    sc = load_scenario(QUICK, ["simulation.duration=3000"])
    return sc, run_memory_bytes(sc, runs=2)


@pytest.mark.parametrize("source", ["free pages", "cgroup", "rlimit"])
def test_check_run_memory_refuses_a_run_one_byte_over_each_fallbacks_figure(monkeypatch,
                                                                           long_quick, source):
    sc, needed = long_quick
    assert 2 * GiB < needed < 8 * GiB
    for available, refused in ((needed - 1, True), (needed, False)):
        plenty = 64 * GiB
        if source == "free pages":
            # (pages of 1 byte, so that the figure can be any number of bytes)
            Sources(monkeypatch, mem_available_kib=None, sysconf_pages=available, page_size=1)
        elif source == "cgroup":
            Sources(monkeypatch, mem_available_kib=plenty // 1024,
                    cgroup=(str(available + GiB), str(GiB)))
        else:
            Sources(monkeypatch, mem_available_kib=plenty // 1024, rlimit_as=available)
        if refused:
            with pytest.raises(ScenarioError) as info:
                check_run_memory(sc, runs=2)
            assert info.value.key == "simulation.duration"
            assert f"3,000,000 steps x 2 runs would need {limits.format_bytes(needed)} ({needed} bytes)" \
                in str(info.value)
            assert f"but only {limits.format_bytes(needed - 1)} is available" in str(info.value)
        else:
            check_run_memory(sc, runs=2)  # exactly enough: accepted


# -- a real address-space limit ---------------------------------------------------------------

def _least_of_memavailable_and_cgroup() -> int | None:
    """MemAvailable and the cgroup v2 headroom of this machine, read here; None if unknown."""
    found = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                found.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError):
        pass
    try:
        limit = Path(CGROUP_MAX).read_text().strip()
        if limit != "max":
            found.append(int(limit) - int(Path(CGROUP_CURRENT).read_text()))
    except (OSError, ValueError):
        pass
    return min(found) if found else None


def test_a_real_address_space_limit_is_the_figure_the_command_line_refuses_with(tmp_path):
    """``auv-mj run`` in a child process whose RLIMIT_AS is 1 GiB (set before it starts):
    3000 s of quick_pid need more, so it is refused as bad input naming what is left of the
    1 GiB once the process's own mappings are counted, before any array is made."""
    available = _least_of_memavailable_and_cgroup()
    if available is None or available < 2 * GiB:
        pytest.skip("needs more memory available than the 1 GiB limit under test")
    soft = 1 * GiB
    # the limit is set by the child itself, before it imports the package
    launcher = ("import resource, runpy, sys\n"
                "hard = resource.getrlimit(resource.RLIMIT_AS)[1]\n"
                f"resource.setrlimit(resource.RLIMIT_AS, ({soft}, hard))\n"
                "sys.argv[0] = 'auv-mj'\n"
                "runpy.run_module('auv_mj.cli', run_name='__main__')\n")
    env = {k: v for k, v in os.environ.items() if k != limits.MEMORY_ENV}
    env["MUJOCO_GL"] = "disable"
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-c", launcher, "run", str(QUICK), "--no-rrd",
                           "--quiet", "--duration", "3000", "--out", str(out)],
                          env=env, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == EXIT_BAD_INPUT, proc.stderr
    assert "simulation.duration: 3,000,000 steps x 2 runs would need" in proc.stderr
    # the limit less what the child has mapped already (the interpreter, numpy, MuJoCo)
    m = re.search(r"but only ([\d.]+) MiB is available", proc.stderr)
    assert m is not None and 0 < float(m.group(1)) < 1024, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()
