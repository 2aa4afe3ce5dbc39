"""The default viewer layout (a Rerun blueprint) of a recording, one function per view group.

The layout is computed from :class:`RunPlan` s, what is known about each run before its
first step (root, colour, limits, envelope, whether it estimates the velocity, telemetry
keys), so :class:`auv_mj.outputs.recording.file.Recording` can write it *first* in the file: the viewer
shows the intended layout while a large file is still loading. Near the end of the file the
same layout is sent again with what only the data can tell (the true velocity's span).

Layout: on the left, the 3-D view (vehicles tinted in their controller's colour and
labelled, the reference path in grey, NED axes, the camera framing the reference path and
the start), a text panel saying which colour is which controller, and the event log; on
the right, the run card (one line per run: the verdict, filled as each run finishes) above
tabs, each a grid of time-series panels with units in their titles and hidden legends:

- ``e/eta``: ``e/eta(t)`` per DOF for every run against the constant bounds ``-alpha``
  and ``beta``: inside over the whole run means inside the prescribed envelope (every run
  is judged against the scenario's envelope);
- ``error``: ``e = q - q_d`` per DOF with the envelope (drawn once), the y-range set to
  the envelope at ``t = 20 s`` (the steady state; the initial errors are one zoom away);
- ``thrust``: one column of panels per run (a chattering run would hide the others):
  commanded (thin, light) and applied (thick) per channel, crosses where the command
  saturated, the limits drawn when the run comes near them (see
  :data:`LIMIT_DRAW_SHARE`); ranged on what is drawn;
- ``velocity``: true (thick) and estimated (thin) nu, ranged on both;
- ``telemetry <root>``: one tab per run, one panel per kind of signal, showing
  ``t >= startup`` (:func:`startup_time`: the start-up spike would flatten the rest; the
  event log gives its peak), each title saying what its colours mean.

Fixed y-ranges are rounded outwards to a 1-2-5 grid (:func:`nice_range`), so each such
panel has at least three ticks on round values.

To add a view group (e.g. per-thruster commands, the water current), write a function
``(plans) -> list of tabs`` and append it to :data:`TAB_GROUPS`; left-column views go in
:func:`left_column`. Views name their entities through :mod:`auv_mj.outputs.recording.paths`,
the functions the recorder logs with.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun.blueprint as rrb

from auv_mj.outputs.palette import BOUND_RGB, REFERENCE_RGB, controller_color_name
from auv_mj.outputs.recording import navigation, paths
from auv_mj.outputs.recording.paths import NU_NAMES, TIMELINE
from auv_mj.outputs.recording.plan import RunPlan
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES
from auv_mj.run.task import performance_spec

if TYPE_CHECKING:
    from auv_mj.run.assembly import PreparedRun
    from auv_mj.scenario.schema import Scenario

DOF_UNITS: tuple[str, ...] = ("m", "m", "m", "rad", "rad", "rad")
NU_UNITS: tuple[str, ...] = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
#: Thrust channels: symbol of the generalized force and its unit (Fossen's X Y Z K M N).
THRUST_SYMBOLS: tuple[str, ...] = ("X", "Y", "Z", "K", "M", "N")
THRUST_UNITS: tuple[str, ...] = ("N", "N", "N", "N m", "N m", "N m")
#: The raw error panels open on the envelope at this time (s), or at half the run if that
#: is shorter: the steady state. (At 10 s the paper's x band is still -1.4..2.1 m, a
#: hundred times the steady error; at 20 s it is -0.2..0.3 m.)
STEADY_VIEW_TIME = 20.0


def steady_view_time(duration: float) -> float:
    """The time (s) whose envelope sets the raw error panels' initial y-range."""
    return min(STEADY_VIEW_TIME, 0.5 * float(duration))
#: Margins of the initial y-ranges: error and e/eta panels, thrust panels (x the limits),
#: velocity panels (x the true velocity's span) of ``auv-mj plot``.
ERROR_RANGE_MARGIN = 1.2
THRUST_RANGE_FACTOR = 1.5
VELOCITY_RANGE_MARGIN = 0.1
#: A thrust panel draws a limit line when the run's command or applied thrust reaches at
#: least this share of that limit (the line would otherwise flatten a small signal).
LIMIT_DRAW_SHARE = 0.5
#: The telemetry panels show ``t >= startup_time(duration)``: this (s), or a tenth of the
#: run if that is shorter (the observers' and adaptive laws' start-up transient).
TELEMETRY_STARTUP = 2.0
#: Colours of the components of a 6-wide telemetry series (one per DOF x y z phi theta
#: psi), and what a person calls them (the panel titles say it).
DOF_RGB: tuple[tuple[int, int, int], ...] = (
    (214, 39, 40), (44, 160, 44), (31, 119, 180), (255, 127, 14), (148, 103, 189),
    (23, 190, 207),
)
DOF_COLOR_NAMES: tuple[str, ...] = ("red", "green", "blue", "orange", "purple", "cyan")
#: Colours of the one-wide telemetry series sharing a panel, in turn.
KEY_RGB: tuple[tuple[int, int, int], ...] = ((214, 39, 40), (31, 119, 180), (44, 160, 44))
KEY_COLOR_NAMES: tuple[str, ...] = ("red", "blue", "green")


def startup_time(duration: float) -> float:
    """Start (s) of the telemetry panels' visible time range."""
    return min(TELEMETRY_STARTUP, 0.1 * float(duration))


def nice_range(lo: float, hi: float, min_ticks: int = 3) -> tuple[float, float]:
    """``[lo, hi]`` widened outwards so that the viewer labels ``min_ticks`` round ticks.

    Rerun's plots label multiples of a power of ten ``P``, only where they are some 40 px
    apart (a few per panel), and not on the panel's edges. So ``P`` is the smallest power of
    ten with at most five ``P`` in ``hi - lo``; the ends go outwards to the next half
    multiple of ``P`` (``(m + 1/2) P``, on the 1-2-5 grid of step ``P/2``), and out by
    ``P`` more, side by side, until ``min_ticks`` multiples of ``P`` lie inside. E.g.
    ``+-0.081 -> +-0.15`` (ticks -0.1, 0, 0.1), ``+-1.2 -> +-1.5``. A range that is not
    finite or empty is returned unchanged.
    """
    lo, hi = float(lo), float(hi)
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        return lo, hi
    p = 10.0 ** int(np.ceil(np.log10((hi - lo) / 5.0) - 1e-12))
    a = np.floor(lo / p - 0.5 + 1e-9) + 0.5  # in units of p, at half multiples
    b = np.ceil(hi / p + 0.5 - 1e-9) - 0.5
    low_side = True
    while np.floor(b) - np.ceil(a) + 1 < min_ticks:
        if low_side:
            a -= 1.0
        else:
            b += 1.0
        low_side = not low_side
    return float(a * p), float(b * p)


def on_125_grid(lo: float, hi: float, min_ticks: int = 3) -> bool:
    """``[lo, hi]`` ends on multiples of a 1-2-5 step with ``min_ticks`` multiples inside."""
    span = hi - lo
    if not span > 0:
        return False
    for k in range(-12, 13):
        for m in (1, 2, 5):
            step = m * 10.0**k
            n_lo, n_hi = lo / step, hi / step
            if (abs(n_lo - round(n_lo)) < 1e-6 and abs(n_hi - round(n_hi)) < 1e-6
                    and round(n_hi) - round(n_lo) + 1 >= min_ticks):
                return True
    return False

#: Telemetry keys of the bundled controllers, grouped into panels of one kind and scale:
#: key -> panel title. Keys not listed get a panel of their own, titled by the key.
TELEMETRY_GROUPS: dict[str, str] = {
    "z1": "z1: first error variable (PPC: transformed error eps [-]; else e [m, rad])",
    "z2_hat": "z2_hat: velocity error estimate [m/s, rad/s]",
    "envelope_lower": "controller's envelope bounds [m, rad]",
    "envelope_upper": "controller's envelope bounds [m, rad]",
    "S_norm": "network weight norms ||S_hat||_F, ||F_hat||_F [-]",
    "F_norm": "network weight norms ||S_hat||_F, ||F_hat||_F [-]",
    "gamma_hat": "adaptive gains gamma_hat, h_bar [-]",
    "h_bar": "adaptive gains gamma_hat, h_bar [-]",
    "P_hat": "P_hat: saturation compensation estimate [N, N m]",
    "envelope_violated": "envelope guard active per DOF [0/1]",
    "integral": "PID integral of the body-frame error [m s, rad s]",
}


def error_range_of(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(6, 2) y-ranges of the raw error panels from the envelope at the steady-view time:
    the envelope widened by :data:`ERROR_RANGE_MARGIN`, rounded out to the 1-2-5 grid."""
    lo = np.asarray(lower, dtype=np.float64).reshape(6)
    hi = np.asarray(upper, dtype=np.float64).reshape(6)
    return np.array([nice_range(ERROR_RANGE_MARGIN * a, ERROR_RANGE_MARGIN * b)
                     for a, b in zip(lo, hi, strict=True)])


def plan_of(scenario: Scenario, run: PreparedRun, index: int) -> RunPlan:
    """The :class:`RunPlan` of a prepared run (its controller has been reset once)."""
    from auv_mj.run.metrics import envelope_bounds

    spec = performance_spec(scenario)
    ctrl = run.controller
    try:
        tel = dict(ctrl.telemetry())
    except Exception:  # noqa: BLE001 -- a controller that raises fails its run in the loop
        tel = {}
    has_nu_hat = tel.pop("nu_hat", None) is not None
    t_view = steady_view_time(scenario.simulation.duration)
    lo, hi = envelope_bounds(spec, np.array([t_view]))
    n = scenario.simulation.n_steps
    ref = np.asarray(run.q_d[:n, :3], dtype=np.float64)
    # the start too: the camera frames the whole path, from where the vehicle starts
    start = np.asarray(scenario.initial_pose, dtype=np.float64).reshape(-1)[:3]
    ref = np.vstack([ref, start[None, :]])
    ref = ref[np.all(np.isfinite(ref), axis=1)]
    box = np.vstack([ref.min(axis=0), ref.max(axis=0)]) if len(ref) else None
    # every run is judged against the scenario's envelope, whatever its controller
    normalised = (np.asarray(spec.alpha, dtype=np.float64).copy(),
                  np.asarray(spec.beta, dtype=np.float64).copy())
    plant = run.plant
    thrusters, thruster_limits = (), None
    layout = getattr(plant, "thrusters", None)
    if layout is not None and not layout.identity:  # placed thrusters, B != I
        thrusters = tuple(layout.names)
        thruster_limits = (np.asarray(layout.f_min, dtype=np.float64).copy(),
                           np.asarray(layout.f_max, dtype=np.float64).copy())
    return RunPlan(
        root=run.entry.label, index=index,
        u_min=np.broadcast_to(np.asarray(plant.u_min, dtype=np.float64), (6,)).copy(),
        u_max=np.broadcast_to(np.asarray(plant.u_max, dtype=np.float64), (6,)).copy(),
        normalised=normalised, has_nu_hat=has_nu_hat, telemetry=tuple(tel),
        error_range=error_range_of(lo[0], hi[0]), reference_box=box,
        thrusters=thrusters, thruster_limits=thruster_limits,
        has_current=getattr(plant, "water", None) is not None,
        telemetry_widths={k: int(np.prod(np.shape(v), dtype=np.int64)) for k, v in tel.items()},
        duration=float(scenario.simulation.duration),
        navigation=nav.present() if (nav := scenario.sensors.navigation) is not None else (),
    )


# -- small helpers ---------------------------------------------------------------------------


def _hidden_legend() -> rrb.PlotLegend:
    # the controller's colour is the legend (see the text panel): legends covered the data
    return rrb.PlotLegend(visible=False)


def _axis(lo: float, hi: float) -> rrb.ScalarAxis | None:
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        return None
    return rrb.ScalarAxis(range=nice_range(lo, hi), zoom_lock=False)


def _series_view(name: str, origin: str, contents: list[str],
                 y_range: tuple[float, float] | None = None, **kwargs: Any) -> rrb.TimeSeriesView:
    if y_range is not None and (axis := _axis(*y_range)) is not None:
        kwargs["axis_y"] = axis
    return rrb.TimeSeriesView(name=name, origin=origin, contents=contents,
                              plot_legend=_hidden_legend(), **kwargs)


def _union_range(ranges: Sequence[np.ndarray | None], i: int) -> tuple[float, float] | None:
    rows = [np.asarray(r)[i] for r in ranges if r is not None]
    if not rows:
        return None
    return (float(min(r[0] for r in rows)), float(max(r[1] for r in rows)))


def error_title(i: int) -> str:
    return f"e_{DOF_NAMES[i]} [{DOF_UNITS[i]}]"


def normalised_title(i: int) -> str:
    d = DOF_NAMES[i]
    return f"e_{d}/eta_{d} [-] vs -alpha, beta"


def thrust_title(i: int) -> str:
    return f"{ACTUATOR_NAMES[i]} thrust {THRUST_SYMBOLS[i]} [{THRUST_UNITS[i]}]"


def velocity_title(i: int) -> str:
    return f"{NU_NAMES[i]} vs {NU_NAMES[i]}_hat [{NU_UNITS[i]}]"


# -- view groups -----------------------------------------------------------------------------


def normalised_tab(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """``e/eta`` per DOF for every run with the envelope's ``alpha``, ``beta``; the bounds
    ``-alpha``, ``beta`` drawn once."""
    env = [p for p in plans if p.normalised is not None]
    if not env:
        return []
    first = env[0]
    views = []
    for i, dof in enumerate(DOF_NAMES):
        contents = [paths.normalised_ratio(p.root, dof) for p in env]
        contents += [paths.normalised_lower(first.root, dof), paths.normalised_upper(first.root, dof)]
        lo = -ERROR_RANGE_MARGIN * float(max(p.normalised[0][i] for p in env))  # type: ignore[index]
        hi = ERROR_RANGE_MARGIN * float(max(p.normalised[1][i] for p in env))  # type: ignore[index]
        views.append(_series_view(normalised_title(i), paths.normalised(first.root, dof),
                                  contents, (lo, hi)))
    runs = "every run" if len(env) == len(plans) else ", ".join(p.root for p in env)
    return [rrb.Grid(*views, grid_columns=2,
                     name=f"e/eta, {runs} (inside = within the envelope)")]


def tracking_tab(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """Raw error per DOF, every run, the envelope of the first run drawn once."""
    first = plans[0]
    views = []
    for i, dof in enumerate(DOF_NAMES):
        contents = [paths.tracking_error(p.root, dof) for p in plans]
        contents += [paths.tracking_upper(first.root, dof), paths.tracking_lower(first.root, dof)]
        views.append(_series_view(error_title(i), paths.tracking(first.root, dof), contents,
                                  _union_range([p.error_range for p in plans], i)))
    return [rrb.Grid(*views, grid_columns=2, name="error e = q - q_d")]


def thrust_tab(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """Commanded vs applied thrust per channel, one column per run (its chatter hides no
    other run), saturation marks; ranged on what is drawn, the limits drawn when near."""
    views = []
    for i, act in enumerate(ACTUATOR_NAMES):  # row-major: a row per channel
        for p in plans:
            contents = [paths.thrust_commanded_applied(p.root, act),
                        paths.thrust_saturated(p.root, act),
                        paths.thrust_limit_upper(p.root, act),
                        paths.thrust_limit_lower(p.root, act)]
            views.append(_series_view(f"{p.root}: {thrust_title(i)}", paths.thrust(p.root, act),
                                      contents))
    return [rrb.Grid(*views, grid_columns=len(plans),
                     name="thrust (thin: commanded, thick: applied)")]


def velocity_tab(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """True vs estimated body velocity, for the runs that estimate it; ranged on both."""
    est = [p for p in plans if p.has_nu_hat]
    if not est:
        return []
    views = []
    for i, nu in enumerate(NU_NAMES):
        contents = [paths.velocity_true_estimated(p.root, nu) for p in est]
        views.append(_series_view(velocity_title(i), paths.velocity(est[0].root, nu), contents))
    return [rrb.Grid(*views, grid_columns=2, name="velocity (thick: true, thin: estimate)")]


def thrusters_tab(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """Demanded vs applied force per placed thruster, one column per run; ranged on what is
    drawn, the limits drawn when near."""
    runs = [p for p in plans if p.thrusters]
    if not runs:
        return []
    names = list(dict.fromkeys(n for p in runs for n in p.thrusters))
    views = []
    for name in names:  # row-major: a row per thruster (an empty cell where a run has none)
        for p in runs:
            if name not in p.thrusters:
                views.append(_series_view(f"{p.root}: no {name}", paths.thrusters(p.root), []))
                continue
            contents = [paths.thruster_commanded_applied(p.root, name),
                        paths.thruster_limit_upper(p.root, name),
                        paths.thruster_limit_lower(p.root, name)]
            views.append(_series_view(f"{p.root}: {name} force [N]",
                                      paths.thruster(p.root, name), contents))
    return [rrb.Grid(*views, grid_columns=len(runs),
                     name="thrusters (thin: demanded, thick: applied)")]


def water_tab(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """The water velocity at each vehicle in moving water (NED)."""
    wet = [p for p in plans if p.has_current]
    if not wet:
        return []
    return [rrb.Grid(_series_view("water velocity at the vehicle v_N, v_E, v_D [m/s]",
                                  paths.water(wet[0].root),
                                  [paths.water_current(p.root) for p in wet]),
                     grid_columns=1, name="water")]


def telemetry_groups(keys: Sequence[str]) -> dict[str, list[str]]:
    """Panel title -> the telemetry keys shown in it (see :data:`TELEMETRY_GROUPS`)."""
    groups: dict[str, list[str]] = {}
    for key in keys:
        groups.setdefault(TELEMETRY_GROUPS.get(key, key), []).append(key)
    return groups


def telemetry_colors(keys: Sequence[str], widths: Mapping[str, int]
                     ) -> tuple[dict[str, list[tuple[int, int, int]] | None], str]:
    """The colours of one telemetry panel's series and what they mean.

    ``keys`` are the panel's keys (:func:`telemetry_groups`), ``widths`` their number of
    components. A 6-wide key is coloured per DOF (:data:`DOF_RGB`), the one-wide keys of a
    panel one colour each (:data:`KEY_RGB`); other keys keep the viewer's colours (None).
    Returns ``({key: colours or None}, "colours: ...")`` (the text empty if nothing is said).
    """
    colors: dict[str, list[tuple[int, int, int]] | None] = {}
    said: list[str] = []
    scalars = [k for k in keys if widths.get(k, 1) == 1]
    for key in keys:
        w = widths.get(key, 1)
        if w == 6:
            colors[key] = list(DOF_RGB)
        elif w == 1 and len(scalars) > 1 and scalars.index(key) < len(KEY_RGB):
            j = scalars.index(key)
            colors[key] = [KEY_RGB[j]]
            said.append(f"{key} {KEY_COLOR_NAMES[j]}")
        else:
            colors[key] = None
    if any(widths.get(k, 1) == 6 for k in keys):
        said.insert(0, ", ".join(f"{d} {c}" for d, c in zip(DOF_NAMES, DOF_COLOR_NAMES,
                                                            strict=True)))
    return colors, ("colours: " + "; ".join(said)) if said else ""


def telemetry_tabs(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """One tab per run with telemetry, one panel per kind of signal, from the start-up on."""
    tabs: list[rrb.Container] = []
    for p in plans:
        if not p.telemetry:
            continue
        kwargs: dict[str, Any] = {}
        t_s = startup_time(p.duration)
        shown = ""
        if t_s > 0:
            kwargs["time_ranges"] = rrb.VisibleTimeRange(
                TIMELINE, start=rrb.TimeRangeBoundary.absolute(seconds=t_s),
                end=rrb.TimeRangeBoundary.infinite())
            shown = f" | t >= {t_s:g} s (start-up: see events)"
        views = []
        for title, keys in telemetry_groups(p.telemetry).items():
            note = telemetry_colors(keys, p.telemetry_widths)[1]
            views.append(_series_view(
                f"{p.root}: {title}{shown}" + (f" | {note}" if note else ""),
                paths.telemetry(p.root), [paths.telemetry_series(p.root, k) for k in keys],
                **kwargs))
        tabs.append(rrb.Grid(*views, grid_columns=2, name=f"telemetry {p.root}"))
    return tabs


def navigation_tabs(plans: Sequence[RunPlan]) -> list[rrb.Container]:
    """A ``navigation <root>`` tab per run with navigation sensors
    (:func:`auv_mj.outputs.recording.navigation.navigation_tabs`)."""

    return navigation.navigation_tabs(plans)


#: The right-hand tabs, in order; each function returns zero or more tabs. The navigation
#: tabs come right after the verdict: with navigation sensors, the next question is how far
#: the pose the controller saw was from the truth.
TAB_GROUPS: list[Callable[[Sequence[RunPlan]], list[rrb.Container]]] = [
    normalised_tab, navigation_tabs, tracking_tab, thrust_tab, thrusters_tab, velocity_tab,
    water_tab, telemetry_tabs,
]


def camera_of(plans: Sequence[RunPlan]) -> rrb.EyeControls3D | None:
    """An orbital camera looking at the box of the reference path and the start from above
    south-west, close enough that the box fills the view."""
    boxes = [p.reference_box for p in plans if p.reference_box is not None]
    if not boxes:
        return None
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    centre = 0.5 * (lo + hi)
    size = max(float(np.linalg.norm(hi - lo)), 0.5)
    # NED: "up" is -z; look from the south-west (-x, -y), above (-z)
    direction = np.array([-0.55, -0.65, -0.52])
    position = centre + CAMERA_DISTANCE * size * direction / np.linalg.norm(direction)
    return rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=position.tolist(),
                             look_target=centre.tolist(), eye_up=[0.0, 0.0, -1.0])


#: Camera distance from the centre of the box, in box diagonals (the viewer's default field
#: of view then shows the whole box with a margin).
CAMERA_DISTANCE = 1.3


def spatial_view(plans: Sequence[RunPlan]) -> rrb.Spatial3DView:
    """Every vehicle and travelled path, one reference path (the first run's), NED axes."""
    # everything in the world, but the reference path only once (the first run's)
    contents = [f"{paths.WORLD}/**"] + [f"- {paths.reference_path(p.root)}" for p in plans[1:]]
    kwargs: dict[str, Any] = {}
    if (eye := camera_of(plans)) is not None:
        kwargs["eye_controls"] = eye
    return rrb.Spatial3DView(name="3-D path (NED, m)", origin=paths.WORLD, contents=contents,
                             **kwargs)


def legend_markdown(plans: Sequence[RunPlan]) -> str:
    """The text panel: which colour is which controller, and the line styles."""
    rows = "\n".join(
        f"- **{p.root}**: {controller_color_name(p.index)} "
        f"(#{p.rgb[0]:02x}{p.rgb[1]:02x}{p.rgb[2]:02x})" for p in plans)
    grey = "#{:02x}{:02x}{:02x}".format(*BOUND_RGB)
    ref = "#{:02x}{:02x}{:02x}".format(*REFERENCE_RGB)
    return (
        "### Colour = controller\n\n"
        f"{rows}\n\n"
        f"Grey ({grey}): the prescribed envelope, the bounds -alpha and beta, the thrust "
        f"limits; the reference path is dark grey ({ref}).\n\n"
        "Thrust: thin light line = commanded, thick = applied, crosses = saturated. "
        "Velocity: thick = true nu, thin light = estimate nu_hat.\n\n"
        "The error panels open on the steady state: zoom out (double-click) for the "
        "initial errors. Units: m, rad, s, N, N m.\n"
        + (f"\n{_navigation_legend()}\n" if any(p.navigation for p in plans) else "")
    )


def _navigation_legend() -> str:

    return navigation.legend_markdown()


def left_column(plans: Sequence[RunPlan]) -> rrb.Container:
    """3-D view, the colour legend and the event log."""
    return rrb.Vertical(
        spatial_view(plans),
        rrb.TextDocumentView(name="legend", origin=paths.LEGEND),
        rrb.TextLogView(name="events", origin=paths.TREE_ROOT,
                        contents=[paths.events(p.root) for p in plans]),
        row_shares=[4, 2, 2],
    )


def right_column(plans: Sequence[RunPlan]) -> rrb.Container:
    """The run card above the tabs."""
    tabs: list[rrb.Container] = []
    for group in TAB_GROUPS:
        tabs += group(plans)
    card = rrb.TextDocumentView(name="run card: the verdict of each run", origin=paths.RUN_CARD)
    # no active_tab: the viewer opens the first, and a later layout has nothing to reset
    return rrb.Vertical(card, rrb.Tabs(*tabs), row_shares=[1 + len(plans), 16])


def build_blueprint(plans: Sequence[RunPlan]) -> rrb.Blueprint:
    """The layout of a recording holding the runs of ``plans`` (at least one)."""
    if not plans:
        raise ValueError("a blueprint needs at least one run plan")
    return rrb.Blueprint(
        rrb.Horizontal(left_column(plans), right_column(plans), column_shares=[2, 3]),
        # following: the 3-D view shows the latest state (the vehicles on the reference)
        rrb.TimePanel(state="collapsed", timeline=TIMELINE, play_state="following"),
        collapse_panels=True,
    )
