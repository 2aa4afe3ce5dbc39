"""Specification of the ``.rrd`` recordings (auv_mj.outputs.recording), read back with RrdReader.

Entity paths are named through :mod:`auv_mj.outputs.recording.paths`, as the recorder and
the layout name them; the tree documented there is checked against what a file holds.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import mujoco
import numpy as np
import pyarrow as pa
import pytest
from blueprint_reader import first_chunk_store_kind, read_views
from rerun.chunk import RrdReader

from auv_mj.outputs.recording import paths
from auv_mj.outputs.recording.file import Recording, make_recording_id, record_stride
from auv_mj.outputs.recording.layout import RunPlan
from auv_mj.outputs.recording.paths import NU_NAMES, entity_tree_markdown
from auv_mj.physics.frames import euler_zyx_to_quat_xyzw
from auv_mj.run.results import ACTUATOR_NAMES, DOF_NAMES, RunArrays

REPO = Path(__file__).parents[2]
U_MAX = np.full(6, 80.0)
U_MIN = -U_MAX


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(REPO / "models" / "elhaki2020" / "elhaki2020.xml"))


def _rerun_cli() -> str | None:
    local = Path(sys.executable).parent / "rerun"
    return str(local) if local.exists() else shutil.which("rerun")


@pytest.fixture(scope="module")
def rerun_cli() -> str:
    cli = _rerun_cli()
    if cli is None:
        pytest.skip("the `rerun` CLI (rerun-sdk's rerun_cli) is not installed")
    subprocess.run([cli, "analytics", "disable"], capture_output=True, timeout=60, check=False)
    return cli


def assert_verifies(cli: str, path: Path) -> None:
    out = subprocess.run([cli, "rrd", "verify", str(path)], capture_output=True, text=True,
                         timeout=120, check=False)
    assert out.returncode == 0, f"rerun rrd verify {path} failed:\n{out.stdout}\n{out.stderr}"


def synthetic_arrays(
    steps: int, capacity: int | None = None, *, nu_hat: bool = True, seed: int = 0,
) -> RunArrays:
    """Smooth signals like a run's, with rows [0, steps) written of ``capacity``."""
    rng = np.random.default_rng(seed)
    a = RunArrays.allocate(capacity or steps, {"gamma_hat": (), "W_hat": (2, 3)},
                           with_nu_hat=nu_hat)
    t = np.arange(steps) * 1e-3
    phase = rng.uniform(0, np.pi, 6)
    a.t[:steps] = t
    a.q_ref[:steps] = np.sin(0.5 * t[:, None] + phase)
    a.q[:steps] = a.q_ref[:steps] + 0.05 * np.exp(-t[:, None]) * np.cos(3 * t[:, None] + phase)
    a.q_meas[:steps] = a.q[:steps] + 1e-3 * rng.standard_normal((steps, 6))
    a.nu[:steps] = np.cos(0.5 * t[:, None] + phase)
    if nu_hat:
        a.nu_hat[:steps] = a.nu[:steps] + 1e-2 * rng.standard_normal((steps, 6))
    a.tau_cmd[:steps] = 50.0 * np.sin(2 * t[:, None] + phase)
    a.u_applied[:steps] = np.clip(a.tau_cmd[:steps], U_MIN, U_MAX)
    a.upper[:steps] = 0.2 * np.exp(-t[:, None]) + 0.06
    a.lower[:steps] = -a.upper[:steps]
    a.telemetry["gamma_hat"][:steps] = t
    a.telemetry["W_hat"][:steps] = t[:, None, None] * np.arange(6).reshape(2, 3)
    a.n = steps
    return a


class Contents:
    """Every chunk of a file's recording (and its blueprint), grouped by entity path."""

    def __init__(self, path: Path) -> None:
        reader = RrdReader(path)
        self.recordings = reader.recordings()
        self.blueprints = reader.blueprints()
        self.temporal: dict[str, list[pa.RecordBatch]] = defaultdict(list)
        self.static: dict[str, list[pa.RecordBatch]] = defaultdict(list)
        for ch in reader.stream().to_chunks():
            (self.static if ch.is_static else self.temporal)[ch.entity_path].append(
                ch.to_record_batch())
        self.blueprint_batches: list[pa.RecordBatch] = []
        for bp in self.blueprints:
            self.blueprint_batches += [c.to_record_batch()
                                       for c in reader.stream(store=bp).to_chunks()]

    @property
    def entities(self) -> set[str]:
        return set(self.temporal) | set(self.static)

    def column(self, entity: str, component: str) -> tuple[np.ndarray, list]:
        """(sim_time ns, values per row) of a temporal component, sorted by time."""
        ts, vs = [], []
        for rb in self.temporal[entity]:
            if component not in rb.schema.names:
                continue
            ts.append(rb.column("sim_time").cast(pa.int64()).to_numpy())
            vs += rb.column(component).to_pylist()
        assert ts, f"no {component} rows on {entity}"
        t = np.concatenate(ts)
        order = np.argsort(t, kind="stable")
        return t[order], [vs[i] for i in order]

    def scalars(self, entity: str) -> tuple[np.ndarray, np.ndarray]:
        """(sim_time ns, float64 values (N, k)) of a Scalars entity."""
        t, v = self.column(entity, "Scalars:scalars")
        return t, np.asarray(v, dtype=np.float64)

    def texts(self, entity: str) -> tuple[np.ndarray, list[str]]:
        t, v = self.column(entity, "TextLog:text")
        return t, [row[0] for row in v]

    def blueprint_values(self, component: str) -> list[list]:
        """Rows of a blueprint component, each a list of values."""
        out = []
        for rb in self.blueprint_batches:
            if component in rb.schema.names:
                out += [row for row in rb.column(component).to_pylist() if row is not None]
        return out


def ns(t: np.ndarray) -> np.ndarray:
    return np.rint(t * 1e9).astype(np.int64)


def record_run(path: Path, model, arrays: RunArrays, root: str = "ppc_nn", thrusters=None, *,
               rrd_rate: float | None = None, plans=(), events=(), **finish) -> None:
    """Drive a Recording the way the simulation loop does: a flush per block, then finish.

    ``rrd_rate=None`` records every step (the tests of the contents compare every row).
    """
    with Recording(path, make_recording_id("test", root, 0), rrd_rate=rrd_rate,
                   plans=plans) as rec:
        run = rec.add_run(root, arrays, model=model, u_min=U_MIN, u_max=U_MAX)
        if thrusters is not None:
            run.add_thrusters(thrusters)
        n = arrays.n
        for k in range(run.block, n, run.block):
            run.flush(k)
        if events:
            run.add_events(list(events))
        run.finish(**(finish or {"status": "ok"}))


# -- contents of a single run ---------------------------------------------------------------


def write_tracking_run(tmp_path: Path, model) -> tuple[Path, RunArrays]:
    arrays = synthetic_arrays(2500)
    path = tmp_path / "run.rrd"
    record_run(path, model, arrays)
    return path, arrays


def test_tracking_error_has_one_row_per_step_equal_to_q_minus_q_ref(tmp_path, model):
    path, arrays = write_tracking_run(tmp_path, model)
    c = Contents(path)
    assert [r.recording_id for r in c.recordings] == ["test-ppc_nn-0"]
    for i, dof in enumerate(DOF_NAMES):
        t, e = c.scalars(paths.tracking_error("ppc_nn", dof))
        assert e.shape == (2500, 1)
        np.testing.assert_array_equal(t, ns(arrays.t))
        np.testing.assert_array_equal(e[:, 0], arrays.error[:, i])     # exact float64
        _, up = c.scalars(paths.tracking_upper("ppc_nn", dof))
        _, lo = c.scalars(paths.tracking_lower("ppc_nn", dof))
        np.testing.assert_array_equal(up[:, 0], arrays.upper[:2500, i])
        np.testing.assert_array_equal(lo[:, 0], arrays.lower[:2500, i])
        assert c.static[paths.tracking_error("ppc_nn", dof)], "a static SeriesLines style"


def test_thrust_velocity_and_telemetry_series_equal_the_arrays(tmp_path, model):
    arrays = synthetic_arrays(1500)
    path = tmp_path / "run.rrd"
    record_run(path, model, arrays)
    c = Contents(path)
    for i, act in enumerate(ACTUATOR_NAMES):
        _, pair = c.scalars(paths.thrust_commanded_applied("ppc_nn", act))
        assert pair.shape == (1500, 2)
        np.testing.assert_array_equal(pair[:, 0], arrays.tau_cmd[:, i])
        np.testing.assert_array_equal(pair[:, 1], arrays.u_applied[:, i])
        # a limit line is drawn when the drawn thrust reaches half of it (else it would
        # flatten the signal); then it spans the run
        drawn = np.concatenate([arrays.tau_cmd[:, i], arrays.u_applied[:, i]])
        for entity, limit, near in (
                (paths.thrust_limit_upper("ppc_nn", act), 80.0, drawn.max() >= 40.0),
                (paths.thrust_limit_lower("ppc_nn", act), -80.0, drawn.min() <= -40.0)):
            if not near:
                assert entity not in c.temporal
                continue
            t_lim, v = c.scalars(entity)
            assert np.all(v == limit)
            assert t_lim[0] == 0 and t_lim[-1] == ns(arrays.t[-1:])[0], "limits span the run"
    for i, nu in enumerate(NU_NAMES):
        _, pair = c.scalars(paths.velocity_true_estimated("ppc_nn", nu))
        np.testing.assert_array_equal(pair[:, 0], arrays.nu[:, i])
        np.testing.assert_array_equal(pair[:, 1], arrays.nu_hat[:, i])
    _, g = c.scalars(paths.telemetry_series("ppc_nn", "gamma_hat"))
    _, w = c.scalars(paths.telemetry_series("ppc_nn", "W_hat"))
    np.testing.assert_array_equal(g[:, 0], arrays.telemetry["gamma_hat"])
    assert w.shape == (1500, 6), "a (N, 2, 3) telemetry array is one 6-wide series"
    np.testing.assert_array_equal(w, arrays.telemetry["W_hat"].reshape(1500, 6))


def test_a_command_far_past_the_limits_is_drawn_at_one_and_a_half_times_them(tmp_path, model):
    arrays = synthetic_arrays(1500)
    arrays.tau_cmd[3, 0] = 3.6e5            # a start-up spike (the paper's ppc_nn: 3.7e5 N)
    arrays.tau_cmd[4, 1] = -1e4
    arrays.tau_cmd[5, 2] = np.nan
    path = tmp_path / "run.rrd"
    record_run(path, model, arrays, rrd_rate=None)
    c = Contents(path)
    for i, act in enumerate(ACTUATOR_NAMES[:3]):
        _, pair = c.scalars(paths.thrust_commanded_applied("ppc_nn", act))
        want = arrays.tau_cmd[:, i].copy()
        want[want > 120.0], want[want < -120.0] = 120.0, -120.0   # 1.5 x +-80 N
        np.testing.assert_array_equal(pair[:, 0], want)
        np.testing.assert_array_equal(pair[:, 1], arrays.u_applied[:, i])
    _, hi = c.scalars(paths.thrust_limit_upper("ppc_nn", "surge"))
    assert np.all(hi == 80.0), "went past the limit: the limit is drawn"


def test_run_without_velocity_estimate_has_no_velocity_entities(tmp_path, model):
    path = tmp_path / "run.rrd"
    record_run(path, model, synthetic_arrays(500, nu_hat=False))
    assert not [e for e in Contents(path).entities if "/velocity/" in e]


def test_pose_has_one_row_per_step_with_the_zyx_rotation(tmp_path, model):
    arrays = synthetic_arrays(2200)
    path = tmp_path / "run.rrd"
    record_run(path, model, arrays)
    c = Contents(path)
    t, trans = c.column(paths.vehicle("ppc_nn"), "Transform3D:translation")
    _, quat = c.column(paths.vehicle("ppc_nn"), "Transform3D:quaternion")
    assert len(t) == 2200
    np.testing.assert_array_equal(t, ns(arrays.t))
    np.testing.assert_allclose(np.asarray(trans).reshape(-1, 3), arrays.q[:, :3], atol=1e-6)
    xyzw = np.asarray(quat).reshape(-1, 4)
    for k in (0, 1111, 2199):
        phi, theta, psi = arrays.q[k, 3:6]
        cx, sx, cy, sy, cz, sz = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                                  np.cos(psi), np.sin(psi))
        Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, xyzw[k, [3, 0, 1, 2]].astype(np.float64))
        np.testing.assert_allclose(R.reshape(3, 3), Rz @ Ry @ Rx, atol=1e-6)
    t_f, _ = c.column(paths.thrust_force("ppc_nn"), "Arrows3D:vectors")
    assert len(t_f) == 2200


def test_euler_to_quaternion_matches_mujoco():
    rng = np.random.default_rng(3)
    angles = rng.uniform(-3, 3, (50, 3))
    ours = euler_zyx_to_quat_xyzw(angles)               # the recorder's, Rerun's (x, y, z, w)
    for a, q in zip(angles, ours, strict=True):
        ref = np.empty(4)
        mujoco.mju_euler2Quat(ref, a, "XYZ")          # intrinsic x-y-z = extrinsic Rz Ry Rx
        assert np.allclose(q[[3, 0, 1, 2]], ref) or np.allclose(q[[3, 0, 1, 2]], -ref)


def test_hull_is_drawn_from_the_mjcf_visual_geoms(tmp_path, model):
    path = tmp_path / "run.rrd"
    record_run(path, model, synthetic_arrays(300))
    c = Contents(path)
    hull = {e.rsplit("/", 1)[1]: c.static[e][0] for e in c.static if "/auv/hull/" in e}
    assert set(hull) == {"hull", "fin_top", "fin_side", "nose"}
    ell = hull["hull"].column("Ellipsoids3D:half_sizes").to_pylist()[0]
    np.testing.assert_allclose(ell, [[1.0, 0.3, 0.3]], rtol=1e-6)
    assert "Boxes3D:half_sizes" in hull["fin_top"].schema.names
    np.testing.assert_allclose(hull["fin_top"].column("Boxes3D:centers").to_pylist()[0],
                               [[-0.9, 0.0, -0.3]], atol=1e-6)
    # The nose capsule runs from x = 0.85 to 1.05 (fromto): Rerun's capsule starts at its
    # translation and extends `length` along its rotated +z.
    nose = hull["nose"]
    start = np.asarray(nose.column("Capsules3D:translations").to_pylist()[0][0])
    length = nose.column("Capsules3D:lengths").to_pylist()[0][0]
    xyzw = np.asarray(nose.column("Capsules3D:quaternions").to_pylist()[0][0], dtype=np.float64)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, xyzw[[3, 0, 1, 2]])
    end = start + length * R.reshape(3, 3)[:, 2]
    np.testing.assert_allclose(sorted([start[0], end[0]]), [0.85, 1.05], atol=1e-6)
    assert paths.WORLD in c.static, "NED view coordinates"


def test_paths_are_logged(tmp_path, model):
    arrays = synthetic_arrays(1200)
    path = tmp_path / "run.rrd"
    with Recording(path, "test-ppc_nn-0", rrd_rate=None) as rec:
        ref = np.column_stack([np.linspace(0, 5, 50), np.zeros(50), np.ones(50)])
        run = rec.add_run("ppc_nn", arrays, model=model, u_min=U_MIN, u_max=U_MAX,
                          reference_path=ref)
        run.finish("ok")
    c = Contents(path)
    strip = c.static[paths.reference_path("ppc_nn")][0].column("LineStrips3D:strips")
    np.testing.assert_allclose(np.asarray(strip.to_pylist()[0][0]), ref, atol=1e-6)
    trav = c.static[paths.travelled_path("ppc_nn")][0].column("LineStrips3D:strips")
    np.testing.assert_allclose(np.asarray(trav.to_pylist()[0][0]), arrays.q[:, :3], atol=1e-5)


# -- events ----------------------------------------------------------------------------------


def test_saturation_and_envelope_events_are_logged_once_per_transition(tmp_path, model):
    arrays = synthetic_arrays(2500)
    arrays.tau_cmd[:] = 0.0
    arrays.tau_cmd[900:1300, 0] = 95.0              # surge saturated across a block boundary
    arrays.tau_cmd[2000:, 5] = -81.0                # yaw saturated until the end
    arrays.u_applied[:] = np.clip(arrays.tau_cmd, U_MIN, U_MAX)
    arrays.q[:] = arrays.q_ref
    arrays.q[1500:1600, 2] += 1.0                   # z error outside the envelope
    path = tmp_path / "run.rrd"
    record_run(path, model, arrays)
    t, texts = Contents(path).texts(paths.events("ppc_nn"))
    events = list(zip((t // 1_000_000).tolist(), texts, strict=True))   # ms
    assert [e for e in events if "surge" in e[1]] == [
        (900, "surge saturated: commanded 95 N outside [-80, 80]"),
        (1300, "surge left saturation"),
    ]
    assert [e for e in events if "yaw" in e[1]] == [
        (2000, "yaw saturated: commanded -81 N m outside [-80, 80]")]
    env = [e for e in events if "e_z" in e[1]]
    assert [ms for ms, _ in env] == [1500, 1600]
    assert env[0][1].startswith("envelope violated: e_z = 1 outside")
    assert env[1][1] == "e_z back inside the envelope"
    assert events[-1] == (2499, "run finished: status ok, 2500 steps, t = 2.499 s")
    assert len(events) == 6
    assert np.all(np.diff(t) >= 0), "events in time order"


def write_diverged_run(tmp_path: Path, model) -> tuple[Path, RunArrays]:
    arrays = synthetic_arrays(1234, capacity=5000)
    arrays.q[1233] = np.nan                          # the row where the state blew up
    path = tmp_path / "diverged.rrd"
    record_run(path, model, arrays, status="diverged", reason="non-finite state at t=1.233")
    return path, arrays


def test_diverged_run_stopping_early_leaves_a_file_with_the_reason(tmp_path, model):
    path, arrays = write_diverged_run(tmp_path, model)
    c = Contents(path)
    t, e = c.scalars(paths.tracking_error("ppc_nn", "x"))
    assert len(t) == 1234 and np.isnan(e[-1, 0])
    np.testing.assert_array_equal(e[:-1, 0], arrays.error[:-1, 0])
    t_pose, _ = c.column(paths.vehicle("ppc_nn"), "Transform3D:translation")
    assert len(t_pose) == 1233, "the non-finite pose row is skipped"
    _, texts = c.texts(paths.events("ppc_nn"))
    assert "run diverged: non-finite state at t=1.233" in texts
    assert texts[-1].startswith("run finished: status diverged, 1234 steps")
    assert len(c.blueprints) == 1


def write_crashed_run(tmp_path: Path, model) -> tuple[Path, RunArrays]:
    arrays = synthetic_arrays(1500, capacity=3000)
    path = tmp_path / "crashed.rrd"
    with pytest.raises(RuntimeError, match="controller blew up"):
        with Recording(path, "test-ppc_nn-0", rrd_rate=None) as rec:
            run = rec.add_run("ppc_nn", arrays, model=model, u_min=U_MIN, u_max=U_MAX)
            run.flush(1000)
            raise RuntimeError("controller blew up")
    return path, arrays


def test_exception_inside_the_with_block_still_flushes_and_closes_the_file(tmp_path, model):
    path, _ = write_crashed_run(tmp_path, model)
    c = Contents(path)
    t, _ = c.scalars(paths.tracking_error("ppc_nn", "psi"))
    assert len(t) == 1500, "close() flushes the rows written before the exception"
    _, texts = c.texts(paths.events("ppc_nn"))
    assert "run aborted: RuntimeError: controller blew up" in texts
    assert len(c.blueprints) == 1


def write_closed_twice(tmp_path: Path, model) -> tuple[Path, None]:
    path = tmp_path / "run.rrd"
    rec = Recording(path, "test-x-0")
    rec.add_run("a", synthetic_arrays(10), model=model, u_min=U_MIN, u_max=U_MAX)
    with pytest.raises(ValueError, match="already"):
        rec.add_run("a", synthetic_arrays(10), model=model, u_min=U_MIN, u_max=U_MAX)
    with pytest.raises(ValueError, match="bad run root"):
        rec.add_run("a/b", synthetic_arrays(10), model=model, u_min=U_MIN, u_max=U_MAX)
    rec.close()
    rec.close()
    return path, None


def test_close_is_idempotent_and_roots_are_checked(tmp_path, model):
    path, _ = write_closed_twice(tmp_path, model)
    c = Contents(path)
    assert len(c.blueprints) == 1
    assert [r.recording_id for r in c.recordings] == ["test-x-0"]


# -- blueprint and comparisons ---------------------------------------------------------------


def test_blueprint_is_in_the_file_with_a_panel_per_dof(tmp_path, model):
    path = tmp_path / "run.rrd"
    record_run(path, model, synthetic_arrays(300))
    c = Contents(path)
    assert len(c.blueprints) == 1
    assert c.blueprints[0].application_id == "auv_mj"
    origins = {o for row in c.blueprint_values("ViewBlueprint:space_origin") for o in row}
    assert {paths.tracking("ppc_nn", dof) for dof in DOF_NAMES} <= origins
    assert paths.WORLD in origins
    kinds = {k for row in c.blueprint_values("ViewBlueprint:class_identifier") for k in row}
    assert {"3D", "TimeSeries", "TextLog"} <= kinds


def write_comparison(tmp_path: Path, model) -> tuple[Path, dict[str, RunArrays]]:
    arrays = {"a": synthetic_arrays(2100, seed=1), "b": synthetic_arrays(2100, seed=2)}
    path = tmp_path / "compare.rrd"
    with Recording(path, make_recording_id("test", "compare", 0), rrd_rate=None) as rec:
        runs = {r: rec.add_run(r, arr, model=model, u_min=U_MIN, u_max=U_MAX)
                for r, arr in arrays.items()}
        for k in (1000, 2000):
            for run in runs.values():
                run.flush(k)
        for run in runs.values():
            run.finish("ok")
    return path, arrays


def test_comparison_file_holds_every_controllers_series(tmp_path, model):
    path, arrays = write_comparison(tmp_path, model)
    c = Contents(path)
    assert len(c.recordings) == 1 and len(c.blueprints) == 1
    for root, arr in arrays.items():
        for i, dof in enumerate(DOF_NAMES):
            _, e = c.scalars(paths.tracking_error(root, dof))
            np.testing.assert_array_equal(e[:, 0], arr.error[:, i])
        t, _ = c.column(paths.vehicle(root), "Transform3D:translation")
        assert len(t) == 2100
        assert paths.hull_geom(root, "hull") in c.static
    # every DOF panel overlays both controllers
    queries = c.blueprint_values("ViewContents:query")
    for dof in DOF_NAMES:
        want = {paths.tracking_error("a", dof), paths.tracking_error("b", dof)}
        assert any(want <= set(q) for q in queries), f"no panel overlays a and b for {dof}"


def documented_paths(tree: str) -> set[str]:
    """Entity paths of the Markdown tree: full paths, and leaves listed under a `/.../` item."""
    paths, prefix = set(), None
    for line in tree.splitlines():
        top = re.match(r"^\s*- `(/[^`]*)`", line)
        if top:
            prefix = top.group(1) if top.group(1).endswith("/") else None
            paths.add(top.group(1))
        elif prefix and re.match(r"^\s+- `[a-z_]+`", line):
            names = re.findall(r"`([a-z_]+)`", line.split(":", 1)[0])
            paths |= {prefix + name for name in names}
    return paths


def test_entity_tree_documents_every_logged_entity(tmp_path, model):
    path = tmp_path / "run.rrd"
    arrays = synthetic_arrays(1100)
    arrays.tau_cmd[500:520, 1] = 100.0               # a saturation, so its marks are logged
    event = [{"applied_at": 0.5, "step": 500, "kind": "current", "what": "current step"}]
    record_run(path, model, with_water(arrays), plans=[envelope_plan()], events=event)
    documented = documented_paths(entity_tree_markdown())
    assert paths.tracking_upper("<root>", "<dof>") in documented
    patterns = [re.compile("^" + re.sub(r"<[a-z]+>", "[^/]+", d) + "$") for d in documented]
    logged = {e for e in Contents(path).entities if e != "/__properties"}
    # a vehicle with placed thrusters adds /<root>/thrusters/<name>/...
    sys.path.insert(0, str(REPO / "tests" / "physics"))  # tests/physics/test_thrusters.py
    try:
        from test_thrusters import two_thruster_layout
    finally:
        sys.path.remove(str(REPO / "tests" / "physics"))

    record_run(tmp_path / "thrusters.rrd", model, synthetic_arrays(1100),
               thrusters=two_thruster_layout(), events=event)
    logged |= {e for e in Contents(tmp_path / "thrusters.rrd").entities if e != "/__properties"}
    # a run with sensors.navigation adds /<root>/navigation/... (test_recording_navigation.py)
    from test_recording_navigation import navigation_plan, with_navigation

    record_run(tmp_path / "nav.rrd", model, with_navigation(synthetic_arrays(1100)),
               plans=[navigation_plan()])
    logged |= {e for e in Contents(tmp_path / "nav.rrd").entities if e != "/__properties"}
    undocumented = sorted(e for e in logged if not any(p.match(e) for p in patterns))
    assert not undocumented
    unused = sorted(d for d, p in zip(documented, patterns, strict=True)
                    if not d.endswith("/") and not any(p.match(e) for e in logged))
    assert not unused, "documented but never logged"


_PLACEHOLDERS = {"root": "<root>", "dof": "<dof>", "act": "<act>", "nu": "<nu>",
                 "name": "<thruster>", "geom": "<geom>", "key": "<key>", "sensor": "<sensor>"}


def test_every_path_function_names_a_documented_entity():
    """paths.py is the one definition: each of its functions, called with the tree's
    placeholders, gives a path of the documented tree (or of a documented entity's group)."""
    import inspect

    documented = documented_paths(entity_tree_markdown())
    functions = [f for name, f in vars(paths).items() if inspect.isfunction(f)
                 and f.__module__ == paths.__name__ and name != "entity_tree_markdown"]
    assert len(functions) > 25
    for f in functions:
        path = f(*(_PLACEHOLDERS[p] for p in inspect.signature(f).parameters))
        assert (path in documented or path + "/" in documented
                or any(d.startswith(path + "/") for d in documented)), (f.__name__, path)
    for constant in (paths.WORLD, paths.AXES, paths.LEGEND, paths.RUN_CARD):
        assert constant in documented


def test_a_recording_satisfies_the_loops_recorder_protocols(tmp_path, model):
    """auv_mj.run never imports outputs: the loop types its recorders with the protocols of
    auv_mj.run.recorder, which Recording and RunRecorder satisfy, call for call."""
    import inspect

    from auv_mj.outputs.recording.run_recorder import RunRecorder
    from auv_mj.run.recorder import RecordingLike, RunRecorderLike

    with Recording(tmp_path / "p.rrd", "test-p-0") as rec:
        run = rec.add_run("p", synthetic_arrays(10), model=model, u_min=U_MIN, u_max=U_MAX)
        assert isinstance(rec, RecordingLike) and isinstance(run, RunRecorderLike)
        assert isinstance(run.block, int)
        run.finish("ok")
    for protocol, cls in ((RecordingLike, Recording), (RunRecorderLike, RunRecorder)):
        for name, member in vars(protocol).items():
            if name.startswith("_") or not inspect.isfunction(member):
                continue
            want = inspect.signature(member).parameters
            have = inspect.signature(getattr(cls, name)).parameters
            for p, spec in want.items():   # every parameter the loop may pass, the same way
                assert p in have and have[p].kind == spec.kind, (cls.__name__, name, p)
                assert (spec.default is inspect.Parameter.empty
                        or have[p].default is not inspect.Parameter.empty), (name, p)
            extra = [q for q in have.values() if q.name not in want]
            assert all(q.default is not inspect.Parameter.empty for q in extra), (name, extra)


def with_water(arrays: RunArrays) -> RunArrays:
    """The arrays of a run in moving water: the optional ``current`` column filled."""
    n = len(arrays.t)
    arrays.current = np.zeros((n, 3))
    arrays.current[:, 0] = 0.2 + 0.05 * np.sin(np.arange(n) * 1e-3)
    return arrays


# -- recording rate, e/eta series, blueprint first -------------------------------------------

ALPHA = np.array([10.0, 10, 10, 0.3, 0.3, 0.5])
BETA = np.array([15.0, 15, 15, 0.3, 0.3, 0.5])


def envelope_plan(root: str = "ppc_nn", index: int = 0, *, normalised: bool = True,
                  nu_hat: bool = True) -> RunPlan:
    return RunPlan(root=root, index=index, u_min=U_MIN, u_max=U_MAX,
                   normalised=(ALPHA, BETA) if normalised else None, has_nu_hat=nu_hat,
                   telemetry=("gamma_hat", "W_hat"),
                   error_range=np.column_stack([-0.5 * ALPHA, 0.5 * BETA]) * 0.1,
                   reference_box=np.array([[-1.0, 0.0, -2.5], [1.0, 2.0, -1.5]]))


def paper_envelope(arrays: RunArrays) -> np.ndarray:
    """Give ``arrays`` the envelope -alpha eta, beta eta of eq. (2); return eta (N, 6)."""
    eta0 = np.array([1.0, 1, 1, 1, 1, 2])
    eta_inf = np.array([0.002, 0.002, 0.002, 0.02, 0.02, 0.02])
    eta = (eta0 - eta_inf) * np.exp(-0.2 * arrays.t[:, None]) + eta_inf
    arrays.lower[:] = -ALPHA * eta
    arrays.upper[:] = BETA * eta
    return eta


def test_record_stride_rounds_the_rate_to_whole_steps():
    assert record_stride(100.0, 1e-3) == 10
    assert record_stride(None, 1e-3) == 1              # --rrd-rate full
    assert record_stride(5000.0, 1e-3) == 1            # faster than the physics: every step
    assert record_stride(30.0, 1e-3) == 33
    assert record_stride(100.0, 5e-4) == 20


def test_series_are_decimated_to_the_rate_and_equal_the_arrays_at_the_recorded_rows(
    tmp_path, model,
):
    arrays = synthetic_arrays(2505)
    path = tmp_path / "run.rrd"
    record_run(path, model, arrays, rrd_rate=100.0)
    c = Contents(path)
    rows = np.r_[np.arange(0, 2505, 10), 2504]          # every 10th step and the last
    for i, dof in enumerate(DOF_NAMES):
        t, e = c.scalars(paths.tracking_error("ppc_nn", dof))
        np.testing.assert_array_equal(t, ns(arrays.t[rows]))
        np.testing.assert_array_equal(e[:, 0], arrays.error[rows, i])
        t_up, up = c.scalars(paths.tracking_upper("ppc_nn", dof))
        np.testing.assert_array_equal(t_up, ns(arrays.t[rows]))
        np.testing.assert_array_equal(up[:, 0], arrays.upper[rows, i])
    for i, act in enumerate(ACTUATOR_NAMES):
        t, pair = c.scalars(paths.thrust_commanded_applied("ppc_nn", act))
        np.testing.assert_array_equal(t, ns(arrays.t[rows]))
        np.testing.assert_array_equal(pair, np.column_stack([arrays.tau_cmd[rows, i],
                                                             arrays.u_applied[rows, i]]))
    for i, nu in enumerate(NU_NAMES):
        _, pair = c.scalars(paths.velocity_true_estimated("ppc_nn", nu))
        np.testing.assert_array_equal(pair[:, 1], arrays.nu_hat[rows, i])
    _, w = c.scalars(paths.telemetry_series("ppc_nn", "W_hat"))
    np.testing.assert_array_equal(w, arrays.telemetry["W_hat"][rows].reshape(-1, 6))
    t_pose, _ = c.column(paths.vehicle("ppc_nn"), "Transform3D:translation")
    np.testing.assert_array_equal(t_pose, ns(arrays.t[rows]))


def test_events_stay_exact_in_time_whatever_the_rate(tmp_path, model):
    arrays = synthetic_arrays(2500)
    arrays.tau_cmd[:] = 0.0
    arrays.tau_cmd[903:906, 0] = 95.0               # 3 steps, between two recorded rows
    arrays.u_applied[:] = np.clip(arrays.tau_cmd, U_MIN, U_MAX)
    arrays.q[:] = arrays.q_ref
    arrays.q[1501:1507, 2] += 1.0
    texts = {}
    for rate in (None, 100.0):
        path = tmp_path / f"run-{rate}.rrd"
        record_run(path, model, arrays, rrd_rate=rate)
        c = Contents(path)
        t, tx = c.texts(paths.events("ppc_nn"))
        texts[rate] = list(zip((t // 1_000_000).tolist(), tx, strict=True))
    assert texts[100.0] == texts[None]
    assert (903, "surge saturated: commanded 95 N outside [-80, 80]") in texts[100.0]
    assert (906, "surge left saturation") in texts[100.0]
    assert [ms for ms, tx in texts[100.0] if "e_z" in tx] == [1501, 1507]
    # the saturation between recorded rows 900 and 910 is marked at 910, at the limit
    t, v = c.scalars(paths.thrust_saturated("ppc_nn", "surge"))
    assert (t // 1_000_000).tolist() == [910] and v[:, 0].tolist() == [80.0]
    assert paths.thrust_saturated("ppc_nn", "sway") not in c.temporal, "marks only where saturated"


def test_normalised_error_is_e_over_eta_against_constant_bounds(tmp_path, model):
    arrays = synthetic_arrays(1500)
    eta = paper_envelope(arrays)
    arrays.q[:] = arrays.q_ref + 0.5 * arrays.upper     # e/eta = beta / 2
    arrays.q[700:800, 0] = arrays.q_ref[700:800, 0] - 12.0 * eta[700:800, 0]   # below -alpha
    path = tmp_path / "run.rrd"
    record_run(path, model, arrays, rrd_rate=100.0, plans=[envelope_plan()])
    c = Contents(path)
    rows = np.r_[np.arange(0, 1500, 10), 1499]
    for i, dof in enumerate(DOF_NAMES):
        t, r = c.scalars(paths.normalised_ratio("ppc_nn", dof))
        np.testing.assert_array_equal(t, ns(arrays.t[rows]))
        np.testing.assert_allclose(r[:, 0], arrays.error[rows, i] / eta[rows, i], rtol=1e-12)
        t_b, hi = c.scalars(paths.normalised_upper("ppc_nn", dof))
        _, lo = c.scalars(paths.normalised_lower("ppc_nn", dof))
        assert np.all(hi == BETA[i]) and np.all(lo == -ALPHA[i])
        assert t_b[0] == 0 and t_b[-1] == ns(arrays.t[-1:])[0], "the bounds span the run"
    _, r = c.scalars(paths.normalised_ratio("ppc_nn", "x"))
    assert np.all(r[(rows >= 700) & (rows < 800), 0] < -ALPHA[0]), "outside shows as outside"


def test_run_without_an_envelope_plan_has_no_normalised_series(tmp_path, model):
    path = tmp_path / "run.rrd"
    record_run(path, model, synthetic_arrays(300), root="pid", rrd_rate=100.0,
               plans=[envelope_plan("pid", normalised=False)])
    c = Contents(path)
    assert not [e for e in c.entities if "/normalised/" in e]
    assert not [n for n in read_views(path) if "/eta_" in n]


def write_decimated_run(tmp_path: Path, model) -> tuple[Path, None]:
    path = tmp_path / "run.rrd"
    record_run(path, model, synthetic_arrays(2100), rrd_rate=100.0, plans=[envelope_plan()])
    return path, None


def test_a_planned_recording_has_one_layout_the_first(tmp_path, model):
    path, _ = write_decimated_run(tmp_path, model)
    c = Contents(path)
    assert len(c.blueprints) == 1, "nothing waits for the data: no second layout"
    assert "e_x [m]" in read_views(path, which=0)


def on_125_grid(lo: float, hi: float) -> bool:
    """``lo`` and ``hi`` are multiples of one step 1, 2 or 5 x 10^k, three or more apart."""
    for k in range(-9, 10):
        for m in (1, 2, 5):
            step = m * 10.0**k
            a, b = lo / step, hi / step
            if abs(a - round(a)) < 1e-9 and abs(b - round(b)) < 1e-9 and round(b - a) >= 2:
                return True
    return False


def test_blueprint_is_the_first_chunk_of_the_file(tmp_path, model, rerun_cli):
    path, _ = write_decimated_run(tmp_path, model)
    assert first_chunk_store_kind(rerun_cli, path) == "Blueprint"  # `rerun rrd print`


def test_blueprint_panels_have_units_ranges_and_one_envelope(tmp_path, model):
    arrays = {"ppc_nn": synthetic_arrays(1200, seed=1), "pid": synthetic_arrays(1200, seed=2)}
    arrays["pid"].nu[:] *= 3.0
    plans = [envelope_plan("ppc_nn", 0), envelope_plan("pid", 1, normalised=False)]
    path = tmp_path / "compare.rrd"
    with Recording(path, "test-compare-0", plans=plans) as rec:
        for root, arr in arrays.items():
            rec.add_run(root, arr, model=model, u_min=U_MIN, u_max=U_MAX).finish("ok")
    views = read_views(path)
    for i, dof in enumerate(DOF_NAMES):
        unit = "m" if i < 3 else "rad"
        v = views[f"e_{dof} [{unit}]"]
        lo, hi = -0.05 * ALPHA[i], 0.05 * BETA[i]                       # the plan's
        assert v.y_range[0] <= lo and v.y_range[1] >= hi and on_125_grid(*v.y_range)
        assert v.y_range[1] - v.y_range[0] <= 2.5 * (hi - lo), "rounded, not widened"
        assert set(v.contents) == {paths.tracking_error("ppc_nn", dof),
                                   paths.tracking_error("pid", dof),
                                   paths.tracking_upper("ppc_nn", dof),
                                   paths.tracking_lower("ppc_nn", dof)}, "envelope drawn once"
        n = views[f"e_{dof}/eta_{dof} [-] vs -alpha, beta"]
        assert n.y_range[0] <= -1.2 * ALPHA[i] and n.y_range[1] >= 1.2 * BETA[i]
        assert on_125_grid(*n.y_range)
        assert not [q for q in n.contents if q.startswith("/pid/")], "pid's plan has none"
    for act, sym, unit in zip(ACTUATOR_NAMES, "XYZKMN", ["N"] * 3 + ["N m"] * 3, strict=True):
        for root in ("ppc_nn", "pid"):  # a panel per run: a chattering run hides no other
            v = views[f"{root}: {act} thrust {sym} [{unit}]"]
            assert v.y_range is None, "ranged on what it draws"
            assert set(v.contents) == {paths.thrust_commanded_applied(root, act),
                                       paths.thrust_saturated(root, act),
                                       paths.thrust_limit_upper(root, act),
                                       paths.thrust_limit_lower(root, act)}
    assert views["3-D path (NED, m)"].kind == "3D"
    assert views["legend"].kind == "TextDocument"
    assert views["run card: the verdict of each run"].origin == paths.RUN_CARD
    for i, nu in enumerate(NU_NAMES):  # ranged on the true and the estimated velocity
        unit = "m/s" if i < 3 else "rad/s"
        assert views[f"{nu} vs {nu}_hat [{unit}]"].y_range is None
    legend = Contents(path).static[paths.LEGEND][-1].column("TextDocument:text").to_pylist()[0][0]
    assert "**ppc_nn**: blue" in legend and "**pid**: red" in legend


def test_vehicles_are_tinted_and_labelled(tmp_path, model):
    path = tmp_path / "run.rrd"
    record_run(path, model, synthetic_arrays(300), root="b", plans=[envelope_plan("b", 1)])
    hull = Contents(path).static[paths.hull_geom("b", "hull")][0]
    assert hull.column("Ellipsoids3D:labels").to_pylist()[0] == ["b"]
    r, g, b = (hull.column("Ellipsoids3D:colors").to_pylist()[0][0] >> np.array([24, 16, 8])) \
        & 0xFF
    assert r > g and r > b, "tinted towards the second controller's red"


def test_docs_recordings_md_holds_the_entity_tree_of_the_module():
    tree = entity_tree_markdown().split("\n", 2)[2].strip()
    assert tree in (REPO / "docs" / "recordings.md").read_text(encoding="utf-8")


def test_layout_has_thruster_and_water_tabs_only_when_planned(tmp_path, model):
    plan = envelope_plan()
    plan.thrusters = ("t1", "t2")
    plan.thruster_limits = (np.array([-5.0, -6.0]), np.array([10.0, 12.0]))
    plan.has_current = True
    path = tmp_path / "run.rrd"
    with Recording(path, "test-x-0", plans=[plan]):
        pass
    views = read_views(path, which=0)
    assert views["ppc_nn: t1 force [N]"].y_range is None  # ranged on what it draws
    assert views["ppc_nn: t2 force [N]"].contents[0] == paths.thruster_commanded_applied(
        "ppc_nn", "t2")
    assert paths.water_current("ppc_nn") in views[
        "water velocity at the vehicle v_N, v_E, v_D [m/s]"].contents
    path = tmp_path / "plain.rrd"
    with Recording(path, "test-x-0", plans=[envelope_plan()]):
        pass
    assert not [n for n in read_views(path, which=0) if "force" in n or "water" in n]


# -- every file the content tests above write passes `rerun rrd verify` -----------------------
# (the only part that needs the `rerun` command; the contents are read with the SDK)

WRITERS = {"tracking": write_tracking_run, "diverged": write_diverged_run,
           "crashed": write_crashed_run, "closed_twice": write_closed_twice,
           "comparison": write_comparison, "decimated": write_decimated_run}


@pytest.mark.parametrize("name", WRITERS)
def test_the_files_of_the_content_tests_pass_rrd_verify(name, tmp_path, model, rerun_cli):
    path, _ = WRITERS[name](tmp_path, model)
    assert_verifies(rerun_cli, path)
