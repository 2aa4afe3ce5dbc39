import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
# tests/ holds helper modules (the independent reference model, blueprint reader, faulty
# controllers) imported by name from the test folders below it
sys.path.insert(0, str(Path(__file__).parent))
# and a test module may import another's helpers by name (``from test_recording import ns``)
# whichever folders a run collects: every test folder is on the path, not only those collected
for _folder in sorted(p for p in Path(__file__).parent.iterdir() if p.is_dir() and p.name != "__pycache__"):
    if str(_folder) not in sys.path:
        sys.path.append(str(_folder))


# -- the kernels compiled beside the tests on a cold cache (tests/warm_kernels.py) ----------
_warmer = None


def _whole_suite(config) -> bool:
    """Whether this session runs the whole suite (``python -m pytest`` with no paths, or the
    repository or tests/ folder), with no selection by keyword or mark."""
    here = Path(__file__).parent
    paths = [Path(a.split("::")[0]).resolve() for a in config.args] or [Path.cwd().resolve()]
    whole = all(p in (here, here.parent) for p in paths)
    return whole and not config.getoption("keyword", "") and not config.getoption("markexpr", "")


def pytest_sessionstart(session):
    """On the whole suite with compilation on, start tests/warm_kernels.py in a process of
    its own: it compiles, on the machine's other core, the kernels the tests reach later,
    and writes them to numba's disk cache, where the tests load them (a cold run, as in CI,
    otherwise compiles them one after the other in this process). ``AUV_MJ_TEST_WARM=0``
    turns it off; with a warm cache it only loads what is there, in a few seconds."""
    global _warmer
    import subprocess

    from controllers.jit import enabled

    if (not enabled() or os.environ.get("AUV_MJ_TEST_WARM", "1").strip() == "0"
            or not _whole_suite(session.config)):
        return
    _warmer = subprocess.Popen([sys.executable, str(Path(__file__).with_name("warm_kernels.py"))],
                               stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)


def pytest_sessionfinish(session, exitstatus):
    """Stop the warming process if it still runs (it is of no use once the tests ended)."""
    if _warmer is not None and _warmer.poll() is None:
        _warmer.terminate()
        try:
            _warmer.wait(10)
        except Exception:  # noqa: BLE001 - it had 10 s to exit
            _warmer.kill()
