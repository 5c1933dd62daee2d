"""Blend time profiles built in one batch (``docs/method.md`` §10): the batch gives every
piece the profile it gets alone (its panels, split where 1/√u is steep, in x order), and the
times agree with an independent quadrature of dt/dx = 1/√u, the lateral transfers with an
integration of the lateral motion (DOP853 in x), narrow blends included."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from footplan.dynamics import blend_profile
from footplan.dynamics.blend_profile import (
    _WEIGHTS,
    BlendDynamics,
    ProfileRequest,
    build_profiles,
    dynamics_rows,
    prepare_transfers,
)
from footplan.dynamics.chebyshev import barycentric4

G = 9.81


def _requests() -> list[ProfileRequest]:
    """Blends of both curvature signs: short ones on one panel, and long ones where the CoM
    nearly stops over the foot (1/√u steep: split into several panels)."""
    out = []
    for c, x0, width, u_ref in [
        (0.5, 0.2, 0.06, 0.36),
        (-0.8, -0.25, 0.05, 0.49),
        (0.5, -0.3, 0.29, 0.95),
        (-0.5, -0.3, 0.3, 0.9),
        (2.0, 0.0, 0.5, 0.01),
        (-0.5, -0.2, 0.4, 0.45),
    ]:
        dyn = BlendDynamics(c, 0.0, 1.0 + 0.5 * c * x0 * x0, G, x0, u_ref)
        out.append(ProfileRequest(dyn, x0, x0 + width))
    return out


def test_batched_profiles_equal_single_ones() -> None:
    requests = _requests()
    batch = build_profiles(requests)
    assert max(p.x.shape[0] for p in batch) > 1  # (the sharp blends are split)
    for req, prof in zip(requests, batch, strict=True):
        (alone,) = build_profiles([req])
        for name in ("x", "speed", "lam"):
            np.testing.assert_array_equal(getattr(prof, name), getattr(alone, name))
        # (the time integral is one matrix product over the batch: rounding may differ)
        np.testing.assert_allclose(prof.time, alone.time, rtol=1e-14, atol=1e-18)
        np.testing.assert_array_equal(prof.starts, prof.x[:, 0])
        np.testing.assert_array_equal(prof.t_starts, prof.time[:, 0])
        for one in (prof, alone):  # (the ends read for the whole batch: the arrays' own)
            ends = (float(one.x[0, 0]), float(one.x[-1, -1]), float(one.time[-1, -1]))
            assert (one.x_low, one.x_high, one.duration_s) == ends


def test_profile_nodes_are_evaluated_alone() -> None:
    """The batch evaluates u and H at the nodes and the midpoints in one array: the nodes'
    x, √u and λ are those of the panel's own nodes evaluated by themselves, bit for bit."""
    nodes01 = blend_profile.chebyshev_grid(blend_profile.ORDER).nodes
    for req, prof in zip(_requests(), build_profiles(_requests()), strict=True):
        row = req.dynamics.row
        for lo, hi, x, speed, lam in zip(
            prof.x[:, 0], prof.x[:, -1], prof.x, prof.speed, prof.lam, strict=True
        ):
            np.testing.assert_array_equal(x, lo + (hi - lo) * nodes01)
            a, b, h = blend_profile.speed_and_height_terms(row, x)
            u = a * row[5] + b
            np.testing.assert_array_equal(speed, np.sqrt(u))
            np.testing.assert_array_equal(lam, (row[3] + row[0] * u) / h)


def test_one_panel_each_is_the_general_batch() -> None:
    """A batch whose profiles all have one panel (the shortcut: times without offsets) gives
    each the profile it gets in a batch with split profiles (the general path)."""
    pairs = list(zip(_requests(), build_profiles(_requests()), strict=True))
    single = [r for r, p in pairs if p.x.shape[0] == 1]
    split = [r for r, p in pairs if p.x.shape[0] > 1]
    assert single and split
    for prof, ref in zip(build_profiles(single), build_profiles(single + split), strict=False):
        for name in ("x", "speed", "lam", "time"):
            np.testing.assert_array_equal(getattr(prof, name), getattr(ref, name))
        assert (prof.x_low, prof.x_high, prof.duration_s) == (ref.x_low, ref.x_high, ref.duration_s)


def test_profile_times_match_quadrature() -> None:
    for req, prof in zip(_requests(), build_profiles(_requests()), strict=True):
        dyn = req.dynamics
        xs = np.linspace(req.x_low, req.x_high, 7)
        for x in xs[1:]:
            ref, _ = quad(
                lambda s, d=dyn: 1.0 / float(np.sqrt(d.speed_squared(s))),
                req.x_low,
                float(x),
                epsabs=0.0,
                epsrel=1e-13,
                limit=200,
            )
            assert abs(prof.time_at_x(float(x)) - ref) <= 1e-12 * ref
            assert abs(float(prof.time_at(x)[0]) - ref) <= 1e-12 * ref


def _lateral_reference(dyn: BlendDynamics, x0: float, x1: float) -> np.ndarray:
    """Φ from x0 to x1 by DOP853 in x on d/dx (e, ė) = (ė/v, λe/v)."""

    def rhs(x: float, y: np.ndarray) -> list[float]:
        v = float(np.sqrt(dyn.speed_squared(x)))
        return [y[1] / v, float(dyn.lam(x)) * y[0] / v]

    cols = [
        solve_ivp(rhs, (x0, x1), start, method="DOP853", rtol=1e-13, atol=1e-16).y[:, -1]
        for start in ([1.0, 0.0], [0.0, 1.0])
    ]
    return np.column_stack(cols)


def test_lateral_transfers_match_integration() -> None:
    # the requests above, and narrow sharp blends like a plan's (panels under a millimetre)
    requests = _requests()
    for c, width in [(-21.37, 0.0007174), (-21.37, 0.00245), (35.0, 0.0004)]:
        dyn = BlendDynamics(c, 0.0, 1.0 + 0.5 * c * 0.09, G, 0.3, 0.36)
        requests.append(ProfileRequest(dyn, 0.3, 0.3 + width))
    profiles = build_profiles(requests)
    prepare_transfers(profiles)
    for req, prof in zip(requests, profiles, strict=True):
        ref = _lateral_reference(req.dynamics, req.x_low, req.x_high)
        np.testing.assert_allclose(prof.transfer_nodes[-1, -1], ref, rtol=1e-12, atol=1e-12)
        mid = 0.5 * (req.x_low + req.x_high)
        ref_mid = _lateral_reference(req.dynamics, req.x_low, mid)
        np.testing.assert_allclose(prof.transfer(mid)[0], ref_mid, rtol=1e-12, atol=1e-12)


def test_scalar_transfers_at_nodes_are_the_interpolated_ones() -> None:
    """``transfer_at_x`` reads a panel's first and last node straight from the node table:
    the value the barycentric interpolation gives there (and the vectorised ``transfer``), on
    profiles of one and of several panels; ``dynamics_rows`` is ``np.array`` of the tuples."""
    requests = _requests()
    np.testing.assert_array_equal(
        dynamics_rows([r.dynamics for r in requests]),
        np.array([tuple(r.dynamics) for r in requests]),
    )
    for prof in build_profiles(requests):
        prepare_transfers([prof])
        nodes = prof.x.tolist()
        xs = [x for panel in nodes for x in (panel[0], panel[-1], 0.5 * (panel[0] + panel[-1]))]
        for x in xs:
            i = min(max(int(np.searchsorted(prof.starts, x, side="right")) - 1, 0), len(nodes) - 1)
            expected = barycentric4(nodes[i], _WEIGHTS, x, prof._transfer_rows[i])
            assert prof.transfer_at_x(x) == expected
            np.testing.assert_allclose(
                np.reshape(prof.transfer_at_x(x), (2, 2)),
                prof.transfer(x)[0],
                rtol=1e-14,
                atol=1e-15,
            )


def test_x_at_time_late_in_long_profiles(monkeypatch: pytest.MonkeyPatch) -> None:
    """Newton on t(x) stops at the rounding of t (``newton_floor``), not only of x: late in a
    long profile (t ~ 10 s) it converges in a few steps (the rounding of x alone kept it to
    the cap) and its x is still the root of the interpolant t(x) = t to the last bits
    (bisection on ``time_at``), vectorised and scalar alike."""
    dyn = BlendDynamics(1e-6, 0.0, 1e4, G, -0.1, 0.36)  # (nearly uniform: ẋ ≈ 0.6 m/s)
    (prof,) = build_profiles([ProfileRequest(dyn, -0.1, 9.5)])
    assert prof.duration_s > 10.0
    t = np.linspace(0.0, prof.duration_s, 37)[1:-1]
    steps = []
    interpolate = blend_profile._interpolate
    monkeypatch.setattr(
        blend_profile, "_interpolate", lambda *a: steps.append(1) or interpolate(*a)
    )
    x = prof.x_at_time(t)
    assert len(steps) < blend_profile.NEWTON_ITERATIONS
    for ti, xi in zip(t.tolist(), x.tolist(), strict=True):
        lo, hi = prof.x_low, prof.x_high
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            lo, hi = (mid, hi) if float(prof.time_at(mid)[0]) < ti else (lo, mid)
        assert abs(xi - lo) <= 1e-14 * (1.0 + abs(lo))
        assert abs(prof.x_at(ti) - xi) <= 1e-14 * (1.0 + abs(xi))
