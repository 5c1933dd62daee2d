"""The "auto" blend widths (``footplan.planning.blends``, ``docs/method.md`` §10) and their lean
kinked curves (``footplan.planning.kinked_curves``): the curves, switches and speeds from plain
lists equal the exact curves' and switches' on the kinked surface bit for bit, on random
scenarios; the widths equal those of the full path they replaced (main 4514327) bit for bit."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import footplan
from footplan.dynamics.exact_curve import ExactCurve
from footplan.dynamics.surface import blended_surface, surface_points
from footplan.errors import FootplanError, InfeasiblePlanError, PendulumHeightError
from footplan.planning.blends import _dual_reach, _Reach, auto_widths
from footplan.planning.curves import instant_switches, phase_curves
from footplan.planning.footholds import initial_foot_y, resolve_footholds
from footplan.planning.kinked_curves import LineCurve, kinked_transitions
from footplan.scenario.generators import lateral_slope, rough_blocks, stairs
from tests.scenarios import random_scenario_dict

EXAMPLES = Path(__file__).parent.parent / "examples"


def _random_scenario(seed: int) -> footplan.Scenario:
    """Rough blocks or a random polyline (feet off its points, several corners a step, the
    ends maybe short of the feet), with random apex speeds and dual support: some of them
    with curves that stop or do not cross."""
    rng = np.random.default_rng(seed)
    data: dict[str, Any]
    if seed % 2:
        data = random_scenario_dict(rng, int(rng.integers(3, 9)), int(rng.integers(1, 4)))
        data["com_surface"] = {"points": data["com_surface"]["points"]}
        if seed % 3 == 0:  # the polyline short of the last foot: its end line extended
            data["com_surface"]["points"] = data["com_surface"]["points"][:-1]
    else:
        length, cruise = float(rng.uniform(0.35, 0.9)), float(rng.uniform(0.2, 1.4))
        data = rough_blocks(int(rng.integers(3, 12)), seed, step_length=length, cruise=cruise)
    for st in data["steps"][1:]:
        if rng.random() < 0.3:
            st["apex_velocity"] = float(rng.uniform(0.02, 2.0))
    data["dual_support"] = {
        "enabled": bool(rng.random() < 0.8),
        "fraction": float(rng.uniform(0.05, 0.4)),
        "model": "quintic" if rng.random() < 0.3 else "dynamic",
    }
    raw = footplan.scenario_from_dict(data)
    return resolve_footholds(raw, initial_foot_y(raw))


def _assert_curve_equal(lean: LineCurve, full: Any) -> None:
    assert isinstance(full, ExactCurve)
    assert len(lean.pieces) == len(full.pieces)
    for mine, theirs in zip(lean.pieces, full.pieces, strict=True):
        assert mine == (
            theirs.x_start,
            theirs.x_end,
            theirs.velocity_start,
            theirs.velocity_end,
            theirs.omega,
            theirs.orbital_energy,
        )
    xs = np.linspace(full.x_low - 0.01, full.x_high + 0.01, 23).tolist()
    xs += [p.x_start for p in full.pieces] + [p.x_end for p in full.pieces]
    for x in xs:
        assert lean.speed_squared(x) == full.velocity_at(x) ** 2
        assert lean.velocity_at(x) == full.velocity_at(x)
        if full.x_low <= x <= full.x_high:
            assert lean.time_at(x) == full.time_at(x)


def test_kinked_transitions_equal_the_exact_curves_and_switches() -> None:
    outcomes = []
    sides = dict.fromkeys((-1, 0, 1), 0)
    for seed in range(60):
        scenario = _random_scenario(seed)
        points = surface_points(scenario.com_surface, scenario.steps)
        kinked = blended_surface(points, [0.0] * (len(points) - 2))
        lean = kinked_transitions(points, scenario)
        try:
            pairs = phase_curves(kinked, scenario, method="exact", time_step_s=0.0)
            switches = instant_switches(kinked, scenario, pairs, time_step_s=0.0)
        except InfeasiblePlanError:
            assert lean is None, seed
            outcomes.append(False)
            continue
        assert lean is not None, seed
        outcomes.append(True)
        for k, (tr, pair, sw) in enumerate(zip(lean, pairs, switches, strict=True)):
            _assert_curve_equal(tr.forward, pair.forward)
            _assert_curve_equal(tr.backward, pair.backward)
            assert (tr.switch_x, tr.switch_velocity) == (sw.x, sw.velocity)
            assert tr.step_duration() == sw.step_duration_s
            low, high = tr.duration_bounds()
            assert low < sw.step_duration_s < high, (seed, k)
            # the bounds' reaches around the switch, and the side the rounds read from them:
            # the exact reach's (every side drawn)
            reach = _Reach(scenario, k, tr)
            exact = _dual_reach(scenario.dual_support_of(k), tr.switch_velocity, sw.step_duration_s)
            assert reach.low <= exact <= reach.high
            for x in np.linspace(pair.forward.foot_x, pair.backward.foot_x, 41).tolist():
                for width in (0.0, 0.03):
                    near = exact + 0.5 * width
                    want = -1 if x < sw.x - near else (1 if x > sw.x + near else 0)
                    assert _Reach(scenario, k, tr).side(x, sw.x, width) == want
                    sides[want] += 1
    assert 10 <= sum(outcomes) < len(outcomes)  # (both kinds drawn)
    assert min(sides.values()) > 100


def test_a_line_below_a_foot_gives_none_where_the_exact_curves_raise() -> None:
    steps = [{"x": float(x), "z": 0.0, "apex_velocity": 0.5} for x in (0, 1, 2)]
    points = [[0.0, 1.0], [0.5, 1.0], [0.6, 1.9], [2.0, 1.9]]  # (extended: −3.5 m at x = 0)
    scenario = footplan.scenario_from_dict(
        {"steps": [steps[0] | {"y": -0.05}, *steps[1:]], "com_surface": {"points": points}}
    )
    kinked = blended_surface(surface_points(scenario.com_surface, scenario.steps), [0.0] * 2)
    with pytest.raises(PendulumHeightError):
        phase_curves(kinked, scenario, method="exact", time_step_s=0.0)
    assert kinked_transitions(kinked.points, scenario) is None


def _pinned_scenarios() -> dict[str, footplan.Scenario]:
    out = {p.name: footplan.load_scenario(p) for p in sorted(EXAMPLES.glob("*.toml"))}
    out |= {p.name: footplan.load_scenario(p) for p in sorted(EXAMPLES.glob("*.yaml"))}
    for n, seed in ((20, 2012), (8, 2012), (12, 5), (30, 7), (6, 11)):
        out[f"rough_blocks({n}, {seed})"] = footplan.scenario_from_dict(rough_blocks(n, seed))
    out["stairs(8)"] = footplan.scenario_from_dict(stairs(8))
    out["stairs(8, up=False)"] = footplan.scenario_from_dict(stairs(8, up=False))
    out["lateral_slope(8)"] = footplan.scenario_from_dict(lateral_slope(8))
    duals = (("quintic", {"model": "quintic"}), ("0.1 s", {"duration_s": 0.1}))
    for name, dual in (*duals, ("off", {"enabled": False})):
        data = rough_blocks(8, 3) | {"dual_support": dual}
        out[f"rough_blocks(8, 3), dual {name}"] = footplan.scenario_from_dict(data)
    for k, v in ((3, 0.05), (2, 2.0)):  # (the second: curves that do not cross)
        data = rough_blocks(8, 2012)
        data["steps"][k]["apex_velocity"] = v
        out[f"rough_blocks(8, 2012), apex {k} at {v}"] = footplan.scenario_from_dict(data)
    return out


# sha256 (16 hex digits) of the widths' float.hex() joined by spaces (or the error's name), as
# main 4514327 computed them from its full kinked curves and switches
PINNED = {
    "flat_0p7.toml": "8e6e2e445130ab55",
    "flat_1p2.toml": "ad9ea942a733255c",
    "flat_1p6.toml": "3dc4d18ffa8d5987",
    "flat_walk.toml": "e3b0c44298fc1c14",
    "grid_measured.toml": "7f9db254df9ad065",
    "paper_kinked.toml": "2fa02885b2e570f7",
    "rough_blocks_random.toml": "2fa02885b2e570f7",
    "slope_lateral_0p15.toml": "faab7a7e8999efb8",
    "stairs_down_0p18.toml": "0281bf2778057692",
    "stairs_up_0p18.toml": "a30ce6422978c172",
    "rough_points.yaml": "4cbe8dd5558f2c55",
    "rough_blocks(20, 2012)": "45737942583ee21d",
    "rough_blocks(8, 2012)": "2fa02885b2e570f7",
    "rough_blocks(12, 5)": "89da9c090118e07c",
    "rough_blocks(30, 7)": "9167fad17132a87d",
    "rough_blocks(6, 11)": "c62a026270184b43",
    "stairs(8)": "a30ce6422978c172",
    "stairs(8, up=False)": "0281bf2778057692",
    "lateral_slope(8)": "faab7a7e8999efb8",
    "rough_blocks(8, 3), dual quintic": "34e8956d0e0cddff",
    "rough_blocks(8, 3), dual 0.1 s": "368ddf66e144c989",
    "rough_blocks(8, 3), dual off": "7752adc8b524ab29",
    "rough_blocks(8, 2012), apex 3 at 0.05": "77747fbc341351a1",
    "rough_blocks(8, 2012), apex 2 at 2.0": "277e9cb9179705ea",
}


def test_auto_widths_are_the_full_paths_bit_for_bit() -> None:
    scenarios = _pinned_scenarios()
    assert set(scenarios) == set(PINNED)
    for name, scenario in scenarios.items():
        resolved = resolve_footholds(scenario, initial_foot_y(scenario))
        try:
            text = " ".join(float(w).hex() for w in auto_widths(resolved))
        except FootplanError as err:
            text = type(err).__name__
        assert hashlib.sha256(text.encode()).hexdigest()[:16] == PINNED[name], name
