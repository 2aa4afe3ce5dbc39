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
