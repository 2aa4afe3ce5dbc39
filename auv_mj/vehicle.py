"""Load an MJCF vehicle, apply a run's overrides to its MJCF tree, own the MjModel/MjData.

A vehicle file (``models/<name>.xml``) holds one free body (``auv`` by default) with a
navigation site ``nav`` (pose sensors ``framepos``/``framequat`` on it), six actuators on a
thrust site with unit body-frame gears, and the coefficients of the paper's eq. (1) in a
``<custom>`` block (see ``models/elhaki2020.xml``).

Overrides are applied to the tree parsed by dm_control's PyMJCF before compiling, never by
editing XML text.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mjcf

#: ``models/`` of the source tree: vehicles are looked up there by name.
MODELS_DIR = Path(__file__).resolve().parents[1] / "models"

#: Names of the ``<custom><numeric>`` entries a vehicle file must define, with their sizes.
COEFFICIENT_SIZES = {"mass_matrix": 6, "linear_damping": 6, "unmodeled": 3, "restoring": 2}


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
    mass_matrix : (6,) diagonal of the total inertia ``M = M_RB + M_A`` (kg, kg m^2).
    linear_damping : (6,) diagonal of ``D`` (N s/m, N m s/rad).
    unmodeled : (3,) ``(a, b, c)`` of ``H_i(x) = a x + b x|x| + c x^3`` (+ on the right-hand side).
    restoring : (2,) ``(c1, c2)`` of ``g(q) = [0, 0, 0, -c1 sin(phi)cos(theta), -c2 sin(theta), 0]``,
        entering eq. (1) as ``-g(q)`` (the paper's printed sign; negative values restore).
    """

    mass_matrix: np.ndarray
    linear_damping: np.ndarray
    unmodeled: np.ndarray
    restoring: np.ndarray

    def replaced(self, **changes: Sequence[float] | None) -> HydroCoefficients:
        """A copy with the given (non-None) fields replaced."""
        clean = {k: np.asarray(v, dtype=float) for k, v in changes.items() if v is not None}
        return replace(self, **clean)


@dataclass(frozen=True)
class VehicleOverrides:
    """Changes a run makes to the vehicle file before compiling.

    Attributes
    ----------
    hydrodynamics : dict of coefficient name -> values (see :data:`COEFFICIENT_SIZES`).
    actuator_limits : (lower, upper) of the *applied* thrust ``[B_m, B_M]`` (N, N m).
    actuator_gain : ``l`` in ``u_a = sat(l tau)``.
    thruster_time_constant : first-order thruster lag (s); 0 or None means none.
    reference_path : (N, 3) NED points drawn as visual markers (no physics).
    """

    hydrodynamics: dict[str, Sequence[float]] | None = None
    actuator_limits: tuple[float, float] | None = None
    actuator_gain: float | None = None
    thruster_time_constant: float | None = None
    reference_path: np.ndarray | None = None


def list_vehicles() -> list[tuple[str, Path]]:
    """Vehicles shipped in ``models/``: (name, path) pairs."""
    return [(p.stem, p) for p in sorted(MODELS_DIR.glob("*.xml"))]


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
        candidates.append(MODELS_DIR / f"{raw}.xml")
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
    """

    def __init__(self, path: Path, overrides: VehicleOverrides | None = None,
                 body: str = "auv") -> None:
        self.path = Path(path)
        overrides = overrides or VehicleOverrides()
        try:
            root = mjcf.from_path(str(self.path))
        except Exception as exc:  # dm_control raises several types for malformed files
            raise VehicleError(f"{self.path}: cannot parse MJCF: {exc}") from exc
        self.mjcf_root = root
        coeffs = self._read_coefficients(root)
        if overrides.hydrodynamics:
            coeffs = coeffs.replaced(**overrides.hydrodynamics)
        self.coefficients = coeffs
        self._apply_inertia(root, body, coeffs)
        self._apply_actuators(root, overrides)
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
        if self.body_id < 0 or m.nv != 6 or m.nu != 6:
            raise VehicleError(
                f"{self.path}: expected one free body {body!r} and 6 actuators "
                f"(found nv={m.nv}, nu={m.nu})")
        fluid = [g for g in range(m.ngeom)
                 if m.geom_bodyid[g] == self.body_id and m.geom_fluid[g, 0] > 0]
        if len(fluid) != 1:
            raise VehicleError(f"{self.path}: body {body!r} needs exactly one geom with "
                               f"fluidshape=\"ellipsoid\" (found {len(fluid)})")
        self.hull_geom_id = fluid[0]
        nav = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "nav")
        if nav < 0:
            raise VehicleError(f"{self.path}: no site named 'nav'")
        self.nav_site_id = nav
        self.pos_sensor_adr = self._sensor_adr("nav_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS)
        self.quat_sensor_adr = self._sensor_adr("nav_quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT)
        gain = float(m.actuator_gainprm[0, 0])
        self.gain = gain
        self.u_min = m.actuator_ctrlrange[:, 0] * gain
        self.u_max = m.actuator_ctrlrange[:, 1] * gain
        if not m.actuator_ctrllimited.all():
            raise VehicleError(f"{self.path}: every actuator needs a ctrlrange (saturation)")

    # -- construction helpers --------------------------------------------------------
    def _read_coefficients(self, root: mjcf.RootElement) -> HydroCoefficients:
        values = {}
        for name, size in COEFFICIENT_SIZES.items():
            el = root.find("numeric", name)
            if el is None or el.data is None or len(el.data) != size:
                raise VehicleError(
                    f"{self.path}: <custom><numeric name=\"{name}\"> with {size} values is required")
            values[name] = np.asarray(el.data, dtype=float)
            if not np.isfinite(values[name]).all():
                raise VehicleError(
                    f"{self.path}: <custom><numeric name=\"{name}\"> must be finite, "
                    f"got {values[name].tolist()}")
        return HydroCoefficients(**values)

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
            if o.thruster_time_constant:
                a.dyntype = "filterexact"
                a.dynprm = [o.thruster_time_constant]

    def _sensor_adr(self, name: str, kind: mujoco.mjtSensor) -> int:
        m = self.model
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if sid < 0 or m.sensor_type[sid] != kind or m.sensor_objid[sid] != self.nav_site_id:
            raise VehicleError(f"{self.path}: sensor {name!r} ({kind.name}) on site 'nav' required")
        return int(m.sensor_adr[sid])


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
