"""Load an MJCF vehicle, apply a run's overrides to its MJCF tree, own the MjModel/MjData.

A vehicle file (``models/<name>/<name>.xml``) holds one free body (``auv`` by default) with a
navigation site ``nav`` (pose sensors ``framepos``/``framequat`` on it), its actuators, one
geom carrying MuJoCo's ellipsoid fluid model, and its coefficients in a ``<custom>`` block.
Two kinds exist (docs/vehicles.md):

* a *coefficient vehicle* (``models/elhaki2020/elhaki2020.xml``) declares the total inertia
  ``mass_matrix`` of eq. (1); MuJoCo's body takes the smallest translational entry, and the
  rest is added mass whose velocity terms the fluid geom applies;
* a *fluid-model vehicle* (``models/bluerov2/``, ``models/bluerov2_heavy/``) has its
  rigid mass and inertia in ``<inertial>`` and takes its added mass from the fluid geom:
  the virtual masses and inertias MuJoCo derives from the geom's size, or the declared
  ``added_mass``. Its body origin is the centre of gravity and its fluid geom sits there.

Optional declarations: ``displaced_volume`` (m^3, switches buoyancy on; needs a site ``cb``
on the body, the centre of buoyancy), ``quadratic_damping`` (custom Fossen terms),
``unmodeled`` and ``restoring`` (default zero).

Overrides are applied to the tree parsed by dm_control's PyMJCF before compiling, never by
editing XML text.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

from auv_mj import bundled
from auv_mj.physics.model_files import ModelFileError, check_model_files

#: Names of the ``<custom><numeric>`` entries a coefficient vehicle must define, with their sizes.
COEFFICIENT_SIZES = {"mass_matrix": 6, "linear_damping": 6, "unmodeled": 3, "restoring": 2}

#: Optional ``<custom><numeric>`` entries (any vehicle), with their sizes.
OPTIONAL_SIZES = {"quadratic_damping": 6, "added_mass": 6, "displaced_volume": 1}
#: How a message names a coefficient read from the vehicle file (``.format(name)``).
FILE_NUMERIC = '<custom><numeric name="{}">'

#: Name of the centre-of-buoyancy site a vehicle with ``displaced_volume`` needs.
BUOYANCY_SITE = "cb"

#: How far (m) the COM of a fluid-model vehicle may sit from its body origin (the CG): the
#: 1e-6 m offset that keeps MuJoCo's mass matrix dense is allowed.
CG_TOLERANCE = 1e-5


#: What MuJoCo raises when it stops a step (``mju_error``: an arena too small for the
#: contacts of a state, ...): the run it stops is diverged, not a bug of the testbed.
ENGINE_ERRORS: tuple[type[BaseException], ...] = (mujoco.FatalError,)


class VehicleError(ValueError):
    """A vehicle file is missing, malformed or lacks a required element.

    ``field`` names the override involved (``"hydrodynamics.mass_matrix"``,
    ``"actuators.limits"``) when the problem is in a value a scenario may set, else None.
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class HydroCoefficients:
    """The coefficients of eq. (1) for a diagonal-inertia vehicle.

    Attributes
    ----------
    mass_matrix : (6,) diagonal of the total inertia ``M = M_RB + M_A`` (kg, kg m^2), or
        None for a fluid-model vehicle (rigid inertia in the MJCF, added mass from the fluid geom).
    linear_damping : (6,) diagonal of ``D`` (N s/m, N m s/rad).
    unmodeled : (3,) ``(a, b, c)`` of ``H_i(x) = a x + b x|x| + c x^3`` (+ on the right-hand side).
    restoring : (2,) ``(c1, c2)`` of ``g(q) = [0, 0, 0, -c1 sin(phi)cos(theta), -c2 sin(theta), 0]``,
        entering eq. (1) as ``-g(q)`` (the paper's printed sign; negative values restore).
    quadratic_damping : (6,) custom Fossen quadratic damping, ``-d_i |nu_i| nu_i`` (N s^2/m^2,
        N m s^2); zero by default (the fluid geom's drag is MuJoCo's, not counted here).
    added_mass : (6,) added mass ``X_udot .. N_rdot`` (kg, kg m^2) that replaces the fluid
        geom's virtual masses and inertias, or None (a fluid-model vehicle then uses MuJoCo's).
    displaced_volume : displaced volume ``V`` (m^3), or None (no buoyancy).
    """

    mass_matrix: np.ndarray | None
    linear_damping: np.ndarray
    unmodeled: np.ndarray
    restoring: np.ndarray
    quadratic_damping: np.ndarray = field(default_factory=lambda: np.zeros(6))
    added_mass: np.ndarray | None = None
    displaced_volume: float | None = None

    def replaced(self, **changes: Sequence[float] | None) -> HydroCoefficients:
        """A copy with the given (non-None) fields replaced."""
        clean: dict[str, object] = {}
        for k, v in changes.items():
            if v is None:
                continue
            if k == "displaced_volume":
                clean[k] = float(np.asarray(v, dtype=float).reshape(-1)[0])
            else:
                clean[k] = np.asarray(v, dtype=float)
        return replace(self, **clean)


@dataclass(frozen=True)
class VehicleOverrides:
    """Changes a run makes to the vehicle file before compiling.

    Attributes
    ----------
    hydrodynamics : dict of coefficient name -> values (see :data:`COEFFICIENT_SIZES`).
    actuator_limits : (lower, upper) of the *applied* thrust ``[B_m, B_M]`` (N, N m).
    actuator_gain : ``l`` in ``u_a = sat(l tau)``.
    thruster_time_constant : first-order thruster lag (s); 0 removes the lag, None keeps the MJCF's.
    reference_path : (N, 3) NED points drawn as visual markers (no physics).
    """

    hydrodynamics: dict[str, Sequence[float]] | None = None
    actuator_limits: tuple[float, float] | None = None
    actuator_gain: float | None = None
    thruster_time_constant: float | None = None
    reference_path: np.ndarray | None = None


def resolve_model(name_or_path: str | Path, base_dir: Path | None = None) -> Path:
    """Find a vehicle file: a name in ``models/``, or a path (relative to ``base_dir``).

    Raises
    ------
    VehicleError
        Naming every path tried.
    """
    raw = Path(name_or_path)
    candidates = []
    if raw.suffix == "" and len(raw.parts) == 1:
        candidates.append(bundled.vehicle_file(str(raw)))
    candidates.append(raw if raw.is_absolute() else (base_dir or Path.cwd()) / raw)
    for c in candidates:
        if c.is_file():
            return c.resolve()
    tried = ", ".join(str(c) for c in candidates)
    raise VehicleError(f"vehicle model {str(name_or_path)!r} not found (tried {tried})")


class Vehicle:
    """A compiled vehicle: MuJoCo model and data plus the coefficients of eq. (1).

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    coefficients : HydroCoefficients
    body_id : id of the free body; ``hull_geom_id`` the geom carrying the fluid model.
    u_min, u_max : (6,) limits of the applied generalized thrust, N and N m.
    gain : actuator gain ``l``.
    rigid_mass : the body's scalar mass in MuJoCo (kg); ``added_mass_linear`` the rest of
        the translational entries of ``M`` (kg), applied by the added-mass split.
    fluid_added_mass : True for a fluid-model vehicle (no ``mass_matrix``).
    added_mass : (6,) added mass the vehicle uses, ``X_udot .. N_rdot`` (kg, kg m^2), body
        frame at the CG: the fluid geom's virtual masses and inertias times the density
        (for a coefficient vehicle: ``added_mass_linear`` and zero rotational entries, the
        rotational added inertia being inside MuJoCo's ``diaginertia``).
    buoyancy : buoyancy ``rho g V`` (N), 0 without ``displaced_volume``.
    cb_site_id, cb_position : the ``cb`` site and its body-frame position about the body
        origin (m); -1 and zeros without buoyancy.
    """

    def __init__(self, path: Path, overrides: VehicleOverrides | None = None,
                 body: str = "auv") -> None:
        self.path = Path(path)
        overrides = overrides or VehicleOverrides()
        try:  # before the parser opens them: no FIFO, device or oversized file
            check_model_files(self.path)
        except ModelFileError as exc:
            raise VehicleError(f"{self.path}: {exc}") from None
        try:
            root = mjcf.from_path(str(self.path))
        except Exception as exc:  # dm_control raises several types for malformed files
            raise VehicleError(f"{self.path}: cannot parse MJCF: {exc}") from exc
        self.mjcf_root = root
        coeffs = self._read_coefficients(root)
        if overrides.hydrodynamics:
            coeffs = self._overridden(coeffs, overrides.hydrodynamics)
        self.coefficients = coeffs
        self.fluid_added_mass = coeffs.mass_matrix is None
        if self.fluid_added_mass:
            self._check_fluid_inertia(root, body, coeffs)
        else:
            self._apply_inertia(root, body, coeffs)
        self._apply_actuators(root, overrides)
        _check_gears(root, self.path)  # before MuJoCo compiles: it would log a warning per NaN first
        if overrides.reference_path is not None:
            add_path_markers(root, overrides.reference_path)
        try:
            self.model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
        except Exception as exc:
            raise VehicleError(f"{self.path}: MuJoCo cannot compile the model: "
                               f"{' '.join(str(exc).split())}",
                               field=_compile_error_field(str(exc))) from exc
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.body_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
        n_act = "6 actuators" if not self.fluid_added_mass else "at least one actuator"
        if (self.body_id < 0 or m.nv != 6 or m.njnt < 1
                or m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE
                or (m.nu != 6 if not self.fluid_added_mass else m.nu < 1)):
            raise VehicleError(
                f"{self.path}: expected one free body {body!r} and {n_act} "
                f"(found nv={m.nv}, nu={m.nu})")
        fluid = [g for g in range(m.ngeom)
                 if m.geom_bodyid[g] == self.body_id and m.geom_fluid[g, 0] > 0]
        if len(fluid) != 1:
            raise VehicleError(f"{self.path}: body {body!r} needs exactly one geom with "
                               f"fluidshape=\"ellipsoid\" (found {len(fluid)})")
        self.hull_geom_id = fluid[0]
        if self.fluid_added_mass:
            self._take_fluid_added_mass(coeffs)
        else:
            self.added_mass = np.concatenate([self.added_mass_linear, np.zeros(3)])
        self._find_buoyancy(coeffs)
        nav = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "nav")
        if nav < 0:
            raise VehicleError(f"{self.path}: no site named 'nav'")
        self.nav_site_id = nav
        self.pos_sensor_adr = self._sensor_adr("nav_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS)
        self.quat_sensor_adr = self._sensor_adr("nav_quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT)
        if not np.isfinite(m.actuator_gear).all():
            bad = int(np.flatnonzero(~np.isfinite(m.actuator_gear).all(axis=1))[0])
            raise VehicleError(f"{self.path}: actuator "
                               f"{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, bad)!r} has "
                               f"gear {m.actuator_gear[bad].tolist()}; expected finite values")
        gain = float(m.actuator_gainprm[0, 0])
        self.gain = gain
        self.u_min = m.actuator_ctrlrange[:, 0] * gain
        self.u_max = m.actuator_ctrlrange[:, 1] * gain
        if not m.actuator_ctrllimited.all():
            raise VehicleError(f"{self.path}: every actuator needs a ctrlrange (saturation)")

    def copy(self) -> Vehicle:
        """An independent vehicle equal to this one, without parsing and compiling again.

        The model is copied (MuJoCo copies the compiled ``mjModel``: bit-identical) with
        fresh data; arrays are copied, so a plant changing its model (time step, fluid
        terms, wind) or its limits leaves this one as it is. The runs of one comparison
        share one scenario, hence one vehicle: each takes a copy (about 1 ms instead of
        the ~0.3 s of building the MJCF, mostly serialising it).
        """
        new = copy.copy(self)
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray):
                setattr(new, name, value.copy())
        new.coefficients = copy.deepcopy(self.coefficients)
        new.model = copy.copy(self.model)
        new.data = mujoco.MjData(new.model)
        return new

    # -- construction helpers --------------------------------------------------------
    def _numeric(self, root: mjcf.RootElement, name: str, size: int,
                 required: str | None) -> np.ndarray | None:
        """The values of ``<custom><numeric name=...>``; None if absent and not required.

        ``required`` is None (optional) or the text appended to the "is required" message.
        """
        el = root.find("numeric", name)
        if el is None or el.data is None:
            if required is None:
                return None
            raise VehicleError(f"{self.path}: <custom><numeric name=\"{name}\"> with {size} "
                               f"values is required{required}")
        values = np.asarray(el.data, dtype=float).reshape(-1)
        if len(values) != size:
            raise VehicleError(f"{self.path}: <custom><numeric name=\"{name}\"> with {size} "
                               f"values is required (found {len(values)})")
        if not np.all(np.isfinite(values)):
            raise VehicleError(f"{self.path}: <custom><numeric name=\"{name}\"> must be finite")
        return values

    def _read_coefficients(self, root: mjcf.RootElement) -> HydroCoefficients:
        values: dict[str, np.ndarray | None] = {}
        mass = self._numeric(root, "mass_matrix", 6, None)
        if mass is not None:  # a coefficient vehicle: eq. (1) in full, as before
            for name, size in COEFFICIENT_SIZES.items():
                values[name] = self._numeric(root, name, size, "")
        else:
            values["mass_matrix"] = None
            values["linear_damping"] = self._numeric(
                root, "linear_damping", 6,
                " (a vehicle without <numeric name=\"mass_matrix\"> is a fluid-model vehicle: its "
                "added mass comes from its fluid geom)")
            for name, size, default in (("unmodeled", 3, 0.0), ("restoring", 2, 0.0)):
                v = self._numeric(root, name, size, None)
                values[name] = np.full(size, default) if v is None else v
        quad = self._numeric(root, "quadratic_damping", 6, None)
        values["quadratic_damping"] = np.zeros(6) if quad is None else quad
        values["added_mass"] = self._numeric(root, "added_mass", 6, None)
        vol = self._numeric(root, "displaced_volume", 1, None)
        c = HydroCoefficients(**values, displaced_volume=None if vol is None else float(vol[0]))
        self._check_values(c, FILE_NUMERIC)
        return c

    def _check_values(self, c: HydroCoefficients, where: str,
                      from_file: frozenset[str] = frozenset()) -> None:
        """Refuse inconsistent coefficients; ``where`` names a coefficient (``.format(name)``),
        except those of ``from_file``, named as the vehicle file's ``<numeric>``."""

        def named(name: str) -> str:
            return (FILE_NUMERIC.format(name) + " of the vehicle file" if name in from_file
                    else where.format(name))

        if c.mass_matrix is not None and c.added_mass is not None:
            hint = (" (this coefficient vehicle's added mass is part of its mass matrix: "
                    "override 'mass_matrix' instead)" if "mass_matrix" in from_file else "")
            raise VehicleError(f"{self.path}: {named('added_mass')} cannot be combined with "
                               f"{named('mass_matrix')}, which already holds the added mass{hint}")
        if c.added_mass is not None and np.any(c.added_mass < 0):
            raise VehicleError(f"{self.path}: {where.format('added_mass')} entries must be >= 0")
        if np.any(c.quadratic_damping < 0):
            raise VehicleError(f"{self.path}: {where.format('quadratic_damping')} entries must "
                               "be >= 0 (magnitudes, entering as -d |x| x)")
        if c.displaced_volume is not None and not c.displaced_volume > 0:
            raise VehicleError(f"{self.path}: {where.format('displaced_volume')} must be > 0 (m^3)")

    def _overridden(self, c: HydroCoefficients,
                    changes: dict[str, Sequence[float]]) -> HydroCoefficients:
        sizes = {**COEFFICIENT_SIZES, **OPTIONAL_SIZES}
        for name, values in changes.items():
            if name not in sizes:
                raise VehicleError(f"{self.path}: unknown hydrodynamic override {name!r} "
                                   f"(expected one of {', '.join(sizes)})")
            if values is not None and np.size(values) != sizes[name]:
                raise VehicleError(f"{self.path}: override {name!r} needs {sizes[name]} values "
                                   f"(got {np.size(values)})")
        if c.mass_matrix is None and changes.get("mass_matrix") is not None:
            raise VehicleError(f"{self.path}: override 'mass_matrix' applies to coefficient "
                               "vehicles only; this fluid-model vehicle takes its rigid inertia "
                               "from <inertial> and its added mass from its fluid geom "
                               "(override 'added_mass' instead)")
        out = c.replaced(**changes)
        try:
            self._check_values(out, "override {!r}", frozenset(n for n in sizes if n not in changes))
        except VehicleError as exc:  # blame the override the message names, not the file
            named = [n for n in changes if f"override {n!r}" in str(exc)]
            raise VehicleError(str(exc), field=f"hydrodynamics.{named[0]}" if named else None
                               ) from None
        return out

    def _check_fluid_inertia(self, root: mjcf.RootElement, body: str,
                             c: HydroCoefficients) -> None:
        # A fluid-model vehicle keeps the file's rigid inertia; its body origin is the CG.
        el = root.find("body", body)
        if el is None or el.inertial is None or el.inertial.mass is None:
            raise VehicleError(f"{self.path}: body {body!r} with an <inertial> (mass, inertia "
                               "about the CG) is required")
        pos = np.zeros(3) if el.inertial.pos is None else np.asarray(el.inertial.pos, float)
        if np.linalg.norm(pos) > CG_TOLERANCE:
            raise VehicleError(
                f"{self.path}: body {body!r} <inertial pos> must be the body origin (the CG, "
                f"within {CG_TOLERANCE} m; found {pos.tolist()}): buoyancy, thrust and fluid "
                "forces are placed about the CG")
        if np.allclose(pos, 0.0):
            el.inertial.pos = [0.0, 0.0, 1e-6]  # keep the mass matrix dense (see elhaki2020.xml)
        for name in ("linear_damping", "unmodeled", "restoring", "quadratic_damping",
                     "added_mass", "displaced_volume"):
            value = getattr(c, name)
            el_num = root.find("numeric", name)
            if el_num is not None and value is not None:
                el_num.data = np.atleast_1d(value)

    def _take_fluid_added_mass(self, c: HydroCoefficients) -> None:
        # MuJoCo applies the fluid forces at the geom centre in the geom frame: the added-mass
        # matrix is the body's (at the CG, body axes) only if the geom sits there unrotated.
        m, g = self.model, self.hull_geom_id
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"
        if (np.linalg.norm(m.geom_pos[g]) > CG_TOLERANCE
                or not np.allclose(m.geom_quat[g], [1, 0, 0, 0], atol=1e-9)):
            raise VehicleError(
                f"{self.path}: fluid geom {name!r} must sit at the body origin (the CG) with "
                f"no rotation (found pos {m.geom_pos[g].tolist()}, quat "
                f"{m.geom_quat[g].tolist()}): MuJoCo applies its fluid forces at the geom centre "
                "in the geom frame")
        rho = float(m.opt.density)
        if not rho > 0:
            raise VehicleError(f"{self.path}: <option density> must be > 0 for a fluid-model "
                               f"vehicle (found {rho})")
        if c.added_mass is not None:  # per unit density, as MuJoCo stores them
            m.geom_fluid[g, 6:12] = c.added_mass / rho
        self.added_mass = m.geom_fluid[g, 6:12] * rho
        self.rigid_mass = float(m.body_mass[self.body_id])
        self.added_mass_linear = self.added_mass[:3].copy()

    def _find_buoyancy(self, c: HydroCoefficients) -> None:
        m = self.model
        self.buoyancy = 0.0
        self.cb_site_id = -1
        self.cb_position = np.zeros(3)
        if c.displaced_volume is None:
            return
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, BUOYANCY_SITE)
        if sid < 0 or m.site_bodyid[sid] != self.body_id:
            raise VehicleError(f"{self.path}: <numeric name=\"displaced_volume\"> needs a site "
                               f"named {BUOYANCY_SITE!r} (the centre of buoyancy) on the vehicle body")
        g = float(np.linalg.norm(m.opt.gravity))
        if not (g > 0 and m.opt.density > 0):
            raise VehicleError(f"{self.path}: buoyancy needs <option gravity> != 0 and "
                               f"density > 0 (found gravity {m.opt.gravity.tolist()}, "
                               f"density {m.opt.density})")
        self.buoyancy = float(m.opt.density) * g * c.displaced_volume
        self.cb_site_id = sid
        self.cb_position = m.site_pos[sid].copy()

    def _apply_inertia(self, root: mjcf.RootElement, body: str, c: HydroCoefficients) -> None:
        # MuJoCo's body has one scalar mass: it takes the smallest translational entry of M
        # so that the remaining added mass M_A >= 0; the rotational entries (rigid + added)
        # go into the diagonal inertia, where MuJoCo handles them exactly.
        el = root.find("body", body)
        if el is None or el.inertial is None:
            raise VehicleError(f"{self.path}: body {body!r} with an <inertial> is required")
        if np.any(c.mass_matrix <= 0):
            raise VehicleError(f"{self.path}: mass_matrix entries must be positive",
                               field="hydrodynamics.mass_matrix")
        for name, values in (
            ("mass_matrix", c.mass_matrix), ("linear_damping", c.linear_damping),
            ("unmodeled", c.unmodeled), ("restoring", c.restoring),
        ):
            root.find("numeric", name).data = values
        self.rigid_mass = float(c.mass_matrix[:3].min())
        self.added_mass_linear = c.mass_matrix[:3] - self.rigid_mass
        el.inertial.mass = self.rigid_mass
        el.inertial.diaginertia = c.mass_matrix[3:]
        pos = np.zeros(3) if el.inertial.pos is None else np.asarray(el.inertial.pos, float)
        if np.allclose(pos, 0.0):
            # Keep the free body's mass matrix dense (see the model file's header).
            el.inertial.pos = [0.0, 0.0, 1e-6]

    @staticmethod
    def _apply_actuators(root: mjcf.RootElement, o: VehicleOverrides) -> None:
        acts = root.find_all("actuator")
        for a in acts:
            lo_hi = o.actuator_limits
            gain = o.actuator_gain
            if gain is not None or lo_hi is not None:
                g = gain if gain is not None else 1.0
                if lo_hi is None:
                    cr = a.ctrlrange if a.ctrlrange is not None else a.dclass.general.ctrlrange
                    if cr is None:
                        raise VehicleError(f"actuator {a.name!r} has no ctrlrange to scale by "
                                           "the gain; every actuator needs a ctrlrange")
                    lo_hi = (cr[0] * 1.0, cr[1] * 1.0)
                # u_a = sat(l tau) = l * clip(tau, B_m / l, B_M / l) for l > 0
                a.ctrlrange = [lo_hi[0] / g, lo_hi[1] / g]
                a.gainprm = [g]
            if o.thruster_time_constant is not None:
                # 0 removes the lag: no activation state, the thrust follows ctrl at once
                a.dyntype = "filterexact" if o.thruster_time_constant > 0 else "none"
                a.dynprm = [o.thruster_time_constant]

    def _sensor_adr(self, name: str, kind: mujoco.mjtSensor) -> int:
        m = self.model
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if sid < 0 or m.sensor_type[sid] != kind or m.sensor_objid[sid] != self.nav_site_id:
            raise VehicleError(f"{self.path}: sensor {name!r} ({kind.name}) on site 'nav' required")
        return int(m.sensor_adr[sid])


def _check_gears(root, path: Path) -> None:
    """Refuse an actuator whose ``gear`` holds a NaN or an infinity, naming it (MuJoCo would
    compile it after a warning on stderr, and the allocation would fail on it later)."""
    for n, act in enumerate(root.find_all("actuator")):
        gear = getattr(act, "gear", None)
        if gear is not None and not np.isfinite(np.asarray(gear, dtype=float)).all():
            name = act.name if act.name else f"number {n}"
            raise VehicleError(f"{path}: actuator {name!r} has gear "
                               f"{np.asarray(gear, dtype=float).tolist()}; expected finite values")


def _compile_error_field(message: str) -> str | None:
    """The override a MuJoCo compile error is about (by its wording), or None."""
    text = message.lower()
    if "mass" in text or "inertia" in text:
        return "hydrodynamics.mass_matrix"
    if "ctrlrange" in text or "gain" in text:
        return "actuators.limits"
    return None


def add_path_markers(root: mjcf.RootElement, points: np.ndarray, max_markers: int = 200,
                     rgba: Sequence[float] = (0.1, 0.8, 0.2, 0.6)) -> None:
    """Draw a path as small visual sites in the world body (group 4, no physics)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) > max_markers:
        pts = pts[np.linspace(0, len(pts) - 1, max_markers).astype(int)]
    for i, p in enumerate(pts):
        root.worldbody.add("site", name=f"reference_path_{i}", pos=p, size=[0.03],
                           rgba=list(rgba), group=4)
