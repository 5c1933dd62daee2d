"""The numba kernels (the ``fast`` extra) compute what the numpy code computes: phase maps and
internal-force splits agree to rounding, missing bases are solved on demand, a non-finite
compiled result defers to numpy, and whole plans are the same either way."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import footplan
from footplan import kernels
from footplan.contact import forces as contact_forces
from footplan.contact import vertical_load
from footplan.dynamics import dual_phase_map as phase_map
from footplan.dynamics.pivot_bases import BasisBank, BasisCache, prepare_caches
from footplan.scenario.generators import rough_blocks

from .scenarios import blended_scenario, dual_phase_caches, feasible_scenario

pytestmark = pytest.mark.skipif(
    kernels.compiled("phase_map") is None, reason="numba is not installed (the fast extra)"
)


def _assert_same_map(a, b):
    np.testing.assert_allclose(a.x_end, b.x_end, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.v_end, b.v_end, rtol=0, atol=1e-12)
    # across a blend the Jacobian comes from one solve of the collocation matrix (condition
    # ~1e5·M⁴): LAPACK's and the loop's LU agree to ~1e-11 there
    np.testing.assert_allclose(a.jacobian, b.jacobian, rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(np.isnan(a.node_states), np.isnan(b.node_states))
    np.testing.assert_allclose(a.node_states, b.node_states, rtol=0, atol=1e-12)
    assert len(a.pieces) == len(b.pieces)
    for pa, pb in zip(a.pieces, b.pieces, strict=True):
        assert [p[2] for p in pa] == [p[2] for p in pb]  # the same segments
        for qa, qb in zip(pa, pb, strict=True):
            np.testing.assert_allclose(qa[:2], qb[:2], rtol=0, atol=1e-13)  # times
            np.testing.assert_allclose(qa[3], qb[3], rtol=0, atol=1e-12)  # coefficients
            assert (qa[4] is None) == (qb[4] is None)
            if qa[4] is not None:
                np.testing.assert_allclose(np.ravel(qa[4]), np.ravel(qb[4]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", [1, 8, 2012])
def test_compiled_phase_map_equals_numpy(seed):
    result = footplan.plan(footplan.scenario_from_dict(rough_blocks(10, seed)))
    caches, x0, v0 = dual_phase_caches(result)
    prepare_caches(caches)
    assert sum(len(c.solved) for c in caches) > len(caches)  # several segments per phase
    assert any(
        p[5] is not None for ps in phase_map.phase_map_numpy(caches, x0, v0).pieces for p in ps
    )
    for record in (True, False):
        fast = phase_map.phase_map(caches, x0, v0, record=record)
        slow = phase_map.phase_map_numpy(caches, x0, v0, record=record)
        _assert_same_map(fast, slow)
    assert sum(len(p) for p in fast.pieces) == 0  # record=False keeps no pieces
    assert sum(len(p) for p in phase_map.phase_map(caches, x0, v0).pieces) > len(caches)


@pytest.mark.parametrize("seed", [1, 2012])
def test_compiled_blend_lateral_solutions_equal_numpy(seed, monkeypatch):
    """On a blend the compiled loop also solves the lateral solutions (and their values at the
    phase's nodes): the same LAPACK solve as :func:`blend_pivot.fill_lateral`, bit for bit on
    the blend's grid, and the values at the nodes those the numpy map records."""
    from footplan.dynamics.blend_pivot import BlendBasis, fill_lateral

    result = footplan.plan(footplan.scenario_from_dict(rough_blocks(10, seed)))
    caches, x0, v0 = dual_phase_caches(result)
    prepare_caches(caches)
    fast = phase_map.phase_map(caches, x0, v0)
    slow = phase_map.phase_map_numpy(caches, x0, v0)
    assert fast.node_bases is not None and slow.node_bases is not None
    blends = [p.blend for ps in fast.pieces for p in ps if p.blend is not None]
    assert blends
    for b in blends:
        fresh = BlendBasis(
            segment=b.segment,
            duration=b.duration,
            gravity=b.gravity,
            time_start=b.time_start,
            time_end=b.time_end,
            sagittal_nodes=b.sagittal_nodes,
            sensitivity=b.sensitivity,
            lam_nodes=b.lam_nodes,
        )
        fill_lateral([fresh])
        np.testing.assert_array_equal(b.stacked, fresh.stacked)
    motions = phase_map.dual_motions(caches, x0, v0)
    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")
    references = phase_map.dual_motions(caches, x0, v0)  # node bases the numpy map records
    assert any(len(r.pieces) > 1 for r in references)
    for motion, reference in zip(motions, references, strict=True):
        assert motion.node_lateral is not None and reference.node_lateral is not None
        # (the numpy map's blend motion differs from the loop's by its LU's rounding, ~1e-11)
        np.testing.assert_allclose(
            motion._node_bases, reference._node_bases, rtol=1e-10, atol=1e-12
        )


def test_the_runge_kutta_guess_is_near_the_collocation_solution():
    """The compiled collocation starts from a Runge–Kutta integration over the nodes: within
    1e-7 m of the converged collocation solution on the intervals a blend takes (the quadratic
    start is ~1e-3 m off), close enough for the fixed-point iteration to converge in ~3 updates
    (Newton's method: two steps)."""
    from footplan.dynamics.chebyshev import chebyshev_grid
    from footplan.kernels import blend_collocation as bc

    result = footplan.plan(footplan.scenario_from_dict(rough_blocks(10, 2012)))
    caches, _, v0 = dual_phase_caches(result)
    bank = BasisBank(caches)
    grid = chebyshev_grid(20)
    m = grid.nodes.size
    blends = [i for i, g in enumerate(bank.geometry) if g[4] != 0.0]
    rng = np.random.default_rng(1)
    checked = 0
    for j in range(len(caches)):
        seg = int(np.searchsorted(bank.geometry[:, 0], bank.feet[j].mean())) - 1
        near = [i for i in blends if abs(i - seg) <= 2]
        if not near:
            continue
        geometry = bank.geometry[near[0]]
        feet = np.array([*bank.feet[j], *bank.feet_z[j]])
        big_t = float(bank.duration[j])
        t_s = rng.uniform(0.0, 0.5) * big_t
        t_e = min(t_s + rng.uniform(0.02, 0.06), big_t)  # (a blend's: ~0.045 s here)
        x_s, v_s = float(geometry[0]), float(v0[j]) * rng.uniform(0.9, 1.1)
        args = (geometry, feet, 9.81, big_t, t_s, t_e, x_s, v_s)
        xv, sens, lam = np.empty((2, m)), np.empty((4, m)), np.empty(m)
        code = bc.collocate(
            *args, grid.nodes, grid.diff, grid.diff2, phase_map.PICARD, phase_map.BLEND_SETTINGS,
            xv, sens, lam, np.empty((m, m)), np.empty(m, dtype=np.int64),
        )  # fmt: skip
        guess, rate = np.empty(m), np.empty(m)
        ok = bc._rk4_guess(
            geometry, feet, 9.81, big_t, t_s, t_e - t_s, x_s, v_s, grid.nodes, guess, rate
        )
        assert code == bc.OK and ok
        np.testing.assert_allclose(guess, xv[0] - x_s, rtol=0, atol=1e-7)
        checked += 1
    assert checked >= 5


def test_record_arrays_grow_for_transitions_with_more_pieces(monkeypatch):
    """The compiled loop first has room for PIECE_ROOM pieces per transition; those with more
    stop (PIECES_FULL) and run again with twice the room: the same map as numpy."""
    result = footplan.plan(footplan.scenario_from_dict(rough_blocks(10, 2012)))
    caches, x0, v0 = dual_phase_caches(result)
    prepare_caches(caches)
    assert max(len(p) for p in phase_map.phase_map_numpy(caches, x0, v0).pieces) >= 3
    monkeypatch.setattr(phase_map, "PIECE_ROOM", 1)  # every transition needs more room
    _assert_same_map(phase_map.phase_map(caches, x0, v0), phase_map.phase_map_numpy(caches, x0, v0))


def test_compiled_phase_map_solves_missing_bases_on_demand():
    """Caches that were never prepared: the loop asks for each basis as it needs it."""
    result = footplan.plan(feasible_scenario(5, steps=6, dual=True))
    cold, x0, v0 = dual_phase_caches(result)
    warm, _, _ = dual_phase_caches(result)
    prepare_caches(warm)
    fast = phase_map.phase_map(cold, x0, v0)
    assert all(c.solved for c in cold)  # solved on demand
    _assert_same_map(fast, phase_map.phase_map_numpy(warm, x0, v0))


def test_a_shared_bank_gives_the_same_map_as_a_fresh_one():
    result = footplan.plan(feasible_scenario(11, steps=5, dual=True))
    caches, x0, v0 = dual_phase_caches(result)
    prepare_caches(caches)
    bank = BasisBank(caches)
    _assert_same_map(
        phase_map.phase_map(caches, x0, v0, bank=bank), phase_map.phase_map(caches, x0, v0)
    )
    pick = [2, 0]
    sub = bank.select(pick)
    _assert_same_map(
        phase_map.phase_map([caches[i] for i in pick], x0[pick], v0[pick], bank=sub),
        phase_map.phase_map_numpy([caches[i] for i in pick], x0[pick], v0[pick]),
    )


def test_a_non_finite_compiled_result_defers_to_numpy(monkeypatch):
    result = footplan.plan(feasible_scenario(3, steps=4, dual=True))
    caches, x0, v0 = dual_phase_caches(result)
    kernel = kernels.compiled("phase_map")
    calls = []

    def broken(*args):
        kernel(*args)
        args[16][:] = np.nan  # x_end
        calls.append(1)

    monkeypatch.setitem(kernels._LOADED, "phase_map", broken)
    out = phase_map.phase_map(caches, x0, v0)
    assert calls
    assert np.isfinite(out.x_end).all()
    _assert_same_map(out, phase_map.phase_map_numpy(caches, x0, v0))


def test_without_numba_the_kernels_are_none(monkeypatch):
    import sys

    monkeypatch.setattr(kernels, "_LOADED", {})
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba → ImportError
    monkeypatch.delitem(sys.modules, "footplan.kernels.split_dual", raising=False)
    assert kernels.compiled("split_dual") is None
    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")
    monkeypatch.setattr(kernels, "_LOADED", {"phase_map": object()})
    assert kernels.compiled("phase_map") is None


def test_required_kernels_without_numba_name_the_extra(monkeypatch, tmp_path):
    """FOOTPLAN_NUMBA=1 requires the kernels: without numba, one MissingDependencyError (exit
    code 2) with the install command, from the planner and from the command line."""
    import sys

    from typer.testing import CliRunner

    from footplan.cli import app

    monkeypatch.setattr(kernels, "_LOADED", {})
    monkeypatch.setitem(sys.modules, "numba", None)
    for name in ("phase_map", "split_dual", "load_extremes", "panel_kinematics"):
        monkeypatch.delitem(sys.modules, f"footplan.kernels.{name}", raising=False)
    monkeypatch.setenv("FOOTPLAN_NUMBA", "1")
    with pytest.raises(footplan.MissingDependencyError) as err:
        footplan.plan(footplan.default_scenario())
    assert err.value.exit_code == 2 and "pip install 'footplan[fast]'" in str(err.value)
    result = CliRunner().invoke(app, ["plan", "--out", str(tmp_path / "o"), "-q"])
    assert result.exit_code == 2, result.output
    assert not (tmp_path / "o").exists()
    assert "footplan[fast]" in result.output and "Traceback" not in result.output


unit = st.floats(-1.0, 1.0)


@given(
    st.integers(0, 2**32 - 1),
    st.floats(0.05, 2.0),
    st.floats(0.05, 2.0),
    st.tuples(unit, unit),
    st.tuples(unit, unit),
)
def test_compiled_split_equals_numpy(seed, mu_t, mu_l, tilt_t, tilt_l):
    rng = np.random.default_rng(seed)
    n = 40
    net = rng.normal(size=(n, 3)) * [120.0, 60.0, 80.0] + [0.0, 0.0, 500.0]
    s = rng.uniform(0.0, 1.0, n)
    s[:2] = (0.0, 1.0)  # the ends of the phase, where one foot is unloaded
    q_t = rng.normal(size=(n, 3)) * 0.1
    q_l = q_t + rng.uniform([0.2, -0.3, -0.3], [0.9, 0.3, 0.3], (n, 3))
    n_t = np.array([0.4 * tilt_t[0], 0.4 * tilt_t[1], 1.0])
    n_l = np.array([0.4 * tilt_l[0], 0.4 * tilt_l[1], 1.0])
    n_t, n_l = n_t / np.linalg.norm(n_t), n_l / np.linalg.norm(n_l)
    cones = {
        "normal_trailing": n_t,
        "mu_trailing": mu_t,
        "normal_leading": n_l,
        "mu_leading": mu_l,
    }
    fast = contact_forces.split_dual(net, s, q_t, q_l, **cones)
    slow = contact_forces.split_dual_numpy(net, s, q_t, q_l, **cones, iterations=44)
    scale = np.linalg.norm(net, axis=1)
    for a, b in zip(fast, slow, strict=True):
        err = np.abs(a - b).reshape(n, -1).max(axis=1)
        assert np.all(err <= 1e-9 * scale), err.max()
    # per-row normals and friction give the same as the shared ones
    rows = contact_forces.split_dual(
        net,
        s,
        q_t,
        q_l,
        normal_trailing=np.tile(n_t, (n, 1)),
        mu_trailing=np.full(n, mu_t),
        normal_leading=np.tile(n_l, (n, 1)),
        mu_leading=np.full(n, mu_l),
    )
    for a, b in zip(rows, fast, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_plan_is_the_same_with_and_without_numba(monkeypatch):
    scenario = footplan.scenario_from_dict(rough_blocks(12, 2012))
    fast = footplan.plan(scenario)
    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")
    slow = footplan.plan(scenario)
    for a, b in zip(fast.transitions, slow.transitions, strict=True):
        assert a.dual_support is not None and b.dual_support is not None
        assert a.dual_support.start_time_s == pytest.approx(b.dual_support.start_time_s, abs=1e-12)
        assert a.dual_support.end_x == pytest.approx(b.dual_support.end_x, abs=1e-12)
        assert a.peak_velocity == pytest.approx(b.peak_velocity, abs=1e-12)
        assert a.dual_support.min_friction_margin == pytest.approx(
            b.dual_support.min_friction_margin, abs=1e-7
        )
    for a, b in zip(fast.steps, slow.steps, strict=True):
        assert a.foot_position_world == pytest.approx(b.foot_position_world, abs=1e-12)
        assert a.apex_time_s == pytest.approx(b.apex_time_s, abs=1e-12)
    t = np.linspace(0.0, fast.duration_s, 777)
    tf, ts = fast.sample_times(t), slow.sample_times(t)
    np.testing.assert_allclose(tf.com_position, ts.com_position, rtol=0, atol=1e-11)
    np.testing.assert_allclose(tf.internal_force, ts.internal_force, rtol=0, atol=1e-6)


def test_a_height_error_names_the_same_transition_as_numpy():
    """Bases solved on demand can fail the height check; the compiled path then reports the
    transition and segment the reference (numpy) order meets first."""
    from footplan.dynamics.surface import ComSurface
    from footplan.errors import PendulumHeightError

    rng = np.random.default_rng(0)
    for _ in range(5):
        bx = np.concatenate(([-1.0], np.sort(rng.uniform(-0.5, 1.5, 40)), [2.0]))
        surface = ComSurface.from_points(
            list(zip(bx, 1.0 + 0.02 * rng.normal(size=bx.size), strict=True))
        )
        spec = []
        for _ in range(20):
            xt = rng.uniform(-0.3, 0.5)
            xl = xt + rng.uniform(0.3, 0.8)
            spec.append((rng.uniform(0.1, 0.4), xt, xl, rng.uniform(xt, xl), rng.uniform(0.2, 3)))
        x0 = np.array([s[3] for s in spec])
        v0 = np.array([s[4] for s in spec])
        errors = []
        for fn in (phase_map.phase_map_numpy, phase_map.phase_map):
            caches = [
                BasisCache(
                    surface=surface,
                    duration=d,
                    trailing=(xt, 0.0, 0.0),
                    leading=(xl, 0.0, 0.0),
                    gravity=9.81,
                    step=j,
                )
                for j, (d, xt, xl, _, _) in enumerate(spec)
            ]
            prepare_caches(caches)
            with pytest.raises(PendulumHeightError) as err:
                fn(caches, x0, v0)
            errors.append((err.value.step, err.value.segment))
        assert errors[0] == errors[1]


def test_caches_of_different_surfaces_and_no_caches_use_numpy():
    a = footplan.plan(feasible_scenario(3, steps=4, dual=True))
    b = footplan.plan(feasible_scenario(4, steps=4, dual=True))
    (ca, xa, va), (cb, xb, vb) = dual_phase_caches(a), dual_phase_caches(b)
    mixed = [ca[0], cb[0]]
    x0, v0 = np.array([xa[0], xb[0]]), np.array([va[0], vb[0]])
    _assert_same_map(phase_map.phase_map(mixed, x0, v0), phase_map.phase_map_numpy(mixed, x0, v0))
    with pytest.raises(ValueError, match="one surface"):
        BasisBank(mixed)
    empty = phase_map.phase_map([], np.empty(0), np.empty(0))
    assert empty.x_end.size == 0 and empty.pieces == []


def test_an_unusable_numba_warns_and_falls_back(monkeypatch):
    def broken(name):
        raise ImportError("Numba needs NumPy 2.5 or less")  # numba's own check: name is None

    monkeypatch.setattr(kernels, "_LOADED", {})
    monkeypatch.setattr(kernels.importlib, "import_module", broken)
    with pytest.warns(RuntimeWarning, match="numba cannot be imported"):
        assert kernels.compiled("phase_map") is None
    assert kernels.compiled("phase_map") is None  # decided once

    def ours(name):
        raise ImportError("a bug of ours", name="footplan.kernels.helpers")

    monkeypatch.setattr(kernels, "_LOADED", {})
    monkeypatch.setattr(kernels.importlib, "import_module", ours)
    with pytest.raises(ImportError, match="a bug of ours"):
        kernels.compiled("phase_map")


def _load_extreme_samples(motion):
    return [
        (s.load, s.time_s, s.step, s.speed_sq, s.factor, s.x)
        for pair in vertical_load._blend_extremes(motion)
        for s in pair
    ]


@pytest.mark.parametrize(
    "scenario",
    [
        footplan.scenario_from_dict(rough_blocks(20, 2012)),
        blended_scenario(5, steps=4, dual=True),
        blended_scenario(8, steps=4, dual=False),
    ],
    ids=["rough20", "blended-dual", "blended-single"],
)
def test_compiled_load_extremes_equal_numpy(scenario, monkeypatch):
    """The compiled blend-load extremes (single- and dual-support families) are numpy's: the
    same steps, the loads, times, speeds and line factors to rounding."""
    motion = footplan.plan(scenario).motion
    fast = _load_extreme_samples(motion)
    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")
    slow = _load_extreme_samples(motion)
    assert len(fast) == len(slow) >= 2
    for a, b in zip(fast, slow, strict=True):
        assert a[2] == b[2]
        np.testing.assert_allclose(
            np.array(a[:2] + a[3:], dtype=float),
            np.array(b[:2] + b[3:], dtype=float),
            rtol=1e-12,
            atol=1e-14,
        )


def test_a_non_finite_load_defers_to_numpy(monkeypatch):
    motion = footplan.plan(blended_scenario(5, steps=4, dual=True)).motion
    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")
    slow = _load_extreme_samples(motion)
    monkeypatch.setenv("FOOTPLAN_NUMBA", "1")
    monkeypatch.setitem(kernels._LOADED, "load_extremes", lambda *args: False)
    assert _load_extreme_samples(motion) == slow


def test_compiled_panel_kinematics_equal_numpy(monkeypatch):
    """The stance table's blend rows evaluated by the compiled loop (x by Newton per point on
    its panel, ẋ, ẍ, λ and Φ) are numpy's to rounding, at random times all over each panel."""
    motion = footplan.plan(footplan.scenario_from_dict(rough_blocks(20, 2012))).motion
    panels = motion.stance_table.blends
    rng = np.random.default_rng(11)
    p = np.repeat(np.arange(panels.x.shape[0]), 25)
    lo, hi = panels.start_time[p], panels.time[p, -1]
    t = lo + rng.random(p.size) * (hi - lo)
    t[::25] = lo[::25]  # the panels' own start and end times too
    t[1::25] = hi[1::25]
    fast = panels._kinematics(p, t)
    monkeypatch.setenv("FOOTPLAN_NUMBA", "0")
    slow = panels._kinematics(p, t)
    for a, b in zip(fast[:4], slow[:4], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13)
    # Φ (entries O(1)) changes by up to ~60/m on a narrow panel: x's last ulps (each point's
    # Newton stops on its own step) give it ~2e-13
    np.testing.assert_allclose(fast[4], slow[4], rtol=0, atol=1e-12)
