"""``[com_surface]`` blends (``docs/method.md`` §10): bad input, kinks refused with a width that
plans, load errors whose remedies work as printed, the load bounds held at every sample, the
paper method on blends, and ż's largest step between samples before and after blending."""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import footplan
from footplan.cli.app import app
from footplan.errors import KinkedSurfaceError, ScenarioError, VerticalLoadError
from footplan.io.toml_writer import to_toml
from footplan.scenario.schema import DEFAULT_SCENARIO

from .scenarios import blended_scenario

G = 9.81


def walk(**surface):
    """Four steps on flat ground, the automatic surface with a 3 cm dip."""
    steps = [
        {"x": 0.6 * k, "z": 0.0, "apex_velocity": v} for k, v in enumerate([0.7, 0.8, 0.8, 0.5])
    ]
    steps[0]["y"] = -0.05
    return {
        "name": "walk",
        "steps": steps,
        "com_surface": {"auto": {"height": 1.0, "dip": 0.03}, **surface},
    }


def plan(data):
    return footplan.plan(footplan.scenario_from_dict(data))


# ---------------------------------------------------------------------------------------------
# bad input: one message naming the field, exit 2, nothing written


@pytest.mark.parametrize(
    ("surface", "field"),
    [
        ({"blend": -0.01}, "com_surface.blend"),
        ({"blend": float("nan")}, "com_surface.blend"),
        ({"blend": "wide"}, "com_surface.blend"),
        ({"blend": True}, "com_surface.blend"),
        ({"blend": [0.01, "x", 0.01, 0.01, 0.01]}, "com_surface.blend"),
        ({"blend": [0.01, 0.01]}, "com_surface.blend"),  # 5 interior points
        ({"blend": [0.01] * 6}, "com_surface.blend"),
        ({"min_load": -0.1}, "com_surface.min_load"),
        ({"min_load": 1.0}, "com_surface.min_load"),
        ({"min_load": "low"}, "com_surface.min_load"),
        ({"max_load": 1.0}, "com_surface.max_load"),
        ({"allow_impulses": True, "blend": 0.02}, "com_surface.allow_impulses"),
        ({"allow_impulses": True, "blend": "auto"}, "com_surface.allow_impulses"),
        ({"blend": 0.5}, "com_surface.blend"),  # overlapping blends
    ],
)
def test_bad_blend_settings_are_one_message_naming_the_field(surface, field, tmp_path):
    data = walk(**surface)
    with pytest.raises(ScenarioError) as info:
        footplan.scenario_from_dict(data)
    assert field in str(info.value)
    assert info.value.exit_code == 2
    if not any(isinstance(v, float) and math.isnan(v) for v in surface.values()):
        path = tmp_path / "bad.toml"
        path.write_text(to_toml(data, "bad"), encoding="utf-8")
        out = tmp_path / "out"
        result = CliRunner().invoke(app, ["plan", str(path), "--out", str(out)])
        assert result.exit_code == 2, result.output
        assert field in result.output and "Traceback" not in result.output
        assert not out.exists() or not any(out.iterdir())


def test_overlapping_blends_name_the_points():
    with pytest.raises(ScenarioError) as info:
        footplan.scenario_from_dict(walk(blend=[0.01, 0.5, 0.5, 0.01, 0.01]))
    assert "points 2 and 3" in str(info.value)


def test_allow_impulses_without_blend_keeps_the_kinks():
    result = plan(walk(allow_impulses=True))
    assert not result.surface.is_smooth and result.surface.blends == ()
    assert result.diagnostics.vertical_velocity_jumps
    assert result.diagnostics.blend_widths == (0.0,) * 5


# ---------------------------------------------------------------------------------------------
# kinks are refused, with a width that plans


@pytest.mark.parametrize("blend", [0, 0.0, [0.02, 0.0, 0.02, 0.02, 0.02]])
def test_kinks_are_refused_and_the_printed_width_plans(blend):
    data = walk(blend=blend)
    with pytest.raises(KinkedSurfaceError) as info:
        plan(data)
    err = info.value
    assert err.exit_code == 1 and err.suggested_width is not None
    corners = (1, 2, 3, 4, 5) if blend == 0 else (2,)
    assert err.corners == corners
    printed = re.search(r"com_surface\.blend = ([0-9.]+)", err.remedy or "")
    assert printed is not None
    data["com_surface"]["blend"] = float(printed.group(1))
    result = plan(data)  # exactly as printed
    assert result.surface.is_smooth
    assert result.diagnostics.min_load >= 0.2 - 1e-9


def test_the_default_refuses_kinks_but_plans_on_the_width_it_suggests():
    data = copy.deepcopy(DEFAULT_SCENARIO)
    data["com_surface"]["blend"] = 0
    with pytest.raises(KinkedSurfaceError) as info:
        plan(data)
    data["com_surface"]["blend"] = info.value.suggested_width
    assert plan(data).diagnostics.min_load >= 0.2 - 1e-9


# ---------------------------------------------------------------------------------------------
# load errors: where, the load, and remedies that work as printed


def _one_narrow_corner(corner, share):
    """The walk with its "auto" widths, but the blend at ``corner`` only ``share`` as wide."""
    widths = list(plan(walk()).diagnostics.blend_widths)
    widths[corner - 1] *= share
    return walk(blend=widths)


@pytest.mark.parametrize(("corner", "share"), [(2, 0.3), (4, 0.5), (3, 0.2)])
def test_a_narrow_blend_fails_with_a_width_that_works_as_printed(corner, share):
    data = _one_narrow_corner(corner, share)
    with pytest.raises(VerticalLoadError) as info:
        plan(data)
    err = info.value
    assert err.exit_code == 1 and err.corner == corner and err.required_width is not None
    msg = str(err)
    assert f"t = {err.time_s:.4f} s" in msg and f"step {err.step}" in msg
    assert f"{err.load:.3f} M·g" in msg and f"com_surface point {corner}" in msg
    printed = re.search(r"to at least ([0-9.]+) m", err.remedy or "")
    assert printed is not None
    data["com_surface"]["blend"][corner - 1] = float(printed.group(1))
    result = plan(data)
    assert result.diagnostics.min_load >= 0.2 - 1e-9
    assert result.diagnostics.max_load <= 2.0 + 1e-9
    # a little narrower than needed still fails (the remedy is the least width, not a guess)
    data["com_surface"]["blend"][corner - 1] = 0.9 * err.required_width
    with pytest.raises(VerticalLoadError):
        plan(data)


def test_a_narrow_blend_in_single_support_fails_with_an_apex_speed_that_works_as_printed():
    """At an apex corner (concave, the CoM over one foot) the load is explicit in the apex
    speed: the printed bound on it plans, a little above does not."""
    data = _one_narrow_corner(2, 0.5)  # point 2: the apex of step 1
    with pytest.raises(VerticalLoadError) as info:
        plan(data)
    err = info.value
    assert err.max_apex_velocity is not None and err.step == 1
    printed = re.search(r"apex_velocity below ([0-9.]+) m/s", err.remedy or "")
    assert printed is not None
    data["steps"][err.step]["apex_velocity"] = float(printed.group(1))
    assert plan(data).diagnostics.min_load >= 0.2 - 1e-6
    data["steps"][err.step]["apex_velocity"] = 1.05 * err.max_apex_velocity
    with pytest.raises(VerticalLoadError):
        plan(data)


def test_a_line_too_steep_for_any_blend_says_so():
    """Where the lines alone give a load below min_load no blend can help: the message says
    which point and offers the other knobs."""
    data = walk(min_load=0.99)
    with pytest.raises(VerticalLoadError) as info:
        plan(data)
    msg = str(info.value)
    assert "no blend can mend that" in msg or "do not fit" in msg
    assert "com_surface.min_load" in msg


# ---------------------------------------------------------------------------------------------
# invariants on random blended surfaces


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 5000), dual=st.booleans(), rate=st.floats(200.0, 3000.0))
def test_the_load_stays_within_its_bounds_at_every_sample(seed, dual, rate):
    """(g + z̈)/g of the sampled trajectory, at any rate, never leaves [min_load, max_load]
    of an accepted plan; the plan's reported least load is the sampled least (to sampling)."""
    sc = blended_scenario(seed, steps=4, dual=dual)
    result = footplan.plan(sc)
    traj = result.sample(rate)
    load = 1.0 + traj.com_acceleration[:, 2] / sc.gravity
    assert load.min() >= sc.com_surface.min_load - 1e-9
    assert load.max() <= sc.com_surface.max_load + 1e-9
    assert result.diagnostics.min_load <= load.min() + 1e-9
    assert result.diagnostics.max_load >= load.max() - 1e-9


@pytest.mark.parametrize("seed", [3, 7])
def test_the_paper_method_converges_at_first_order_on_blends(seed):
    sc = blended_scenario(seed, steps=4)
    exact = footplan.plan(sc)
    assert exact.surface.blends
    eps = [1.6e-3, 8e-4, 4e-4, 2e-4]
    errors = []
    for e in eps:
        paper = footplan.plan(sc, method="paper", time_step=e)
        errors.append(
            max(
                abs(a.apex_time_s - b.apex_time_s)
                for a, b in zip(paper.steps, exact.steps, strict=True)
            )
        )
    slope = np.polyfit(np.log(eps), np.log(errors), 1)[0]
    assert 0.8 < slope < 1.25, (errors, slope)


# ---------------------------------------------------------------------------------------------
# what blending changes on the built-in default


def _largest_vz_step(result, rate=1000.0):
    traj = result.sample(rate)
    return float(np.max(np.abs(np.diff(traj.com_velocity[:, 2]))))


def test_the_default_has_no_vertical_velocity_jumps_and_presses_on_the_ground():
    kinked = copy.deepcopy(DEFAULT_SCENARIO)
    kinked["com_surface"]["allow_impulses"] = True
    before, after = plan(kinked), footplan.plan(footplan.default_scenario())
    jumps = [abs(j.jump_vz) for j in before.diagnostics.vertical_velocity_jumps]
    assert max(jumps) > 0.3  # the paper's model: jumps of ż, impulses
    assert after.diagnostics.vertical_velocity_jumps == ()
    # between 1 kHz samples ż now changes by what z̈ gives in a millisecond
    assert _largest_vz_step(before) > 0.3
    assert _largest_vz_step(after) < 0.02
    d = after.diagnostics
    assert 0.2 - 1e-9 <= d.min_load < 0.25 and d.max_load <= 2.0 + 1e-9
    assert d.min_load_step >= 0 and 0.0 <= d.min_load_time_s <= after.duration_s


def test_the_report_shows_the_least_load_and_the_blends():
    from footplan.viz.report import report_html

    result = footplan.plan(footplan.default_scenario())
    page = report_html(result, interactive=False)
    d = result.diagnostics
    assert "least vertical ground load" in page and f"{d.min_load:.3f} at t = " in page
    assert f"{sum(w > 0 for w in d.blend_widths)} of {len(d.blend_widths)}" in page
    kinked = copy.deepcopy(DEFAULT_SCENARIO)
    kinked["com_surface"]["allow_impulses"] = True
    page = report_html(plan(kinked), interactive=False)
    assert "impulses: not executable" in page and "kinks kept: allow_impulses" in page


def test_a_corner_that_widening_cannot_mend_is_one_load_error():
    """Steps 3.5 times the authors' at 0.6 m/s: the automatic widths are widened plan after
    plan, but near that corner the lines themselves ask for about the load (found by a sweep:
    it used to end in an AssertionError). One infeasibility, with the knobs that can help."""
    from footplan.scenario.generators import rough_blocks

    data = rough_blocks(8, 4)
    terrain = data["terrain"]
    terrain["base_height"] = 3.5 * terrain.get("base_height", 0.0)
    for block in terrain["blocks"]:
        block["top"] = 3.5 * block["top"]
    with pytest.raises(VerticalLoadError) as info:
        plan(data)
    msg = str(info.value)
    assert "did not bring it within bounds" in msg and info.value.exit_code == 1
    assert "apex velocities" in (info.value.remedy or "")
