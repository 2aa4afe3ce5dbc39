import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
# tests/ holds helper modules (the independent reference model) imported by name
sys.path.insert(0, str(Path(__file__).parent))
