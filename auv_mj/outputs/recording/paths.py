"""The names in a recording: its timeline and every entity path, defined once.

The recorder (:mod:`auv_mj.outputs.recording.run_recorder`,
:mod:`auv_mj.outputs.recording.file`) logs to these paths and the layout
(:mod:`auv_mj.outputs.recording.layout`) points its views at them, so the two cannot drift
apart. Each function returns one entity's path (or a group's, the origin of a panel), named
after the tree below: ``tracking_error(root, dof)`` is ``/<root>/tracking/<dof>/error``.
A new entity gets its function here, a line in the tree below (the tests check both
against what a recording logs) and the same line in docs/recordings.md.

Entity tree
-----------

All time series are on the `sim_time` timeline (a duration, rounded to the nanosecond).
"Recorded rows" are every `stride`-th physics step `k` (`k % stride == 0`, with
`stride = round(1 / (rrd_rate dt))`, 50 at the default 20 Hz and dt = 1 ms; 1 for
`--rrd-rate full`) and the run's last step, at `t[k]`; their values are the `.npz`
arrays' at those rows, not averages. Events are detected on every step. "Static"
entities have no time. `<root>` is the run's root (the controller entry's label), `<dof>`
one of `x y z phi theta psi`, `<act>` one of `surge sway heave roll pitch yaw` and `<nu>`
one of `u v w p q r`.

- `/world`: ViewCoordinates `RIGHT_HAND_Z_DOWN` (static); the world frame is NED.
  - `/world/axes`: Arrows3D (static); the N, E, D axes at the origin, labelled.
  - `/world/<root>/auv`: Transform3D per recorded row; translation `q[:3]` (m), rotation
    from the ZYX Euler angles `q[3:6]` as a quaternion (x, y, z, w); non-finite rows are
    skipped.
    - `/world/<root>/auv/hull/<geom>`: Ellipsoids3D, Boxes3D, Capsules3D, Cylinders3D or
      Mesh3D (static): the MJCF visual geoms of the vehicle body (pos, quat), their colour
      tinted towards the controller's; the hull ellipsoid is labelled with `<root>`.
    - `/world/<root>/auv/tag`: Points3D (static); the run's root as a label, in the
      controller's colour, above the vehicle (body frame, `-z`) at a height that differs
      from run to run, so that vehicles in the same place stay told apart.
    - `/world/<root>/auv/thrust/force`: Arrows3D per recorded row; applied force
      `u_applied[:3]` in the body frame (FRD), from the `thrust` site; 1 m = the largest
      force limit.
    - `/world/<root>/auv/thrust/torque`: Arrows3D per recorded row; applied torque
      `u_applied[3:]` in the body frame; 1 m = the largest torque limit.
  - `/world/<root>/path/reference`: LineStrips3D (static, grey); the reference path
    (`reference_path` of `add_run`, else `q_ref[:n, :3]` at finish), 1.5 ui points wide.
  - `/world/<root>/path/travelled`: LineStrips3D (static, at finish, the controller's
    colour); `q[:n, :3]`, 2.5 ui points wide (wider than the reference: it stays visible
    on it).
  - `/world/<root>/path/estimated` (runs with `sensors.navigation`): LineStrips3D (static,
    at finish, the controller's colour made faint); the navigation estimate's positions
    `pose_estimate[:n, :3]`, 1.5 ui points wide, beside the travelled path.
  - `/world/<root>/navigation/usbl_fixes` (runs with a USBL): Points3D (static, at finish,
    orange); every USBL fix delivered (`sensor_usbl`, NED, m).
- `/legend`: TextDocument (static, Markdown); which colour is which controller.
- `/card`: TextDocument (static, Markdown, logged again as each run's metrics are known);
  the run card, a table with a line per run: status, inside every envelope (yes / first
  exit at t in DOF), saturation share, max |tau_cmd|, e_f of the positions and the angles,
  the stepping path (`auv_mj.outputs.run_card`, from the run's summary entry).
- `/<root>/tracking/<dof>/`
  - `error`: Scalars per recorded row; tracking error `q - q_ref` (m, rad).
  - `upper`, `lower`: Scalars per recorded row; the prescribed envelope's bounds on the
    error (known in advance: sent once for the whole planned run when the run is added).
  - `event` (only for runs with `events:`, on this and every time-series panel below):
    Scalars drawn as points at each timed event's time, on the panel's first series (here
    the error).
- `/<root>/normalised/<dof>/` (every planned run: each is judged against the envelope)
  - `ratio`: Scalars per recorded row; `e / eta(t)` with `eta = upper / beta` (-).
  - `upper`, `lower`: Scalars at the first and the last planned row; the constant bounds
    `beta` and `-alpha` of `e / eta`.
  - `event`: the timed events' markers, on `ratio`.
- `/<root>/thrust/<act>/`
  - `commanded_applied`: Scalars per recorded row, 2 wide: `[tau_cmd, u_applied]`, the
    commanded thrust (N, N m) before saturation, drawn clipped to 1.5 x the limits
    (`COMMAND_CLIP`; the `.npz` keeps the value), and the thrust the actuators applied.
  - `saturated`: Scalars (drawn as points) at the recorded rows where the command was
    outside the limits at any step since the previous recorded row; the value is the
    limit it went past.
  - `limit_upper`, `limit_lower`: Scalars at the first and the last recorded row, sent
    at finish, each only if the run's commanded or applied thrust on that channel reached
    `LIMIT_DRAW_SHARE` (half) of it; the saturation limits `u_max`, `u_min` (constant;
    the two points draw a line).
  - `event`: the timed events' markers, on the commanded thrust.
- `/<root>/thrusters/<thruster>/` (only for a vehicle with placed thrusters, B != I;
  `<thruster>` is the actuator's name, e.g. `thruster1`)
  - `commanded_applied`: Scalars per recorded row, 2 wide: `[thrust_cmd,
    thrust_applied]`, the force the allocation demanded of that thruster (clipped to 1.5 x
    its limits, as `tau_cmd`) and the force it applied (N, after saturation and lag).
  - `limit_upper`, `limit_lower`: Scalars at the first and the last recorded row, sent
    at finish as for the thrust channels; the thruster's limits (its `ctrlrange`, N).
  - `event`: the timed events' markers, on the demanded force.
- `/<root>/velocity/<nu>/` (only if the controller estimates the velocity, `nu_hat`)
  - `true_estimated`: Scalars per recorded row, 2 wide: `[nu, nu_hat]`, the true body
    velocity (m/s, rad/s) and the controller's estimate.
  - `event`: the timed events' markers, on the true velocity.
- `/<root>/water/current`: Scalars per recorded row, 3 wide (only for runs in moving
  water, see `auv_mj.physics.water`): the water velocity at the vehicle `[v_N, v_E, v_D]` (NED, m/s).
- `/<root>/water/event`: the timed events' markers (runs with `events:` in moving water),
  on `v_N`.
- `/world/<root>/water/current`: Arrows3D per recorded row (same runs): the water velocity
  at the vehicle, drawn from the vehicle's position in the world frame; 1 m per
  1/`WATER_ARROW_SCALE` m/s.
- `/<root>/telemetry/<key>`: Scalars per recorded row, one per controller telemetry
  array; an `(N, k, ...)` array is one k-wide entity with series named `<key>[i]`.
- `/<root>/navigation/pose/<dof>/` (runs with `sensors.navigation`, sent at finish: the
  loop has the estimate's rows then; see `auv_mj.outputs.recording.navigation`)
  - `truth_estimate`: Scalars per recorded row, 2 wide: `[q, pose_estimate]`, the true
    pose and the navigation estimate the controller saw (m, rad).
- `/<root>/navigation/pose/<dof>/fix/<sensor>`: Scalars (drawn as points) at the sample
  times of each sensor that measures `<dof>` (`usbl`: x, y, z; `depth`: z; `ahrs`: phi,
  theta, psi): the sample `sensor_<sensor>` at the sensor's site (a sensor sampled faster
  than the recorded rows keeps every k-th sample: at most the recorded rate).
- `/<root>/navigation/error/<dof>/` (same runs)
  - `error_sigma`: Scalars per recorded row, 3 wide: `[pose_estimate - q,
    -pose_estimate_std, +pose_estimate_std]`, the estimation error and the filter's
    +-1 sigma band (m, rad).
- `/<root>/navigation/velocity/<nu>/` (same runs; `<nu>` one of `u v w`)
  - `truth_estimate`: Scalars per recorded row, 2 wide: `[nu, velocity_estimate]` (m/s).
- `/<root>/navigation/velocity/<nu>/fix/dvl`: Scalars (points) at the DVL's sample times:
  its body velocity at the DVL site (m/s).
- `/<root>/events`: TextLog at the event's exact step time; saturation entered (WARN) or
  left (INFO) per actuator, envelope violated (ERROR) or re-entered (INFO) per DOF, run
  diverged or aborted with its reason (ERROR), run finished (INFO), a timed event of the
  scenario (`events:`) applied (WARN), and at finish the start-up peak of each telemetry
  key the telemetry panels leave out (INFO, at the peak's time).

Every Scalars entity carries a static SeriesLines (or SeriesPoints) style (name
`<root>: ...`, the controller's colour; bounds and limits grey). Saturation means
`tau_cmd` outside `[u_min, u_max]`; an envelope violation means the error is not strictly
inside `(lower, upper)` (a non-finite error counts as outside, a NaN bound as no bound),
as in `auv_mj.run.metrics`.
"""

from __future__ import annotations

#: Name of the time line every series is on (a duration).
TIMELINE = "sim_time"
#: Names of the body-velocity components, in the order of ``nu`` (the ``<nu>`` of a path).
NU_NAMES: tuple[str, ...] = ("u", "v", "w", "p", "q", "r")

#: The root of the entity tree (the event log's origin: every run's events).
TREE_ROOT = "/"
#: The world frame (NED) and everything drawn in 3-D.
WORLD = "/world"
#: The N, E, D axes at the origin.
AXES = "/world/axes"
#: The colour legend (which colour is which controller).
LEGEND = "/legend"
#: The run card (a line per run: the verdict).
RUN_CARD = "/card"
#: Names a run's root may not take: the top-level entities that are not runs.
RESERVED_ROOTS: tuple[str, ...] = (WORLD[1:], LEGEND[1:], RUN_CARD[1:])


def entity_tree_markdown() -> str:
    """The entity tree of a recording as Markdown (this module docstring's section)."""
    doc = __doc__ or ""
    return doc[doc.index("Entity tree\n-----------\n"):].strip() + "\n"


# -- in the 3-D world: /world/<root>/... -----------------------------------------------------


def vehicle(root: str) -> str:
    """The vehicle's pose (Transform3D), the parent of its hull and thrust arrows."""
    return f"{WORLD}/{root}/auv"


def vehicle_tag(root: str) -> str:
    """The run's label above its vehicle (static, in the body frame)."""
    return f"{vehicle(root)}/tag"


def hull_geom(root: str, geom: str) -> str:
    """One visual geom of the vehicle's hull (static, in the body frame)."""
    return f"{vehicle(root)}/hull/{geom}"


def thrust_force(root: str) -> str:
    """The applied force arrow (body frame)."""
    return f"{vehicle(root)}/thrust/force"


def thrust_torque(root: str) -> str:
    """The applied torque arrow (body frame)."""
    return f"{vehicle(root)}/thrust/torque"


def reference_path(root: str) -> str:
    """The reference path (static line strip, NED)."""
    return f"{WORLD}/{root}/path/reference"


def travelled_path(root: str) -> str:
    """The travelled path (static line strip, NED, at the end of the run)."""
    return f"{WORLD}/{root}/path/travelled"


def water_arrow(root: str) -> str:
    """The water velocity arrow at the vehicle (world frame)."""
    return f"{WORLD}/{root}/water/current"


# -- time series: /<root>/... ----------------------------------------------------------------


def tracking(root: str, dof: str) -> str:
    """The group of one DOF's tracking error and envelope (a panel's origin)."""
    return f"/{root}/tracking/{dof}"


def tracking_error(root: str, dof: str) -> str:
    return f"{tracking(root, dof)}/error"


def tracking_upper(root: str, dof: str) -> str:
    return f"{tracking(root, dof)}/upper"


def tracking_lower(root: str, dof: str) -> str:
    return f"{tracking(root, dof)}/lower"


def normalised(root: str, dof: str) -> str:
    """The group of one DOF's ``e/eta`` and its bounds (a panel's origin)."""
    return f"/{root}/normalised/{dof}"


def normalised_ratio(root: str, dof: str) -> str:
    return f"{normalised(root, dof)}/ratio"


def normalised_upper(root: str, dof: str) -> str:
    return f"{normalised(root, dof)}/upper"


def normalised_lower(root: str, dof: str) -> str:
    return f"{normalised(root, dof)}/lower"


def thrust(root: str, act: str) -> str:
    """The group of one thrust channel (a panel's origin)."""
    return f"/{root}/thrust/{act}"


def thrust_commanded_applied(root: str, act: str) -> str:
    return f"{thrust(root, act)}/commanded_applied"


def thrust_saturated(root: str, act: str) -> str:
    return f"{thrust(root, act)}/saturated"


def thrust_limit_upper(root: str, act: str) -> str:
    return f"{thrust(root, act)}/limit_upper"


def thrust_limit_lower(root: str, act: str) -> str:
    return f"{thrust(root, act)}/limit_lower"


def thrusters(root: str) -> str:
    """The group of every placed thruster of the run."""
    return f"/{root}/thrusters"


def thruster(root: str, name: str) -> str:
    """The group of the placed thruster ``name`` (a panel's origin)."""
    return f"/{root}/thrusters/{name}"


def thruster_commanded_applied(root: str, name: str) -> str:
    return f"{thruster(root, name)}/commanded_applied"


def thruster_limit_upper(root: str, name: str) -> str:
    return f"{thruster(root, name)}/limit_upper"


def thruster_limit_lower(root: str, name: str) -> str:
    return f"{thruster(root, name)}/limit_lower"


def velocity(root: str, nu: str) -> str:
    """The group of one body-velocity component (a panel's origin)."""
    return f"/{root}/velocity/{nu}"


def velocity_true_estimated(root: str, nu: str) -> str:
    return f"{velocity(root, nu)}/true_estimated"


def water(root: str) -> str:
    """The group of the water velocity series (a panel's origin)."""
    return f"/{root}/water"


def water_current(root: str) -> str:
    return f"{water(root)}/current"


def telemetry(root: str) -> str:
    """The group of the controller's telemetry (the panels' origin)."""
    return f"/{root}/telemetry"


def telemetry_series(root: str, key: str) -> str:
    return f"{telemetry(root)}/{key}"


def events(root: str) -> str:
    """The run's event log."""
    return f"/{root}/events"


def tracking_event(root: str, dof: str) -> str:
    """The timed events' markers on the tracking panel of ``dof``."""
    return f"{tracking(root, dof)}/event"


def normalised_event(root: str, dof: str) -> str:
    """The timed events' markers on the normalised-error panel of ``dof``."""
    return f"{normalised(root, dof)}/event"


def thrust_event(root: str, act: str) -> str:
    """The timed events' markers on the thrust panel of ``act``."""
    return f"{thrust(root, act)}/event"


def thruster_event(root: str, name: str) -> str:
    """The timed events' markers on the panel of thruster ``name``."""
    return f"{thruster(root, name)}/event"


def velocity_event(root: str, nu: str) -> str:
    """The timed events' markers on the velocity panel of ``nu``."""
    return f"{velocity(root, nu)}/event"


def navigation_pose(root: str, dof: str) -> str:
    """The group of one DOF's true pose, estimate and fixes (a panel's origin)."""
    return f"/{root}/navigation/pose/{dof}"


def navigation_truth_estimate(root: str, dof: str) -> str:
    return f"{navigation_pose(root, dof)}/truth_estimate"


def navigation_error_group(root: str, dof: str) -> str:
    """The group of one DOF's estimation error and 1-sigma band (a panel's origin)."""
    return f"/{root}/navigation/error/{dof}"


def navigation_error(root: str, dof: str) -> str:
    return f"{navigation_error_group(root, dof)}/error_sigma"


def navigation_velocity_group(root: str, nu: str) -> str:
    """The group of one body velocity's truth, estimate and DVL fixes (a panel's origin)."""
    return f"/{root}/navigation/velocity/{nu}"


def navigation_velocity(root: str, nu: str) -> str:
    return f"{navigation_velocity_group(root, nu)}/truth_estimate"


def navigation_fix(root: str, dof: str, sensor: str) -> str:
    """The samples of ``sensor`` measuring ``dof`` (a pose DOF, or a body velocity u v w)."""
    group = navigation_velocity_group if dof in NU_NAMES else navigation_pose
    return f"{group(root, dof)}/fix/{sensor}"


def estimated_path(root: str) -> str:
    """The navigation estimate's path (static line strip, NED, at the end of the run)."""
    return f"{WORLD}/{root}/path/estimated"


def usbl_fixes(root: str) -> str:
    """The USBL's fixes in 3-D (static points, NED)."""
    return f"{WORLD}/{root}/navigation/usbl_fixes"


def water_event(root: str) -> str:
    """The timed events' markers on the water panel."""
    return f"{water(root)}/event"
