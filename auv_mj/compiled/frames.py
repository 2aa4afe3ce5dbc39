"""The scalar pose conversions of :mod:`auv_mj.physics.frames`, compiled from their source.

Not copies: numba compiles the very functions the plant and the pose sensor call, so the
compiled loop's truth and measurement (:mod:`auv_mj.compiled.loop`) do the same float
operations by construction. Each one's ``py_func`` is the reference function itself
(with ``AUV_MJ_NO_JIT=1``, :func:`controllers.jit.njit` returns the function unchanged).
"""

from __future__ import annotations

from auv_mj.physics import frames
from controllers.jit import njit

#: :func:`auv_mj.physics.frames.quat_to_euler_zyx`, compiled.
quat_to_euler_zyx = njit(cache=True)(frames.quat_to_euler_zyx)
#: :func:`auv_mj.physics.frames.unwrap_near`, compiled.
unwrap_near = njit(cache=True)(frames.unwrap_near)
