"""Queries of exact curves on a blended surface (``docs/method.md`` §3, §5, §10): a curve cut
to a sub-range (``ExactCurve.restricted``, the stance motions) is the same motion — speeds,
times, states and lateral transfers agree with the whole curve, whole line pieces are kept as
they are, joined halves are one curve — and ``motion_at`` is ``velocity_at`` and
``acceleration_at`` at once."""

from __future__ import annotations

import math

import numpy as np
import pytest

from footplan.dynamics.blend_profile import BlendDynamics, ProfileRequest, build_profiles
from footplan.dynamics.exact_curve import (
    _TRANSFER_MEMO,
    IDENTITY,
    BlendPiece,
    CurvePiece,
    ExactCurve,
    _blend_transfer,
    _check_moving,
    build_exact_curve,
    compose,
    join_exact_curves,
)
from footplan.dynamics.pendulum import check_blend_height
from footplan.dynamics.surface import Segment, blended_surface
from footplan.errors import InfeasiblePlanError, PendulumHeightError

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


def test_blend_checks_decide_as_the_least_over_ends_and_closest_point() -> None:
    """The sweep's blend checks (``check_blend_height``: H > 0, ``_check_moving``: u > 0 over
    the span) against their definition: the least over the span's ends and the point of it
    closest to the foot, ``min(max(x_f, x0), x1)``; feet inside, at and beyond the span."""
    rng = np.random.default_rng(5)
    decided = set()
    for _ in range(400):
        c = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 40.0))
        x0 = float(rng.uniform(-0.3, 0.3))
        x1 = x0 + float(rng.uniform(0.01, 0.2))
        foot = float(rng.choice([x0, x1, rng.uniform(x0 - 0.3, x1 + 0.3)]))
        segment = Segment(3, x0, x1, 0.1, 1.0 + float(rng.uniform(-1.1, 0.1)), c)
        h_f = segment.height(foot) - 0.0
        closest = min(max(foot, x0), x1)
        least = min(h_f - 0.5 * c * (x - foot) ** 2 for x in {x0, x1, closest})
        if least <= 0.0:
            with pytest.raises(PendulumHeightError):
                check_blend_height(segment, (x0, x1), foot, 0.0, step=0)
            decided.add("height")
            continue
        assert check_blend_height(segment, (x0, x1), foot, 0.0, step=0) == h_f
        forward = bool(rng.random() < 0.5)
        v = float(rng.uniform(0.01, 1.0))
        dyn = BlendDynamics(c, foot, h_f, 9.81, x0 if forward else x1, v * v)
        speeds = [dyn.scalar_affine(x)[0] * v * v + dyn.scalar_affine(x)[1] for x in (x0, x1)]
        if closest not in (x0, x1):
            speeds.append(dyn.scalar_affine(closest)[0] * v * v + dyn.scalar_affine(closest)[1])
        end = dyn.scalar_affine(x1 if forward else x0)
        if min(speeds) <= 0.0:
            with pytest.raises(InfeasiblePlanError):
                _check_moving(dyn, (x0, x1), 0, v, forward=forward)
            decided.add("stops")
        else:
            assert _check_moving(dyn, (x0, x1), 0, v, forward=forward) == end
            decided.add("moves")
    assert decided == {"height", "stops", "moves"}


def test_blend_transfers_from_a_profiles_start_are_the_general_ones(implementation: str) -> None:
    """Φ over a blend piece from its profile's start is read as Φ(x_b) alone: Φ there is the
    identity (its first node's, numpy and compiled), so Φ(x_b) Φ(x_a)⁻¹ is Φ(x_b) bit for bit;
    and Φ at a profile's end is its last node's, as the interpolation gives it."""
    curve = _curve(0.3, 0.55, -0.2, 1.1)
    blends = [p for p in curve.pieces if isinstance(p, BlendPiece)]
    assert blends
    for p in blends:
        prof = p.profile
        assert prof.transfer_at_x(prof.x_low) == IDENTITY
        for x_b in (prof.x_high, 0.5 * (prof.x_low + prof.x_high), prof.x_low):
            a11, a12, a21, a22 = prof.transfer_at_x(prof.x_low)
            det = a11 * a22 - a12 * a21
            inverse = (a22 / det, -a12 / det, -a21 / det, a11 / det)
            general = compose(prof.transfer_at_x(x_b), inverse)
            assert _blend_transfer(p, prof.x_low, x_b) == general
        end = prof._transfer_within(prof.x_high)
        assert prof.transfer_at_x(prof.x_high) == end


def test_swept_blends_are_their_own_profile_requests() -> None:
    """The sweep hands its blend drafts to ``build_profiles`` as the requests themselves: each
    blend piece's profile is the one a :class:`ProfileRequest` of its dynamics and range gets
    in the same batch (both sides of the anchor, the anchor inside a blend)."""
    curve = _curve(0.45, 0.6, -0.1, 1.0)
    blends = [p for p in curve.pieces if isinstance(p, BlendPiece)]
    assert len(blends) >= 4 and any(p.x_end <= 0.45 for p in blends)
    order = sorted(blends, key=lambda p: (p.x_start < 0.45, abs(p.x_start - 0.45)))
    requests = [ProfileRequest(p.dynamics, p.x_start, p.x_end) for p in order]
    for p, ref in zip(order, build_profiles(requests), strict=True):
        assert p.profile_offset == 0.0 and p.profile.dynamics == ref.dynamics
        for name in ("x", "speed", "lam", "time"):
            np.testing.assert_array_equal(getattr(p.profile, name), getattr(ref, name))
        assert (p.profile.x_low, p.profile.x_high, p.profile.duration_s) == (
            ref.x_low,
            ref.x_high,
            ref.duration_s,
        )
