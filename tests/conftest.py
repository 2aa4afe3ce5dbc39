import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
# tests/ holds helper modules (the independent reference model, blueprint reader, faulty
# controllers) imported by name from the test folders below it
sys.path.insert(0, str(Path(__file__).parent))
