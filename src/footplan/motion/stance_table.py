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

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.blend_profile import NEWTON_ITERATIONS as PANEL_NEWTON_ITERATIONS
from footplan.dynamics.blend_profile import ORDER, BlendProfile, dynamics_rows, panel_kinematics
from footplan.dynamics.chebyshev import chebyshev_grid
from footplan.dynamics.exact_curve import (
    IDENTITY,
    BlendPiece,
    CurvePiece,
    ExactCurve,
    Matrix2,
    propagate,
)
from footplan.dynamics.surface import ComSurface
from footplan.kernels import compiled
from footplan.motion.schedule import Phase, SinglePhase

FloatArray = NDArray[np.float64]
_PANEL_WEIGHTS = chebyshev_grid(ORDER).weights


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
        x, v, a, lam, phi = self._kinematics(p, times)
        b0, b1 = self.lateral[p, 0], self.lateral[p, 1]
        e = phi[:, 0] * b0 + phi[:, 1] * b1
        ve = phi[:, 2] * b0 + phi[:, 3] * b1
        return x, v, a, self.foot_y[p] + e, ve, lam * e

    def _kinematics(self, p: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, ...]:
        """:func:`~footplan.dynamics.blend_profile.panel_kinematics` at ``times`` on panels
        ``p``: by the compiled loop of :mod:`footplan.kernels.panel_kinematics` when numba is
        installed (equal to rounding), else — or where a result is not finite — numpy."""
        kernel = compiled("panel_kinematics")
        if kernel is not None:
            out = np.empty((times.size, 8))
            t = np.ascontiguousarray(times, dtype=float)
            args = (self.x, self.time, self.params, self.phi, p.astype(np.int64), t)
            if kernel(*args, _PANEL_WEIGHTS, PANEL_NEWTON_ITERATIONS, out):
                return out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4:]
        return panel_kinematics(self.x[p], self.time[p], self.params[:, p], times, phi=self.phi[p])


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
    exact curves. The blend rows' panels are found for all blend rows at once
    (:func:`_blend_windows`); only the lateral state runs row by row."""
    spans: list[list[_Span]] = []
    for ph in phases:
        if not isinstance(ph, SinglePhase):
            continue
        if not isinstance(ph.stance, ExactCurve):
            return None
        spans.append(_phase_spans(ph, ph.stance))
    blend_spans = [s for phase in spans for s in phase if isinstance(s.piece, BlendPiece)]
    windows = _blend_windows(blend_spans, surface) if blend_spans else None
    rows: list[tuple[float, ...]] = []
    lateral: list[tuple[float, float]] = []  # each blend row's b
    phase_last: list[int] = []
    last_panel: list[int] = []
    nan = float("nan")
    k = 0  # the blend rows so far
    for phase in spans:
        e, ve, _ = phase[0].phase.lateral_start
        for span in phase:
            ph, stance, p, lo, hi = span.phase, span.stance, span.piece, span.lo, span.hi
            if isinstance(p, CurvePiece):
                d, v = propagate(
                    p.omega, p.x_start - stance.foot_x, p.velocity_start, lo - p.time_start
                )
                rows.append((ph.apex_time_s + lo, d, v, e, ve, p.omega, stance.foot_x, ph.foot_y))
                last_panel.append(0)
                if hi > lo:
                    e, ve = propagate(p.omega, e, ve, hi - lo)
                continue
            assert windows is not None
            rows.append((ph.apex_time_s + lo, nan, nan, nan, nan, nan, stance.foot_x, nan))
            (a11, a12, a21, a22), (f11, f12, f21, f22) = windows.transfers[k]
            det = a11 * a22 - a12 * a21
            b = ((a22 * e - a12 * ve) / det, (a11 * ve - a21 * e) / det)
            lateral.append(b)
            e, ve = f11 * b[0] + f12 * b[1], f21 * b[0] + f22 * b[1]
            last_panel.append(windows.last_panel[k])
            k += 1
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
        blends=None if windows is None else windows.panels(lateral),
    )


class _Span(NamedTuple):
    """The part [lo, hi] (times relative to the apex) of one piece of a phase's stance curve
    that the phase spans (a named tuple: a plan has ~75, a frozen dataclass takes ~3× as long
    to build)."""

    phase: SinglePhase
    stance: ExactCurve
    piece: CurvePiece | BlendPiece
    lo: float
    hi: float


def _phase_spans(ph: SinglePhase, stance: ExactCurve) -> list[_Span]:
    """The pieces of ``stance`` that single-support phase ``ph`` spans, in time order (the
    last piece at least)."""
    _, _, tau0 = ph.lateral_start
    tau_end = ph.end_time_s - ph.apex_time_s
    spans = []
    for p in stance.pieces:
        if p.time_end <= tau0 and p is not stance.pieces[-1]:
            continue
        spans.append(_Span(ph, stance, p, max(p.time_start, tau0), min(p.time_end, tau_end)))
        if p.time_end >= tau_end:
            break
    return spans


@dataclass(frozen=True)
class _BlendWindows:
    """The blend rows' panels before the lateral pass: per row (in order) the lateral
    transfers Φ (row-major) from its profile's x_low to both ends of its window and the index
    of its last panel; ``table`` the panels with b still 0, ``owner`` each panel's row."""

    transfers: list[tuple[Matrix2, Matrix2]]
    last_panel: list[int]
    table: BlendPanels
    owner: NDArray[np.intp]

    def panels(self, lateral: list[tuple[float, float]]) -> BlendPanels:
        """The panels, each with its row's b = Φ(x_lo)⁻¹ (e₀, ė₀) from ``lateral``."""
        return replace(self.table, lateral=np.array(lateral)[self.owner])


def _blend_windows(spans: Sequence[_Span], surface: ComSurface) -> _BlendWindows:
    """The panels of the blend rows ``spans`` in a few array passes (``docs/method.md`` §10):
    a row keeps the panels of its profile whose times overlap its window [t_lo, t_hi]
    (absolute; the panel holding t_lo if none does). x at both ends of the window comes from
    ``BlendPiece.x_at`` at the curve's own time (the piece's end exactly when the window ends
    there, Newton's method only where a phase starts or ends inside the piece) and Φ there
    from ``transfer_from_start`` (remembered by the profile) — at the profile's x_low, where
    most windows start, the identity it is there (its first node's Φ, set so) without the
    profile's node lists. The rows' scalars are read in
    one pass into one array (a list and an array per quantity cost more than the sums)."""
    pieces: list[tuple[SinglePhase, ExactCurve, BlendPiece]] = []
    profiles: list[BlendProfile] = []
    transfers: list[tuple[Matrix2, Matrix2]] = []
    scalars: list[tuple[float, ...]] = []
    for sp in spans:
        ph, stance, p = sp.phase, sp.stance, sp.piece
        assert isinstance(p, BlendPiece)
        prof, seg, apex = p.profile, surface.segment(p.segment), ph.apex_time_s
        x_lo, x_hi = p.x_at(sp.lo), p.x_at(sp.hi)
        pieces.append((ph, stance, p))
        profiles.append(prof)
        start = IDENTITY if x_lo == prof.x_low else p.transfer_from_start(x_lo)
        transfers.append((start, p.transfer_from_start(x_hi)))
        scalars.append(
            (
                *(apex + sp.lo, apex + sp.hi, apex + p.time_shift, prof.x.shape[0]),
                *(stance.foot_x, ph.foot_y, stance.foot_z, x_lo, x_hi),
                *(seg.x_start, seg.slope, seg.intercept, seg.curvature),
            )
        )
    rows = len(pieces)
    # columns: window (0, 1), profile time shift (2), panel count (3), feet x, y, z (4–6),
    # x at the window's ends (7, 8), the surface piece's geometry (9–12)
    flat = np.fromiter(itertools.chain.from_iterable(scalars), dtype=float, count=13 * rows)
    cols = np.ascontiguousarray(flat.reshape(rows, 13).T)
    count = cols[3].astype(np.intp)
    owner = np.repeat(np.arange(rows), count)
    window = cols[0:2].T
    x_nodes = np.concatenate([prof.x for prof in profiles])
    profile_time = np.concatenate([prof.time for prof in profiles])
    phi = np.concatenate([prof.transfer_nodes for prof in profiles]).reshape(-1, ORDER + 1, 4)
    params = dynamics_rows([prof.dynamics for prof in profiles]).T  # (6, rows)
    times = profile_time + cols[2][owner][:, None]
    # one panel each (most plans): each row keeps its own, as kept_panels finds
    keep = owner if owner.size == rows else kept_panels(owner, times, window)
    mine = owner[keep]
    own = cols[:, mine]
    table = BlendPanels(
        start_time=np.maximum(times[keep, 0], own[0]),
        x=x_nodes[keep],
        time=times[keep],
        phi=phi[keep],
        params=params[:, mine],
        lateral=np.zeros((keep.size, 2)),
        foot_x=own[4],
        foot_y=own[5],
        x_range=own[7:9].T,
        geometry=own[9:13],
        foot_z=own[6],
        piece=mine,
        pieces=tuple(pieces),
    )
    last = (np.cumsum(np.bincount(mine, minlength=rows)) - 1).tolist()
    return _BlendWindows(transfers=transfers, last_panel=last, table=table, owner=mine)


def kept_panels(owner: NDArray[np.intp], times: FloatArray, window: FloatArray) -> NDArray[np.intp]:
    """The panels (rows of ``times``, absolute node times; ``owner`` each one's blend row,
    nondecreasing) that the blend rows keep: those whose times overlap the row's ``window``
    (rows × [t_lo, t_hi]), and the panel holding t_lo where none does — so a row with one
    panel keeps it."""
    rows = window.shape[0]
    overlap = (times[:, -1] > window[owner, 0]) & (times[:, 0] < window[owner, 1])
    kept = np.bincount(owner[overlap], minlength=rows)
    if np.any(kept == 0):  # an empty window: the panel holding its time
        count = np.bincount(owner, minlength=rows)
        first = np.cumsum(count) - count  # each row's first panel
        empty = np.flatnonzero(kept == 0)
        below = np.bincount(owner, weights=times[:, 0] < window[owner, 0], minlength=rows)
        overlap[first[empty] + np.maximum(below[empty].astype(np.intp) - 1, 0)] = True
    return np.flatnonzero(overlap)
