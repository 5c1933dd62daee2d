"""The blend panels' lateral transfer by the compiled loop (kernels/panel_transfers.py) against
the numpy reference (blend_profile.panel_transfers), and the bound of a profile's memo."""

from __future__ import annotations

import math

import numpy as np
import pytest

import footplan
from footplan import kernels
from footplan.dynamics import blend_profile
from footplan.dynamics.blend_profile import (
    _WEIGHTS,
    TRANSFER_MEMO,
    _local_transfers,
    panel_transfers,
    prepare_transfers,
)
from footplan.dynamics.chebyshev import barycentric
from footplan.dynamics.exact_curve import BlendPiece, ExactCurve, build_exact_curve
from footplan.dynamics.surface import blended_surface
from footplan.scenario.generators import rough_blocks

pytest.importorskip("numba")


def _plan_panels(monkeypatch: pytest.MonkeyPatch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (x, √u, λ) node tables a smooth 20-step plan solves its transfers on."""
    seen: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def spy(x: np.ndarray, speed: np.ndarray, lam: np.ndarray) -> np.ndarray:
        seen.append((x.copy(), speed.copy(), lam.copy()))
        return panel_transfers(x, speed, lam)

    monkeypatch.setattr(blend_profile, "_local_transfers", spy)
    footplan.plan(footplan.scenario_from_dict(rough_blocks(20, 2012)))
    monkeypatch.undo()
    assert seen
    return tuple(np.concatenate(part) for part in zip(*seen, strict=True))  # type: ignore[return-value]


def test_compiled_panel_transfers_equal_numpy(monkeypatch):
    """Every panel of a smooth plan: Φ at every node from the compiled elimination is numpy's
    (LAPACK's) to rounding; both are the identity at the panel's start."""
    x, speed, lam = _plan_panels(monkeypatch)
    monkeypatch.setenv("FOOTPLAN_NUMBA", "1")
    fast = _local_transfers(x, speed, lam)
    slow = panel_transfers(x, speed, lam)
    assert fast.shape == slow.shape == (x.shape[0], x.shape[1], 2, 2)
    np.testing.assert_array_equal(fast[:, 0], slow[:, 0])
    np.testing.assert_allclose(fast, slow, rtol=1e-13, atol=1e-14)
    # a wrong system (a node's speed off by 1e-6) is seen
    bent = speed.copy()
    bent[:, 5] *= 1.0 + 1e-6
    assert np.max(np.abs(_local_transfers(x, bent, lam) - slow)) > 1e-9


def test_a_non_finite_transfer_defers_to_numpy(monkeypatch):
    x, speed, lam = _plan_panels(monkeypatch)
    monkeypatch.setenv("FOOTPLAN_NUMBA", "1")
    monkeypatch.setitem(kernels._LOADED, "panel_transfers", lambda *args: False)
    np.testing.assert_array_equal(_local_transfers(x, speed, lam), panel_transfers(x, speed, lam))


def test_plans_with_and_without_the_kernel_agree(monkeypatch):
    """The sampled motion of a smooth plan with the compiled transfers and with numpy's."""
    scenario = footplan.scenario_from_dict(rough_blocks(8, 7))
    monkeypatch.setenv("FOOTPLAN_NUMBA", "1")
    fast = footplan.plan(scenario).sample(1000.0)
    monkeypatch.setitem(kernels._LOADED, "panel_transfers", lambda *args: False)
    slow = footplan.plan(scenario).sample(1000.0)
    for a, b in ((fast.com_position, slow.com_position), (fast.com_velocity, slow.com_velocity)):
        np.testing.assert_array_equal(a[:, [0, 2]], b[:, [0, 2]])  # (x, z do not use Φ)
        np.testing.assert_allclose(a[:, 1], b[:, 1], rtol=1e-12, atol=1e-13)


def _blend_curve() -> ExactCurve:
    """A curve over one blend (0.08 m wide) of a three-point surface."""
    surface = blended_surface([(-0.2, 1.0), (0.15, 0.97), (0.45, 1.02)], [0.08])
    return build_exact_curve(
        surface,
        step=0,
        foot_x=0.1,
        foot_z=0.0,
        gravity=9.81,
        anchor_x=0.1,
        anchor_velocity=0.55,
        x_low=0.0,
        x_high=0.4,
    )


def test_a_profile_remembers_a_bounded_number_of_points():
    """transfer_at_x keeps at most TRANSFER_MEMO points, and its answers do not change."""
    curve = _blend_curve()
    prof = next(p.profile for p in curve.pieces if isinstance(p, BlendPiece))
    prepare_transfers([prof])
    xs = np.linspace(prof.x_low, prof.x_high, 3 * TRANSFER_MEMO).tolist()
    first = [prof.transfer_at_x(x) for x in xs]
    assert 0 < len(prof._memo) <= TRANSFER_MEMO
    assert [prof.transfer_at_x(x) for x in xs] == first
    assert first[0] == pytest.approx((1.0, 0.0, 0.0, 1.0))


def test_time_at_x_low_is_the_interpolants():
    """time_at_x at x_low (read from the node table) is the barycentric interpolant's value
    there, and the other points are unchanged by it."""
    curve = _blend_curve()
    for piece in curve.pieces:
        if not isinstance(piece, BlendPiece):
            continue
        prof = piece.profile
        quick = prof.time_at_x(prof.x_low)
        _, _, xs, ts = prof._rows
        assert quick == barycentric(xs[0], _WEIGHTS, prof.x_low, ts[0])
        inner = 0.5 * (prof.x_low + prof.x_high)
        assert math.isclose(prof.time_at_x(inner), float(prof.time_at(inner)[0]), rel_tol=1e-14)
