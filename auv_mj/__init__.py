"""auv-mj: a MuJoCo-based testbed for controlling autonomous underwater vehicles.

Frames and units everywhere: NED world frame, FRD body frame (Fossen), SI units, pose
``q = [x, y, z, phi, theta, psi]`` (ZYX Euler, unwrapped), body velocity
``nu = [u, v, w, p, q, r]``.
"""

__version__ = "0.1.0"
