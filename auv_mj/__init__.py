"""auv-mj: a MuJoCo-based testbed for controlling autonomous underwater vehicles.

Frames and units everywhere: NED world frame, FRD body frame (Fossen), SI units, pose
``q = [x, y, z, phi, theta, psi]`` (ZYX Euler, unwrapped), body velocity
``nu = [u, v, w, p, q, r]``.
"""

import os as _os

# Headless by default: dm_control probes a display at import time otherwise (and warns).
_os.environ.setdefault("MUJOCO_GL", "disable")

__version__ = "0.1.0"
