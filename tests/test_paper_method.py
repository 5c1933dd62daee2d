"""The paper's constant-acceleration scheme (Eqs. 15–16) converges to the exact method."""

from __future__ import annotations

import math

import numpy as np
import pytest

import footplan
from footplan.dynamics.paper_curve import integrate_paper_curve
from footplan.dynamics.surface import ComSurface

from .scenarios import feasible_scenario


def _errors(sc, exact, eps):
    paper = footplan.plan(sc, method="paper", time_step=eps)
    return (
        max(
            abs(a.apex_time_s - b.apex_time_s)
            for a, b in zip(paper.steps, exact.steps, strict=True)
        ),
        max(
            abs(a.switch_x - b.switch_x)
            for a, b in zip(paper.transitions, exact.transitions, strict=True)
        ),
        max(
            abs(a.foot_position_world[1] - b.foot_position_world[1])
            for a, b in zip(paper.steps, exact.steps, strict=True)
        ),
    )


@pytest.mark.parametrize("seed", [3, 11])
def test_paper_method_is_first_order(seed):
    sc = feasible_scenario(seed, steps=4, breakpoints=2)
    exact = footplan.plan(sc)
    eps_list = [1.6e-3, 8e-4, 4e-4, 2e-4]
    errs = [_errors(sc, exact, e) for e in eps_list]
    time_err = [e[0] for e in errs]
    y_err = [e[2] for e in errs]
    orders = [math.log2(time_err[i] / time_err[i + 1]) for i in range(len(eps_list) - 1)]
    assert all(0.8 < p < 1.25 for p in orders), orders
    # observed order over the whole range (least squares on log-log)
    slope = np.polyfit(np.log(eps_list), np.log(y_err), 1)[0]
    assert 0.8 < slope < 1.25
    assert time_err[-1] < 2e-3


def test_paper_default_step_accuracy_on_default_scenario():
    sc = footplan.default_scenario()
    exact = footplan.plan(sc)
    t_err, x_err, y_err = _errors(sc, exact, 1e-4)
    assert t_err < 1e-3 and x_err < 1e-4 and y_err < 1e-4


def test_paper_lateral_rule_is_exact_for_its_own_scheme():
    """The scheme is linear in y, so the secant-free solve gives ẏ = 0 at each apex exactly."""
    sc = feasible_scenario(5, steps=5)
    result = footplan.plan(sc, method="paper", time_step=5e-4)
    assert max(abs(s.apex_com_velocity_y) for s in result.steps[1:]) < 1e-12


def test_paper_nodes_follow_equations_15_16():
    surface = ComSurface.from_points([(-1.0, 1.0), (0.3, 1.05), (2.0, 0.9)])
    eps = 1e-3
    c = integrate_paper_curve(
        surface,
        step=0,
        foot_x=0.0,
        foot_z=0.0,
        gravity=9.81,
        anchor_x=0.0,
        anchor_velocity=0.5,
        x_limit=0.6,
        time_step=eps,
    )
    dt = np.diff(c.times)
    np.testing.assert_allclose(dt, eps, rtol=1e-9)
    acc = c.interval_acceleration
    np.testing.assert_allclose(c.velocity[1:], c.velocity[:-1] + acc * eps, atol=1e-15)
    np.testing.assert_allclose(
        c.x[1:], c.x[:-1] + c.velocity[:-1] * eps + 0.5 * acc * eps**2, atol=1e-15
    )
    # ẍ = ω²(x − x_f) with ω² of the segment the node is on
    w2 = np.where(c.x[:-1] < 0.3, 9.81 / (1.0 + 0.05 / 1.3 * 1.0), 0.0)
    mask = c.x[:-1] < 0.3
    np.testing.assert_allclose(acc[mask], w2[mask] * c.x[:-1][mask], rtol=1e-12)
    back = integrate_paper_curve(
        surface,
        step=1,
        foot_x=0.6,
        foot_z=0.0,
        gravity=9.81,
        anchor_x=0.6,
        anchor_velocity=0.5,
        x_limit=0.0,
        time_step=eps,
    )
    assert back.times[-1] == 0.0 and back.times[0] < 0.0 and back.x[0] < 0.0


def test_sampled_paper_trajectory_is_continuous():
    sc = footplan.default_scenario()
    result = footplan.plan(sc, method="paper", time_step=1e-3)
    traj = result.sample(1000.0)
    assert np.max(np.abs(np.diff(traj.com_x))) < 1.5 * np.max(traj.com_velocity_x) * 1e-3
    assert np.max(np.abs(np.diff(traj.com_velocity_x))) < 0.02
