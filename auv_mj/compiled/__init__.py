"""The compiled (numba) twins of the plant and the loop, and the MuJoCo C calls they make.

:func:`accelerate` is the one entry a run's assembly calls: it hands a
:class:`~auv_mj.physics.plant.Plant` (and its allocator) their twins wherever they cover
it, and returns how the plant will step (``"compiled"`` or ``"python: <reason>"``). The
modules, each named after what it mirrors: :mod:`.plant` (the plant's step),
:mod:`.loop` (the loop's bookkeeping), :mod:`.vehicle` (fluid-model and thruster terms),
:mod:`.water` (moving water), :mod:`.thrusters` (the allocation solver), :mod:`.frames`
(the pose conversions, compiled from :mod:`auv_mj.physics.frames`), :mod:`.mujoco_c`
(MuJoCo's C functions by address), :mod:`.layout` (the slot layouts), :mod:`.stepper`
(the Python side of the twins) and :mod:`.admission` (which plants are admitted, and why
not).
"""

from auv_mj.compiled.admission import TESTED_MUJOCO, accelerate, unsupported_reason

__all__ = ["TESTED_MUJOCO", "accelerate", "unsupported_reason"]
