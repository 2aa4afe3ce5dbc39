"""A learned policy as a controller (``policy``): an MLP read from an ``.npz`` file.

The policy is the function an environment of :mod:`auv_mj.envs` was trained through: the
controller builds the environment's observation from what every controller receives (the
measured pose, the reference and its first derivative) and its own previous output, runs
the network, and maps its action in ``[-1, 1]`` onto the actuators exactly as the
environment does (the same code, :class:`ActionMap`). So a policy trained in the
environment runs unchanged in ``auv-mj run``, ``compare``, ``sweep`` and ``league``, and
its run through the command line is the environment's episode of the same seed.

Observation (``n_obs = 18 + n_act`` values, float64, in this order)::

    [ q_meas (6): x, y, z (m), phi, theta, psi (rad)   measured pose, NED, angles unwrapped
                  (with sensors.navigation: the navigation estimate, what q_meas is then)
      q_d    (6): the reference pose at t (m, rad)
      dq_d   (6): its time derivative at t (m/s, rad/s)
      a_prev (n_act): the previous action (0 before the first step) ]

Network (file format, every array float, read with ``allow_pickle=False``)::

    x = (obs - obs_mean) / obs_std          (optional keys obs_mean, obs_std: (n_obs,), std > 0)
    h_0 = x,  h_{i+1} = tanh(layer_{i}_weight @ h_i + layer_{i}_bias)   for i = 0 .. L-1
    a = h_L                                  (n_act,), in [-1, 1]

``layer_{i}_weight`` has shape (out, in), ``layer_{i}_bias`` (out,), for consecutive
``i`` from 0; every layer, the last included, ends in ``tanh``. Optional 0-d string keys:
``action`` (``"actuators"``, the default, or ``"wrench"``, the environment's action mode
the policy was trained in) and ``format`` (``"auv_mj.policy/1"``); keys starting with
``meta_`` are ignored (training notes). Any other key is an error.

Action (``n_act`` values in ``[-1, 1]``), mapped per component onto ``[lo_j, hi_j]`` with
zero kept at zero (``f_j = a_j hi_j`` for ``a_j >= 0``, ``f_j = -a_j lo_j`` below)::

    actuators: f the actuator forces, lo/hi each actuator's limits (Task.thrust_min/max),
               tau = B f / l   (B = Task.thrust_matrix, l = Task.gain)
    wrench:    f the body wrench, lo/hi the task's per-DOF wrench bounds (Task.u_min/u_max),
               tau = f / l

``tau`` goes through the vehicle's allocation as every controller's command does (with
placed thrusters a per-actuator action is applied as the wrench ``B f`` it produces).

Compiled step: :mod:`controllers.compiled.policy` (the network, its buffers, the previous
action and the map in one flat state; the compiled loop steps it inside its block). The
numpy code here is its reference and computes the same floats (:class:`MLP`).
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import numpy as np

from controllers import ordered
from controllers.base import ControllerParameterError, ParameterSpec, ReferenceSample, Task
from controllers.compiled.policy import (
    MAX_LAYERS,
    MLP_CONSTANTS,
    MLP_SLOTS,
    POLICY_CONSTANTS,
    POLICY_SLOTS,
    action_command,
    mlp_act,
    mlp_constants_size,
    mlp_state_size,
    policy_step,
    policy_step_row,
)
from controllers.compiled.rows import CompiledRowStep
from controllers.jit import enabled
from controllers.state import FlatState

#: The action modes: per actuator (default) or per DOF of the body wrench.
ACTION_MODES = ("actuators", "wrench")
#: The observation's blocks and their sizes (``a_prev``: the number of actions).
OBSERVATION_BLOCKS = (("q_meas", 6), ("q_d", 6), ("dq_d", 6), ("a_prev", None))
#: The ``format`` value of a policy file.
FILE_FORMAT = "auv_mj.policy/1"
#: Refusals of hostile files: the file's size, the number of layers and of parameters.
MAX_FILE_BYTES = 64 << 20
MAX_PARAMETERS = 4_000_000

_MC = MLP_CONSTANTS
_C = POLICY_CONSTANTS

PARAMETERS: dict[str, ParameterSpec] = {
    "path": ParameterSpec(
        "", doc="the policy's .npz file (format in the module docstring); a relative path is "
                "looked up in the working directory, then in the repository",
    ),
}


def observation_size(n_act: int) -> int:
    """Length of the observation for ``n_act`` actions."""
    return 18 + int(n_act)


def build_observation(q_meas: np.ndarray, q_d: np.ndarray, dq_d: np.ndarray,
                      a_prev: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Write the observation ``[q_meas, q_d, dq_d, a_prev]`` into ``out`` and return it."""
    out[0:6] = q_meas
    out[6:12] = q_d
    out[12:18] = dq_d
    out[18:] = a_prev
    return out


class ActionMap:
    """The map from an action in ``[-1, 1]^n`` to the command ``tau`` (6,) of the loop.

    Parameters
    ----------
    mode : ``"actuators"`` or ``"wrench"``.
    B : (6, n) actuator layout (``actuators``) or None (``wrench``: the identity).
    lo, hi : (n,) limits of what each action component commands (``lo <= 0 <= hi``).
    gain : the actuator gain ``l`` between ``tau`` and the applied wrench.

    Each component is mapped with zero kept at zero: ``f_j = a_j hi_j`` for ``a_j >= 0``,
    ``f_j = -a_j lo_j`` below; then ``tau = B f / l`` (:func:`action_command`).
    """

    def __init__(self, mode: str, B: np.ndarray | None, lo: np.ndarray, hi: np.ndarray,
                 gain: float) -> None:
        if mode not in ACTION_MODES:
            raise ValueError(f"unknown action mode {mode!r}; expected one of "
                             f"{', '.join(ACTION_MODES)}")
        self.mode = mode
        self.lo = np.array(lo, dtype=float).reshape(-1)
        self.hi = np.array(hi, dtype=float).reshape(-1)
        self.n = self.lo.shape[0]
        if self.hi.shape != (self.n,):
            raise ValueError("the lower and upper limits differ in length")
        self.gain = float(gain)
        self.identity = B is None or (np.shape(B) == (6, 6) and np.array_equal(B, np.eye(6)))
        #: the layout, or an empty (0, 0) array for the identity (:func:`action_command`)
        self.B = np.zeros((0, 0)) if self.identity else np.array(B, dtype=float)
        if not self.identity and self.B.shape != (6, self.n):
            raise ValueError(f"the actuator layout has shape {self.B.shape}, expected (6, {self.n})")
        if self.identity and self.n != 6:
            raise ValueError(f"{self.n} actions without an actuator layout (6 expected)")
        self.f = np.zeros(self.n)

    @classmethod
    def for_task(cls, mode: str, task: Task) -> ActionMap:
        """The map of ``mode`` for a controller reset with ``task``. Without an actuator
        layout in the task, ``actuators`` is the paper's convention (six generalized
        actuators, B = I, limits ``u_min``/``u_max``)."""
        if mode == "wrench" or task.thrust_matrix is None:
            return cls(mode, None, task.u_min, task.u_max, task.gain)
        return cls(mode, task.thrust_matrix, task.thrust_min, task.thrust_max, task.gain)

    def __call__(self, action: np.ndarray) -> np.ndarray:
        """The command ``tau`` (6,), N and N m, body frame, of ``action`` (a new array);
        :attr:`f` holds what each component commands."""
        tau = np.zeros(6)
        action_command(np.asarray(action, dtype=float), self.B, self.lo, self.hi, self.gain,
                       self.f, tau)
        return tau


class MLP:
    """The network of a policy file (:func:`load_policy`): tanh layers, optional input
    normalisation. ``act(obs)`` returns a new (n_act,) array in ``[-1, 1]``.

    Parameters
    ----------
    weights, biases : every layer's (out, in) weight and (out,) bias, layer 0 first.
    obs_mean, obs_std : (n_obs,) input normalisation, or None (the file has none).
    action : the action mode the policy was trained in (:data:`ACTION_MODES`).
    source : the file it was read from (for messages).
    state : the :class:`~controllers.state.FlatState` it lives in (slots
        :data:`~controllers.compiled.policy.MLP_SLOTS`: a copy of the arrays, the input and
        hidden buffers, the sizes), a controller's; None: a state of its own.

    Notes
    -----
    :meth:`act` runs the compiled :func:`controllers.compiled.policy.mlp_act` when
    :attr:`compiled` is True (the default unless ``AUV_MJ_NO_JIT=1``), else the numpy code
    below, its reference, which computes the same floats bit for bit: the products summed
    in the kernel's order (:func:`controllers.ordered.matvec`), the C library's ``tanh``
    (:func:`controllers.ordered.tanh`), and without a normalisation ``x - 0.0`` and
    ``x / 1.0``, which are exact.
    """

    def __init__(self, weights: list[np.ndarray], biases: list[np.ndarray],
                 obs_mean: np.ndarray | None = None, obs_std: np.ndarray | None = None,
                 action: str = "actuators", source: str = "<arrays>",
                 state: FlatState | None = None) -> None:
        weights = [np.asarray(w, dtype=float) for w in weights]
        biases = [np.asarray(b, dtype=float) for b in biases]
        n_obs = weights[0].shape[1]
        if state is None:
            state = FlatState(mlp_state_size([n_obs] + [w.shape[0] for w in weights]))
        flat_w = state.take("mlp.weights", sum(w.size for w in weights))
        flat_b = state.take("mlp.biases", sum(b.size for b in biases))
        hidden = state.take("mlp.hidden", sum(w.shape[0] for w in weights))
        self.weights, self.biases, self._h = [], [], []
        ow = ob = 0
        for w, b in zip(weights, biases, strict=True):
            view = flat_w[ow:ow + w.size].reshape(w.shape)
            view[...] = w
            self.weights.append(view)
            self.biases.append(flat_b[ob:ob + b.size])
            self.biases[-1][...] = b
            self._h.append(hidden[ob:ob + b.size])
            ow += w.size
            ob += b.size
        #: the normalisation applied: the file's, or 0 and 1 (exact)
        self._mean = state.take("mlp.mean", n_obs)
        self._std = state.take("mlp.std", n_obs)
        self._std.fill(1.0)
        self.obs_mean = None if obs_mean is None else self._mean
        self.obs_std = None if obs_std is None else self._std
        if obs_mean is not None:
            self._mean[:] = obs_mean
        if obs_std is not None:
            self._std[:] = obs_std
        self._x = state.take("mlp.x", n_obs)
        c = state.take("mlp.c", mlp_constants_size(len(weights)))
        c[_MC.n_layers] = len(weights)
        c[_MC.sizes] = n_obs
        for i, w in enumerate(weights):
            c[_MC.sizes + 1 + i] = w.shape[0]
        self.action = action
        self.source = source
        #: Run the compiled forward pass (True unless ``AUV_MJ_NO_JIT=1``); False: numpy.
        self.compiled = enabled()
        self._flat = state.flat
        self._ix = state.index(MLP_SLOTS)

    @property
    def n_obs(self) -> int:
        return self.weights[0].shape[1]

    @property
    def n_act(self) -> int:
        return self.weights[-1].shape[0]

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action of ``obs`` (n_obs,): a new array."""
        obs = np.asarray(obs, dtype=float)
        if obs.shape != self._x.shape:  # (the kernel would read past it)
            raise ValueError(f"observation of shape {obs.shape}, expected {self._x.shape}")
        if self.compiled:
            out = np.empty(self.n_act)
            mlp_act(self._flat, self._ix, obs, out)
            return out
        x = self._x
        np.subtract(obs, self._mean, out=x)
        np.divide(x, self._std, out=x)
        h = x
        for w, b, out in zip(self.weights, self.biases, self._h, strict=True):
            ordered.matvec(w, h, out)
            out += b
            ordered.tanh(out, out)
            h = out
        return h.copy()

    def save(self, path: str, **meta: Any) -> None:
        """Write the network in the policy format (``meta``: ``meta_<key>`` entries)."""
        arrays: dict[str, Any] = {"format": np.array(FILE_FORMAT), "action": np.array(self.action)}
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            arrays[f"layer_{i}_weight"] = w
            arrays[f"layer_{i}_bias"] = b
        if self.obs_mean is not None:
            arrays["obs_mean"] = self.obs_mean
        if self.obs_std is not None:
            arrays["obs_std"] = self.obs_std
        for key, value in meta.items():
            arrays[f"meta_{key}"] = np.asarray(value)
        np.savez(path, **arrays)


def _error(message: str) -> ControllerParameterError:
    return ControllerParameterError(f"policy: parameter 'path': {message}", parameter="path")


def resolve_policy_path(path: Any) -> str:
    """The policy file named by ``path``: as given when absolute or found from the working
    directory, else relative to the repository (the directory holding ``controllers/``), else
    in the installed package data (a wheel installs the top-level ``policies/`` folder as
    ``auv_mj/policies/``, beside ``controllers/`` in site-packages)."""
    if isinstance(path, os.PathLike):
        path = os.fspath(path)
    if not isinstance(path, str) or not path.strip():
        raise _error(f"expected the path of a policy .npz file, got {path!r}")
    if os.path.isabs(path) or os.path.exists(path):
        return path
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for candidate in (os.path.join(repo, path), os.path.join(repo, "auv_mj", path)):
        if os.path.exists(candidate):
            return candidate
    return path


def load_policy(path: Any) -> MLP:
    """Read and check a policy file (format: the module docstring).

    Raises
    ------
    ControllerParameterError
        (parameter ``path``) naming the file and what is wrong: missing, not an ``.npz``,
        an unknown or missing key, a shape that does not chain, a non-finite value.
    """
    name = resolve_policy_path(path)
    if not os.path.isfile(name):
        raise _error(f"{name}: no such policy file" if not os.path.exists(name)
                     else f"{name}: not a regular file")
    size = os.path.getsize(name)
    if size > MAX_FILE_BYTES:
        raise _error(f"{name}: {size:,} bytes, larger than a policy file may be "
                     f"({MAX_FILE_BYTES:,})")
    try:
        data = np.load(name, allow_pickle=False)
    except Exception as exc:  # noqa: BLE001 -- any failure to read is the file's fault
        raise _error(f"{name}: not a readable .npz file ({type(exc).__name__}: {exc})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise _error(f"{name}: a single .npy array, expected an .npz archive of the layers")
    with data:
        try:
            arrays = {k: data[k] for k in data.files}
        except Exception as exc:  # noqa: BLE001 -- a truncated member, an object array
            raise _error(f"{name}: a member cannot be read ({type(exc).__name__}: {exc})") from None
    return _policy_from_arrays(arrays, name)


def _policy_from_arrays(arrays: dict[str, np.ndarray], name: str) -> MLP:
    def fail(key: str, message: str) -> ControllerParameterError:
        return _error(f"{name}: {key}: {message}")

    def numeric(key: str, ndim: int) -> np.ndarray:
        a = arrays[key]
        if a.dtype.kind not in "fiu":
            raise fail(key, f"expected numbers, got dtype {a.dtype}")
        if a.ndim != ndim:
            raise fail(key, f"expected a {ndim}-d array, got shape {a.shape}")
        a = a.astype(float)
        if not np.isfinite(a).all():
            raise fail(key, "not finite")
        return a

    def text(key: str, default: str) -> str:
        if key not in arrays:
            return default
        a = arrays[key]
        if a.dtype.kind != "U" or a.ndim != 0:
            raise fail(key, f"expected a string, got {a.dtype} of shape {a.shape}")
        return str(a)

    layers = set()
    for key in arrays:
        head, _, part = key.rpartition("_")
        if head.startswith("layer_") and head[6:].isdigit() and part in ("weight", "bias"):
            layers.add(int(head[6:]))
    if len(layers) > MAX_LAYERS or (layers and max(layers) >= MAX_LAYERS):
        raise fail("layer_*", f"more than {MAX_LAYERS} layers")
    n_layers = max(layers) + 1 if layers else 0
    known = {f"layer_{i}_{part}" for i in range(n_layers) for part in ("weight", "bias")}
    known |= {"obs_mean", "obs_std", "action", "format"}
    unknown = sorted(k for k in arrays if k not in known and not k.startswith("meta_"))
    if unknown:
        raise fail(unknown[0], "unknown key (expected layer_{i}_weight, layer_{i}_bias with "
                               "consecutive i from 0, obs_mean, obs_std, action, format, "
                               "meta_*)")
    if n_layers == 0:
        raise fail("layer_0_weight", "missing: a policy has at least one layer")
    for i in range(n_layers):
        for part in ("weight", "bias"):
            if f"layer_{i}_{part}" not in arrays:
                raise fail(f"layer_{i}_{part}", "missing")
    fmt = text("format", FILE_FORMAT)
    if fmt != FILE_FORMAT:
        raise fail("format", f"expected {FILE_FORMAT!r}, got {fmt!r}")
    action = text("action", "actuators")
    if action not in ACTION_MODES:
        raise fail("action", f"expected one of {', '.join(map(repr, ACTION_MODES))}, got {action!r}")
    weights, biases = [], []
    total = 0
    for i in range(n_layers):
        wk, bk = f"layer_{i}_weight", f"layer_{i}_bias"
        w, b = numeric(wk, 2), numeric(bk, 1)
        if 0 in w.shape:
            raise fail(wk, f"empty, shape {w.shape}")
        if b.shape != (w.shape[0],):
            raise fail(bk, f"shape {b.shape} does not fit {wk} of shape {w.shape} "
                           f"(expected ({w.shape[0]},))")
        if weights and w.shape[1] != weights[-1].shape[0]:
            raise fail(wk, f"takes {w.shape[1]} inputs but layer_{i - 1} gives "
                           f"{weights[-1].shape[0]} (shape {w.shape})")
        total += w.size + b.size
        if total > MAX_PARAMETERS:
            raise fail(wk, f"more than {MAX_PARAMETERS:,} parameters")
        weights.append(w)
        biases.append(b)
    n_obs = weights[0].shape[1]
    mean = std = None
    if "obs_mean" in arrays:
        mean = numeric("obs_mean", 1)
        if mean.shape != (n_obs,):
            raise fail("obs_mean", f"shape {mean.shape}, expected ({n_obs},) (the inputs of "
                                   "layer_0_weight)")
    if "obs_std" in arrays:
        std = numeric("obs_std", 1)
        if std.shape != (n_obs,):
            raise fail("obs_std", f"shape {std.shape}, expected ({n_obs},) (the inputs of "
                                  "layer_0_weight)")
        if not (std > 0).all():
            raise fail("obs_std", "every entry must be > 0")
    return MLP(weights, biases, mean, std, action, name)


def check_fits(policy: MLP, n_act: int, what: str) -> None:
    """Refuse (parameter ``path``) a policy whose input or output size is not that of an
    observation and action of ``n_act`` components (``what`` names the vehicle's)."""
    n_obs = observation_size(n_act)
    if policy.n_obs != n_obs:
        raise _error(f"{policy.source}: layer_0_weight takes {policy.n_obs} inputs, but the "
                     f"observation has {n_obs} (18 + {n_act} actions: {what})")
    if policy.n_act != n_act:
        raise _error(f"{policy.source}: layer_{len(policy.weights) - 1}_weight gives "
                     f"{policy.n_act} actions, but {what} needs {n_act}")


def state_size(policy: MLP) -> int:
    """Float64 entries of the flat state of a :class:`PolicyController` running ``policy``."""
    n_obs, n_act = policy.n_obs, policy.n_act
    mlp = mlp_state_size([n_obs] + [w.shape[0] for w in policy.weights])
    own = n_obs + n_act + 6 * n_act + 3 * n_act + 6 + len(_C)
    return mlp + own


class PolicyController(CompiledRowStep):
    """A trained MLP policy (``policy``): observation, network, action map (module docs).

    Parameters
    ----------
    path : str
        The policy file.

    Notes
    -----
    Telemetry: ``action`` (n_act,) the network's output of this step. The network, its
    buffers, the previous action and the action map live in one
    :class:`~controllers.state.FlatState` (:data:`~controllers.compiled.policy.POLICY_SLOTS`):
    :meth:`step` runs the compiled :func:`controllers.compiled.policy.policy_step` when
    :attr:`compiled` is True (the default unless ``AUV_MJ_NO_JIT=1``), else the numpy code
    below, its reference, which computes the same floats; the compiled loop steps it inside
    its block (:meth:`compiled_step`).
    """

    name: ClassVar[str] = "policy"
    requires_envelope: ClassVar[bool] = False
    estimates_velocity: ClassVar[bool] = False
    INFORMATION: ClassVar[str] = "learned: trained in simulation"
    STEP_ROW = staticmethod(policy_step_row)

    def __init__(self, **params: Any) -> None:
        unknown = sorted(set(params) - set(PARAMETERS))
        if unknown:
            raise ControllerParameterError(
                f"policy: unknown parameter(s) {', '.join(map(repr, unknown))}; valid "
                f"parameters: {', '.join(PARAMETERS)}", parameter=unknown[0])
        if "path" not in params:
            raise _error("missing: name the policy's .npz file")
        self.params = dict(params)
        read = load_policy(params["path"])
        #: Run the compiled step (True unless ``AUV_MJ_NO_JIT=1``); False: the numpy code.
        self.compiled = enabled()
        st = self._state = FlatState(state_size(read))
        #: the network, its arrays copied into the flat state
        self.policy = MLP(read.weights, read.biases, read.obs_mean, read.obs_std, read.action,
                          read.source, state=st)
        # the compiled step runs the whole step (policy_step); the numpy step, its
        # reference, runs the network's numpy code
        self.policy.compiled = False
        self.action_map: ActionMap | None = None
        n = self.policy.n_act
        self._obs = st.take("obs", observation_size(n))
        self._a = st.take("action", n)
        self._B = st.take("B", (6, n))
        self._lo = st.take("lo", n)
        self._hi = st.take("hi", n)
        self._f = st.take("f", n)
        self._tau = st.take("tau", 6)
        self._c = st.take("policy.c", len(_C))
        #: the layout as the map takes it: ``B`` or, for the identity, an empty (0, n) view
        self._layout = self._B[:0]
        self._tel = {"action": self._a}
        self._ix = st.index(POLICY_SLOTS)

    def reset(self, task: Task) -> None:
        """Fit the policy to the task's actuators (refusing a file of the wrong sizes)."""
        mode = self.policy.action
        amap = ActionMap.for_task(mode, task)
        if mode == "wrench":
            what = "the body wrench (6 DOFs)"
        elif amap.identity:
            what = "this vehicle's 6 generalized actuators"
        else:
            what = f"this vehicle's {amap.n} thrusters"
        check_fits(self.policy, amap.n, what)
        self.action_map = amap
        self._lo[:] = amap.lo
        self._hi[:] = amap.hi
        self._c[_C.identity] = 1.0 if amap.identity else 0.0
        self._c[_C.gain] = amap.gain
        self._B.fill(0.0)
        if not amap.identity:
            self._B[:] = amap.B
        self._layout = self._B[:0] if amap.identity else self._B
        self._a.fill(0.0)

    def telemetry(self) -> dict[str, np.ndarray]:
        return self._tel

    def step(self, t: float, q_meas: np.ndarray, ref: ReferenceSample) -> np.ndarray:
        """The command of the policy's action for this observation (6,), N and N m."""
        if self.compiled:
            policy_step(self._state.flat, self._ix, float(t), q_meas, ref.q_d, ref.dq_d)
            return self._tau.copy()
        obs = build_observation(q_meas, ref.q_d, ref.dq_d, self._a, self._obs)
        a = self.policy.act(obs)
        self._a[:] = a
        action_command(a, self._layout, self._lo, self._hi, float(self._c[_C.gain]), self._f,
                       self._tau)
        return self._tau.copy()
