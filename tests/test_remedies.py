"""Remedies that work as printed (issue 16, item 6): every number a remedy suggests is parsed from
the message and applied exactly; the plan then gets past that check. Bounds are printed in the
safe direction (lower bounds up, upper bounds down), a value beyond the schema's limits is not
offered, and the paper method's node cap names a time step that fits. The remedies of
tests/test_infeasible.py (apex-velocity intervals, pendulum height, coverage) are not repeated.
"""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import footplan
from footplan.errors import (
    SCHEMA_LIMITS,
    DualSupportTooLongError,
    FootplanError,
    LateralPlacementError,
    LateralSpeedError,
    LegLengthError,
    SwingError,
    TransitionError,
    round_down,
    round_up,
)

NUMBER = r"(-?[0-9]+(?:\.[0-9]+)?(?:e-?[0-9]+)?)"


def walk(vs: list[float], *, step_m: float = 0.6, **extra: Any) -> dict[str, Any]:
    """A flat walk with apex speeds ``vs`` (dual support on, as by default)."""
    xs = [step_m * k for k in range(len(vs))]
    steps = [{"x": x, "z": 0.0, "apex_velocity": v} for x, v in zip(xs, vs, strict=True)]
    steps[0]["y"] = -0.05
    data: dict[str, Any] = {
        "steps": steps,
        "com_surface": {"points": [[-1.0, 1.0], [xs[-1] + 1.0, 1.0]]},
    }
    for key, value in extra.items():
        data[key] = value
    return data


WALKS = [
    walk([0.5, 0.8, 0.8, 0.6, 0.3]),
    walk([0.4, 0.7, 0.9, 0.5], step_m=0.5),
    walk([0.6, 1.0, 1.0, 0.7, 0.4], step_m=0.7),
    walk([0.45, 0.65, 0.55], step_m=0.55),
]


def plan(data: dict[str, Any]) -> footplan.Plan:
    return footplan.plan(footplan.scenario_from_dict(data))


def failure(data: dict[str, Any], kind: type[FootplanError]) -> FootplanError:
    with pytest.raises(kind) as info:
        plan(data)
    return info.value


def printed(err: FootplanError, pattern: str) -> float:
    m = re.search(pattern.replace("#", NUMBER), err.remedy or "")
    assert m, err.remedy
    return float(m.group(1))


def test_safe_rounding_helpers():
    assert round_up(0.2585, 3) == "0.259" and round_down(0.2585, 3) == "0.258"
    assert round_up(0.258, 3) == "0.258"  # a value that prints exactly stays
    assert round_up(1.17700001, 4) == "1.1771" and round_down(1.78729999, 4) == "1.7872"
    assert round_up(-1e-9, 4) == "0.0000" and round_down(-1e-9, 4) == "-0.0001"
    assert round_up(np.float64(0.2585), 3) == "0.259"  # numpy scalars too (their repr differs)


def test_schema_limits_are_the_schema_s():
    """SCHEMA_LIMITS (what remedies stay within) equals the bounds of the pydantic schema."""
    from footplan.scenario import schema

    models = {
        "friction": schema.ScenarioModel,
        "steps[]": schema.StepModel,
        "lateral": schema.LateralModel,
        "swing": schema.SwingModel,
        "legs": schema.LegsModel,
        "dual_support": schema.DualSupportModel,
        "com_surface": schema.ComSurfaceModel,
    }
    for path, limit in SCHEMA_LIMITS.items():
        section, _, name = path.rpartition(".")
        info = models[section or path].model_fields[name or path]
        found: dict[str, float] = {}
        for meta in info.metadata:
            for attr in ("gt", "ge", "lt", "le"):
                if getattr(meta, attr, None) is not None:
                    found[attr] = float(getattr(meta, attr))
        low = found.get("gt", found.get("ge"))
        high = found.get("lt", found.get("le"))
        assert (limit.low, limit.high) == (low, high), path
        assert limit.low_open == ("gt" in found) and limit.high_open == ("lt" in found), path


@pytest.mark.parametrize("data", WALKS)
def test_max_leg_length_as_printed_plans(data):
    data = copy.deepcopy(data) | {"legs": {"max_length": 0.9}}
    err = failure(data, LegLengthError)
    value = printed(err, r"set legs\.max_length to # m or more")
    assert value >= err.length
    data["legs"]["max_length"] = value
    plan(data)
    # and the surface change it offers is never the empty "0.0000 m"
    assert "by 0.0000 m" not in (err.remedy or "")


@pytest.mark.parametrize("data", WALKS)
def test_min_leg_length_as_printed_plans(data):
    data = copy.deepcopy(data) | {"legs": {"min_length": 1.09}}
    err = failure(data, LegLengthError)
    data["legs"]["min_length"] = printed(err, r"set legs\.min_length to # m or less")
    plan(data)


def test_leg_surface_change_is_never_zero():
    """A max_length just under the longest leg: the surface change printed is at least the
    printed resolution, not 'by 0.0000 m'."""
    data = copy.deepcopy(WALKS[0])
    longest = plan(data).diagnostics.leg_length_range[1]
    data["legs"] = {"max_length": longest - 1e-6}
    err = failure(data, LegLengthError)
    assert printed(err, r"by more than # m") >= 1e-4


@pytest.mark.parametrize("data", WALKS)
def test_lateral_speed_as_printed_plans(data):
    data = copy.deepcopy(data) | {"lateral": {"max_com_speed_y": 0.05}}
    err = failure(data, LateralSpeedError)
    data["lateral"]["max_com_speed_y"] = printed(err, r"max_com_speed_y to at least #")
    plan(data)


@pytest.mark.parametrize("data", WALKS)
def test_step_width_as_printed_plans(data):
    data = copy.deepcopy(data) | {"lateral": {"max_step_width": 0.05}}
    err = failure(data, LateralPlacementError)
    data["lateral"]["max_step_width"] = printed(err, r"set lateral\.max_step_width to # m")
    plan(data)


def test_step_width_beyond_the_schema_is_not_offered():
    """A sideways launch that needs a step wider than the schema's 5 m: the width is not
    offered (it would be a validation error), the limit is named, and the fixed y it offers
    instead is inside the step-width bounds as printed."""
    data = walk([0.5, 0.8, 0.8, 0.5], lateral={"com_vy": 8.0, "max_com_speed_y": 1e4})
    err = failure(data, LateralPlacementError)
    assert isinstance(err, LateralPlacementError)
    remedy = err.remedy or ""
    assert "set lateral.max_step_width" not in remedy, remedy
    assert "the scenario schema allows at most 5" in remedy
    y = printed(err, r"fix steps\[[0-9]+\]\.y = #")
    assert y in err.allowed_y
    data["steps"][err.step]["y"] = y
    try:
        plan(data)
    except LateralPlacementError as again:  # a later step may fail, never this one
        assert again.step != err.step


@pytest.mark.parametrize("data", WALKS[:2])
def test_swing_speed_as_printed_plans(data):
    data = copy.deepcopy(data) | {"swing": {"max_speed": 0.5}}
    err = failure(data, SwingError)
    data["swing"]["max_speed"] = printed(err, r"swing\.max_speed ≥ # m/s")
    plan(data)


def test_swing_speed_beyond_the_schema_is_not_offered():
    """A swing that would need more than the schema's 50 m/s: the speed is not offered, the
    limit is named and the other knobs are."""
    data = walk([0.5, 0.8, 0.8, 0.5], dual_support={"duration_s": 0.62})  # short swings
    err = failure(data, SwingError)
    remedy = err.remedy or ""
    assert "allow swing.max_speed" not in remedy, remedy
    assert "the scenario schema allows at most 50" in remedy
    assert "swing.clearance" in remedy and "apex velocities" in remedy


def test_dual_phase_length_as_printed_plans():
    data = walk([0.5, 0.8, 0.8, 0.5], dual_support={"duration_s": 2.0})
    err = failure(data, DualSupportTooLongError)
    longest = printed(err, r"duration_s\) to at most # s")
    assert 0.0 < longest <= err.longest_duration_s
    data["dual_support"]["duration_s"] = longest
    try:
        plan(data)
    except FootplanError as again:  # a later check may fail (longer phases, shorter swings)
        assert not isinstance(again, DualSupportTooLongError) or again.step > err.step, again


@pytest.mark.parametrize(("vs", "k"), [([0.6, 0.6, 3.0, 0.6], 1), ([2.0, 0.2], 0)])
def test_apex_velocity_interval_ends_as_printed_plan(vs, k):
    """Both printed ends of the apex-velocity interval of the next step lie inside it (rounded
    inwards): applied exactly, the transition exists."""
    data = walk(vs, step_m=0.5, dual_support={"enabled": False}, swing={"max_speed": 50.0})
    err = failure(data, TransitionError)
    m = re.search(rf"steps\[{k + 1}\]\.apex_velocity in \({NUMBER}, {NUMBER}\)", err.remedy or "")
    assert m, err.remedy
    for end in (float(m.group(1)), float(m.group(2))):
        trial = copy.deepcopy(data)
        trial["steps"][k + 1]["apex_velocity"] = end
        try:
            plan(trial)
        except FootplanError as again:  # the transition exists; a later check may fail
            assert not isinstance(again, TransitionError) or again.step != k, (end, again)


def test_paper_node_cap_refuses_and_its_time_step_fits(monkeypatch):
    """Past the node cap (lowered here so that the test runs quickly) the paper method is
    refused before integrating (exit code 2), naming a time step that fits; that time step,
    applied as printed, plans; the default cap refuses ε = 1e-7 on the default scenario."""
    scenario = footplan.default_scenario()
    with pytest.raises(footplan.ScenarioError) as info:
        footplan.plan(scenario, method="paper", time_step=1e-7)
    assert info.value.exit_code == 2 and "time_step" in str(info.value)
    monkeypatch.setenv("FOOTPLAN_MAX_PAPER_NODES", "60000")
    with pytest.raises(footplan.ScenarioError) as info:
        footplan.plan(scenario, method="paper", time_step=1e-4)
    eps = printed(info.value, r"--time-step #\)")
    assert eps > 1e-4
    result = footplan.plan(scenario, method="paper", time_step=eps)
    assert result.diagnostics.time_step_s == eps
    monkeypatch.setenv("FOOTPLAN_MAX_PAPER_NODES", "lots")
    with pytest.raises(footplan.ScenarioError, match="FOOTPLAN_MAX_PAPER_NODES"):
        footplan.plan(scenario, method="paper", time_step=1e-4)


def test_paper_node_cap_on_the_command_line(tmp_path: Path):
    from footplan.cli.app import app

    result = CliRunner().invoke(
        app, ["plan", "--out", str(tmp_path / "o"), "--method", "paper", "--time-step", "1e-7"]
    )
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output and "--time-step" in result.output
    assert not (tmp_path / "o").exists()
