"""An independent reference: integrate the PIPM ODE with scipy (DOP853, tight tolerances),
restarting at every surface breakpoint. Shares no code with footplan's solvers."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def omega2(
    points: list[tuple[float, float]],
    x: float,
    foot_x: float,
    foot_z: float,
    g: float,
    direction: int,
) -> float:
    xs = np.array([p[0] for p in points])
    zs = np.array([p[1] for p in points])
    # segment the motion is about to use
    i = np.searchsorted(xs, x, side="right" if direction > 0 else "left") - 1
    i = int(np.clip(i, 0, len(xs) - 2))
    a = (zs[i + 1] - zs[i]) / (xs[i + 1] - xs[i])
    b = zs[i] - a * xs[i]
    return g / (a * foot_x + b - foot_z)


def integrate(points, foot, state0, duration, g=9.81, rtol=1e-13, atol=1e-14):
    """Integrate (x, ẋ, y, ẏ) over stance foot (x_f, y_f, z_f) for ``duration`` (may be < 0).

    Returns the final state. ω² is recomputed after every breakpoint crossing.
    """
    fx, fy, fz = foot
    bx = np.array([p[0] for p in points])
    direction = 1 if duration > 0 else -1
    s = np.array(state0, dtype=float)
    t, t_end = 0.0, float(duration)
    while direction * (t_end - t) > 1e-15:
        w2 = omega2(points, s[0], fx, fz, g, direction)

        def rhs(_t, u, w2=w2):
            return [u[1], w2 * (u[0] - fx), u[3], w2 * (u[2] - fy)]

        # stop at the next breakpoint in the direction of motion (in x)
        ahead = bx[bx > s[0] + 1e-13] if direction > 0 else bx[bx < s[0] - 1e-13]
        events = []
        if ahead.size:
            xb = ahead[0] if direction > 0 else ahead[-1]

            def hit(_t, u, xb=xb):
                return u[0] - xb

            hit.terminal = True
            events.append(hit)
        sol = solve_ivp(
            rhs, (t, t_end), s, method="DOP853", rtol=rtol, atol=atol, events=events or None
        )
        s = sol.y[:, -1]
        t = float(sol.t[-1])
        if sol.status == 1:  # event: nudge past the breakpoint
            s[0] = xb
    return s


def integrate_dual(points, q_trailing, q_leading, state0, duration, g=9.81, rtol=1e-13, atol=1e-14):
    """Integrate the moving-pivot pendulum (x, ẋ, y, ẏ) over a dual phase of ``duration``:
    q(s) = (1 − s) q_k + s q_{k+1}, s = 3u² − 2u³, λ = g / (a x_q + b − z_q) with (a, b) the
    segment under the CoM. Restarts at every breakpoint."""
    xs = np.array([p[0] for p in points])
    zs = np.array([p[1] for p in points])
    qt, ql = np.asarray(q_trailing, float), np.asarray(q_leading, float)
    s_state = np.array(state0, dtype=float)
    t = 0.0
    while duration - t > 1e-15:
        i = int(np.clip(np.searchsorted(xs, s_state[0], side="right") - 1, 0, len(xs) - 2))
        a = (zs[i + 1] - zs[i]) / (xs[i + 1] - xs[i])
        b = zs[i] - a * xs[i]

        def rhs(tt, u, a=a, b=b):
            w = tt / duration
            s = w * w * (3 - 2 * w)
            q = (1 - s) * qt + s * ql
            lam = g / (a * q[0] + b - q[2])
            return [u[1], lam * (u[0] - q[0]), u[3], lam * (u[2] - q[1])]

        events = None
        if i + 1 < len(xs) - 1:
            xb = xs[i + 1]

            def hit(_t, u, xb=xb):
                return u[0] - xb

            hit.terminal = True
            hit.direction = 1
            events = [hit]
        sol = solve_ivp(
            rhs, (t, duration), s_state, method="DOP853", rtol=rtol, atol=atol, events=events
        )
        s_state = sol.y[:, -1]
        t = float(sol.t[-1])
        if sol.status == 1:
            s_state[0] = xb + 1e-15
    return s_state


class SmoothSurface:
    """A polyline with parabolic blends at its interior corners, built here independently of
    footplan: h, h', h'' by piece, and the x of every piece boundary."""

    def __init__(self, points, widths):
        xs = np.array([p[0] for p in points], float)
        zs = np.array([p[1] for p in points], float)
        slopes = np.diff(zs) / np.diff(xs)
        self.pieces = []  # (x0, x1, z0, slope0, curvature)
        half = np.concatenate(([0.0], 0.5 * np.asarray(widths, float), [0.0]))
        for i in range(len(xs) - 1):
            a, b = xs[i] + half[i], xs[i + 1] - half[i + 1]
            if b > a:
                self.pieces.append((a, b, zs[i] + slopes[i] * (a - xs[i]), slopes[i], 0.0))
            if i + 1 < len(xs) - 1 and half[i + 1] > 0:
                a = xs[i + 1] - half[i + 1]
                c = (slopes[i + 1] - slopes[i]) / (2 * half[i + 1])
                self.pieces.append(
                    (a, xs[i + 1] + half[i + 1], zs[i] + slopes[i] * (a - xs[i]), slopes[i], c)
                )
        self.bounds = np.array([p[0] for p in self.pieces] + [self.pieces[-1][1]])

    def index(self, x, direction=1):
        side = "right" if direction > 0 else "left"
        i = int(np.searchsorted(self.bounds, x, side=side)) - 1
        return int(np.clip(i, 0, len(self.pieces) - 1))

    def h(self, x, i):
        a, _, z0, s0, c = self.pieces[i]
        d = x - a
        return z0 + s0 * d + 0.5 * c * d * d, s0 + c * d, c


def integrate_smooth(surface, foot, state0, duration, g=9.81, rtol=1e-13, atol=1e-14):
    """(x, ẋ, y, ẏ) after ``duration`` (may be < 0) over stance foot (x_f, y_f, z_f) on a
    SmoothSurface: ẍ = d (g + h''ẋ²)/(h − z_f − h'd), ÿ = (y − y_f)·(same λ). Restarts at
    every piece boundary (h'' jumps there)."""
    fx, fy, fz = foot
    direction = 1 if duration > 0 else -1
    s = np.array(state0, dtype=float)
    t, t_end = 0.0, float(duration)
    while direction * (t_end - t) > 1e-15:
        i = surface.index(s[0], direction * (1 if s[1] > 0 else -1))

        def rhs(_t, u, i=i):
            h, dh, c = surface.h(u[0], i)
            d = u[0] - fx
            lam = (g + c * u[1] * u[1]) / (h - fz - dh * d)
            return [u[1], lam * d, u[3], lam * (u[2] - fy)]

        lo, hi = surface.bounds[i], surface.bounds[i + 1]
        events = []
        for xb in (lo, hi):
            if lo < xb < hi or (xb == hi and i + 1 < len(surface.pieces)) or (xb == lo and i > 0):

                def hit(_t, u, xb=xb):
                    return u[0] - xb

                hit.terminal = True
                events.append(hit)
        sol = solve_ivp(
            rhs, (t, t_end), s, method="DOP853", rtol=rtol, atol=atol, events=events or None
        )
        s = sol.y[:, -1]
        t = float(sol.t[-1])
        if sol.status == 1:  # an event: step just across the boundary
            s[0] += 1e-15 * (1 if direction * s[1] > 0 else -1)
    return s


def integrate_dual_smooth(surface, q_trailing, q_leading, state0, duration, g=9.81):
    """(x, ẋ, y, ẏ) after a dual phase of ``duration`` on a SmoothSurface: the moving pivot
    q(s) = (1 − s) q_k + s q_{k+1}, s = 3u² − 2u³, and ẍ = λ (x − x_q), ÿ = λ (y − y_q) with
    λ = (g + h''ẋ²)/(h − z_q − h'(x − x_q)). Restarts at every piece boundary."""
    qt, ql = np.asarray(q_trailing, float), np.asarray(q_leading, float)
    s_state = np.array(state0, dtype=float)
    t = 0.0
    while duration - t > 1e-15:
        i = surface.index(s_state[0], 1)

        def rhs(tt, u, i=i):
            w = tt / duration
            s = w * w * (3 - 2 * w)
            q = (1 - s) * qt + s * ql
            h, dh, c = surface.h(u[0], i)
            lam = (g + c * u[1] * u[1]) / (h - q[2] - dh * (u[0] - q[0]))
            return [u[1], lam * (u[0] - q[0]), u[3], lam * (u[2] - q[1])]

        events = None
        if i + 1 < len(surface.pieces):
            xb = surface.bounds[i + 1]

            def hit(_t, u, xb=xb):
                return u[0] - xb

            hit.terminal = True
            hit.direction = 1
            events = [hit]
        sol = solve_ivp(
            rhs, (t, duration), s_state, method="DOP853", rtol=1e-13, atol=1e-14, events=events
        )
        s_state = sol.y[:, -1]
        t = float(sol.t[-1])
        if sol.status == 1:
            s_state[0] = xb + 1e-15
    return s_state
