"""Which plants the compiled twins step, and why the others step on their Python code.

Whoever assembles a run asks for the twins (:func:`accelerate`, called by
:func:`auv_mj.run.assembly.build_plant`); the reference classes of :mod:`auv_mj.physics`
never import this package. A plant is admitted by capability, part by part: the twin asks
the plant and every part it mirrors (hydrodynamics, environment and its disturbances,
thrust allocation, water and its parts) whether it holds a term the twin does not cover
(``uncovered_term()``, :mod:`auv_mj.physics.twin`); a part that cannot answer is not
covered either. Then the model must be one free body without contacts or constraints
(what makes calling MuJoCo's C functions directly safe, :mod:`auv_mj.compiled.mujoco_c`),
and MuJoCo a version the kernels were tested with (:data:`TESTED_MUJOCO`).

The first reason found is the plant's :attr:`~auv_mj.physics.plant.Plant.stepping`
(``"python: <reason>"``), which every run reports (``summary.json`` ``runs[*].stepping``).
``AUV_MJ_NO_JIT=1`` keeps every plant on its Python code.
"""

from __future__ import annotations

import sys

import mujoco

from auv_mj.compiled import thrusters as T
from auv_mj.compiled import water as W
from auv_mj.compiled.mujoco_c import function_addresses
from auv_mj.compiled.stepper import PlantKernels
from controllers.jit import enabled

#: The MuJoCo release (major, minor) the kernels were tested with: they call its C
#: functions by address and read MjData's arrays in place, so any other minor release (a
#: changed struct or function) steps on the bindings' path. Keep in step with pyproject.toml.
TESTED_MUJOCO = (4, 2)
_noticed: set[str] = set()


def mujoco_version_reason(version: str | None = None) -> str | None:
    """Why the kernels may not call this MuJoCo (``version``, default the one imported),
    or None when it is a tested release."""
    version = mujoco.__version__ if version is None else version
    try:
        major, minor = (int(x) for x in version.split(".")[:2])
    except ValueError:
        major = minor = -1
    if (major, minor) == TESTED_MUJOCO:
        return None
    tested = ".".join(str(x) for x in TESTED_MUJOCO)
    return (f"MuJoCo {version} is outside the versions the compiled kernels were tested "
            f"with ({tested}.x)")


def _notice_once(reason: str) -> None:
    """One line on stderr per reason and process: a slow path the user did not ask for."""
    if reason not in _noticed:
        _noticed.add(reason)
        print(f"auv-mj: {reason}; runs step on MuJoCo's Python bindings (slower)",
              file=sys.stderr, flush=True)


def _ask(part: object, what: str) -> str | None:
    """``part.uncovered_term()``, or why a part that cannot answer is not covered."""
    ask = getattr(part, "uncovered_term", None)
    if ask is None:
        return f"{what} ({type(part).__name__}) has no compiled twin"
    return ask()


def _parts(plant):
    """(part, what) of everything the twin of ``plant`` mirrors, the plant first."""
    yield plant, "the plant"
    yield plant.hydro, "the hydrodynamics"
    env = plant.environment
    yield env, "the environment"
    for part, what in ((env.kinematic, "the kinematic disturbance"),
                       (env.dynamic, "the wrench disturbance")):
        if part is not None:
            yield part, what
    if plant.allocator is not None:
        yield plant.allocator, "the thrust allocation"
    water = plant.water
    if water is not None:
        yield water, "the water"
        for part, what in ((water.speed, "the Gauss-Markov current"),
                           (water.direction, "the Gauss-Markov heading"),
                           (water.profile, "the depth profile"),
                           (water.waves, "the wave kinematics")):
            if part is not None:
                yield part, what


def unsupported_reason(plant) -> str | None:
    """Why ``plant`` cannot be stepped by the kernels, or None if it can."""
    if not enabled():
        return "AUV_MJ_NO_JIT is set"
    reason = mujoco_version_reason()
    if reason is not None:
        _notice_once(reason)
        return reason
    for part, what in _parts(plant):
        reason = _ask(part, what)
        if reason is not None:
            return reason
    profile = plant.water.profile if plant.water is not None else None
    if profile is not None and profile.kernel_constants().get("kind") not in W.PROFILE_KINDS:
        return f"the depth profile's kind {profile.kernel_constants().get('kind')!r} has no compiled twin"
    m = plant.model
    if m.njnt != 1 or m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or m.nv != 6:
        return "the model is not one free body"
    # what makes calling MuJoCo's C functions directly safe (auv_mj.compiled.mujoco_c): no
    # contacts, no constraints, so a step's use of MjData's arena never changes
    # (the actuators: six generalized ones, B = I, or placed thrusters, both site/joint
    # transmissions with fixed gains, auv_mj.physics.thrusters.ThrusterLayout)
    n_act = 6 if plant.allocator is None else plant.allocator.n
    if (m.npair or m.neq or m.ntendon or m.nu != n_act
            or m.opt.integrator != mujoco.mjtIntegrator.mjINT_EULER
            or (m.geom_contype.any() or m.geom_conaffinity.any())
            and not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT):
        return "the model may have contacts or constraints"
    if function_addresses() is None:
        return "MuJoCo's shared library was not found"
    return None


def build_kernels(plant) -> PlantKernels | str:
    """The twin of ``plant`` (:class:`~auv_mj.compiled.stepper.PlantKernels`), or why there
    is none (:func:`unsupported_reason`); what :func:`accelerate` hands the plant, which
    calls it after every ``reset``."""
    reason = unsupported_reason(plant)
    if reason is not None:
        return reason
    try:
        return PlantKernels(plant)
    except ValueError as exc:
        return f"the compiled twin could not reach the plant's arrays ({exc})"


def accelerate(plant) -> str:
    """Step ``plant`` through its compiled twins wherever they cover it, from now on.

    Its allocator (placed thrusters) gets the compiled solver
    (:func:`auv_mj.compiled.thrusters.allocate`; it calls no MuJoCo function), the plant its
    compiled step (:func:`build_kernels`, rebuilt at every ``reset``). Returns how the plant
    steps: ``"compiled"`` or ``"python: <reason>"`` (:attr:`Plant.stepping`).
    """
    alloc = plant.allocator
    if alloc is not None and enabled() and _ask(alloc, "the thrust allocation") is None:
        alloc.use_kernel(T.allocate)
    return plant.use_kernels(build_kernels)
