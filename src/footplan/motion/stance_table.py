"""All exact single-support pieces of a plan in flat arrays, for vectorised evaluation.

Evaluating stance by stance costs a few dozen numpy calls per phase; a plan has tens of phases.
Here every piece of every single-support phase is one row — absolute start time, the foot, and
what its motion needs — so that any set of times is evaluated in a few array passes:

* a line (constant ω): the sagittal state (d₀ = x₀ − x_f, ẋ₀) and lateral state
  (e₀ = y₀ − y_f, ė₀) at the row's start and the cosh/sinh closed forms of ``docs/method.md``
  §3, d(τ) = d₀ cosh ωτ + (ḋ₀/ω) sinh ωτ, the same for e;
* a blend (``docs/method.md`` §10): the panels of its time profile that the row spans, each
  with its dynamics and the lateral transfer matrix Φ at its nodes; x(t) by Newton's method on
  the panel's t(x), ẋ² explicit, and (e, ė)(t) = Φ(x(t))·b with b = Φ(x_row start)⁻¹(e₀, ė₀).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.blend_profile import ORDER, panel_kinematics
from footplan.dynamics.exact_curve import BlendPiece, CurvePiece, ExactCurve, propagate
from footplan.dynamics.surface import ComSurface
from footplan.motion.schedule import Phase, SinglePhase

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BlendPanels:
    """The panels of the blend rows, in time order: ``start_time`` (P,) absolute, clipped to
    the row's start (so increasing); nodes ``x`` and absolute ``time`` (P, M+1); ``phi``
    (P, M+1, 4) the lateral transfer at the nodes; ``params`` (6, P) the dynamics; ``lateral``
    (P, 2) the row's b; the foot (x, y) of each."""

    start_time: FloatArray
    x: FloatArray
    time: FloatArray
    phi: FloatArray
    params: FloatArray
    lateral: FloatArray
    foot_x: FloatArray
    foot_y: FloatArray
    # for the vertical-load check: each panel's x range within its piece, the piece's surface
    # geometry (x_start, slope, intercept, curvature), the foot's z, and which piece it is
    x_range: FloatArray
    geometry: FloatArray
    foot_z: FloatArray
    piece: NDArray[np.intp]
    pieces: tuple[tuple[SinglePhase, ExactCurve, BlendPiece], ...]

    def evaluate(self, times: FloatArray, last: NDArray[np.intp]) -> tuple[FloatArray, ...]:
        """(x, ẋ, ẍ, y, ẏ, ÿ) at ``times``, which must lie in blend rows whose last panels are
        ``last`` (a time shared with the next row belongs to this one)."""
        p = np.clip(np.searchsorted(self.start_time, times, side="right") - 1, 0, last)
        x, v, a, lam, phi = panel_kinematics(
            self.x[p], self.time[p], self.params[:, p], times, phi=self.phi[p]
        )
        b0, b1 = self.lateral[p, 0], self.lateral[p, 1]
        e = phi[:, 0] * b0 + phi[:, 1] * b1
        ve = phi[:, 2] * b0 + phi[:, 3] * b1
        return x, v, a, self.foot_y[p] + e, ve, lam * e


@dataclass(frozen=True)
class StanceTable:
    """The line rows (cosh/sinh columns; ``omega`` NaN marks a blend row), the last row of
    each single-support phase (in order), the last panel of each blend row and the blend rows'
    panels."""

    start_time: FloatArray
    d0: FloatArray
    v0: FloatArray
    e0: FloatArray
    ve0: FloatArray
    omega: FloatArray
    foot_x: FloatArray
    foot_y: FloatArray
    phase_last_row: NDArray[np.intp]
    last_panel: NDArray[np.intp]
    blends: BlendPanels | None = None

    def evaluate(
        self, times: FloatArray, phase: NDArray[np.intp] | None = None
    ) -> tuple[FloatArray, ...]:
        """(x, ẋ, ẍ, y, ẏ, ÿ) at ``times``, which must lie in single-support phases; ``phase``
        (the ordinal of each time's single-support phase) settles a time shared by two phases
        (an instant switch), else the later one is used."""
        last = self.start_time.size - 1 if phase is None else self.phase_last_row[phase]
        i = np.clip(np.searchsorted(self.start_time, times, side="right") - 1, 0, last)
        w = self.omega[i]
        on_blend = np.isnan(w)
        w = np.where(on_blend, 1.0, w)
        tau = times - self.start_time[i]
        c, s = np.cosh(w * tau), np.sinh(w * tau)
        d = self.d0[i] * c + self.v0[i] / w * s
        v = self.d0[i] * w * s + self.v0[i] * c
        e = self.e0[i] * c + self.ve0[i] / w * s
        ve = self.e0[i] * w * s + self.ve0[i] * c
        out = [self.foot_x[i] + d, v, w * w * d, self.foot_y[i] + e, ve, w * w * e]
        if self.blends is not None and on_blend.any():
            found = self.blends.evaluate(times[on_blend], self.last_panel[i[on_blend]])
            for col, values in zip(out, found, strict=True):
                col[on_blend] = values
        return tuple(out)


def stance_table(phases: Sequence[Phase], surface: ComSurface) -> StanceTable | None:
    """The table of the single-support phases on ``surface``, or ``None`` unless all use
    exact curves."""
    rows: list[tuple[float, ...]] = []
    blend_pieces: list[tuple[SinglePhase, ExactCurve, BlendPiece]] = []
    panels: list[_Panel] = []
    phase_last: list[int] = []
    last_panel: list[int] = []
    for ph in phases:
        if not isinstance(ph, SinglePhase):
            continue
        stance = ph.stance
        if not isinstance(stance, ExactCurve):
            return None
        e, ve, tau0 = ph.lateral_start
        tau_end = ph.end_time_s - ph.apex_time_s
        for p in stance.pieces:
            if p.time_end <= tau0 and p is not stance.pieces[-1]:
                continue
            lo = max(p.time_start, tau0)
            hi = min(p.time_end, tau_end)
            if isinstance(p, CurvePiece):
                d, v = propagate(
                    p.omega, p.x_start - stance.foot_x, p.velocity_start, lo - p.time_start
                )
                rows.append((ph.apex_time_s + lo, d, v, e, ve, p.omega, stance.foot_x, ph.foot_y))
                last_panel.append(0)
                if hi > lo:
                    e, ve = propagate(p.omega, e, ve, hi - lo)
            else:
                nan = float("nan")
                rows.append((ph.apex_time_s + lo, nan, nan, nan, nan, nan, stance.foot_x, nan))
                window = (ph.apex_time_s + lo, ph.apex_time_s + hi)
                seg = surface.segment(p.segment)
                e, ve = _blend_rows(
                    panels,
                    p,
                    window,
                    shift=ph.apex_time_s,
                    lateral=(e, ve),
                    foot=(stance.foot_x, ph.foot_y, stance.foot_z),
                    extra=(
                        (seg.x_start, seg.slope, seg.intercept, seg.curvature),
                        len(blend_pieces),
                    ),
                )
                blend_pieces.append((ph, stance, p))
                last_panel.append(len(panels) - 1)
            if p.time_end >= tau_end:
                break
        phase_last.append(len(rows) - 1)
    if not rows:
        return None
    cols = [np.ascontiguousarray(c) for c in np.array(rows).T]
    return StanceTable(
        start_time=cols[0],
        d0=cols[1],
        v0=cols[2],
        e0=cols[3],
        ve0=cols[4],
        omega=cols[5],
        foot_x=cols[6],
        foot_y=cols[7],
        phase_last_row=np.array(phase_last, dtype=np.intp),
        last_panel=np.array(last_panel, dtype=np.intp),
        blends=_stack(panels, tuple(blend_pieces)) if panels else None,
    )


@dataclass(frozen=True)
class _Panel:
    start_time: float
    x: FloatArray
    time: FloatArray
    phi: FloatArray
    params: FloatArray
    lateral: tuple[float, float]
    foot: tuple[float, float, float]
    x_range: tuple[float, float]
    geometry: tuple[float, float, float, float]
    piece: int


def _blend_rows(
    panels: list[_Panel],
    p: BlendPiece,
    window: tuple[float, float],
    *,
    shift: float,
    lateral: tuple[float, float],
    foot: tuple[float, float, float],
    extra: tuple[tuple[float, float, float, float], int],
) -> tuple[float, float]:
    """Append the panels of blend piece ``p`` that the absolute time ``window`` spans (the
    curve's time + ``shift`` is absolute); return the lateral state at the window's end.
    ``foot`` is (x, y, z), ``extra`` the piece's surface geometry and its index."""
    t_lo, t_hi = window
    prof = p.profile
    times = prof.time + (shift + p.time_shift)
    x_lo, x_hi = p.x_at(t_lo - shift), p.x_at(t_hi - shift)
    a11, a12, a21, a22 = p.transfer_from_start(x_lo)
    det = a11 * a22 - a12 * a21
    e, ve = lateral
    b = ((a22 * e - a12 * ve) / det, (a11 * ve - a21 * e) / det)
    keep = np.flatnonzero((times[:, -1] > t_lo) & (times[:, 0] < t_hi))
    if not keep.size:  # an empty window: the panel holding its time
        keep = np.array([int(np.clip(np.searchsorted(times[:, 0], t_lo) - 1, 0, None))])
    phi = prof.transfer_nodes.reshape(-1, ORDER + 1, 4)
    params = prof.dynamics.row
    geometry, index = extra
    for i in keep.tolist():
        start = max(float(times[i, 0]), t_lo)
        panel = _Panel(
            start, prof.x[i], times[i], phi[i], params, b, foot, (x_lo, x_hi), geometry, index
        )
        panels.append(panel)
    f11, f12, f21, f22 = p.transfer_from_start(x_hi)
    return f11 * b[0] + f12 * b[1], f21 * b[0] + f22 * b[1]


def _stack(
    panels: Sequence[_Panel], pieces: tuple[tuple[SinglePhase, ExactCurve, BlendPiece], ...]
) -> BlendPanels:
    return BlendPanels(
        start_time=np.array([q.start_time for q in panels]),
        x=np.array([q.x for q in panels]),
        time=np.array([q.time for q in panels]),
        phi=np.array([q.phi for q in panels]),
        params=np.array([q.params for q in panels]).T.copy(),
        lateral=np.array([q.lateral for q in panels]),
        foot_x=np.array([q.foot[0] for q in panels]),
        foot_y=np.array([q.foot[1] for q in panels]),
        x_range=np.array([q.x_range for q in panels]),
        geometry=np.array([q.geometry for q in panels]).T.copy(),
        foot_z=np.array([q.foot[2] for q in panels]),
        piece=np.array([q.piece for q in panels], dtype=np.intp),
        pieces=pieces,
    )
