"""The "auto" blend widths' fast path (``footplan.planning.blends``, ``docs/method.md`` §10):
ẋ² along the kinked phase curves from plain piece lists equals the curves' own
``velocity_at`` squared, everywhere between the feet and at the piece boundaries."""

from __future__ import annotations

import numpy as np

import footplan
from footplan.dynamics.exact_curve import ExactCurve
from footplan.dynamics.surface import blended_surface, surface_points
from footplan.planning.blends import _speed_squared
from footplan.planning.curves import phase_curves
from footplan.planning.footholds import initial_foot_y, resolve_footholds
from footplan.scenario.generators import rough_blocks


def test_kinked_speed_lists_equal_velocity_at() -> None:
    raw = footplan.scenario_from_dict(rough_blocks(6, 11))
    scenario = resolve_footholds(raw, initial_foot_y(raw))
    points = surface_points(scenario.com_surface, scenario.steps)
    kinked = blended_surface(points, [0.0] * (len(points) - 2))
    pairs = phase_curves(kinked, scenario, method="exact", time_step_s=0.0)
    for pair in pairs:
        for curve in (pair.forward, pair.backward):
            assert isinstance(curve, ExactCurve)
            fast = _speed_squared(curve)
            xs = np.linspace(curve.x_low - 0.01, curve.x_high + 0.01, 41).tolist()
            xs += [p.x_start for p in curve.pieces] + [p.x_end for p in curve.pieces]
            for x in xs:
                assert fast(x) == curve.velocity_at(x) ** 2
