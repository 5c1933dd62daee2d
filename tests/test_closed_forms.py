"""The exact method against closed forms (``docs/method.md`` §3) and an independent ODE
reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

import footplan
from footplan.dynamics.exact_curve import build_exact_curve
from footplan.dynamics.surface import ComSurface

from .reference import integrate
from .scenarios import feasible_scenario

G = 9.81


def flat_lipm(xs, vs, height=1.0, y0=-0.06, com_vy=0.05):
    steps = [{"x": x, "z": 0.0, "apex_velocity": v} for x, v in zip(xs, vs, strict=True)]
    steps[0]["y"] = y0
    return footplan.scenario_from_dict(
        {
            "steps": steps,
            "com_surface": {"points": [[xs[0] - 1, height], [xs[-1] + 1, height]]},
            "lateral": {"com_vy": com_vy, "min_step_width": -1, "max_step_width": 2},
            "dual_support": {"enabled": False},
            "swing": {"max_speed": 50.0},
        }
    )


def test_flat_ground_equals_linear_inverted_pendulum():
    xs = [0.0, 0.55, 1.25, 1.8, 2.5]
    vs = [0.5, 0.7, 0.6, 0.8, 0.4]
    h = 0.95
    result = footplan.plan(flat_lipm(xs, vs, h))
    w = math.sqrt(G / h)
    t_apex, y_foot = 0.0, -0.06
    com_y, com_vy = 0.0, 0.05
    for k in range(len(xs) - 1):
        # switch: v_k² + ω²(x − x_k)² = v_{k+1}² + ω²(x − x_{k+1})²
        x_sw = (vs[k + 1] ** 2 - vs[k] ** 2 + w**2 * (xs[k + 1] ** 2 - xs[k] ** 2)) / (
            2 * w**2 * (xs[k + 1] - xs[k])
        )
        v_sw = math.sqrt(vs[k] ** 2 + w**2 * (x_sw - xs[k]) ** 2)
        t_out = math.asinh(w * (x_sw - xs[k]) / vs[k]) / w
        t_in = math.asinh(w * (xs[k + 1] - x_sw) / vs[k + 1]) / w
        tr = result.transitions[k]
        assert tr.switch_x == pytest.approx(x_sw, abs=1e-12)
        assert tr.switch_velocity == pytest.approx(v_sw, abs=1e-12)
        assert tr.switch_time_s == pytest.approx(t_apex + t_out, abs=1e-12)
        t_apex += t_out + t_in
        assert result.steps[k + 1].apex_time_s == pytest.approx(t_apex, abs=1e-12)
        # lateral: y − y_f = e0 cosh ωt + (ė0/ω) sinh ωt
        e0 = com_y - y_foot
        e_sw = e0 * math.cosh(w * t_out) + com_vy / w * math.sinh(w * t_out)
        ve_sw = e0 * w * math.sinh(w * t_out) + com_vy * math.cosh(w * t_out)
        y_sw = y_foot + e_sw
        # zero lateral speed at apex k+1: (y_sw − y1) ω sinh(ωT) + ẏ_sw cosh(ωT) = 0
        y_next = y_sw + ve_sw * math.cosh(w * t_in) / (w * math.sinh(w * t_in))
        assert result.steps[k + 1].foot_position_world[1] == pytest.approx(y_next, abs=1e-12)
        com_y = y_next + (y_sw - y_next) * math.cosh(w * t_in) + ve_sw / w * math.sinh(w * t_in)
        com_vy = 0.0
        assert result.steps[k + 1].apex_com_position[1] == pytest.approx(com_y, abs=1e-12)
        assert abs(result.steps[k + 1].apex_com_velocity_y) < 1e-12
        y_foot = y_next


@pytest.mark.parametrize("seed", range(12))
def test_exact_method_matches_ode_reference(seed):
    """Each half-step, integrated independently from the plan's own states and times, lands on
    the plan's next state to 1e-9 (m, m/s) — positions, speeds and times all checked."""
    sc = feasible_scenario(seed, steps=5, breakpoints=3)
    result = footplan.plan(sc)
    points = list(sc.com_surface.points)
    crossed = 0
    for k, tr in enumerate(result.transitions):
        a, b = result.steps[k], result.steps[k + 1]
        crossed += len(result.stances[k].pieces) - 1
        start = (
            a.apex_com_position[0],
            a.apex_velocity,
            a.apex_com_position[1],
            a.apex_com_velocity_y,
        )
        end = integrate(points, a.foot_position_world, start, tr.switch_time_s - a.apex_time_s)
        np.testing.assert_allclose(
            end,
            [tr.switch_x, tr.switch_velocity, tr.switch_com_position[1], tr.switch_com_velocity_y],
            atol=1e-9,
            rtol=0,
        )
        start = (
            tr.switch_x,
            tr.switch_velocity,
            tr.switch_com_position[1],
            tr.switch_com_velocity_y,
        )
        end = integrate(points, b.foot_position_world, start, b.apex_time_s - tr.switch_time_s)
        np.testing.assert_allclose(
            end,
            [b.apex_com_position[0], b.apex_velocity, b.apex_com_position[1], 0.0],
            atol=1e-9,
            rtol=0,
        )
    assert crossed >= 2 * len(result.transitions)  # breakpoints crossed mid-step


def test_single_segment_time_and_energy_closed_forms():
    surface = ComSurface.from_points([(-1.0, 0.9), (2.0, 1.2)])
    curve = build_exact_curve(
        surface,
        step=0,
        foot_x=0.0,
        foot_z=0.05,
        gravity=G,
        anchor_x=0.0,
        anchor_velocity=0.7,
        x_low=-0.4,
        x_high=0.6,
    )
    a = 0.1
    w = math.sqrt(G / (a * 0.0 + 1.0 - 0.05))
    for x in (-0.4, -0.1, 0.0, 0.3, 0.6):
        assert curve.velocity_at(x) == pytest.approx(math.sqrt(0.49 + w**2 * x**2), abs=1e-14)
        assert curve.time_at(x) == pytest.approx(math.asinh(w * x / 0.7) / w, abs=1e-14)
    t = np.linspace(curve.time_low, curve.time_high, 7)
    x, v, acc = curve.state_at(t)
    np.testing.assert_allclose(x, 0.7 / w * np.sinh(w * t), atol=1e-14)
    np.testing.assert_allclose(v, 0.7 * np.cosh(w * t), atol=1e-14)
    np.testing.assert_allclose(acc, w**2 * x, atol=1e-13)


@pytest.mark.parametrize("seed", range(4))
def test_orbital_energy_constant_on_every_piece(seed):
    sc = feasible_scenario(100 + seed, steps=4, breakpoints=2)
    result = footplan.plan(sc)
    traj = result.sample(2000.0)
    for k, stance in enumerate(result.stances):
        mask = traj.stance_step == k
        tau = traj.time_s[mask] - result.steps[k].apex_time_s
        w2 = stance.lam_at(tau)  # ω² on the lines of a kinked surface
        sigma = traj.com_velocity_x[mask] ** 2 - w2 * (traj.com_x[mask] - stance.foot_x) ** 2
        pieces = np.searchsorted([p.time_start for p in stance.pieces], tau, side="right")
        for p in np.unique(pieces):
            s = sigma[pieces == p]
            assert np.ptp(s) < 1e-10


def test_vertical_velocity_jumps_at_kinks():
    sc = feasible_scenario(7, steps=3, breakpoints=2)
    result = footplan.plan(sc)
    jumps = result.diagnostics.vertical_velocity_jumps
    assert len(jumps) == len(sc.com_surface.points) - 2
    surf = result.surface
    for j in jumps:
        traj_before = result.stances[j.step].state_at(
            np.array([j.time_s - result.steps[j.step].apex_time_s])
        )
        v = traj_before[1][0]
        expected = (surf.slope(j.x, side="right") - surf.slope(j.x, side="left")) * v
        assert j.jump_vz == pytest.approx(expected, abs=1e-12)
        assert traj_before[0][0] == pytest.approx(j.x, abs=1e-12)
