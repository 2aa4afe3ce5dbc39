"""Thrusters: the allocation matrix B from MuJoCo's transmission, and thrust allocation.

A vehicle has N thrusters, each a MuJoCo actuator on its own site: a ``<general>`` actuator
with a site transmission whose gear ``(dx, dy, dz, 0, 0, 0)`` is the unit direction of
positive thrust, ``ctrlrange`` its saturation (newtons, asymmetric allowed) and, for a lag,
``dyntype="filterexact"`` with the time constant in ``dynprm`` (both applied by MuJoCo).

Allocation matrix (body frame, at the body origin = CG)::

    tau = B f,   B in R^{6 x N},   f = actuator forces (N)

B is read from MuJoCo's own transmission, not from a second geometry table: after
``mj_fwdPosition`` the generalized force of actuator k is ``actuator_moment[k] * f_k``
(MuJoCo 4 stores ``actuator_moment`` sparse, rows ``moment_rowadr``/``moment_rownnz``,
columns ``moment_colind``). For the free joint of the vehicle the three translational dofs
are *world*-frame forces and the three rotational dofs *body*-frame torques about the body
origin, so ``B = blockdiag(R^T, I) M^T`` with ``R`` the body's rotation (body -> world) and
``M`` the dense moment rows of the free joint's six dofs. B is constant in the body frame.

Allocation (:class:`Allocator`): a controller commands a body wrench ``tau`` (6,). With
per-DOF weights ``W = diag(w)`` the thrusters get

* the minimum-norm solution ``f = (W B)^+ W tau`` when it respects every thruster's limits
  (then ``B f = tau`` exactly whenever ``tau`` is in the range of B);
* otherwise the box-constrained weighted least-squares optimum
  ``min ||W (B f - tau)||  s.t.  f_min <= f <= f_max`` (bounded-variable least squares,
  an active-set method after Stark & Parker 1995, with each free set's pseudo-inverse
  cached and the active set warm-started from the previous call), so the achieved wrench
  ``B f`` is as close to ``tau`` as the thrusters allow.

DOFs the layout cannot actuate (``e_i`` outside the range of B, e.g. the standard
BlueROV2's pitch) are reported by :attr:`ThrusterLayout.actuated`, never faked. The per-DOF
wrench bounds a controller is told (:func:`wrench_bounds`) are the largest ``|tau_i|``
reachable along DOF i alone with the other five components zero, from a small linear
programme solved once at preparation. Derivations: ``docs/thrusters.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from auv_mj.physics.twin import exact_type
from controllers import ordered

#: Names of the six wrench components, in the order of ``tau``.
WRENCH_NAMES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: Relative singular-value threshold below which a direction counts as not actuable.
RANK_RTOL = 1e-9
#: Relative tolerance of the allocator's bound and optimality (KKT) tests.
BVLS_RTOL = 1e-12
#: Free sets whose pseudo-inverses are all computed up front (2^N of them) up to this N.
PRECOMPUTE_MAX_THRUSTERS = 8


class ThrusterError(ValueError):
    """A vehicle's actuators cannot be read as thrusters (wrong transmission, no limits)."""


# ---------------------------------------------------------------------------------------
# B from MuJoCo's transmission


def free_joint_dofs(model: mujoco.MjModel, body_id: int) -> int:
    """First dof address of the free joint of ``body_id`` (raises if it has none)."""
    jnt = int(model.body_jntadr[body_id])
    if jnt < 0 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
        raise ThrusterError(f"body {body_id} has no free joint")
    return int(model.jnt_dofadr[jnt])


def dense_actuator_moment(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The (nu, nv) actuator moment matrix from MuJoCo's sparse storage (after mj_fwdPosition)."""
    out = np.zeros((model.nu, model.nv))
    for k in range(model.nu):
        a, n = int(data.moment_rowadr[k]), int(data.moment_rownnz[k])
        out[k, data.moment_colind[a:a + n]] = data.actuator_moment[a:a + n]
    return out


def allocation_matrix(model: mujoco.MjModel, body_id: int,
                      qpos: np.ndarray | None = None) -> np.ndarray:
    """B (6, nu): body wrench (N, N m about the body origin, FRD) per unit actuator force.

    Computed on a scratch ``MjData`` at ``qpos`` (default ``qpos0``) by ``mj_fwdPosition``;
    the free joint's world-frame force rows are rotated into the body frame. The result does
    not depend on the pose (tested).
    """
    d = mujoco.MjData(model)
    if qpos is not None:
        d.qpos[:] = qpos
    mujoco.mj_fwdPosition(model, d)
    moment = dense_actuator_moment(model, d)
    a = free_joint_dofs(model, body_id)
    R = d.xmat[body_id].reshape(3, 3)  # body -> world
    B = np.empty((6, model.nu))
    B[:3] = R.T @ moment[:, a:a + 3].T  # world force -> body force
    B[3:] = moment[:, a + 3:a + 6].T    # free-joint torques are already body-frame
    return B


def actuated_dofs(B: np.ndarray, rtol: float = RANK_RTOL) -> tuple[np.ndarray, int]:
    """Which DOFs the layout actuates, and the rank ``r`` of ``B``.

    The wrenches no thrust vector can produce are the left null space of B (``6 - r``
    orthonormal directions ``N``, from the SVD; singular values below ``rtol * s_max`` count
    as zero). Each such direction is charged to the DOF it points along most: the ``6 - r``
    un-actuated DOFs are picked from ``N^T`` by greedy column pivoting (largest remaining
    component first, then orthogonalised against it). The remaining ``r`` DOFs are
    independently actuated: their rows of B are linearly independent, so any values of
    them are reachable (the un-actuated components then follow from the geometry).

    Example: the standard BlueROV2's horizontal thrusters sit 11 mm below the CG, so a surge
    force X always comes with a pitch moment 0.011 X; ``N`` is ``(0.011, 0, 0, 0, -1, 0)``
    normalised and pitch (not surge) is the un-actuated DOF.

    Returns
    -------
    actuated : (6,) bool
    rank : int
    """
    U, s, _ = np.linalg.svd(np.asarray(B, dtype=float), full_matrices=True)
    r = int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0
    rest = U[:, r:].T.copy()  # (6 - r, 6): rows span the unreachable wrenches
    actuated = np.ones(6, dtype=bool)
    for _ in range(6 - r):
        norms = np.linalg.norm(rest, axis=0)
        norms[~actuated] = -1.0
        j = int(np.argmax(norms))
        actuated[j] = False
        q = rest[:, j] / norms[j]
        rest -= np.outer(q, q @ rest)
    return actuated, r


def wrench_bounds(B: np.ndarray, f_min: np.ndarray, f_max: np.ndarray,
                  actuated: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-DOF wrench bounds: the extreme ``tau_i`` reachable with the other actuated DOFs zero.

    For each actuated DOF i, two linear programmes over ``(f, t)``:
    ``max / min t  s.t.  B_S f = t e_i|S,  f_min <= f <= f_max``, where ``S`` are the
    actuated DOFs (:func:`actuated_dofs`) and the un-actuated components are left free
    (they follow from the geometry); scipy's HiGHS, at preparation only. For a fully
    actuated layout this is "the other five zero". Un-actuated DOFs get ``(0, 0)``.

    Returns
    -------
    lower, upper : (6,) N and N m.
    """
    from scipy.optimize import linprog

    n = B.shape[1]
    if actuated is None:
        actuated, _ = actuated_dofs(B)
    lower, upper = np.zeros(6), np.zeros(6)
    bounds = [(float(lo), float(hi)) for lo, hi in zip(f_min, f_max, strict=True)] + [(None, None)]
    rows = np.flatnonzero(actuated)
    for i in rows:
        e = np.zeros((6, 1))
        e[i] = -1.0
        A_eq = np.hstack([B, e])[rows]  # B_S f - t e_i|S = 0
        for sign, out in ((-1.0, upper), (1.0, lower)):
            c = np.zeros(n + 1)
            c[-1] = sign
            res = linprog(c, A_eq=A_eq, b_eq=np.zeros(len(rows)), bounds=bounds, method="highs")
            if res.status != 0:
                raise ThrusterError(f"wrench bound LP of {WRENCH_NAMES[i]} failed: {res.message}")
            out[i] = float(res.x[-1])
    return lower, upper


def _description(n: int, identity: bool, unactuated: Sequence[str]) -> str:
    if identity:
        return "6 generalized actuators at the CG (B = I)"
    text = f"{n} thruster{'s' if n != 1 else ''}"
    if unactuated:
        text += f", not actuated: {', '.join(unactuated)}"
    return text


def describe_model(model: mujoco.MjModel, body: str = "auv") -> str:
    """A vehicle's actuators in one line (``auv-mj list``): thruster count, un-actuated DOFs."""
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if body_id < 0:
        raise ThrusterError(f"no body named {body!r}")
    B = allocation_matrix(model, body_id)
    identity = model.nu == 6 and bool(np.array_equal(B, np.eye(6)))
    actuated, _ = actuated_dofs(B)
    return _description(model.nu, identity,
                        [n for n, a in zip(WRENCH_NAMES, actuated, strict=True) if not a])


# ---------------------------------------------------------------------------------------
# The layout of one vehicle


@dataclass(frozen=True)
class ThrusterLayout:
    """A vehicle's actuators seen as thrusters.

    Attributes
    ----------
    names : actuator names, in MuJoCo's order.
    B : (6, N) allocation matrix, body frame (FRD) about the body origin.
    f_min, f_max : (N,) thrust limits (N; ``ctrlrange`` times the actuator gain).
    gain : (N,) actuator gains (force = gain * ctrl); the allocator's output is divided by it.
    time_constant : (N,) first-order lag of each thruster (s; 0 = none).
    actuated : (6,) bool, the DOFs a pure wrench can be produced along.
    rank : rank of B.
    wrench_min, wrench_max : (6,) per-DOF wrench bounds (:func:`wrench_bounds`).
    """

    names: tuple[str, ...]
    B: np.ndarray
    f_min: np.ndarray
    f_max: np.ndarray
    gain: np.ndarray
    time_constant: np.ndarray
    actuated: np.ndarray
    rank: int
    wrench_min: np.ndarray
    wrench_max: np.ndarray

    @property
    def n(self) -> int:
        """Number of thrusters N."""
        return len(self.names)

    @property
    def identity(self) -> bool:
        """True for six generalized actuators at the body origin (B = I, the paper's vehicle)."""
        return self.n == 6 and bool(np.array_equal(self.B, np.eye(6)))

    @property
    def unactuated_names(self) -> tuple[str, ...]:
        """Names of the wrench components the layout cannot produce alone."""
        return tuple(n for n, a in zip(WRENCH_NAMES, self.actuated, strict=True) if not a)

    def describe(self) -> str:
        """One line for listings: count, and the DOFs not actuated."""
        return _description(self.n, self.identity, self.unactuated_names)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, body_id: int) -> ThrusterLayout:
        """Read the layout from a compiled model (see the module docstring for the rules).

        Raises
        ------
        ThrusterError
            If an actuator is not ``gaintype fixed`` / ``biastype none`` with a positive
            gain, or has no ``ctrlrange``.
        """
        nu = model.nu
        names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, k) or f"actuator{k}"
                      for k in range(nu))
        if nu == 0:
            raise ThrusterError("the vehicle has no actuators")
        gain = model.actuator_gainprm[:, 0].copy()
        for k in range(nu):
            if (model.actuator_gaintype[k] != mujoco.mjtGain.mjGAIN_FIXED
                    or model.actuator_biastype[k] != mujoco.mjtBias.mjBIAS_NONE or gain[k] <= 0):
                raise ThrusterError(f"actuator {names[k]!r}: expected a fixed positive gain "
                                    f"and no bias (force = gain * ctrl)")
            if not model.actuator_ctrllimited[k]:
                raise ThrusterError(f"actuator {names[k]!r} needs a ctrlrange (its saturation)")
        f_min = model.actuator_ctrlrange[:, 0] * gain
        f_max = model.actuator_ctrlrange[:, 1] * gain
        limited = model.actuator_forcelimited.astype(bool)
        f_min = np.where(limited, np.maximum(f_min, model.actuator_forcerange[:, 0]), f_min)
        f_max = np.where(limited, np.minimum(f_max, model.actuator_forcerange[:, 1]), f_max)
        lag = np.isin(model.actuator_dyntype, (mujoco.mjtDyn.mjDYN_FILTER,
                                               mujoco.mjtDyn.mjDYN_FILTEREXACT))
        tc = np.where(lag, model.actuator_dynprm[:, 0], 0.0)
        B = allocation_matrix(model, body_id)
        actuated, rank = actuated_dofs(B)
        if nu == 6 and np.array_equal(B, np.eye(6)):
            # generalized actuators: the DOF bounds are the actuator limits themselves
            lo, hi = f_min.copy(), f_max.copy()
        else:
            lo, hi = wrench_bounds(B, f_min, f_max, actuated)
        return cls(names=names, B=B, f_min=f_min, f_max=f_max, gain=gain, time_constant=tc,
                   actuated=actuated, rank=rank, wrench_min=lo, wrench_max=hi)


# ---------------------------------------------------------------------------------------
# Allocation


class Allocator:
    """Thrust allocation ``tau (6,) -> f (N,)`` for one layout, per control step.

    Parameters
    ----------
    B : (6, N) allocation matrix.
    f_min, f_max : (N,) thrust limits (N), ``f_min <= f_max``.
    weights : (6,) positive per-DOF weights ``w`` of ``||W (B f - tau)||``; ones by default.
        They only matter when the thrusters cannot deliver ``tau`` (saturation, or a
        component outside the range of B).

    Notes
    -----
    :meth:`allocate` first tries the precomputed minimum-norm solution ``(W B)^+ W tau``;
    when it breaks a limit it runs bounded-variable least squares from the previous call's
    active set. Each free set's pseudo-inverse is cached (all 2^N up front for small N).
    ``iterations`` and ``saturated`` describe the last call.
    """

    def __init__(self, B: np.ndarray, f_min: Sequence[float], f_max: Sequence[float],
                 weights: Sequence[float] | None = None) -> None:
        B = np.asarray(B, dtype=float)
        self.n = n = B.shape[1]
        self.w = np.ones(6) if weights is None else np.asarray(weights, dtype=float).copy()
        if self.w.shape != (6,) or not np.all(self.w > 0) or not np.all(np.isfinite(self.w)):
            raise ValueError(f"allocation weights must be 6 positive finite numbers, got {weights!r}")
        self.lo = np.asarray(f_min, dtype=float).copy()
        self.hi = np.asarray(f_max, dtype=float).copy()
        if self.lo.shape != (n,) or self.hi.shape != (n,) or np.any(self.lo > self.hi):
            raise ValueError("thrust limits must be (N,) arrays with f_min <= f_max")
        self.A = np.ascontiguousarray(self.w[:, None] * B)
        self._AT = self.A.T.copy()
        # C-contiguous, so the compiled kernel sees one signature
        self._pinv = np.ascontiguousarray(np.linalg.pinv(self.A, rcond=RANK_RTOL))
        scale = max(float(np.max(np.abs(np.concatenate([self.lo, self.hi])))), 1e-300)
        self._xtol = BVLS_RTOL * scale
        self._a_scale = max(float(np.max(np.abs(self.A))), 1e-300)
        self._sub: dict[int, np.ndarray] = {}
        self._table: np.ndarray | None = None
        if n <= PRECOMPUTE_MAX_THRUSTERS:
            # every free set's pseudo-inverse, rows = its free thrusters in order (padded)
            self._table = np.zeros((1 << n, n, 6))
            for mask in range(1 << n):
                p = self._sub_pinv(mask)
                self._table[mask, :len(p)] = p
        self._bits = 1 << np.arange(n)
        self.f = np.zeros(n)
        self._b = np.zeros(6)
        self._z = np.zeros(n)
        self._r = np.zeros(6)
        self._state = np.zeros(n, dtype=np.int8)  # -1 at f_min, +1 at f_max, 0 free
        self.iterations = 0
        self.saturated = False
        self.max_iterations = 10 * n + 20
        #: the compiled solver :meth:`allocate` calls (None: :meth:`allocate_numpy`)
        self._kernel: Callable | None = None

    # -- the seam with the compiled twin (auv_mj.compiled.thrusters, auv_mj.physics.twin) --
    def use_kernel(self, allocate: Callable | None) -> None:
        """Let :meth:`allocate` call ``allocate`` (the compiled solver,
        :func:`auv_mj.compiled.thrusters.allocate`, which mirrors :meth:`allocate_numpy`);
        None: the numpy code again. Refused (ValueError) when :meth:`uncovered_term` says
        the solver does not cover this allocation."""
        if allocate is not None and self.uncovered_term() is not None:
            raise ValueError(self.uncovered_term())
        self._kernel = allocate

    @property
    def compiled(self) -> bool:
        """True when :meth:`allocate` runs the compiled solver (:meth:`use_kernel`)."""
        return self._kernel is not None

    def uncovered_term(self) -> str | None:
        """Why the compiled solver cannot stand in for this allocation, or None (it can)."""
        reason = exact_type(self, Allocator, "the thrust allocation")
        if reason is None and self._table is None:
            reason = (f"the thrust allocation has {self.n} thrusters, more than the compiled "
                      f"solver tabulates ({PRECOMPUTE_MAX_THRUSTERS})")
        return reason

    def kernel_constants(self) -> dict:
        """What the compiled solver takes: ``A`` = W B (6, N), ``pinv`` its pseudo-inverse
        (N, 6), ``table`` every free set's pseudo-inverse (2^N, N, 6), the limits ``lo``,
        ``hi`` (N,), the weights ``w`` (6,) and the tolerances ``xtol`` (N), ``rtol``,
        ``a_scale``, ``max_iterations`` (the arrays are this allocator's own, not copies)."""
        return {"A": self.A, "pinv": self._pinv, "table": self._table, "lo": self.lo,
                "hi": self.hi, "w": self.w, "xtol": self._xtol, "rtol": BVLS_RTOL,
                "a_scale": self._a_scale, "max_iterations": self.max_iterations}

    def kernel_state(self) -> dict:
        """The warm start a twin takes over: the last thrust ``f`` (N,), the ``active_set``
        (N,) (-1 at f_min, +1 at f_max, 0 free) and the last call's ``iterations``."""
        return {"f": self.f, "active_set": self._state, "iterations": self.iterations}

    def load_kernel_state(self, f: np.ndarray, active_set: np.ndarray, iterations: int) -> None:
        """Take back the warm start of a twin that allocated meanwhile (see :meth:`kernel_state`),
        as if this allocator had made its last call itself."""
        self.f[:] = f
        self._state[:] = active_set
        self.iterations = int(iterations)
        self.saturated = self.iterations > 0

    def reset(self) -> None:
        """Forget the warm start (the next saturated call starts with every thruster free)."""
        self._state.fill(0)
        self.f.fill(0.0)

    def reconfigure(self, B: np.ndarray, f_min: Sequence[float], f_max: Sequence[float]) -> None:
        """Allocate over a changed layout from now on (a thruster fault the allocation is
        told of, :func:`auv_mj.physics.faults.faulted_allocation`): ``B`` (6, N) and the
        limits ``f_min <= f_max`` (N,) replace the ones given so far, the weights stay, the
        warm start is forgotten. Every array is rewritten in place (a twin that was handed
        them, :meth:`kernel_constants`, reads the new values once it copies them again)."""
        B = np.asarray(B, dtype=float)
        lo, hi = np.asarray(f_min, dtype=float), np.asarray(f_max, dtype=float)
        if B.shape != (6, self.n) or lo.shape != (self.n,) or hi.shape != (self.n,) or np.any(lo > hi):
            raise ValueError("reconfigure takes B (6, N) and (N,) limits with f_min <= f_max")
        self.lo[:], self.hi[:] = lo, hi
        self.A[:] = self.w[:, None] * B
        self._AT[:] = self.A.T
        # a dead thruster (zero column) gets exactly 0 from every pseudo-inverse, not round-off
        dead = ~np.any(self.A != 0.0, axis=0)
        self._pinv[:] = np.linalg.pinv(self.A, rcond=RANK_RTOL)
        self._pinv[dead] = 0.0
        scale = max(float(np.max(np.abs(np.concatenate([self.lo, self.hi])))), 1e-300)
        self._xtol = BVLS_RTOL * scale
        self._a_scale = max(float(np.max(np.abs(self.A))), 1e-300)
        self._sub.clear()
        for mask in range(1 << self.n) if self._table is not None else ():
            p = self._sub_pinv(mask)
            p[dead[[k for k in range(self.n) if mask >> k & 1]]] = 0.0
            self._table[mask].fill(0.0)
            self._table[mask, :len(p)] = p
        self.reset()

    def _sub_pinv(self, mask: int) -> np.ndarray:
        p = self._sub.get(mask)
        if p is None:
            cols = [k for k in range(self.n) if mask >> k & 1]
            p = np.linalg.pinv(self.A[:, cols], rcond=RANK_RTOL) if cols else np.zeros((0, 6))
            self._sub[mask] = p
        return p

    def allocate(self, tau: np.ndarray) -> np.ndarray:
        """Thrust vector f (N,) for the body wrench ``tau`` (6,); a buffer reused per call.

        Runs the compiled solver when it was given one (:meth:`use_kernel`), else
        :meth:`allocate_numpy` (the reference it mirrors).
        """
        if self._kernel is None:
            return self.allocate_numpy(tau)
        it = self._kernel(
            self.A, self._pinv, self._table, self.lo, self.hi, self.w,
            np.asarray(tau, dtype=float), self._b, self.f, self._state, self._z, self._r,
            self._xtol, BVLS_RTOL, self._a_scale, self.max_iterations)
        self.iterations, self.saturated = it, it > 0
        return self.f

    def allocate_numpy(self, tau: np.ndarray) -> np.ndarray:
        """:meth:`allocate` in numpy (the reference of the compiled kernel)."""
        b = self._b
        np.multiply(self.w, tau, out=b)
        f = self.f
        # every product summed in the compiled solver's order (controllers.ordered), so
        # that both give the same thrusts to the last bit
        ordered.matvec(self._pinv, b, f)
        if (f >= self.lo).all() and (f <= self.hi).all():
            self._state.fill(0)
            self.iterations, self.saturated = 0, False
            return f
        self.saturated = True
        self._bvls(b)
        return f

    def _bvls(self, b: np.ndarray) -> None:
        """Bounded-variable least squares from the warm-started active set, in place on f."""
        A, lo, hi, s, x = self.A, self.lo, self.hi, self._state, self.f
        # a feasible start: bound variables at their bound, free ones at 0 clipped
        x[:] = np.where(s < 0, lo, np.where(s > 0, hi, np.clip(0.0, lo, hi)))
        xtol = self._xtol
        wtol = BVLS_RTOL * self._a_scale * (1.0 + float(np.abs(b).max()))
        just_freed = -1
        it = 0
        while it < self.max_iterations:
            it += 1
            free = s == 0
            mask = int(self._bits[free].sum())
            r = ordered.residual(b, A[:, ~free], x[~free])
            p = self._sub_pinv(mask)
            z = ordered.matvec(p, r, np.empty(p.shape[0]))
            zlo, zhi = lo[free], hi[free]
            if (z >= zlo - xtol).all() and (z <= zhi + xtol).all():
                x[free] = np.clip(z, zlo, zhi)
                # -gradient of 1/2 ||A x - b||^2
                w = ordered.vecmat(ordered.residual(b, A, x), A, np.empty(self.n))
                viol = np.where(s < 0, w, np.where(s > 0, -w, 0.0))
                j = int(np.argmax(viol))
                if viol[j] <= wtol:
                    break
                s[j] = 0
                just_freed = j
                continue
            # step from the feasible x_F toward z until the first free variable hits a bound
            xf = x[free]
            dz = z - xf
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(z < zlo, (zlo - xf) / dz, np.where(z > zhi, (zhi - xf) / dz, np.inf))
            t = np.clip(t, 0.0, 1.0)
            alpha = float(t.min())
            idx = np.flatnonzero(free)
            if alpha <= 0.0 and idx[int(np.argmin(t))] == just_freed:
                # the variable just freed would leave at once: a degenerate corner, optimal
                # up to round-off; put it back and stop
                s[just_freed] = -1 if x[just_freed] <= lo[just_freed] else 1
                break
            xf += alpha * dz
            hit = t <= alpha + 1e-15
            for k in idx[hit]:
                s[k] = -1 if z[np.searchsorted(idx, k)] < lo[k] else 1
                x[k] = lo[k] if s[k] < 0 else hi[k]
            x[free & (s == 0)] = xf[~hit]
            just_freed = -1
        self.iterations = it
        np.clip(x, lo, hi, out=x)
