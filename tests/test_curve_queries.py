"""Queries of exact curves on a blended surface (``docs/method.md`` §3, §5, §10): a curve cut
to a sub-range (``ExactCurve.restricted``, the stance motions) is the same motion — speeds,
times, states and lateral transfers agree with the whole curve, whole line pieces are kept as
they are, joined halves are one curve — and ``motion_at`` is ``velocity_at`` and
``acceleration_at`` at once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from footplan.dynamics.exact_curve import (
    _TRANSFER_MEMO,
    BlendPiece,
    CurvePiece,
    ExactCurve,
    build_exact_curve,
    join_exact_curves,
)
from footplan.dynamics.surface import blended_surface

POINTS = [(-0.2, 1.0), (0.15, 0.97), (0.45, 1.02), (0.8, 0.98), (1.1, 1.0)]
WIDTHS = [0.06, 0.08, 0.05]


def _curve(anchor: float, velocity: float, x_low: float, x_high: float) -> ExactCurve:
    surface = blended_surface(POINTS, WIDTHS)
    return build_exact_curve(
        surface,
        step=0,
        foot_x=anchor,
        foot_z=0.0,
        gravity=9.81,
        anchor_x=anchor,
        anchor_velocity=velocity,
        x_low=x_low,
        x_high=x_high,
    )


@pytest.mark.parametrize("cut", [(0.0, 0.9), (0.13, 0.44), (0.16, 0.17), (0.3, 0.3)])
def test_restricted_is_the_same_motion(cut: tuple[float, float]) -> None:
    whole = _curve(0.1, 0.55, -0.1, 1.0)
    part = whole.restricted(*cut)
    assert part.x_low == cut[0] and part.x_high == cut[1]
    assert any(isinstance(p, BlendPiece) for p in whole.pieces)
    for x in np.linspace(cut[0], cut[1], 9).tolist():
        assert math.isclose(part.velocity_at(x), whole.velocity_at(x), rel_tol=1e-14)
        assert math.isclose(part.time_at(x), whole.time_at(x), rel_tol=1e-13, abs_tol=1e-15)
        alpha, beta = part.affine_at(x)
        assert math.isclose(alpha * 0.55**2 + beta, whole.velocity_at(x) ** 2, rel_tol=1e-12)
    times = np.linspace(part.time_low, part.time_high, 11)
    for mine, ref in zip(part.state_at(times), whole.state_at(times), strict=True):
        np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=1e-13)
    if part.time_high > part.time_low:
        np.testing.assert_allclose(
            part.lateral_transfer(part.time_low, part.time_high),
            whole.lateral_transfer(part.time_low, part.time_high),
            rtol=1e-12,
            atol=1e-13,
        )
    for p in part.pieces:  # a line piece inside the cut is the whole curve's own
        if isinstance(p, CurvePiece) and cut[0] < p.x_start and p.x_end < cut[1]:
            assert any(p is q for q in whole.pieces)


def test_joined_halves_are_one_curve() -> None:
    left = _curve(0.5, 0.4, 0.0, 0.5).restricted(0.2, 0.5)
    right = _curve(0.5, 0.4, 0.5, 1.0).restricted(0.5, 0.9)
    joined = join_exact_curves(left, right)
    assert joined.pieces == left.pieces + right.pieces
    assert (joined.x_low, joined.x_high, joined.foot_x) == (0.2, 0.9, 0.5)
    assert math.isclose(joined.time_at(0.9), right.time_at(0.9), rel_tol=1e-15)


def test_motion_at_is_speed_and_acceleration() -> None:
    curve = _curve(0.1, 0.55, -0.1, 1.0)
    for x in np.linspace(-0.1, 1.0, 97).tolist():
        assert curve.motion_at(x) == (curve.velocity_at(x), curve.acceleration_at(x))


def test_remembered_blend_transfers_are_the_fresh_ones() -> None:
    """The blend pieces' transfers :meth:`ExactCurve.lateral_transfer` remembers give
    :meth:`ExactCurve.lateral_speed_peak` exactly what a fresh curve computes, for the same
    spans and for other ones (a span names its piece, so nothing is mixed up)."""
    spans = [(0.0, 0.9), (0.05, 0.6), (0.0, 0.3)]
    used = _curve(0.1, 0.55, -0.1, 1.0)
    t_end = used.time_high
    for lo, hi in spans:
        used.lateral_transfer(lo * t_end, hi * t_end)
    assert used._blend_transfers  # (the memo is in use)
    for lo, hi in [*spans, (0.2, 0.95)]:
        fresh = _curve(0.1, 0.55, -0.1, 1.0)
        t_a, t_b = lo * t_end, hi * t_end
        assert used.lateral_speed_peak(0.02, -0.1, t_a, t_b) == fresh.lateral_speed_peak(
            0.02, -0.1, t_a, t_b
        )
        assert used.lateral_transfer(t_a, t_b) == _curve(0.1, 0.55, -0.1, 1.0).lateral_transfer(
            t_a, t_b
        )


def test_remembered_blend_transfers_are_bounded() -> None:
    """A curve asked about ever new spans (kept across replans) remembers a bounded number,
    and still answers each exactly."""
    used = _curve(0.1, 0.55, -0.1, 1.0)
    t_end = used.time_high
    for i in range(3 * _TRANSFER_MEMO):
        t_b = t_end * (0.5 + 0.4 * i / (3 * _TRANSFER_MEMO))
        fresh = _curve(0.1, 0.55, -0.1, 1.0)
        assert used.lateral_transfer(0.0, t_b) == fresh.lateral_transfer(0.0, t_b)
    assert len(used._blend_transfers) <= _TRANSFER_MEMO
