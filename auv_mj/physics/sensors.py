"""Pose measurement from MuJoCo's sensors plus seeded noise.

The controller sees only :meth:`PoseSensor.measure`: the ``framepos`` and ``framequat``
readings of the navigation site, converted to the ZYX Euler pose ``q`` (angles unwrapped
continuously so that ψ keeps growing when the vehicle circles), plus Gaussian noise. The
MJCF ``noise`` attribute is inert in MuJoCo, so noise is added here.
"""

from __future__ import annotations

import numpy as np

from auv_mj.physics.frames import quat_to_euler_zyx, unwrap_near


def window_steps(t_from: float, t_until: float, dt: float) -> tuple[int, int]:
    """The physics steps ``[k0, k1)`` of the window ``t_from <= t < t_until`` (s): the first
    step at or after each time (``k dt >= t`` up to a relative 1e-9 of round-off)."""
    return first_step_at(t_from, dt), first_step_at(t_until, dt)


def first_step_at(t: float, dt: float) -> int:
    """The first physics step ``k`` with ``k dt >= t`` (s; ``t`` a hair over ``k dt`` from
    round-off, within 1e-9 of a step, still counts as step ``k``)."""
    return max(0, int(np.ceil(t / dt - 1e-9)))


class PoseSensor:
    """Measured pose ``q_meas = q + n``, ``n ~ N(0, diag(std²))``, resampled at ``rate``.

    Parameters
    ----------
    sensordata : the MjData ``sensordata`` array (read in place).
    pos_adr, quat_adr : addresses of the ``framepos`` (3) and ``framequat`` (4) readings.
    noise_std : (6,) standard deviations, m and rad (zeros: no noise).
    rng : generator of this sensor's stream.
    hold_steps : the noise sample is held for this many calls of :meth:`measure`
        (sample-and-hold at the sensor rate; 1 = a new sample every call).
    q0 : initial pose, rad; fixes the branch of the unwrapped angles.
    """

    _BLOCK = 4096

    def __init__(self, sensordata: np.ndarray, pos_adr: int, quat_adr: int,
                 noise_std: np.ndarray, rng: np.random.Generator, hold_steps: int = 1,
                 q0: np.ndarray | None = None) -> None:
        self._data = sensordata
        self._pa, self._qa = pos_adr, quat_adr
        self.noise_std = np.asarray(noise_std, dtype=float).reshape(6)
        self._noisy = bool(np.any(self.noise_std > 0))
        self._rng = rng
        self.hold_steps = max(1, int(hold_steps))
        q0 = np.zeros(6) if q0 is None else np.asarray(q0, float)
        self._prev = [float(q0[3]), float(q0[4]), float(q0[5])]
        self._calls = 0
        self._noise = np.zeros((self._BLOCK, 6))
        self._row = self._BLOCK
        self._current = np.zeros(6)
        self.out = np.zeros(6)
        #: the physics step (s): call c measures the state at t = c dt (set by the plant)
        self.dt = 0.0
        #: dropout windows as [first, end) call indices (:meth:`suspend`)
        self._windows: list[tuple[int, int]] = []
        self._held = np.zeros(6)

    def true_reading(self) -> np.ndarray:
        """The noise-free sensor pose (6,), angles unwrapped; updates the unwrap state."""
        d = self._data
        pa, qa = self._pa, self._qa
        phi, theta, psi = quat_to_euler_zyx(d[qa], d[qa + 1], d[qa + 2], d[qa + 3])
        prev = self._prev
        phi = unwrap_near(phi, prev[0])
        psi = unwrap_near(psi, prev[2])
        prev[0], prev[1], prev[2] = phi, theta, psi
        out = self.out
        out[0], out[1], out[2] = d[pa], d[pa + 1], d[pa + 2]
        out[3], out[4], out[5] = phi, theta, psi
        return out

    def measure(self) -> np.ndarray:
        """The measured pose (6,), m and rad. The returned array is reused by the next call."""
        out = self.true_reading()
        if self._noisy:
            if self._calls % self.hold_steps == 0:
                if self._row == self._BLOCK:
                    # Drawn in blocks: Generator.standard_normal fills sequentially, so the
                    # realisation does not depend on the block size.
                    self._rng.standard_normal(out=self._noise)
                    self._row = 0
                np.multiply(self._noise[self._row], self.noise_std, out=self._current)
                self._row += 1
            out += self._current
        if self._windows and self._suspended(self._calls):
            out[:] = self._held  # no new sample: the last one stays what is seen
        else:
            self._held[:] = out
        self._calls += 1
        return out

    def suspend(self, t_from: float, t_until: float) -> None:
        """No new samples for ``t_from <= t < t_until`` (s): the measurements of the states
        in that window repeat the last sample before it (what a controller sees when the
        link drops). The sensor keeps reading (its angle unwrapping and its noise stream go
        on), so the samples after the window are those it would have given anyway. A window
        starts at the first state at or after ``t_from``; ``dt`` must be set."""
        if self.dt <= 0.0:
            raise ValueError("the sensor's dt is not set")
        self._windows.append(window_steps(t_from, t_until, self.dt))

    def _suspended(self, call: int) -> bool:
        return any(a <= call < b for a, b in self._windows)

    def suspended_calls(self, first: int, n: int) -> np.ndarray:
        """(n,) bool: which of the calls ``first .. first + n - 1`` fall in a dropout."""
        calls = first + np.arange(n)
        out = np.zeros(n, dtype=bool)
        for a, b in self._windows:
            out |= (calls >= a) & (calls < b)
        return out

    def load_kernel_state(self, angles: np.ndarray) -> None:
        """Take back the unwrapping state (the last noise-free angles, (3,) rad) of a twin
        that measured meanwhile (:meth:`compiled_inputs` handed it over)."""
        self._prev = [float(a) for a in angles]

    def compiled_inputs(self, n_calls: int) -> tuple[np.ndarray, np.ndarray | None]:
        """What a compiled loop needs to make the next ``n_calls`` measurements itself.

        Returns the noise-free angles of the last reading (3,) (the unwrapping state) and
        the noise each of those calls adds, (n_calls, 6), or None without noise. The draws
        are those :meth:`measure` would make (same stream, same order: the realisation
        does not depend on the block size), and this sensor's state advances as if the
        calls had been made.
        """
        prev = np.array(self._prev, dtype=float)
        if not self._noisy or n_calls <= 0:
            self._calls += max(n_calls, 0)
            return prev, None
        calls = self._calls + np.arange(n_calls)
        fresh = calls % self.hold_steps == 0  # a new sample at these calls
        n_new = int(fresh.sum())
        left = self._BLOCK - self._row  # samples already drawn, not used yet
        take = min(left, n_new)
        draws = [self._noise[self._row:self._row + take]]
        self._row += take
        if n_new > take:
            more = np.empty((n_new - take, 6))
            self._rng.standard_normal(out=more)
            draws.append(more)
            self._row = self._BLOCK  # the next measure() draws a fresh block
        samples = np.concatenate([self._current[None, :]] + [d * self.noise_std for d in draws])
        table = samples[np.cumsum(fresh)]  # row 0: the sample held from before
        self._current[:] = table[-1]
        self._calls += n_calls
        return prev, table

