"""Blend time profiles built in one batch (``docs/method.md`` §10): the batch gives every
piece the profile it gets alone (its panels, split where 1/√u is steep, in x order), and the
times agree with an independent quadrature of dt/dx = 1/√u."""

from __future__ import annotations

import numpy as np
from scipy.integrate import quad

from footplan.dynamics.blend_profile import BlendDynamics, ProfileRequest, build_profiles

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
