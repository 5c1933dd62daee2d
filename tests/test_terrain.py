"""Terrain, footholds from the terrain, swing feet, leg lengths (issue: terrain & kinematics)."""

from __future__ import annotations

import copy
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import footplan
from footplan.errors import LegLengthError, ScenarioError, SwingError, TerrainClearanceError
from footplan.io.toml_writer import to_toml
from footplan.planning.footholds import FOOTHOLD_TOLERANCE_M
from footplan.scenario.generators import KINDS, generate, lateral_slope
from footplan.terrain import Block, HeightGrid, Ramp, terrain_of

EXAMPLES = Path(__file__).parent.parent / "examples"


def test_heights_blocks_ramps_slope_grid():
    t = terrain_of(
        base_height=-0.1,
        lateral_slope=0.15,
        blocks=(Block((0.0, 1.0), 0.2), Block((0.5, 0.7), 0.5, y=(-0.1, 0.1))),
        ramps=(Ramp((2.0, 3.0), (0.0, 0.4)),),
    )
    h = t.height([-1.0, 0.2, 0.6, 0.6, 2.5, 2.5], [0.0, 0.0, 0.0, 0.3, 0.0, -1.0])
    np.testing.assert_allclose(h, [-0.1, 0.2, 0.5, 0.2 + 0.045, 0.2, 0.2 - 0.15], atol=1e-15)
    g = HeightGrid(0.0, 0.0, 0.5, 0.5, ((0.0, 1.0), (2.0, 3.0)))
    tg = terrain_of(base_height=-5.0, grid=g)
    np.testing.assert_allclose(
        tg.height([0.0, 0.5, 0.25, 0.25], [0.0, 0.5, 0.25, 0.0]), [0.0, 3.0, 1.5, 1.0], atol=1e-15
    )


def _highest_by_brute_force(terrain, x, y):
    """Height and feature id of the highest block or base at each point, block by block."""
    h = np.full(x.size, terrain.base_height)
    fid = np.full(x.size, -1)
    for i, b in enumerate(terrain.features):
        inside = (x >= b.x[0]) & (x <= b.x[1]) & (y >= b.y[0]) & (y <= b.y[1])
        up = inside & (b.top > h)  # strictly higher: the first of equal blocks wins
        h, fid = np.where(up, b.top, h), np.where(up, i, fid)
    return h, fid


@pytest.mark.parametrize("seed", range(25))
def test_block_lookup_equals_testing_every_block(seed):
    """Rows of blocks are looked up as a step function of x; bounded blocks are tested directly.
    Random overlapping, touching, unbounded and equal-height blocks, points on every edge and one
    float either side of it."""
    rng = np.random.default_rng(seed)
    blocks = []
    for i in range(int(rng.integers(1, 14))):
        x0 = float(rng.choice([rng.uniform(-2, 2), -1.0, 0.0, 0.5]))
        x1 = x0 + float(rng.choice([rng.uniform(0.01, 1.5), 0.5]))
        x0 = -math.inf if rng.random() < 0.1 else x0
        y = (-math.inf, math.inf)
        if rng.random() < 0.3:
            y = (float(rng.uniform(-1, 0)), float(rng.uniform(0, 1)))
        top = float(rng.choice([rng.uniform(-0.5, 0.5), 0.1, 0.2]))
        blocks.append(Block((x0, x1), top, y, 0.3 if i % 3 else None))
    terrain = terrain_of(base_height=float(rng.uniform(-0.3, 0.1)), blocks=tuple(blocks))
    edges = np.array([e for b in blocks for e in b.x if math.isfinite(e)])
    near = (edges, np.nextafter(edges, 9.0), np.nextafter(edges, -9.0))
    x = np.concatenate([rng.uniform(-3, 3, 400), *near])
    y = rng.uniform(-1.2, 1.2, x.size)
    h_ref, fid_ref = _highest_by_brute_force(terrain, x, y)
    s = terrain.surface_at(x, y)
    h, fid = s.height, s.feature
    np.testing.assert_array_equal(h, h_ref)
    np.testing.assert_array_equal(fid, fid_ref)
    _, _, mus = terrain.contact(x, y)
    assert mus == [blocks[i].friction if i >= 0 else None for i in fid_ref.tolist()]


def test_block_lookup_of_nan_points_and_huge_coordinates():
    """NaN points lie in no block (every comparison fails), as block by block; knots of 1e17 m,
    where knot − 1 rounds to the knot, still split the cells right."""
    terrain = terrain_of(
        base_height=-0.1, blocks=(Block((0.0, math.inf), 0.2), Block((1e17, 2e17), 0.5))
    )
    x = np.array([np.nan, 0.5, 0.5, 2e17, 3e17, -1e17, 1e17])
    y = np.array([0.0, np.nan, 0.0, 0.0, 0.0, 0.0, 0.0])
    h_ref, fid_ref = _highest_by_brute_force(terrain, x, y)
    s = terrain.surface_at(x, y)
    h, fid = s.height, s.feature
    np.testing.assert_array_equal(h, h_ref)
    np.testing.assert_array_equal(fid, fid_ref)
    assert fid.tolist() == [-1, -1, 0, 1, 0, -1, 1]
    many = np.concatenate((np.linspace(-1.0, 3.0, 3000), [np.nan]))  # chunked: NaN sorts last
    ramps = tuple(Ramp((2.0 + 0.08 * i, 2.05 + 0.08 * i), (0.0, 0.3)) for i in range(12))
    wide = terrain_of(blocks=terrain.features, ramps=ramps)
    h_many = wide.height(many, np.zeros(many.size))
    for i in range(0, 3000, 7):
        assert h_many[i] == wide.height(many[i : i + 1], np.zeros(1))[0]


def test_normals_of_ramps_and_lateral_slopes():
    t = terrain_of(lateral_slope=0.15, ramps=(Ramp((0.0, 1.0), (0.0, 0.3)),))
    n = np.array(t.normal(0.5, 0.2))
    expected = np.array([-0.3, -0.15, 1.0]) / math.sqrt(0.09 + 0.0225 + 1.0)
    np.testing.assert_allclose(n, expected, atol=1e-15)
    flat_top = terrain_of(blocks=(Block((0.0, 1.0), 0.3),))
    assert flat_top.normal(0.5, 0.0) == pytest.approx((0.0, 0.0, 1.0))
    grid = terrain_of(grid=HeightGrid(0.0, 0.0, 1.0, 1.0, ((0.0, 0.0), (0.2, 0.2))))
    np.testing.assert_allclose(grid.normal(0.5, 0.5), np.array([-0.2, 0, 1]) / math.hypot(0.2, 1))


def test_footholds_take_terrain_height_normal_friction():
    data = {
        "steps": [
            {"x": 0.0, "y": -0.05, "apex_velocity": 0.5},
            {"x": 0.5, "apex_velocity": 0.5},
            {"x": 1.0, "apex_velocity": 0.5, "friction": 0.9},
        ],
        "terrain": {"ramps": [{"x": [0.25, 1.5], "z": [0.0, 0.125], "friction": 0.8}]},
    }
    result = footplan.plan(footplan.scenario_from_dict(data))
    zs = [s.foot_position_world[2] for s in result.steps]
    np.testing.assert_allclose(zs, [0.0, 0.025, 0.075], atol=1e-15)
    sc = result.scenario
    assert sc.friction_of(0) == 0.6 and sc.friction_of(1) == 0.8 and sc.friction_of(2) == 0.9
    np.testing.assert_allclose(sc.normal_of(1), np.array([-0.1, 0, 1]) / math.hypot(0.1, 1))
    assert sc.normal_of(0) == pytest.approx((0.0, 0.0, 1.0))


def test_lateral_slope_converges_and_feet_stand_on_terrain():
    sc = footplan.load_scenario(EXAMPLES / "slope_lateral_0p15.toml")
    result = footplan.plan(sc)
    assert result.diagnostics.foothold_iterations > 2  # y and z were solved together
    for s in result.steps:
        x, y, z = s.foot_position_world
        # to the fixed point's tolerance (blended phases are exact to ~1e-12 only)
        assert z == pytest.approx(float(sc.terrain.height(x, y)), abs=FOOTHOLD_TOLERANCE_M)
    assert max(abs(s.apex_com_velocity_y) for s in result.steps[1:]) < 1e-9
    # and the slope matters: without it the feet would be elsewhere
    flat = copy.deepcopy(lateral_slope(8, 2012))
    flat["terrain"]["lateral_slope"] = 0.0
    other = footplan.plan(footplan.scenario_from_dict(flat))
    assert (
        max(
            abs(a.foot_position_world[1] - b.foot_position_world[1])
            for a, b in zip(result.steps, other.steps, strict=True)
        )
        > 1e-4
    )


def test_swings_clear_terrain_and_start_end_at_rest():
    for name in ("rough_blocks_random.toml", "stairs_up_0p18.toml", "grid_measured.toml"):
        sc = footplan.load_scenario(EXAMPLES / name)
        result = footplan.plan(sc)
        assert len(result.swings) == len(result.steps)  # onto steps 1…N−1 and the closing one
        for w in result.swings:
            t = np.linspace(w.lift_off_time_s, w.touch_down_time_s, 2001)
            pos, vel, acc = w.state_at(t)
            np.testing.assert_allclose(pos[0], w.start_position_world, atol=1e-12)
            np.testing.assert_allclose(pos[-1], w.end_position_world, atol=1e-12)
            for i in (0, -1):
                assert np.max(np.abs(vel[i])) < 1e-9 and np.max(np.abs(acc[i])) < 1e-7
            p0, p1 = w.start_position_world, w.end_position_world
            d0 = np.hypot(pos[:, 0] - p0[0], pos[:, 1] - p0[1])
            d1 = np.hypot(pos[:, 0] - p1[0], pos[:, 1] - p1[1])
            free = (d0 > sc.swing.contact_radius) & (d1 > sc.swing.contact_radius)
            ground = sc.terrain.height(pos[free, 0], pos[free, 1])
            assert np.all(pos[free, 2] - ground >= sc.swing.clearance - 1e-4), (name, w.step)
            assert w.peak_speed <= sc.swing.max_speed
        traj = result.sample(500.0)
        # a foot in contact stands still on its foothold
        for side, p, v in (
            ("left", traj.left_foot_position, traj.left_foot_velocity),
            ("right", traj.right_foot_position, traj.right_foot_velocity),
        ):
            lengths = traj.leg_length_left if side == "left" else traj.leg_length_right
            contact = ~np.isnan(lengths)
            assert np.all(np.abs(v[contact]) == 0.0)
            assert not np.isnan(p).any()


def test_swing_too_fast_reports_shortfall_and_remedy_works():
    data = {
        "steps": [
            {"x": 0.0, "y": -0.05, "z": 0.0, "apex_velocity": 0.8},
            {"x": 0.6, "z": 0.0, "apex_velocity": 0.8},
            {"x": 1.2, "z": 0.0, "apex_velocity": 0.8},
        ],
        "terrain": {"blocks": [{"x": [0.5, 0.7], "top": 0.6, "y": [-1, 0]}]},
        "com_surface": {"points": [[-1, 1.0], [2, 1.0]]},
        "swing": {"max_speed": 5.6},
    }
    with pytest.raises(SwingError) as info:
        footplan.plan(footplan.scenario_from_dict(data))
    err = info.value
    assert err.step == 2 and err.shortfall_s > 0 and "too short" in str(err)
    need = float(re.search(r"max_speed ≥ ([0-9.]+)", err.remedy).group(1))
    data["swing"]["max_speed"] = need + 0.01
    result = footplan.plan(footplan.scenario_from_dict(data))
    assert result.swings[1].lift_height > 0.6  # it rose over the block


def test_leg_length_bounds():
    sc_data = tomllib.loads((EXAMPLES / "rough_blocks_random.toml").read_text())
    sc_data["legs"] = {"max_length": 1.2}
    with pytest.raises(LegLengthError) as info:
        footplan.plan(footplan.scenario_from_dict(sc_data))
    err = info.value
    assert err.length > 1.2 and err.bound == 1.2 and f"t = {err.time_s:.4f} s" in str(err)
    assert f"step {err.step}" in str(err)
    worst = float(re.search(r"max_length to ([0-9.]+)", err.remedy).group(1))
    sc_data["legs"]["max_length"] = worst + 1e-3
    result = footplan.plan(footplan.scenario_from_dict(sc_data))
    assert result.diagnostics.leg_length_range[1] <= worst + 1e-3
    sc_data["legs"] = {"min_length": 1.0, "hip_offset": [0.0, 0.0, -0.1]}
    with pytest.raises(LegLengthError, match=r"shorter than legs\.min_length"):
        footplan.plan(footplan.scenario_from_dict(sc_data))


def test_com_too_close_to_terrain():
    data = {
        "steps": [
            {"x": 0.0, "y": -0.05, "z": 0.0, "apex_velocity": 0.6},
            {"x": 0.6, "z": 0.0, "apex_velocity": 0.6},
        ],
        "terrain": {"blocks": [{"x": [0.25, 0.35], "top": 0.8, "y": [-1, 1]}]},
        "com_surface": {"points": [[-1, 1.0], [2, 1.0]]},
        "swing": {"max_speed": 50.0},
    }
    with pytest.raises(TerrainClearanceError, match="min_clearance"):
        footplan.plan(footplan.scenario_from_dict(data))


def test_grid_files(tmp_path):
    heights = np.array([[0.0, 0.0, 0.0], [0.1, 0.1, 0.1], [0.2, 0.2, 0.2]])
    np.savetxt(tmp_path / "h.csv", heights, delimiter=",")
    np.save(tmp_path / "h.npy", heights)
    for name in ("h.csv", "h.npy"):
        text = (
            "[[steps]]\nx = 0.0\ny = 0.0\napex_velocity = 0.5\n"
            "[[steps]]\nx = 0.5\napex_velocity = 0.5\n"
            f'[terrain.grid]\nx0 = -0.5\ny0 = -0.5\ndx = 0.5\ndy = 0.5\nfile = "{name}"\n'
        )
        (tmp_path / "s.toml").write_text(text)
        sc = footplan.load_scenario(tmp_path / "s.toml")
        assert sc.terrain.height(0.0, 0.0) == pytest.approx(0.1)
    (tmp_path / "bad.toml").write_text(text.replace(name, "missing.csv"))
    with pytest.raises(ScenarioError, match=r"terrain\.grid\.file"):
        footplan.load_scenario(tmp_path / "bad.toml")
    np.savetxt(tmp_path / "nan.csv", np.array([[0.0, np.nan], [1.0, 1.0]]), delimiter=",")
    (tmp_path / "nan.toml").write_text(text.replace(name, "nan.csv"))
    with pytest.raises(ScenarioError, match="finite"):
        footplan.load_scenario(tmp_path / "nan.toml")


def test_missing_z_without_terrain_is_an_input_error():
    with pytest.raises(ScenarioError, match="no \\[terrain\\]"):
        footplan.scenario_from_dict(
            {"steps": [{"x": 0, "y": 0, "apex_velocity": 1}, {"x": 1, "apex_velocity": 1}]}
        )


@pytest.mark.parametrize("kind", KINDS)
def test_generators_round_trip_and_plan(kind):
    data = generate(kind, 6, 11)
    assert tomllib.loads(to_toml(data)) == data
    footplan.plan(footplan.scenario_from_dict(data))
    assert generate(kind, 6, 11) == data  # reproducible from the seed


def test_rough_blocks_follow_the_authors_numbers():
    data = generate("rough", 40, 5)
    tops = [b["top"] for b in data["terrain"]["blocks"]]
    steps = np.abs(np.diff(tops))
    assert np.all((steps >= 0.1 - 1e-9) & (steps <= 0.3 + 1e-9))
    assert max(abs(t) for t in tops) <= 1.2
    xs = [s["x"] for s in data["steps"]]
    np.testing.assert_allclose(np.diff(xs), 0.6, atol=1e-9)
    v = [s["apex_velocity"] for s in data["steps"]]
    assert v[:-2] == [0.6] * 38 and v[-2:] == [0.3, 0.05]
    assert data["steps"][0]["x"] == -0.11 and data["steps"][0]["y"] == -0.04


def test_plan_directory_keeps_the_grid_file(tmp_path):
    """The copy of a scenario in a plan directory stays loadable (its grid file comes along)."""
    from footplan.io.export import write_plan

    src = EXAMPLES / "grid_measured.toml"
    result = footplan.plan(footplan.load_scenario(src))
    paths = write_plan(result, tmp_path, rate_hz=50.0, scenario_source=src)
    assert (tmp_path / "grid_measured_heights.csv").is_file()
    again = footplan.plan(footplan.load_scenario(paths["scenario"]))
    assert again.steps[-1].foot_position_world == result.steps[-1].foot_position_world


def _walk(steps: int = 5, **extra):
    data = {
        "steps": [
            {"x": 0.6 * k, "apex_velocity": 0.7} | ({"y": -0.07} if k == 0 else {})
            for k in range(steps)
        ],
        "com_surface": {"auto": {"height": 1.0, "dip": 0.0}},
        "terrain": {},
    }
    return data | extra


def test_swings_name_the_footholds_they_join():
    """Every swing lifts off a foothold of the plan (None: before the walk) and lands on one
    (None: the closing swing, beside the last foothold) — plan.json never names step N."""
    from footplan.io.plan_json import plan_to_dict

    for scenario in (footplan.default_scenario(), footplan.scenario_from_dict(_walk())):
        result = footplan.plan(scenario)
        n = len(result.steps)
        swings = plan_to_dict(result)["swings"]
        assert [w["to_step"] for w in swings] == [*range(1, n), None]
        assert [w["from_step"] for w in swings] == [None, *range(n - 2), n - 2]
        for w in result.swings:
            if w.to_step is not None:
                assert w.end_position_world == result.steps[w.to_step].foot_position_world
            if w.from_step is not None:
                assert w.start_position_world == result.steps[w.from_step].foot_position_world


def test_a_closing_swing_failure_names_the_last_step():
    """A block beside the last foothold makes only the closing swing too fast: the error names
    step N−1 (it used to name step N, which does not exist)."""
    block = {"x": [2.0, 2.5], "y": [0.12, 0.3], "top": 0.5}
    data = _walk(terrain={"blocks": [block]}, swing={"max_speed": 5.5})
    with pytest.raises(SwingError) as err:
        footplan.plan(footplan.scenario_from_dict(data))
    assert err.value.step == 4
    assert err.value.message.startswith("step 4: the closing swing of the left foot")
    data["terrain"] = {}
    assert all(w.peak_speed < 5.5 for w in footplan.plan(footplan.scenario_from_dict(data)).swings)


class Kerb:
    """A new kind of terrain feature, defined here and nowhere in footplan: a thin flat-topped
    wall across the walk (a kerb), with its own friction. Only the TerrainFeature Protocol."""

    def __init__(self, x0: float, width: float, top: float, friction: float, edges: bool = True):
        self.x0, self.width, self.top, self.friction = x0, width, top, friction
        self.edges = edges

    @property
    def x_range(self) -> tuple[float, float]:
        return self.x0, self.x0 + self.width

    @property
    def x_edges(self) -> tuple[float, ...]:
        return self.x_range if self.edges else ()  # edges=False: a feature that hides them

    @property
    def depends_on_y(self) -> bool:
        return False

    def surface(self, x, y):
        from footplan.terrain import FeatureSurface

        inside = (x >= self.x0) & (x <= self.x0 + self.width)
        return FeatureSurface(
            np.where(inside, self.top, -np.inf), np.zeros(x.size), np.zeros(x.size)
        )


class Tilt:
    """A second new kind: a patch whose height rises laterally (∂h/∂y = 0.2) over an x range."""

    friction = 0.45
    x_range = (1.0, 1.4)
    x_edges = (1.0, 1.4)
    depends_on_y = True

    def surface(self, x, y):
        from footplan.terrain import FeatureSurface

        inside = (x >= 1.0) & (x <= 1.4)
        return FeatureSurface(
            np.where(inside, 0.05 + 0.2 * y, -np.inf),
            np.zeros(x.size),
            np.where(inside, 0.2, 0.0),
        )


def _planned_on(features):
    from footplan.scenario.model import ComSurfaceSettings, Scenario, StepSpec
    from footplan.terrain import Terrain

    steps = [StepSpec(x=0.6 * k, apex_velocity=0.7, y=-0.07 if k == 0 else None) for k in range(5)]
    return footplan.plan(
        Scenario(
            steps=tuple(steps),
            terrain=Terrain(base_height=0.0, features=tuple(features)),
            com_surface=ComSurfaceSettings(auto=footplan.scenario.AutoSurface(height=1.0, dip=0.0)),
        )
    )


def test_a_new_feature_kind_is_honoured_by_contacts_and_swing_clearance():
    """A feature class written in this test file — no change to footplan — sets footholds'
    height, normal and friction where it is highest, and the swing clearance check sees it: a
    2 mm kerb between the check grid's points is cleared by swing.clearance, and is stepped
    over too low when the feature hides its edges (so the edges are what makes it work)."""
    kerb = Kerb(0.9, 0.002, 0.25, friction=0.9)
    result = _planned_on([kerb, Tilt()])
    foot = result.steps[2]  # x = 1.2 on the tilted patch, at its solved y
    y = foot.foot_position_world[1]
    assert foot.foot_position_world[2] == pytest.approx(0.05 + 0.2 * y, abs=1e-9)
    np.testing.assert_allclose(foot.normal, np.array([0.0, -0.2, 1.0]) / math.hypot(0.2, 1.0))
    assert foot.friction == 0.45
    h, n, mu = result.terrain.contact(np.array([0.901]), np.array([0.3]))
    assert (h[0], mu[0]) == (0.25, 0.9) and n[0].tolist() == [0.0, 0.0, 1.0]

    def lowest_over_kerb(plan):
        low = np.inf
        for w in plan.swings:
            t = np.linspace(w.lift_off_time_s, w.touch_down_time_s, 200_001)
            pos, _, _ = w.state_at(t)
            over = (pos[:, 0] >= kerb.x0) & (pos[:, 0] <= kerb.x0 + kerb.width)
            if over.any():
                low = min(low, float(pos[over, 2].min()))
        return low

    clearance = result.scenario.swing.clearance
    assert lowest_over_kerb(result) >= kerb.top + clearance - 1e-6
    hidden = _planned_on([Kerb(0.9, 0.002, 0.25, friction=0.9, edges=False), Tilt()])
    assert lowest_over_kerb(hidden) < kerb.top + clearance - 1e-3
