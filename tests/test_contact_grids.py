"""The contact checks' grids and the vertical-load extremes (``docs/method.md`` §6, §10): the
probe grid, evaluated once per plan for the friction screen and the check grid, agrees with the
path trajectory sampling takes; the least and largest loads found in one stacked refinement are
those of refining each on its own, and no dense sampling finds a lower or higher load."""

from __future__ import annotations

import numpy as np
import pytest

import footplan
from footplan.contact import vertical_load
from footplan.contact.check_grid import (
    PROBE_SINGLE,
    SINGLE_POINTS,
    check_kinematics,
    probe_grid,
)
from footplan.contact.cone_search import cone_rows, screen_rows
from footplan.dynamics.exact_curve import BlendPiece
from footplan.dynamics.pivot_bases import NODES
from footplan.motion.kinematics import kinematics_at, phase_kinematics
from footplan.motion.schedule import BlendPhase, DualPhase, SinglePhase
from footplan.motion.stance_table import _blend_windows, _phase_spans, kept_panels
from footplan.scenario.generators import rough_blocks

from .scenarios import blended_scenario


@pytest.fixture(scope="module")
def rough_motion():
    """rough_blocks(20, 2012) on its smooth ("auto" blended) surface with dual support."""
    return footplan.plan(footplan.scenario_from_dict(rough_blocks(20, 2012))).motion


def _motions(rough_motion):
    yield rough_motion
    yield footplan.plan(blended_scenario(5, steps=4, dual=True)).motion
    yield footplan.plan(blended_scenario(8, steps=4, dual=False)).motion
    yield footplan.plan(blended_scenario(8, steps=4), method="paper", time_step=1e-3).motion
    quintic = footplan.scenario_from_dict(
        dict(rough_blocks(6, 7), dual_support={"model": "quintic"})
    )
    yield footplan.plan(quintic).motion


def test_the_probe_grid_is_what_each_phase_evaluates(rough_motion):
    """Every probe point equals its own phase evaluated as sampling does (phase_kinematics), the
    single-support phases at PROBE_SINGLE evenly spaced times, the dual ones at their nodes."""
    for motion in _motions(rough_motion):
        probe = probe_grid(motion)
        kin = probe.kinematics
        for i, ph in enumerate(motion.phases):
            rows = np.flatnonzero(probe.phase == i)
            if isinstance(ph, SinglePhase):
                want = np.linspace(ph.start_time_s, ph.end_time_s, PROBE_SINGLE)
                np.testing.assert_allclose(kin.time_s[rows], want, rtol=1e-15, atol=1e-15)
                assert np.all(np.isnan(kin.load_ratio[rows]))
            elif isinstance(ph, DualPhase):
                assert rows.size == 21
                np.testing.assert_allclose(
                    kin.load_ratio[rows], ph.load_ratio(kin.time_s[rows]), atol=1e-15
                )
            else:
                assert rows.size == 0
                continue
            assert np.all(kin.stance_step[rows] == ph.step)
            assert np.all(kin.phase[rows] == ph.kind)
            ref = phase_kinematics(motion.surface, ph, kin.time_s[rows])
            for got, expected in zip(
                (kin.position, kin.velocity, kin.acceleration), ref, strict=True
            ):
                np.testing.assert_allclose(got[rows], expected, rtol=1e-12, atol=1e-11)


def _check_grid_reference(motion):
    """The check grid built phase by phase with phase_kinematics (singles first, then the dual
    phases, then the quintic blends, in time order; stable): times, stance steps,
    accelerations."""
    parts = []
    singles = [p for p in motion.phases if isinstance(p, SinglePhase)]
    duals = [p for p in motion.phases if isinstance(p, DualPhase)]
    blends = [p for p in motion.phases if isinstance(p, BlendPhase)]
    for ph in singles:
        parts.append((ph, np.linspace(ph.start_time_s, ph.end_time_s, SINGLE_POINTS)))
    for ph in duals:
        parts.append((ph, ph.start_time_s + NODES[::2] * ph.motion.duration))
    for ph in blends:
        parts.append((ph, np.linspace(ph.start_time_s, ph.end_time_s, 33)))
    t = np.concatenate([times for _, times in parts])
    steps = np.concatenate([np.full(times.size, ph.step) for ph, times in parts])
    acc = np.concatenate([phase_kinematics(motion.surface, ph, times)[2] for ph, times in parts])
    order = np.argsort(t, kind="stable")
    return t[order], steps[order], acc[order]


def test_the_check_grid_is_every_other_probe_point_in_time_order(rough_motion):
    """The check grid: 5 points per single-support phase, the 11 odd nodes of each dual phase
    (both ends), in time order, as phase-by-phase evaluation gives them; the screen's rows are
    the cone rows at the probe grid."""
    for motion in _motions(rough_motion):
        probe = probe_grid(motion)
        kin = check_kinematics(motion, probe)
        t, steps, acc = _check_grid_reference(motion)
        np.testing.assert_allclose(kin.time_s, t, rtol=1e-15, atol=1e-14)
        np.testing.assert_array_equal(kin.stance_step, steps)
        np.testing.assert_allclose(kin.acceleration, acc, rtol=1e-12, atol=1e-11)
        again = check_kinematics(motion)  # evaluating its own probe grid: the same
        np.testing.assert_array_equal(again.acceleration, kin.acceleration)
        screen = screen_rows(motion, probe)
        direct = cone_rows(
            motion,
            probe.kinematics.time_s,
            probe.kinematics.acceleration,
            probe.kinematics.load_ratio,
            phase=probe.phase,
            step=probe.kinematics.stance_step,
        )
        np.testing.assert_array_equal(screen.margin_n, direct.margin_n)


def _separate_extremes(load, points, values):
    """The reference: refine the least and (with −load) the largest on their own."""
    out = []
    for sign in (1.0, -1.0):

        def signed(at, sel, sign=sign):
            return sign * load(at, sel)[0]

        job = (lambda x, sel, signed=signed: (signed(x, sel),), points, (sign * values,))
        ((at, _),) = vertical_load._refine_rows([job])
        fresh = sign * load(at)[0]
        best = int(np.argmin(fresh))
        out.append((best, float(at[best]), float(sign * fresh[best])))
    return out


def test_stacked_load_extremes_equal_separate_refinements(rough_motion, monkeypatch):
    """_extremes_of (the least and largest load of both blend families refined in one stacked
    pass) picks the same rows, points and loads as refining each separately (the former code
    path), for the single- and the dual-support blend families; a family refined alone gives
    the same bit for bit; the ẋ² and F it carries along are the load function's at the
    winners, evaluated afresh (what it did before carrying them)."""
    calls = []
    real = vertical_load._extremes_of

    def both(families):
        assert len(families) == 2
        together = real(families)
        for family, found in zip(families, together, strict=True):
            load, points, first = family.load, family.points, family.first
            separate = _separate_extremes(load, points, first[0])
            calls.append(([(e.row, e.at, e.load) for e in found], separate))
            assert real([family]) == [found]
            for e in found:
                fresh = load(np.array([e.at]), np.array([e.row]))
                carried = (e.load, e.speed_sq, e.factor)
                for value, again in zip(carried, fresh, strict=True):
                    assert value == pytest.approx(float(again[0]), rel=1e-14, abs=0.0)
        return together

    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")  # the numpy reference (the kernel: test_kernels)
    monkeypatch.setattr(vertical_load, "_extremes_of", both)
    assert len(vertical_load._blend_extremes(rough_motion)) == 2
    assert len(calls) == 2
    for stacked, separate in calls:
        for (row, at, value), (row_ref, at_ref, value_ref) in zip(stacked, separate, strict=True):
            assert row == row_ref
            assert at == pytest.approx(at_ref, rel=1e-13, abs=1e-13)
            assert value == pytest.approx(value_ref, rel=1e-12)


def test_load_samples_equal_the_interpolated_load(rough_motion, monkeypatch):
    """The samples a blend family's refinement starts from (on a dual blend: the collocation
    solution's own node values, interpolated only where clipped to the piece) are the family's
    load function (interpolating the solution) at those points."""
    seen = []
    real = vertical_load._extremes_of

    def spy(families):
        seen.extend(families)
        return real(families)

    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")  # the numpy reference (the kernel: test_kernels)
    monkeypatch.setattr(vertical_load, "_extremes_of", spy)
    vertical_load._blend_extremes(rough_motion)
    assert len(seen) == 2
    for load, points, first, _ in seen:
        rows = np.repeat(np.arange(points.shape[0]), points.shape[1])
        for part, again in zip(first, load(points.ravel(), rows), strict=True):  # load, ẋ², F
            np.testing.assert_allclose(part, again.reshape(points.shape), rtol=1e-13, atol=0.0)


def test_no_dense_sample_beats_the_refined_load_extremes(rough_motion):
    """Sampling the whole plan at 20 kHz (phase by phase, as trajectory sampling does) finds no
    load below the reported least or above the reported largest (beyond 1e-9), and the refined
    ones are within 1e-4 of the sampled ones (the load jumps at a blend's edges, which the
    samples straddle)."""
    motion = rough_motion
    kin = check_kinematics(motion)
    summary = vertical_load.check_vertical_load(motion, kin, min_load=0.0, max_load=10.0)
    t = np.linspace(0.0, motion.duration_s, int(motion.duration_s * 20000))
    dense = kinematics_at(motion.surface, motion.phases, t)
    load = 1.0 + dense.acceleration[:, 2] / motion.gravity
    assert summary.min_load <= load.min() + 1e-9
    assert summary.max_load >= load.max() - 1e-9
    assert summary.min_load == pytest.approx(load.min(), abs=1e-4)
    assert summary.max_load == pytest.approx(load.max(), abs=1e-4)


def test_the_stance_tables_blend_windows_equal_the_scalar_queries(rough_motion):
    """The blend rows' window ends, found for all rows in one array pass, are what the
    pieces' scalar queries give (BlendPiece.x_at by Newton's method, transfer_from_start), and
    each row's b carries its start state: Φ(x_lo)·b = (e₀, ė₀) of the phase's own lateral
    evaluation."""
    for motion in _motions(rough_motion):
        table = motion.stance_table
        if table is None or table.blends is None:
            continue
        blends = table.blends
        for k, (ph, _, piece) in enumerate(blends.pieces):
            rows = np.flatnonzero(blends.piece == k)
            assert rows.size and np.all(np.diff(rows) == 1)
            i = rows[0]
            t_lo = blends.start_time[i]
            x_lo, x_hi = blends.x_range[i]
            assert x_lo == pytest.approx(piece.x_at(t_lo - ph.apex_time_s), rel=1e-14, abs=1e-14)
            phi = np.array(piece.transfer_from_start(x_lo))
            e, ve = phi.reshape(2, 2) @ blends.lateral[i]
            y, vy, _ = ph.lateral(np.array([t_lo]))
            assert e + blends.foot_y[i] == pytest.approx(y[0], abs=1e-12)
            assert ve == pytest.approx(vy[0], abs=1e-12)
            t_hi = min(piece.time_end, ph.end_time_s - ph.apex_time_s)  # the window's end
            assert x_hi == pytest.approx(piece.x_at(t_hi), rel=1e-14, abs=1e-14)


def test_the_blend_windows_transfers_are_the_profiles_own(implementation):
    """The windows' Φ at both ends is ``transfer_from_start``'s bit for bit: at a profile's
    x_low (where most windows start) the identity, read without the profile's node lists."""
    motion = footplan.plan(footplan.scenario_from_dict(rough_blocks(8, 5))).motion
    spans = [
        s
        for ph in motion.phases
        if isinstance(ph, SinglePhase)
        for s in _phase_spans(ph, ph.stance)
        if isinstance(s.piece, BlendPiece)
    ]
    windows = _blend_windows(spans, motion.surface)
    firsts = np.unique(windows.owner, return_index=True)[1]  # each row's first panel
    ends = windows.table.x_range[firsts]
    starts = 0
    for (lo, hi), (x_lo, x_hi), span in zip(windows.transfers, ends, spans, strict=True):
        piece = span.piece
        assert lo == piece.transfer_from_start(x_lo)
        assert hi == piece.transfer_from_start(x_hi)
        starts += x_lo == piece.profile.x_low
    assert starts >= 2


def test_a_blend_row_with_one_panel_keeps_it():
    """The stance table's shortcut (one panel per blend row: each row keeps its own) is what
    ``kept_panels`` finds, windows overlapping the panel or not; with two panels a row keeps
    the overlapping ones, or the one holding its start."""
    rng = np.random.default_rng(4)
    starts = np.sort(rng.uniform(0.0, 10.0, 12))
    times = starts[:, None] + np.linspace(0.0, 0.3, 17)
    owner = np.arange(12)
    for shift in (0.0, 0.1, -0.2, 0.25, 0.4):  # inside, across either end, before, after
        window = np.column_stack((starts + shift, starts + shift + 0.05))
        assert np.array_equal(kept_panels(owner, times, window), owner)
    two = np.repeat(np.arange(6), 2)  # panels 2r, 2r + 1 of row r: [0.25 p, 0.25 (p + 1)]
    joined = np.arange(12)[:, None] * 0.25 + np.linspace(0.0, 0.25, 17)
    window = np.array(
        [[0.1, 0.2], [0.8, 0.9], [1.2, 1.3], [1.55, 1.6], [2.25, 2.25], [2.75, 2.75]]
    )  # in the first, the second, across both, the first, empty at the boundary, at the end
    assert kept_panels(two, joined, window).tolist() == [0, 3, 4, 5, 6, 8, 10]
