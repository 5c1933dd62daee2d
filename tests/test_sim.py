"""``footplan simulate`` (the ``sim`` extra): the MJCF model against the scenario's terrain, the
force distribution and balance design against independent computations, the controller's
reference swap, the metrics on hand-made logs, every bad-input path of the command, and —
marked slow — whole MuJoCo runs: the flat walk within 1 mm, low friction detected, a push, a
push survived by replanning that the old plan falls from, an unrecoverable push recorded, the
video.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import footplan
from footplan.cli.app import app
from footplan.errors import SimulationSetupError
from footplan.sim.balance import balance_gains, plane_model
from footplan.sim.distribution import distribute, skew, solve_spd
from footplan.sim.settings import Push, SimulationSettings, check_push

ROOT = Path(__file__).parent.parent
EXAMPLES = ROOT / "examples"
FLAT = EXAMPLES / "flat_walk.toml"
runner = CliRunner()

INFEASIBLE_TOML = """\
name = "too-fast"

[[steps]]
x = 0.0
y = -0.1
z = 0.0
apex_velocity = 0.5

[[steps]]
x = 0.5
z = 0.0
apex_velocity = 9.0
"""


def _mujoco():
    """MuJoCo, imported as footplan imports it (offscreen EGL unless MUJOCO_GL says otherwise)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    return pytest.importorskip("mujoco")


# --- force distribution --------------------------------------------------------------------


def test_one_foot_gets_the_net_force_when_the_moment_weighs_little():
    f = np.array([30.0, -10.0, 600.0])
    out = distribute(
        net_force=f,
        moment=np.array([5.0, -3.0, 1.0]),
        points=np.array([[0.1, 0.05, -1.0]]),
        planned=np.zeros((1, 3)),
        normals=np.array([[0.0, 0.0, 1.0]]),
        friction=np.array([0.6]),
        weight_force=1.0,
        weight_moment=np.full(3, 1e-6),
        weight_plan=0.0,
    )
    assert np.allclose(out.forces[0], f, atol=1e-3)
    assert out.clipped == 0


def test_two_feet_meet_net_force_and_moment():
    """With two feet a net force and moment that two forces in their cones can make are met;
    checked by summing forces and moments with plain cross products."""
    pts = np.array([[-0.2, 0.1, -1.0], [0.25, -0.1, -0.95]])
    true = np.array([[15.0, 8.0, 320.0], [5.0, -3.0, 270.0]])  # a feasible pair
    f_net = true.sum(axis=0)
    m_net = np.cross(pts[0], true[0]) + np.cross(pts[1], true[1])
    out = distribute(
        net_force=f_net,
        moment=m_net,
        points=pts,
        planned=np.array([[0.0, 0.0, 300.0], [0.0, 0.0, 300.0]]),
        normals=np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]),
        friction=np.array([0.8, 0.8]),
        weight_force=1.0,
        weight_moment=np.array([1.0, 1.0, 1.0]),
        weight_plan=1e-8,
    )
    f = out.forces
    assert np.allclose(f.sum(axis=0), f_net, atol=1e-4)
    moment = sum(np.cross(pts[i], f[i]) for i in range(2))
    assert np.allclose(moment, m_net, atol=1e-3)
    assert out.clipped == 0
    assert np.allclose(skew(pts[0]) @ f[0], np.cross(pts[0], f[0]))


def test_the_fast_solve_agrees_with_numpy_and_falls_back_when_not_positive_definite():
    rng = np.random.default_rng(3)
    g = rng.normal(size=(6, 6))
    spd = g @ g.T + 0.1 * np.eye(6)
    b = rng.normal(size=(6, 2))
    assert solve_spd(spd, b) == pytest.approx(np.linalg.solve(spd, b), rel=1e-10, abs=1e-12)
    indefinite = np.diag([1.0, -2.0, 3.0])  # Cholesky fails: the LU fallback still solves
    assert solve_spd(indefinite, np.ones(3)) == pytest.approx([1.0, -0.5, 1.0 / 3.0])


def test_forces_are_kept_in_their_cone():
    out = distribute(
        net_force=np.array([400.0, 0.0, 500.0]),
        moment=np.zeros(3),
        points=np.array([[0.0, 0.0, -1.0]]),
        planned=np.zeros((1, 3)),
        normals=np.array([[0.0, 0.0, 1.0]]),
        friction=np.array([0.5]),
        weight_force=1.0,
        weight_moment=np.zeros(3),
        weight_plan=0.0,
    )
    f = out.forces[0]
    assert f[2] == pytest.approx(500.0, rel=1e-6)
    assert math.hypot(f[0], f[1]) == pytest.approx(0.5 * f[2], rel=1e-9)
    assert out.clipped == 1


# --- balance -------------------------------------------------------------------------------


def test_balance_model_matches_the_moment_of_the_ground_force():
    """θ̈ of the plane model against r × f computed directly for a displaced CoM."""
    mass, h, g, inertia = 60.0, 1.0, 9.81, 2.0
    a, b = plane_model(mass_kg=mass, inertia=inertia, height_m=h, gravity=g, sign=1.0)
    e_x, delta = 0.003, 7.0
    # the plan's force passes through the planned CoM, straight up; the CoM is e_x ahead
    foot = np.array([0.0, 0.0, 0.0])
    com = np.array([e_x, 0.0, h])
    f = np.array([delta, 0.0, mass * g])
    moment_y = np.cross(foot - com, f)[1]
    x = np.array([e_x, 0.0, 0.0, 0.0])
    model = (a @ x + b[:, 0] * delta)[3] * inertia
    assert model == pytest.approx(moment_y, rel=1e-3)


def test_balance_gains_stabilise_both_planes():
    g = balance_gains(mass_kg=60.0, inertia_xx=2.4, inertia_yy=2.1, height_m=1.0, gravity=9.81)
    for sign, inertia, k in ((1.0, 2.1, g.sagittal), (-1.0, 2.4, g.lateral)):
        a, b = plane_model(mass_kg=60.0, inertia=inertia, height_m=1.0, gravity=9.81, sign=sign)
        assert np.all(np.linalg.eigvals(a - b @ k[None, :]).real < -0.5)
        assert np.all(np.linalg.eigvals(a).real >= -1e-12)  # open loop: not stable


# --- the controller's reference ------------------------------------------------------------


def test_the_reference_can_be_swapped_mid_run():
    from footplan.sim.controller import Controller, LegState, SensedState
    from footplan.sim.reference import PlanReference

    plan_a = footplan.plan(footplan.load_scenario(FLAT))
    plan_b = footplan.plan(footplan.load_scenario(EXAMPLES / "flat_0p7.toml"))
    gains = SimulationSettings().gains
    bal = balance_gains(mass_kg=60.0, inertia_xx=2.4, inertia_yy=2.1, height_m=1.0, gravity=9.81)
    ref_a, ref_b = PlanReference(plan_a, 1e-3), PlanReference(plan_b, 1e-3)
    leg = LegState(
        foot_position=np.array([0.3, -0.05, 0.0]),
        foot_velocity=np.zeros(3),
        in_contact=True,
        jacobian=np.hstack((np.eye(3), np.array([[0.0], [0.0], [-1.0]]))),
        bias=np.zeros(4),
        mass=np.eye(4),
        twist_angle=0.0,
        twist_rate=0.0,
        axis_up=np.array([0.0, 0.0, 1.0]),
    )
    state = SensedState(
        time_s=0.3,
        com_position=np.array([0.25, 0.0, 1.0]),
        com_velocity=np.array([0.7, 0.0, 0.0]),
        trunk_rotation=np.eye(3),
        trunk_angular_velocity=np.zeros(3),
        trunk_inertia=np.diag([2.4, 2.1, 0.9]),
        legs=(leg, leg),
    )
    swapped = Controller(ref_a, gains=gains, mass_kg=60.0, balance=bal)
    swapped.command(state)
    swapped.replace_reference(ref_b)
    fresh = Controller(ref_b, gains=gains, mass_kg=60.0, balance=bal)
    assert np.allclose(swapped.command(state).torques, fresh.command(state).torques)
    assert not np.allclose(
        Controller(ref_a, gains=gains, mass_kg=60.0, balance=bal).command(state).torques,
        fresh.command(state).torques,
    )


# --- replanning after a push (docs/simulation.md §2.5) ---------------------------------------


def test_a_replanned_plans_reference_starts_at_the_replanning_instant():
    """The tabulated reference of a replanned plan runs from its replanning instant, where it
    is the measured state (on main it started at t = 0, outside the replanned plan)."""
    from footplan.analysis.recovery_map import pushed_state
    from footplan.sim.reference import PlanReference

    plan = footplan.plan(footplan.load_scenario(FLAT))
    state = pushed_state(plan, 2.2, (0.3, 0.0))
    new = footplan.replan(plan, time_s=2.2, com_state=state)
    ref = PlanReference(new, 5e-4)
    assert ref.start_s == pytest.approx(2.2)
    assert ref.end_s == pytest.approx(new.duration_s, abs=5e-4)
    first = ref.at(2.2)
    assert first.com_position[[0, 1]] == pytest.approx([state[0], state[2]], abs=1e-9)
    assert first.com_velocity[[0, 1]] == pytest.approx([state[1], state[3]], abs=1e-9)
    assert first.contact.tolist() == [
        any(s.side == side and s.contact_start_time_s <= 2.2 <= s.contact_end_time_s
            for s in new.steps)
        for side in ("left", "right")
    ]  # fmt: skip


def test_the_video_overlay_draws_the_replanned_plan_from_the_replanning_instant():
    """The gold overlay of a replanned run: the stance foot's and every later foothold of the
    new plan, on the ground below each planned foot point (foot radius − 3 mm along −n, as
    the model's markers), and the new CoM path from the replanning instant (no overlay when
    the run kept its plan); the disc frames are rotations with the normal as z axis."""
    from types import SimpleNamespace

    from footplan.analysis.recovery_map import pushed_state
    from footplan.sim.overlay import frame_from_z, replanned_overlay
    from footplan.sim.replanning import ReplanRecord

    plan = footplan.plan(footplan.load_scenario(FLAT))
    state = pushed_state(plan, 2.2, (0.3, 0.0))
    new = footplan.replan(plan, time_s=2.2, com_state=state, adjust=("step_x",))
    stance = next(s.index for s in new.steps if s.apex_time_s <= 2.2 <= s.contact_end_time_s)
    record = ReplanRecord(enabled=True, attempted=True, replanned=True, time_s=2.2, step=stance)
    model = SimpleNamespace(foot_radius_m=0.03)
    result = SimpleNamespace(replanned_plan=new, replan=record, model=model)
    overlay = replanned_overlay(result)  # type: ignore[arg-type]
    assert overlay is not None and overlay.time_s == 2.2
    later = [s for s in new.steps if s.index >= stance]
    assert len(overlay.disc_center_world) == len(later) >= 2
    for center, normal, s in zip(
        overlay.disc_center_world, overlay.disc_normal, later, strict=True
    ):
        assert center == pytest.approx(np.asarray(s.foot_position_world) - 0.027 * normal)
        assert np.linalg.norm(normal) == pytest.approx(1.0)
    assert overlay.com_path_world[0, [0, 1]] == pytest.approx([state[0], state[2]], abs=1e-9)
    end = new.sample(1000.0).com_position[-1]  # the path reaches the walk's end (one 0.08 s gap)
    assert np.linalg.norm(overlay.com_path_world[-1] - end) < 0.15
    kept = SimpleNamespace(replanned_plan=None, replan=ReplanRecord(enabled=True), model=model)
    assert replanned_overlay(kept) is None  # type: ignore[arg-type]
    for axis in ([0.0, 0.0, 1.0], [0.3, -0.2, 0.93], [1.0, 0.0, 0.0]):
        rot = frame_from_z(np.array(axis))
        assert rot.T @ rot == pytest.approx(np.eye(3), abs=1e-12)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        assert rot[:, 2] == pytest.approx(np.array(axis) / np.linalg.norm(axis))


def test_replanning_waits_for_single_support_and_skips_the_last_step():
    from footplan.motion.schedule import DualPhase, SinglePhase
    from footplan.sim.replanning import single_support_step, too_late

    plan = footplan.plan(footplan.default_scenario())
    dual = next(ph for ph in plan.phases if isinstance(ph, DualPhase))
    single = next(ph for ph in plan.phases if isinstance(ph, SinglePhase) and ph.step == 2)
    assert single_support_step(plan, 0.5 * (dual.start_time_s + dual.end_time_s)) is None
    assert single_support_step(plan, 0.5 * (single.start_time_s + single.end_time_s)) == 2
    last = len(plan.scenario.steps) - 1
    assert single_support_step(plan, plan.duration_s) == last
    record = too_late(plan.duration_s - 0.1, last)
    assert record.enabled and not record.attempted and not record.replanned
    assert f"last step {last}" in record.reason


def test_an_unrecoverable_state_is_recorded_not_raised():
    from footplan.analysis.recovery_map import pushed_state
    from footplan.sim.replanning import replan_from_measurement

    plan = footplan.plan(footplan.load_scenario(FLAT))
    state = pushed_state(plan, 2.2, (1.0, 0.0))
    out = replan_from_measurement(plan, time_s=2.2, step=3, com_state=state)
    assert out.plan is None
    r = out.record
    assert r.attempted and not r.replanned and r.recoverable is False
    assert "no adjustment recovers" in r.reason and "capture point" in r.reason
    assert r.compute_time_s is not None and r.compute_time_s > 0.0
    ok = replan_from_measurement(
        plan, time_s=2.2, step=3, com_state=pushed_state(plan, 2.2, (0.3, 0.0))
    )
    assert ok.plan is not None and ok.record.replanned and ok.record.recoverable is True
    assert ok.record.summary is not None and ok.record.summary.first_step == 3


@pytest.mark.parametrize("delay", [-0.1, 2.0, math.nan])
def test_the_replan_delay_is_checked(delay):
    with pytest.raises(SimulationSetupError, match="replan_delay_s"):
        SimulationSettings(replan_delay_s=delay)


# --- metrics on hand-made logs -------------------------------------------------------------


def _log(n: int = 6):
    from footplan.sim.metrics import SimulationLog

    z3 = np.zeros((n, 3))
    normal = np.zeros((n, 2, 3))
    normal[:, :, 2] = 1.0
    force = np.zeros((n, 2, 3))
    force[:, 0, 2] = [0, 500, 500, 500, 0, 0]
    feet = np.zeros((n, 2, 3))
    feet[:, 0, 0] = [0.0, 0.0, 0.001, 0.003, 0.05, 0.05]  # travels 3 mm while loaded
    feet[:, 0, 2] = [0.0, 0.0, 0.002, 0.0, 0.0, 0.0]  # normal motion is not slip
    contact = np.zeros((n, 2), dtype=bool)
    contact[:, 0] = [True, True, False, True, True, False]
    plan_force = np.zeros((n, 2, 3))
    plan_force[:, 0, 2] = 500.0
    return SimulationLog(
        time_s=np.arange(n) * 0.01,
        com_position=z3,
        com_velocity=z3,
        com_position_plan=z3 + np.array([0.0, 0.0, 0.002]),
        com_velocity_plan=z3,
        trunk_quaternion=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        foot_position=feet,
        foot_position_plan=feet,
        contact=contact,
        contact_plan=np.ones((n, 2), dtype=bool),
        loaded=contact,
        force=force,
        force_plan=plan_force,
        force_command=force,
        normal=normal,
        torque=np.zeros((n, 2, 4)),
        clipped=np.zeros(n, dtype=np.int64),
        foot_radius_m=0.02,
    )


def test_slip_is_the_tangential_travel_of_a_loaded_foot():
    from footplan.sim.metrics import slip_travel

    travel = slip_travel(_log(), load_n=30.0)
    assert travel[0] == pytest.approx(0.003)
    assert travel[1] == 0.0


def test_lift_offs_count_loaded_feet_losing_contact():
    from footplan.sim.metrics import lift_off_count

    assert lift_off_count(_log(), load_n=30.0) == 2


def test_metrics_of_a_log():
    from footplan.sim.metrics import simulation_metrics

    m = simulation_metrics(
        _log(), mass_kg=60.0, gravity=9.81, fall_time_s=None, fall_reason="",
        sim_time_s=0.05, wall_time_s=0.01,
    )  # fmt: skip
    assert m.com_error_max_m == pytest.approx(0.002)
    assert m.com_error_rms_m == pytest.approx(0.002)
    assert m.real_time_factor == pytest.approx(5.0)
    assert not m.fell


# --- settings ------------------------------------------------------------------------------


@pytest.mark.parametrize("scale", [0.0, -1.0, math.nan])
def test_friction_scale_must_be_positive(scale):
    with pytest.raises(SimulationSetupError, match="--friction-scale"):
        SimulationSettings(friction_scale=scale)


@pytest.mark.parametrize("text", ["1,2", "a,b,c", "1,2,3,4", "1,inf,0"])
def test_push_must_be_three_numbers(text):
    with pytest.raises(SimulationSetupError, match="--push"):
        Push.parse(text)


def test_push_must_fall_in_the_plan():
    check_push(Push(time_s=1.0, delta_vx=0.1, delta_vy=0.0), 2.0)
    for t in (0.0, 2.0, 3.0, -1.0):
        with pytest.raises(SimulationSetupError, match="outside the plan"):
            check_push(Push(time_s=t, delta_vx=0.1, delta_vy=0.0), 2.0)


def test_time_step_is_at_most_a_millisecond():
    with pytest.raises(SimulationSetupError, match="time_step_s"):
        SimulationSettings(time_step_s=0.002)


# --- the model -----------------------------------------------------------------------------


def _ray_heights(xml: str, xs, ys) -> np.ndarray:
    mujoco = _mujoco()
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    out = []
    geomid = np.zeros(1, np.int32)
    for x, y in zip(xs, ys, strict=True):
        dist = mujoco.mj_ray(
            m, d, np.array([x, y, 20.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geomid
        )
        out.append(20.0 - dist)
    return np.array(out)


@pytest.mark.parametrize(
    "name",
    [
        "rough_blocks_random.toml",
        "slope_lateral_0p15.toml",
        "grid_measured.toml",
        "stairs_up_0p18.toml",
    ],
)
def test_the_simulated_ground_is_the_scenarios_lowered_by_the_foot_radius(name):
    """Heights the physics engine's ray casts find against footplan's terrain (an independent
    implementation), at the footholds and on a lattice; markers excluded (rays hit geoms
    only)."""
    from footplan.sim.mjcf import biped_model
    from footplan.sim.reference import PlanReference

    plan = footplan.plan(footplan.load_scenario(EXAMPLES / name))
    settings = SimulationSettings()
    table = PlanReference(plan, 0.01).table
    model = biped_model(plan, table, settings, markers=False)
    xml = model.xml.split('<body name="trunk">')[0] + "</worldbody></mujoco>"
    terrain = plan.scenario.terrain
    feet = np.array([s.foot_position_world for s in plan.steps])
    rng = np.random.default_rng(3)
    xs = np.concatenate((feet[:, 0], rng.uniform(feet[0, 0], feet[-1, 0], 60)))
    ys = np.concatenate((feet[:, 1], rng.uniform(-0.3, 0.3, 60)))
    want = terrain.height(xs, ys) - model.foot_radius_m * _normal_z(terrain, xs, ys)
    got = _ray_heights(xml, xs, ys)
    edges = terrain.x_edges
    away = np.array([np.min(np.abs(edges - x)) > 0.01 if edges.size else True for x in xs])
    tol = 5e-4 if "grid" in name else 1e-6  # refined triangles against bilinear cells
    assert np.max(np.abs(got - want)[away]) < tol
    drop = model.foot_radius_m * _normal_z(terrain, feet[:, 0], feet[:, 1])
    assert np.max(np.abs(got[: len(feet)] - (feet[:, 2] - drop))) < tol


def _normal_z(terrain, xs, ys):
    s = terrain.surface_at(xs, ys)
    return np.sqrt(1.0 + s.slope_x**2 + s.slope_y**2)  # 1/n_z: a drop r along n is r/n_z down


# --- the command's bad inputs --------------------------------------------------------------


def _nothing_written(out: Path) -> bool:
    return not out.exists() or not any(out.iterdir())


def test_a_directory_that_is_not_a_plan_directory(tmp_path):
    _mujoco()
    d = tmp_path / "notaplan"
    d.mkdir()
    out = tmp_path / "out"
    r = runner.invoke(app, ["simulate", str(d), "--out", str(out)])
    assert r.exit_code == 2
    assert "without a scenario file" in r.output
    assert "Traceback" not in r.output
    assert _nothing_written(out)


def test_a_corrupt_plan_directory(tmp_path):
    _mujoco()
    d = tmp_path / "plan"
    d.mkdir()
    (d / "scenario.toml").write_text(FLAT.read_text())
    (d / "plan.json").write_text("{not json")
    out = tmp_path / "out"
    r = runner.invoke(app, ["simulate", str(d), "--out", str(out)])
    assert r.exit_code == 2
    assert "plan.json" in r.output
    assert _nothing_written(out)


def test_a_scenario_that_does_not_plan(tmp_path):
    _mujoco()
    src = tmp_path / "fast.toml"
    src.write_text(INFEASIBLE_TOML)
    out = tmp_path / "out"
    r = runner.invoke(app, ["simulate", str(src), "--out", str(out)])
    assert r.exit_code == 1
    assert "infeasible plan" in r.output
    assert "fix:" in r.output
    assert _nothing_written(out)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--friction-scale", "0"], "--friction-scale"),
        (["--friction-scale", "-2"], "--friction-scale"),
        (["--push", "99,0.1,0"], "outside the plan"),
        (["--push", "0.5,x,0"], "--push"),
    ],
)
def test_bad_options(tmp_path, args, needle):
    _mujoco()
    out = tmp_path / "out"
    r = runner.invoke(app, ["simulate", str(FLAT), "--out", str(out), *args])
    assert r.exit_code == 2
    assert needle in r.output
    assert "fix:" in r.output or needle == "--push"
    assert _nothing_written(out)


def test_out_must_be_a_directory(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = runner.invoke(app, ["simulate", str(FLAT), "--out", str(f)])
    assert r.exit_code == 2
    assert "not a directory" in r.output


def test_the_missing_extra_names_the_install_command(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "mujoco", None)
    out = tmp_path / "out"
    r = runner.invoke(app, ["simulate", str(FLAT), "--out", str(out)])
    assert r.exit_code == 2
    assert "pip install 'footplan[sim]'" in r.output
    assert _nothing_written(out)


def test_no_renderer_is_one_clear_message(monkeypatch):
    import footplan.sim.video as video

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(video, "_probe", lambda backend: f"{backend} is not here")
    monkeypatch.delitem(__import__("sys").modules, "mujoco", raising=False)
    with pytest.raises(SimulationSetupError, match=r"egl is not here.*osmesa is not here") as err:
        video.select_backend()
    assert "apt-get install" in str(err.value.remedy)


# --- whole runs (slow) ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def flat_run():
    _mujoco()
    from footplan.sim.engine import simulate

    plan = footplan.plan(footplan.load_scenario(FLAT))
    return plan, simulate(plan, SimulationSettings())


@pytest.mark.slow
def test_the_flat_walk_tracks_within_a_millimetre(flat_run):
    plan, result = flat_run
    m = result.metrics
    assert not m.fell
    assert m.sim_time_s == pytest.approx(plan.duration_s, abs=1e-3)
    assert m.com_error_max_m < 1e-3
    assert m.trunk_tilt_max_rad < 0.1
    # the engine's contact forces carry the body: their mean is the weight
    fz = result.log.force[:, :, 2].sum(axis=1)
    assert np.mean(fz) == pytest.approx(plan.scenario.mass * plan.scenario.gravity, rel=0.01)


@pytest.mark.slow
def test_low_friction_is_detected():
    _mujoco()
    from footplan.sim.engine import simulate

    plan = footplan.plan(footplan.load_scenario(FLAT))
    m = simulate(plan, SimulationSettings(friction_scale=0.1)).metrics
    assert m.fell or m.slip_max_m > 0.002


@pytest.fixture(scope="module")
def default_run():
    _mujoco()
    from footplan.sim.engine import simulate

    plan = footplan.plan(footplan.default_scenario())
    return plan, simulate(plan, SimulationSettings())


@pytest.mark.slow
def test_the_default_walks_its_rough_terrain(default_run):
    """The built-in default (blended CoM surface, docs/method.md) over the random blocks:
    within 2 cm, no loaded foot slipping more than 2 mm, no lift-off, no fall."""
    plan, result = default_run
    assert not plan.diagnostics.vertical_velocity_jumps
    m = result.metrics
    assert not m.fell
    assert m.sim_time_s == pytest.approx(plan.duration_s, abs=1e-3)
    assert m.com_error_max_m < 0.02
    assert m.slip_max_m < 0.002
    assert m.lift_offs == 0


@pytest.mark.slow
def test_a_kinked_plan_tracks_worse_than_its_blended_twin(default_run):
    """``examples/paper_kinked.toml`` is the default on the paper's kinked surface
    (``allow_impulses``): its vertical velocity jumps are impulses the planned forces do not
    contain, and they show up as tracking error."""
    from footplan.sim.engine import simulate

    kinked_plan = footplan.plan(footplan.load_scenario(EXAMPLES / "paper_kinked.toml"))
    assert kinked_plan.diagnostics.vertical_velocity_jumps
    kinked = simulate(kinked_plan, SimulationSettings()).metrics
    blended = default_run[1].metrics
    assert kinked.com_error_max_m > 3.0 * blended.com_error_max_m
    assert kinked.force_error_rms_n > 2.0 * blended.force_error_rms_n


@pytest.mark.slow
def test_a_push_changes_the_com_velocity(flat_run):
    _mujoco()
    from footplan.sim.engine import simulate

    plan = flat_run[0]
    push = Push(time_s=2.0, delta_vx=0.1, delta_vy=0.05)
    result = simulate(plan, SimulationSettings(push=push, replan=False))
    dv = np.array(result.push_delta_v)
    assert dv[:2] == pytest.approx([0.1, 0.05], abs=0.01)
    assert result.metrics.com_error_max_m > flat_run[1].metrics.com_error_max_m


@pytest.mark.slow
def test_replanning_after_a_push_keeps_the_body_up(flat_run):
    """+0.3 m/s forward late in step 3's stance: tracking the old plan the body falls; replanned
    from the measured CoM one tick after the push it walks on and tracks the new plan."""
    _mujoco()
    from footplan.sim.engine import simulate

    plan = flat_run[0]
    push = Push(time_s=2.2, delta_vx=0.3, delta_vy=0.0)
    old = simulate(plan, SimulationSettings(push=push, replan=False))
    assert old.metrics.fell and not old.replan.enabled and old.replanned_plan is None
    new = simulate(plan, SimulationSettings(push=push))
    r = new.replan
    assert r.enabled and r.attempted and r.replanned and r.recoverable is True
    assert r.time_s == pytest.approx(2.2 + 5e-4)
    assert r.step == 3 and r.summary is not None and r.summary.first_step == 3
    assert r.com_state is not None
    nominal_vx = float(plan.sample_times([r.time_s]).com_velocity[0, 0])
    assert r.com_state[1] == pytest.approx(nominal_vx + 0.3, abs=0.03)
    assert r.compute_time_s is not None and r.compute_time_s > 0.0
    assert new.replanned_plan is not None
    m = new.metrics
    assert not m.fell
    assert m.sim_time_s == pytest.approx(new.replanned_plan.duration_s, abs=1e-3)
    assert m.com_error_max_m < 0.01  # against the plan tracked: the new one after the push
    assert m.lift_offs == 0


@pytest.mark.slow
def test_a_delayed_measurement_in_a_dual_phase_waits_for_single_support(default_run):
    """A push at 1.0 s measured ``replan_delay_s`` = 0.15 s later falls in the dual phase
    1.121–1.281 s of the default: the replanner is asked at the first tick of step 2's single
    support, not before (whatever it answers)."""
    from footplan.motion.schedule import DualPhase, SinglePhase
    from footplan.sim.engine import simulate

    plan = default_run[0]
    dual = next(
        ph
        for ph in plan.phases
        if isinstance(ph, DualPhase) and ph.start_time_s < 1.15 < ph.end_time_s
    )
    single = next(
        ph for ph in plan.phases if isinstance(ph, SinglePhase) and ph.step == dual.step + 1
    )
    push = Push(time_s=1.0, delta_vx=0.02, delta_vy=0.0)
    r = simulate(plan, SimulationSettings(push=push, replan_delay_s=0.15)).replan
    assert r.attempted and r.step == dual.step + 1
    assert r.time_s is not None
    assert single.start_time_s <= r.time_s < single.start_time_s + 5e-4 + 1e-9


@pytest.mark.slow
def test_an_unrecoverable_push_keeps_the_old_plan_and_reports_the_fall(tmp_path):
    """+1 m/s at 2.2 s: no adjustment recovers it; the command records why, keeps the old
    plan, and the run honestly reports the fall (exit 0: a fall is a result)."""
    _mujoco()
    out = tmp_path / "sim"
    r = runner.invoke(app, ["simulate", str(FLAT), "--out", str(out), "--push", "2.2,1.0,0"])
    assert r.exit_code == 0, r.output
    assert "not replanned" in r.output
    data = json.loads((out / "simulation.json").read_text())
    rp = data["replan"]
    assert rp["enabled"] and rp["attempted"] and not rp["replanned"]
    assert rp["recoverable"] is False and "no adjustment recovers" in rp["reason"]
    assert rp["summary"] is None
    assert data["settings"]["replan"] is True
    assert data["metrics"]["fell"] is True


@pytest.mark.slow
def test_a_replanned_push_writes_the_tracked_plan_as_a_plan_directory(tmp_path):
    """+0.3 m/s at 2.2 s from a plan directory: the run replans, walks on, and leaves the plan
    it tracked after the push in DIR/replanned/ — a plan set the other commands read (its
    replan replayed from plan.json), starting at the replanning instant."""
    _mujoco()
    from footplan.io.plan_dir import load_plan

    plan_dir, out = tmp_path / "plan", tmp_path / "sim"
    assert runner.invoke(app, ["plan", str(FLAT), "--out", str(plan_dir), "-q"]).exit_code == 0
    args = ["simulate", str(plan_dir), "--out", str(out), "--push", "2.2,0.3,0", "--video"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    data = json.loads((out / "simulation.json").read_text())
    assert data["replan"]["replanned"] is True and data["metrics"]["fell"] is False
    assert (out / "walk.mp4").stat().st_size > 10_000  # rendered with the replanned overlay
    tracked = load_plan(out / "replanned")
    assert tracked.replanned_from is not None
    assert tracked.start_time_s == pytest.approx(data["replan"]["time_s"], abs=1e-12)
    assert tracked.duration_s == pytest.approx(data["plan_duration_s"] + 0.0, rel=0.2)
    assert (out / "replanned" / "scenario.toml").read_text() == FLAT.read_text()
    gait = runner.invoke(app, ["gait-metrics", str(out / "replanned")])
    assert gait.exit_code == 0, gait.output


@pytest.mark.slow
def test_no_replan_keeps_the_old_plan_from_the_command_line(tmp_path):
    _mujoco()
    out = tmp_path / "sim"
    args = ["simulate", str(FLAT), "--out", str(out), "--push", "2.2,0.3,0", "--no-replan"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert "replanned" not in r.output and "fell" in r.output
    data = json.loads((out / "simulation.json").read_text())
    assert data["settings"]["replan"] is False
    assert data["replan"]["enabled"] is False and data["replan"]["attempted"] is False
    assert data["metrics"]["fell"] is True


@pytest.mark.slow
def test_the_seed_perturbs_reproducibly(flat_run):
    _mujoco()
    from footplan.sim.engine import simulate

    plan = flat_run[0]
    a = simulate(plan, SimulationSettings(seed=7)).metrics
    b = simulate(plan, SimulationSettings(seed=7)).metrics
    assert a.com_error_max_m == b.com_error_max_m
    assert a.com_error_max_m != flat_run[1].metrics.com_error_max_m


@pytest.mark.slow
def test_simulate_writes_metrics_log_figure_and_a_video(tmp_path):
    _mujoco()
    iio = pytest.importorskip("imageio.v2")
    plan_dir = tmp_path / "plan"
    assert runner.invoke(app, ["plan", str(FLAT), "--out", str(plan_dir), "-q"]).exit_code == 0
    r = runner.invoke(app, ["simulate", str(plan_dir), "--out", str(plan_dir), "--video"])
    assert r.exit_code == 0, r.output
    data = json.loads((plan_dir / "simulation.json").read_text())
    assert data["replan"]["enabled"] is False and data["replan"]["attempted"] is False
    for key in (
        "com_error_max_m", "com_error_rms_m", "trunk_tilt_max_rad", "slip_max_m", "lift_offs",
        "fell", "fall_time_s", "force_error_rms_n", "sim_time_s", "wall_time_s",
    ):  # fmt: skip
        assert key in data["metrics"]
    header = (plan_dir / "simulation.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "com_x", "com_y", "com_z"]
    assert "force_left_z" in header and "trunk_qw" in header
    assert (plan_dir / "simulation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    reader = iio.get_reader(str(plan_dir / "walk.mp4"))
    assert reader.get_meta_data()["fps"] >= 30
    frames = [f.astype(float) for f in reader]
    assert len(frames) >= 60
    assert np.mean(np.abs(frames[-1] - frames[0])) > 2.0  # the scene moves
    assert np.mean(np.abs(frames[30] - frames[29])) > 0.05
    rep = runner.invoke(app, ["report", str(plan_dir), "--out", str(plan_dir)])
    assert rep.exit_code == 0, rep.output
    html = (plan_dir / "report.html").read_text()
    assert "<video" in html and "data:video/mp4;base64," in html
