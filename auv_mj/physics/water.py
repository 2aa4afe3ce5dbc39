r"""The moving water: the current and wave velocity field v_c(x, t) and its accelerations.

World frame NED (x north, y east, z down), SI units; the mean free surface is ``z = 0`` and
the depth of a point is ``d = z`` (m, positive down). The field is the sum of

* a **constant current** of speed ``V`` (m/s) flowing *toward* heading ``beta`` (rad, from
  north, clockwise seen from above) at vertical angle ``alpha`` (rad, positive = flowing
  downward)::

      v = V e(beta, alpha),   e = [cos(alpha) cos(beta), cos(alpha) sin(beta), sin(alpha)]

* a **first-order Gauss-Markov current** (Fossen, *Handbook of Marine Craft Hydrodynamics
  and Motion Control*, 2nd ed., environmental forces, ocean currents): speed and direction
  each follow ``X_dot + mu (X - X_mean) = w``, ``w`` zero-mean white noise of intensity
  ``sigma^2`` (``E[w(t) w(s)] = sigma^2 delta(t - s)``), clamped to ``[X_min, X_max]``
  (the handbook writes ``V_dot + mu V = w`` for the deviation from the mean). Its closed
  forms (unclamped, ``mu > 0``): stationary mean ``X_mean``, variance ``sigma^2 / (2 mu)``,
  autocorrelation ``exp(-mu tau)``, correlation time ``1 / mu``. It is sampled on its own
  grid ``t_j = j T`` (``T`` = ``step``, independent of the physics step, so a seed gives the
  same current at every ``dt``) by the exact discretisation::

      X_{j+1} = X_mean + phi (X_j - X_mean) + s xi_j,   phi = exp(-mu T),
      s^2 = sigma^2 (1 - phi^2) / (2 mu)   (mu > 0),   s^2 = sigma^2 T   (mu = 0),
      xi_j ~ N(0, 1),   then X_{j+1} <- clip(X_{j+1}, X_min, X_max)

  and interpolated linearly in between (so it has a finite, piecewise-constant rate
  ``(X_{j+1} - X_j) / T``). Speed and heading use the named random streams
  ``current_speed`` and ``current_direction`` of :class:`auv_mj.streams.RandomStreams`
  (independent of ``pose_noise`` and of each other); the vector is ``V(t) e(beta(t), alpha)``.

* scaled by a **depth profile** ``f(d)`` (both current parts, not the waves): a table of
  ``(depth, factor)`` interpolated linearly (constant beyond its ends), or the power law
  ``f(d) = ((D - d) / D)^p`` for ``0 <= d <= D`` (``D`` the water depth, 0 below it, 1
  above the surface; ``p = 1/7`` is the classic tidal profile);

* plus **linear (Airy) deep-water waves**, long-crested, travelling toward heading
  ``beta_w``, from a JONSWAP spectrum (DNV-RP-C205 form)::

      S(w) = A_g (5/16) H_s^2 w_p^4 w^-5 exp(-5/4 (w_p / w)^4) gamma^r,
      r = exp(-(w - w_p)^2 / (2 s^2 w_p^2)),  s = 0.07 (w <= w_p), 0.09 (w > w_p),
      A_g = 1 - 0.287 ln(gamma),   w_p = 2 pi / T_p,   H_s = 4 sqrt(m0),  m0 = int S dw.

  ``N`` components of equal energy: ``(0, 10 w_p]`` is cut into ``N`` bins of equal
  ``int S dw`` = ``m0 / N``; component ``i`` has the bin's median frequency ``w_i``,
  amplitude ``a_i = sqrt(2 m0 / N)`` (so ``sum a_i^2 / 2 = m0``), deep-water wave number
  ``k_i = w_i^2 / g`` and a phase ``phi_i`` uniform in ``[0, 2 pi)`` from the stream
  ``sea_state``. With ``theta_i = k_i (x cos beta_w + y sin beta_w) - w_i t + phi_i`` and
  ``E_i = a_i w_i exp(-k_i d)``::

      eta = sum a_i cos(theta_i)                                 (surface elevation, up)
      u_h = sum E_i cos(theta_i),   w_down = -sum E_i sin(theta_i)   (orbital velocity)
      du_h/dt = sum E_i w_i sin(theta_i),   dw_down/dt = sum E_i w_i cos(theta_i)

  and the velocity vector is ``[u_h cos beta_w, u_h sin beta_w, w_down]``. Above the mean
  surface (``d < 0``) the surface values are used (no stretching).

What the plant needs (:meth:`WaterField.sample`), for a vehicle at ``p`` moving at
``p_dot`` (world): the velocity ``v_c``, the **local** acceleration ``dv_c/dt``, the
**path** acceleration ``a_path = dv_c/dt + (grad v_c) p_dot`` (the rate of change of the
water velocity *seen by the vehicle*, which the relative velocity ``nu_r = nu - nu_c``
needs) and the **fluid** acceleration ``a_fluid = dv_c/dt + (grad v_c) v_c`` (the material
derivative, which the pressure field of the undisturbed flow follows).

How the hydrodynamics use it (Fossen's relative-velocity form, body frame)::

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(q) = tau,
    nu_r = nu - nu_c,   nu_c = [R^T v_c; 0]  (irrotational: no angular part)

* ``C_A(nu_r) nu_r`` (Kirchhoff/Munk) and MuJoCo's quadratic drag: MuJoCo's fluid model
  subtracts ``opt.wind`` from the body's world velocity, so the plant sets
  ``opt.wind = v_c(p, t)`` before each ``mj_step1``;
* ``D nu_r``, ``H(nu_r)`` and the added-mass frame term: the custom terms evaluated at
  ``nu_r`` instead of ``nu``;
* the added-mass acceleration. The plant injects ``M_A`` into MuJoCo's mass matrix, so
  MuJoCo integrates ``(m I + M_A)(v_dot + w x v) = f_mj`` (translational, body frame);
  Fossen needs ``m (v_dot + w x v) + M_A v_r_dot + w x (M_A v_r) = f``. With
  ``nu_c_dot = d/dt (R^T v_c) = R^T a_path - w x (R^T v_c)`` (since ``R_dot = R S(w)``),
  ``v_r_dot = v_dot - R^T a_path + w x v_c^b`` and the fluid model's ``(M_A v_r) x w``::

      f_mj = f + M_A (w x v_r) + M_A R^T a_path

  i.e. the existing frame term ``M_A (w x v)`` taken at ``v_r``, plus the new water
  acceleration term ``M_A R^T a_path``. The torque needs none (``nu_c`` has no angular
  part, and ``(M_A v_r) x v_r`` is the fluid model's). With ``v_c = 0`` this is exactly
  the no-water plant;
* Froude-Krylov (vehicles whose MJCF declares ``<numeric name="displaced_volume">``):
  the undisturbed pressure gradient on the displaced water, ``F = rho V a_fluid`` (the
  hydrostatic part is buoyancy, applied elsewhere), at the ``cb`` site if there is one.

Rotation of the water (shear, wave vorticity is zero) is not applied: ``nu_c`` is
irrotational, as in Fossen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from auv_mj.physics.twin import exact_type

#: Gravitational acceleration of the deep-water dispersion relation k = w^2 / g (m/s^2).
STANDARD_GRAVITY = 9.81
#: Upper end of the frequency band the wave components are drawn from, in units of w_p.
SPECTRUM_CUTOFF = 10.0
#: A time within this fraction of a Gauss-Markov sample period before a sample counts as it.
KNOT_TOLERANCE = 1e-6
#: Points of the grid on which the spectrum is integrated into equal-energy bins.
SPECTRUM_GRID = 20_000


def unit_direction(heading: float, vertical_angle: float = 0.0) -> tuple[float, float, float]:
    """NED unit vector toward ``heading`` (rad from north), ``vertical_angle`` rad downward."""
    ca = math.cos(vertical_angle)
    return (ca * math.cos(heading), ca * math.sin(heading), math.sin(vertical_angle))


# ---------------------------------------------------------------------------------------
# Gauss-Markov process


class GaussMarkovProcess:
    """``X_dot + mu (X - mean) = w`` sampled exactly every ``step`` s, clamped, interpolated.

    The realisation is a fixed function of time: samples are drawn lazily, in order, from
    ``rng`` as later times are asked for, so the query order never changes the values.

    Parameters
    ----------
    mean : stationary mean (unit of X).
    mu : inverse correlation time, 1/s (0: random walk).
    sigma : white-noise intensity, unit of X per sqrt(s).
    lower, upper : clamp (None: unbounded).
    step : sample period T, s.
    rng : the process's own generator (None when ``sigma == 0``).
    initial : X(0) (default ``mean``).
    """

    _BLOCK = 1024

    def __init__(self, mean: float, mu: float, sigma: float, lower: float | None,
                 upper: float | None, step: float, rng: np.random.Generator | None,
                 initial: float | None = None) -> None:
        self.mean, self.mu, self.sigma, self.step = float(mean), float(mu), float(sigma), float(step)
        self.lower = -math.inf if lower is None else float(lower)
        self.upper = math.inf if upper is None else float(upper)
        self._phi = math.exp(-self.mu * self.step)
        if self.mu > 0:
            self._s = self.sigma * math.sqrt((1.0 - self._phi ** 2) / (2.0 * self.mu))
        else:
            self._s = self.sigma * math.sqrt(self.step)
        self._rng = rng
        x0 = self.mean if initial is None else float(initial)
        self.samples: list[float] = [min(self.upper, max(self.lower, x0))]
        self._xi: list[float] = []

    def _extend(self, j: int) -> None:
        """Draw samples up to index ``j`` inclusive."""
        xs, m, phi, s, lo, hi = self.samples, self.mean, self._phi, self._s, self.lower, self.upper
        x = xs[-1]
        while len(xs) <= j:
            if self._s > 0:
                if not self._xi:
                    self._xi = self._rng.standard_normal(self._BLOCK).tolist()[::-1]
                x = m + phi * (x - m) + s * self._xi.pop()
            else:
                x = m + phi * (x - m)
            x = hi if x > hi else (lo if x < lo else x)
            xs.append(x)

    def segment(self, t: float) -> int:
        """Index ``j`` of the sample that starts the segment :meth:`value` uses at ``t`` (s)."""
        # a time a hair before a knot (accumulated rounding of t += dt) counts as the knot,
        # so a physics step starting there takes the next segment's rate
        return int(t / self.step + KNOT_TOLERANCE) if t > 0 else 0

    def cover(self, t: float) -> None:
        """Draw now every sample :meth:`value` needs up to time ``t`` (s): the compiled plant
        (:func:`auv_mj.compiled.water.water_series`) reads them from a table. The draws and
        their order are those :meth:`value` would make, so the realisation is unchanged."""
        j = self.segment(t)
        if j + 1 >= len(self.samples):
            self._extend(j + 1)

    def value(self, t: float) -> tuple[float, float]:
        """``(X(t), X_dot(t))`` for ``t >= 0``: linear between samples, its slope the rate."""
        T = self.step
        j = self.segment(t)
        if j + 1 >= len(self.samples):
            self._extend(j + 1)
        x0, x1 = self.samples[j], self.samples[j + 1]
        rate = (x1 - x0) / T
        return x0 + rate * (t - j * T), rate

    def generate(self, n: int) -> np.ndarray:
        """The first ``n`` samples ``X(j T)``, j = 0..n-1 (for statistics)."""
        self._extend(n - 1)
        return np.array(self.samples[:n])

    def kernel_constants(self) -> dict[str, float]:
        """What its compiled twin needs besides the samples (:meth:`cover`, ``samples``):
        the sample period ``step`` (s)."""
        return {"step": self.step}

    def uncovered_term(self) -> str | None:
        """Why its compiled twin cannot stand in for this process, or None (it can)."""
        return exact_type(self, GaussMarkovProcess, "the Gauss-Markov current")


# ---------------------------------------------------------------------------------------
# Depth profiles


class TableProfile:
    """``f(d)``: linear interpolation of ``(depth, factor)`` pairs, constant beyond the ends."""

    def __init__(self, depths: np.ndarray, factors: np.ndarray) -> None:
        self.depths = [float(x) for x in depths]
        self.factors = [float(x) for x in factors]

    def factor(self, d: float) -> tuple[float, float]:
        """``(f(d), df/dd)``, 1 and 1/m."""
        ds, fs = self.depths, self.factors
        if d <= ds[0]:
            return fs[0], 0.0
        if d >= ds[-1]:
            return fs[-1], 0.0
        i = 1
        while ds[i] < d:
            i += 1
        slope = (fs[i] - fs[i - 1]) / (ds[i] - ds[i - 1])
        return fs[i - 1] + slope * (d - ds[i - 1]), slope

    def kernel_constants(self) -> dict:
        """What its compiled twin needs: ``kind`` "table", the ``depths`` (m) and ``factors``."""
        return {"kind": "table", "depths": self.depths, "factors": self.factors}

    def uncovered_term(self) -> str | None:
        """Why its compiled twin cannot stand in for this profile, or None (it can)."""
        return exact_type(self, TableProfile, "the depth profile")


def power_law_factor(d: float, water_depth: float, exponent: float) -> tuple[float, float]:
    """``(f(d), df/dd)`` of the power-law profile ``f(d) = ((D - d) / D)^p`` (1, 1/m).

    ``d`` is the depth (m, positive down), ``D`` the water depth (m), ``p`` the exponent; 1
    above the surface, 0 below the seabed. Plain scalar Python: the compiled water kernel
    compiles this very function (``auv_mj.compiled.water``), so the two cannot drift apart.
    """
    if d <= 0.0:
        return 1.0, 0.0
    if d >= water_depth:
        return 0.0, 0.0
    h = (water_depth - d) / water_depth
    f = h ** exponent
    return f, -exponent * f / (water_depth - d)


class PowerLawProfile:
    """``f(d) = ((D - d) / D)^p`` on ``[0, D]``, 1 above the surface, 0 below the seabed."""

    def __init__(self, water_depth: float, exponent: float) -> None:
        self.water_depth, self.exponent = float(water_depth), float(exponent)

    def factor(self, d: float) -> tuple[float, float]:
        """``(f(d), df/dd)``, 1 and 1/m."""
        return power_law_factor(d, self.water_depth, self.exponent)

    def kernel_constants(self) -> dict:
        """What its compiled twin needs: ``kind`` "power_law", ``water_depth`` D (m) and
        ``exponent`` p."""
        return {"kind": "power_law", "water_depth": self.water_depth, "exponent": self.exponent}

    def uncovered_term(self) -> str | None:
        """Why its compiled twin cannot stand in for this profile, or None (it can)."""
        return exact_type(self, PowerLawProfile, "the depth profile")


# ---------------------------------------------------------------------------------------
# Waves


def jonswap(omega: np.ndarray, significant_height: float, peak_period: float,
            gamma: float) -> np.ndarray:
    """JONSWAP spectral density ``S(w)`` (m^2 s/rad), DNV-RP-C205 form; ``w`` in rad/s > 0."""
    w = np.asarray(omega, dtype=float)
    wp = 2.0 * math.pi / peak_period
    s = np.where(w <= wp, 0.07, 0.09)
    r = np.exp(-((w - wp) ** 2) / (2.0 * s**2 * wp**2))
    pm = 5.0 / 16.0 * significant_height**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (wp / w) ** 4)
    return (1.0 - 0.287 * math.log(gamma)) * pm * gamma**r


@dataclass(frozen=True)
class WaveComponents:
    """Long-crested linear wave components: ``eta = sum a cos(k x_beta - w t + phase)``.

    Attributes
    ----------
    amplitude : (N,) m.  frequency : (N,) rad/s.  wavenumber : (N,) rad/m.
    phase : (N,) rad.    direction : heading the waves travel toward, rad.
    """

    amplitude: np.ndarray
    frequency: np.ndarray
    wavenumber: np.ndarray
    phase: np.ndarray
    direction: float

    @classmethod
    def from_jonswap(cls, significant_height: float, peak_period: float, gamma: float,
                     direction: float, n: int, rng: np.random.Generator) -> WaveComponents:
        """``n`` equal-energy components of the spectrum with phases drawn from ``rng``."""
        wp = 2.0 * math.pi / peak_period
        w = np.linspace(0.0, SPECTRUM_CUTOFF * wp, SPECTRUM_GRID + 1)[1:]
        S = jonswap(w, significant_height, peak_period, gamma)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (S[1:] + S[:-1]) * np.diff(w))])
        m0 = cum[-1]
        # median frequency of bin i: where the cumulative energy reaches (i + 1/2) m0 / n
        freq = np.interp((np.arange(n) + 0.5) * m0 / n, cum, w)
        amp = np.full(n, math.sqrt(2.0 * m0 / n))
        phase = rng.uniform(0.0, 2.0 * math.pi, n)
        return cls(amp, freq, freq**2 / STANDARD_GRAVITY, phase, float(direction))

    @property
    def m0(self) -> float:
        """Zeroth spectral moment of the components, ``sum a^2 / 2`` (m^2)."""
        return float(0.5 * np.sum(self.amplitude**2))


class WaveKinematics:
    """Orbital velocity, its local rate and its gradient along a vector, at one point."""

    def __init__(self, components: WaveComponents) -> None:
        c = components
        self.components = c
        self._cb, self._sb = math.cos(c.direction), math.sin(c.direction)
        self._a_w = c.amplitude * c.frequency
        self._k, self._w, self._ph = c.wavenumber, c.frequency, c.phase
        self._kx, self._ky = c.wavenumber * self._cb, c.wavenumber * self._sb

    def sample(self, x: float, y: float, z: float, t: float
               ) -> tuple[list[float], list[float], list[list[float]]]:
        """``(v, dv/dt, grad v)`` at world point ``(x, y, z)``, time ``t``; ``G[i][j] = dv_i/dx_j``."""
        d = z if z > 0.0 else 0.0
        theta = self._kx * x + self._ky * y - self._w * t + self._ph
        E = self._a_w * np.exp(-self._k * d) if d > 0.0 else self._a_w
        sin, cos = np.sin(theta), np.cos(theta)
        C0, S0 = float(E @ cos), float(E @ sin)
        Ew = E * self._w
        C2, S2 = float(Ew @ cos), float(Ew @ sin)
        Ek = E * self._k
        C1, S1 = float(Ek @ cos), float(Ek @ sin)
        # above the mean surface the surface values are used: no vertical gradient
        C1z, S1z = (C1, S1) if d > 0.0 else (0.0, 0.0)
        cb, sb = self._cb, self._sb
        vel = [C0 * cb, C0 * sb, -S0]
        acc = [S2 * cb, S2 * sb, C2]
        # u_h = sum E cos(theta): du_h/dx_h = -S1, du_h/dz = -C1; w_down: -C1 and +S1
        grad = [[-S1 * cb * cb, -S1 * cb * sb, -C1z * cb],
                [-S1 * sb * cb, -S1 * sb * sb, -C1z * sb],
                [-C1 * cb, -C1 * sb, S1z]]
        return vel, acc, grad

    def kernel_constants(self) -> dict:
        """What its compiled twin needs: the direction's ``cos_direction``,
        ``sin_direction`` and, per component (N,), ``kx``, ``ky`` (the wave number's
        north and east parts, rad/m), ``frequency`` (rad/s), ``phase`` (rad),
        ``velocity_amplitude`` ``a w`` (m/s) and ``wavenumber`` (rad/m)."""
        return {"cos_direction": self._cb, "sin_direction": self._sb, "kx": self._kx,
                "ky": self._ky, "frequency": self._w, "phase": self._ph,
                "velocity_amplitude": self._a_w, "wavenumber": self._k}

    def uncovered_term(self) -> str | None:
        """Why its compiled twin cannot stand in for these waves, or None (it can)."""
        return exact_type(self, WaveKinematics, "the wave kinematics")


# ---------------------------------------------------------------------------------------
# The field


class WaterField:
    """v_c(x, t): constant + Gauss-Markov current, scaled by a depth profile, plus waves.

    Parameters
    ----------
    constant : ``(speed m/s, heading rad, vertical angle rad)`` or None.
    speed, direction : Gauss-Markov processes of the speed (m/s) and heading (rad), or None
        (``direction`` None with ``speed`` given: a fixed ``heading``).
    heading, vertical_angle : the Gauss-Markov current's fixed heading and vertical angle.
    profile : a :class:`TableProfile` / :class:`PowerLawProfile` or None (factor 1).
    waves : :class:`WaveComponents` or None.
    """

    def __init__(self, constant: tuple[float, float, float] | None = None,
                 speed: GaussMarkovProcess | None = None,
                 direction: GaussMarkovProcess | None = None, heading: float = 0.0,
                 vertical_angle: float = 0.0,
                 profile: TableProfile | PowerLawProfile | None = None,
                 waves: WaveComponents | None = None) -> None:
        if constant is not None:
            V, beta, alpha = constant
            self.constant = tuple(V * e for e in unit_direction(beta, alpha))
        else:
            self.constant = None
        self.speed, self.direction = speed, direction
        self.heading, self.vertical_angle = float(heading), float(vertical_angle)
        self.profile = profile
        self.waves = WaveKinematics(waves) if waves is not None else None

    def current(self, t: float) -> tuple[list[float], list[float]]:
        """The uniform current before the profile: vector and its time derivative (world)."""
        v = [0.0, 0.0, 0.0]
        dv = [0.0, 0.0, 0.0]
        if self.constant is not None:
            v[0], v[1], v[2] = self.constant
        if self.speed is not None:
            V, Vd = self.speed.value(t)
            if self.direction is not None:
                beta, betad = self.direction.value(t)
            else:
                beta, betad = self.heading, 0.0
            ca, sa = math.cos(self.vertical_angle), math.sin(self.vertical_angle)
            cb, sb = math.cos(beta), math.sin(beta)
            e = (ca * cb, ca * sb, sa)
            de = (-ca * sb * betad, ca * cb * betad, 0.0)  # d e / dt
            for i in range(3):
                v[i] += V * e[i]
                dv[i] += Vd * e[i] + V * de[i]
        return v, dv

    def sample(self, pos: list[float], pos_rate: list[float], t: float
               ) -> tuple[list[float], list[float], list[float], list[float]]:
        """Water velocity and accelerations at world point ``pos`` (m) at time ``t`` (s).

        ``pos_rate`` is the point's world velocity (m/s). Returns ``(v, a_local, a_path,
        a_fluid)``, each 3 floats, NED: ``v_c``, ``dv_c/dt``, ``dv_c/dt + (grad v_c)
        pos_rate`` and ``dv_c/dt + (grad v_c) v_c`` (m/s, m/s^2).
        """
        x, y, z = pos
        c, dc = self.current(t)
        f, fd = self.profile.factor(z) if self.profile is not None else (1.0, 0.0)
        v = [f * c[0], f * c[1], f * c[2]]
        a = [f * dc[0], f * dc[1], f * dc[2]]
        # grad of the profiled current: G[i][j] = c_i f'(z) for j = z, else 0
        G = [[0.0, 0.0, fd * c[0]], [0.0, 0.0, fd * c[1]], [0.0, 0.0, fd * c[2]]]
        if self.waves is not None:
            vw, aw, gw = self.waves.sample(x, y, z, t)
            for i in range(3):
                v[i] += vw[i]
                a[i] += aw[i]
                Gi, gi = G[i], gw[i]
                Gi[0] += gi[0]
                Gi[1] += gi[1]
                Gi[2] += gi[2]
        sx, sy, sz = pos_rate
        vx, vy, vz = v
        a_path = [a[i] + G[i][0] * sx + G[i][1] * sy + G[i][2] * sz for i in range(3)]
        a_fluid = [a[i] + G[i][0] * vx + G[i][1] * vy + G[i][2] * vz for i in range(3)]
        return v, a, a_path, a_fluid

    def kernel_constants(self) -> dict:
        """What its compiled twin needs of the field itself: the ``constant`` current
        vector (3,) (NED, m/s; None when absent), the Gauss-Markov current's fixed
        ``heading`` and ``vertical_angle`` (rad). Its parts (``speed``, ``direction``,
        ``profile``, ``waves``) answer for themselves."""
        return {"constant": self.constant, "heading": self.heading,
                "vertical_angle": self.vertical_angle}

    def uncovered_term(self) -> str | None:
        """Why its compiled twin cannot stand in for this field, or None (it can)."""
        return exact_type(self, WaterField, "the water")


def displaced_volume(model: mujoco.MjModel) -> float:
    """The MJCF's ``<numeric name="displaced_volume">`` (m^3), or 0 when it declares none."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "displaced_volume")
    if i < 0:
        return 0.0
    return float(model.numeric_data[model.numeric_adr[i]])
