"""The numpy collocation of dual support over a blend (footplan.dynamics.blend_pivot): the
fixed-point iteration that solves it where it contracts fast finds Newton's solution, rows it
gives up on are Newton's exactly, and no row depends on the batch it is solved in."""

from __future__ import annotations

import numpy as np
import pytest

import footplan
from footplan.dynamics import blend_pivot
from footplan.dynamics.blend_pivot import BlendJob
from footplan.errors import PendulumHeightError
from footplan.scenario.generators import rough_blocks

from .scenarios import dual_phase_caches


@pytest.fixture(scope="module")
def jobs() -> list[BlendJob]:
    """Dual phases entering the blends near their feet, at random times and speeds."""
    result = footplan.plan(footplan.scenario_from_dict(rough_blocks(10, 2012)))
    caches, _, v0 = dual_phase_caches(result)
    blends = result.surface.blends
    rng = np.random.default_rng(4)
    out = []
    for cache, v in zip(caches, v0.tolist(), strict=True):
        middle = 0.5 * (cache.trailing[0] + cache.leading[0])
        segment = min(blends, key=lambda s: abs(s.x_start - middle))
        for _ in range(3):
            out.append(
                BlendJob(
                    segment,
                    cache.trailing,
                    cache.leading,
                    cache.duration,
                    cache.gravity,
                    rng.uniform(0.0, 0.6) * cache.duration,
                    segment.x_start,
                    v * rng.uniform(0.9, 1.1),
                    cache.step,
                )
            )
    return out


def _intervals(jobs: list[BlendJob], length: float) -> np.ndarray:
    return np.array([min(j.time_start + length, j.duration) for j in jobs])


def _long(job: BlendJob) -> BlendJob:
    """``job`` over a whole phase of 2.5 s (λ T² ≈ 60: the iteration contracts slowly), from
    0.3 m/s on an almost flat blend (so that the pendulum height stays positive)."""
    segment = job.segment._replace(curvature=1e-8 * job.segment.curvature)
    return job._replace(segment=segment, duration=2.5, time_start=0.0, v_start=0.3)


def _by_newton(monkeypatch, jobs, t_end):
    """The reference: every row by Newton's method (the fixed-point iteration gives up)."""
    with monkeypatch.context() as patch:
        patch.setattr(
            blend_pivot, "_picard", lambda s: (s.start.copy(), np.zeros(len(s.t_s), dtype=bool))
        )
        return blend_pivot._collocate(jobs, t_end)


def test_the_fixed_point_is_newtons_solution(jobs, monkeypatch):
    t_end = _intervals(jobs, 0.045)  # (a blend's interval: ~0.045 s)
    _, converged = blend_pivot._picard(blend_pivot._system(jobs, t_end))
    assert converged.all()
    fast = blend_pivot._collocate(jobs, t_end)
    reference = _by_newton(monkeypatch, jobs, t_end)
    np.testing.assert_allclose(fast.sagittal[:, 0], reference.sagittal[:, 0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(fast.sagittal[:, 1], reference.sagittal[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.lam, reference.lam, rtol=1e-12)
    # (the sensitivity: one solve of the ill-conditioned collocation matrix, ~1e-11)
    np.testing.assert_allclose(fast.sensitivity, reference.sensitivity, rtol=1e-9, atol=1e-10)


def test_rows_that_contract_slowly_are_newtons_exactly(jobs, monkeypatch):
    """Over a long interval the iteration contracts too slowly and is given up: those rows
    are Newton's, to the bit, next to rows it solves."""
    slow = [_long(j) for j in jobs[4:8]]
    t_end = np.concatenate((_intervals(jobs[:4], 0.045), np.full(4, 2.5)))
    _, converged = blend_pivot._picard(blend_pivot._system(jobs[:4] + slow, t_end))
    assert converged.tolist() == [True] * 4 + [False] * 4
    mixed = blend_pivot._collocate(jobs[:4] + slow, t_end)
    reference = _by_newton(monkeypatch, slow, t_end[4:])
    for a, b in zip(mixed, reference, strict=True):
        np.testing.assert_array_equal(a[4:], b)


def test_no_row_depends_on_its_batch(jobs):
    t_end = _intervals(jobs, 0.045)
    jobs = [_long(j) if i % 5 == 0 else j for i, j in enumerate(jobs)]
    t_end[::5] = 2.5  # (some rows by Newton's method)
    batched = blend_pivot._collocate(jobs, t_end)
    for i, job in enumerate(jobs):
        alone = blend_pivot._collocate([job], t_end[i : i + 1])
        np.testing.assert_array_equal(alone.sagittal[0], batched.sagittal[i])
        np.testing.assert_array_equal(alone.lam[0], batched.lam[i])
        if i % 5:
            np.testing.assert_array_equal(alone.sensitivity[0], batched.sensitivity[i])
        else:  # (Newton's matrix is its last iterate's, and a row done early iterates on)
            np.testing.assert_allclose(
                alone.sensitivity[0], batched.sensitivity[i], rtol=1e-9, atol=1e-12
            )


def test_a_height_that_is_not_positive_is_still_reported(jobs):
    """A pivot far below the blend's tangent line: the fixed-point iteration gives the row up
    and Newton's method reports the height, as without it."""
    job = jobs[0]
    low = job.trailing[0], job.trailing[1], job.trailing[2] + 5.0
    bad = BlendJob(
        job.segment, low, job.leading, job.duration, job.gravity, 0.0, job.x_start, 1.0, 3
    )
    with pytest.raises(PendulumHeightError, match="transition 3 → 4"):
        blend_pivot._collocate([jobs[1], bad], np.array([0.045, 0.045]))


def test_a_map_without_its_jacobian_is_the_same_map():
    """``jacobian=False`` (the recorded map of the plan's dual phases) skips the blend pieces'
    sensitivities: the same end states, node states and pieces, bit for bit."""
    from footplan.dynamics.dual_phase_map import phase_map_numpy

    result = footplan.plan(footplan.scenario_from_dict(rough_blocks(12, 2012)))
    caches, x0, v0 = dual_phase_caches(result)
    full = phase_map_numpy(caches, x0, v0)
    lean = phase_map_numpy(caches, x0, v0, jacobian=False)
    np.testing.assert_array_equal(lean.x_end, full.x_end)
    np.testing.assert_array_equal(lean.v_end, full.v_end)
    np.testing.assert_array_equal(lean.node_states, full.node_states)
    assert np.isfinite(full.jacobian).all() and np.isnan(lean.jacobian).any()
    for a, b in zip(lean.pieces, full.pieces, strict=True):
        assert [p[:5] for p in a] == [p[:5] for p in b]
        for pa, pb in zip(a, b, strict=True):
            if pb.blend is not None:
                np.testing.assert_array_equal(pa.blend.sagittal_nodes, pb.blend.sagittal_nodes)
                np.testing.assert_array_equal(pa.blend.stacked, pb.blend.stacked)


def test_the_compiled_fixed_point_is_the_compiled_newton_solution(jobs):
    """The compiled collocation's fixed-point iteration (from its Runge–Kutta guess) and its
    Newton's method (the iteration given no updates) find the same solution; a long interval,
    where the iteration contracts too slowly, is Newton's to the bit."""
    pytest.importorskip("numba")
    from footplan.dynamics.dual_phase_map import BLEND_SETTINGS
    from footplan.kernels import blend_collocation as bc

    grid = blend_pivot.GRID
    m = grid.nodes.size
    newton_only = BLEND_SETTINGS.copy()
    newton_only[7] = 0  # (no fixed-point updates)

    def solve(job, t_end, settings):
        seg = job.segment
        geometry = np.array([seg.x_start, seg.x_end, seg.slope, seg.intercept, seg.curvature])
        feet = np.array([job.trailing[0], job.leading[0], job.trailing[2], job.leading[2]])
        xv, sens, lam = np.empty((2, m)), np.empty((4, m)), np.empty(m)
        code = bc.collocate(
            geometry, feet, job.gravity, job.duration, job.time_start, t_end, job.x_start,
            job.v_start, grid.nodes, grid.diff, grid.diff2, blend_pivot.PICARD, settings,
            xv, sens, lam, np.empty((m, m)), np.empty(m, dtype=np.int64),
        )  # fmt: skip
        assert code == bc.OK
        return xv, sens, lam

    for job, t_end in zip(jobs, _intervals(jobs, 0.045), strict=True):
        (xv, sens, lam), (xv_n, sens_n, lam_n) = (
            solve(job, t_end, s) for s in (BLEND_SETTINGS, newton_only)
        )
        np.testing.assert_allclose(xv[0], xv_n[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(xv[1], xv_n[1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(lam, lam_n, rtol=1e-12)
        np.testing.assert_allclose(sens, sens_n, rtol=1e-9, atol=1e-10)
    slow = _long(jobs[0])
    for a, b in zip(solve(slow, 2.5, BLEND_SETTINGS), solve(slow, 2.5, newton_only), strict=True):
        np.testing.assert_array_equal(a, b)


def test_intervals_are_lengthened_until_the_blend_is_left(jobs, monkeypatch):
    """With a first interval too short (a third of the way), each job's interval grows ×1.5
    until the CoM leaves the blend or the phase ends: its rows are the collocation on that
    interval, the same as solved alone."""
    monkeypatch.setattr(blend_pivot, "LOOKAHEAD", 0.3)
    solved = blend_pivot.solve_blends(jobs)
    for i, job in enumerate(jobs):
        t_end = solved.time_end[i]
        left = solved.sagittal[i, 0, -1] >= job.segment.x_end
        assert left or t_end == job.duration
        assert t_end > job.time_start + 0.3 * (job.segment.x_end - job.x_start) / job.v_start
        alone = blend_pivot._collocate([job], np.array([t_end]))
        np.testing.assert_array_equal(alone.sagittal[0], solved.sagittal[i])
        np.testing.assert_array_equal(alone.sensitivity[0], solved.sensitivity[i])


def test_a_rounds_crossings_join_in_order():
    """The crossings of a round's lines and blends go on as one batch, rows in order; the
    lateral values at the crossings only when both batches recorded them."""
    from footplan.dynamics.dual_phase_map import _Crossings

    rng = np.random.default_rng(7)

    def batch(rows: list[int], old: bool) -> _Crossings:
        n = len(rows)
        return _Crossings(
            np.array(rows, dtype=np.intp),
            *(rng.uniform(size=n) for _ in range(4)),
            rng.uniform(size=(n, 4)),
            rng.uniform(size=(n, 8)) if old else None,
        )

    a, b = batch([3, 0], True), batch([5], True)
    joined = _Crossings.join([a, b])
    for field, x, y in zip(joined, a, b, strict=True):
        np.testing.assert_array_equal(field, np.concatenate((x, y)))
    assert _Crossings.join([a, batch([1], False)]).old is None
