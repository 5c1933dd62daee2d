"""Gait metrics: the array functions on synthetic signals with known answers, the plan metrics on
walks with closed-form answers, and the human comparison."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import footplan
from footplan.analysis.gait_metrics import (
    cadence_steps_per_min,
    double_support_intervals,
    fluctuation_per_stride,
    gait_metrics,
    interval_fraction,
    mask_fraction,
    peak_to_peak_per_stride,
    stride_bounds,
    time_average,
    true_intervals,
)
from footplan.analysis.human_gait import (
    COMPARED_METRICS,
    CONTROLLED_METRICS,
    DEFAULT_SPEEDS,
    HUMAN_REFERENCES,
    compare_human,
    human_cadence,
    human_step_length,
    human_value,
    plan_walk,
)

# ---------------------------------------------------------------------------------------------
# pure functions, synthetic signals


def test_stride_bounds_pairs_every_other_event():
    b = stride_bounds([0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(b, [[0.0, 1.0], [0.5, 1.5], [1.0, 2.0]])
    assert stride_bounds([0.0, 0.5]).shape == (0, 2)
    with pytest.raises(ValueError):
        stride_bounds([0.0, 0.0, 1.0])


@pytest.mark.parametrize("amplitude", [0.01, 0.035, 0.2])
def test_sine_sway_peak_to_peak_is_twice_the_amplitude(amplitude):
    stride = 1.1  # s, one sway period per stride
    t = np.arange(0.0, 5 * stride + 1e-9, 1e-3)
    y = 0.3 + amplitude * np.sin(2 * np.pi * t / stride + 0.4)
    strides = stride_bounds(np.arange(6) * stride / 2)  # one event per step
    ptp = peak_to_peak_per_stride(t, y, strides)
    assert ptp.shape == (strides.shape[0],)
    np.testing.assert_allclose(ptp, 2 * amplitude, rtol=1e-5)


def test_peak_to_peak_of_a_stride_without_samples_is_nan():
    t = np.linspace(0.0, 1.0, 11)
    out = peak_to_peak_per_stride(t, t, [[0.0, 1.0], [5.0, 6.0]])
    assert out[0] == pytest.approx(1.0) and math.isnan(out[1])


def test_cadence_of_regular_steps():
    assert cadence_steps_per_min(np.arange(11) * 0.5) == pytest.approx(120.0)
    assert cadence_steps_per_min(0.3 + np.arange(5) * (60.0 / 113.0)) == pytest.approx(113.0)
    assert math.isnan(cadence_steps_per_min([1.0]))


def test_double_support_fraction_of_known_intervals():
    step = 0.55
    ds = 0.2 * step
    intervals = [(k * step + 0.3, k * step + 0.3 + ds) for k in range(10)]
    # a window of whole steps holds one double-support period per step: 20 %
    assert interval_fraction(intervals, 0.0, 8 * step) == pytest.approx(0.2)
    # overlapping and out-of-window intervals count once / not at all
    assert interval_fraction([(0.0, 0.4), (0.2, 0.6), (5.0, 6.0)], 0.0, 1.0) == pytest.approx(0.6)
    # the sampled version agrees to a sample interval
    t = np.arange(0.0, 8 * step, 1e-3)
    mask = np.zeros(t.size, dtype=bool)
    for a, b in intervals:
        mask |= (t >= a) & (t < b)
    assert mask_fraction(t, mask, 0.0, 8 * step) == pytest.approx(0.2, abs=2e-3)
    runs = true_intervals(t, mask)
    assert runs.shape[0] == 8
    np.testing.assert_allclose(runs[:, 1] - runs[:, 0], ds, atol=1.5e-3)


def test_speed_fluctuation_of_a_known_signal():
    t = np.arange(0.0, 4.0 + 1e-9, 1e-4)
    v = 1.2 + 0.15 * np.sin(2 * np.pi * t)  # stride 1 s
    strides = stride_bounds(np.arange(0.0, 4.01, 0.5))
    np.testing.assert_allclose(fluctuation_per_stride(t, v, strides), 0.3 / 1.2, rtol=1e-6)
    assert time_average(t, v, 0.0, 1.0) == pytest.approx(1.2, abs=1e-9)


# ---------------------------------------------------------------------------------------------
# metrics of plans with closed-form answers


def _lipm_walk(*, v=0.8, length=0.6, width=0.12, height=1.0, steps=10, surface=None, dual=False):
    """A periodic flat walk: every apex at v, constant height unless ``surface`` is given."""
    g = 9.81
    omega = math.sqrt(g / height)
    tau = math.asinh(omega * 0.5 * length / v) / omega  # apex → mid-step switch
    offset = 0.5 * width / math.cosh(omega * tau)  # lateral CoM offset from the foot at apex
    xs = [k * length for k in range(steps)]
    d = {
        "name": "lipm",
        "gravity": g,
        "steps": [{"x": x, "z": 0.0, "apex_velocity": v} for x in xs],
        "com_surface": surface or {"points": [[-1.0, height], [xs[-1] + 1.0, height]]},
        "lateral": {"com_y": -width / 2 + offset, "first_side": "right"},
        "dual_support": {"enabled": dual},
    }
    d["steps"][0]["y"] = -width / 2
    return footplan.plan(footplan.scenario_from_dict(d)), omega, tau, offset


def test_lipm_walk_metrics_match_closed_forms():
    v, length, width = 0.8, 0.6, 0.12
    result, omega, tau, offset = _lipm_walk(v=v, length=length, width=width)
    m = gait_metrics(result)
    assert m.steady_steps == tuple(range(2, 8)) and m.stride_count == 4
    assert m.step_length_m == pytest.approx(length, abs=1e-12)
    assert m.step_width_m == pytest.approx(width, abs=1e-9)
    assert m.cadence_steps_per_min == pytest.approx(60.0 / (2 * tau), rel=1e-9)
    assert m.mean_forward_speed_m_s == pytest.approx(length / (2 * tau), rel=1e-9)
    assert m.vertical_excursion_m == pytest.approx(0.0, abs=1e-12)
    assert m.lateral_excursion_m == pytest.approx(width - 2 * offset, abs=1e-8)
    assert m.double_support_fraction == 0.0
    v_switch = math.hypot(v, omega * length / 2)
    assert m.forward_speed_fluctuation == pytest.approx(
        (v_switch - v) / (length / (2 * tau)), rel=1e-5
    )
    assert m.notes == ()


def blend_sag(result, corners):
    """How far the blends at interior points ``corners`` cut their corners: the parabola
    tangent to slopes a₁, a₂ over a width W passes |a₂ − a₁|·W/8 inside the corner."""
    pts = np.asarray(result.surface.points)
    slopes = np.diff(pts[:, 1]) / np.diff(pts[:, 0])
    return [
        abs(slopes[i] - slopes[i - 1]) * result.diagnostics.blend_widths[i - 1] / 8 for i in corners
    ]


def test_auto_surface_vertical_excursion_is_the_dip_less_the_blends():
    result, *_ = _lipm_walk(surface={"auto": {"height": 1.0, "dip": 0.03}})
    # points: apex k at index 2k, the dip after it at 2k + 1; one apex and one dip per step
    apex, dip = blend_sag(result, [4, 6, 8]), blend_sag(result, [5, 7, 9])
    assert np.ptp(apex) < 1e-12 and np.ptp(dip) < 1e-12 and 0 < apex[0] + dip[0] < 2e-3
    expected = 0.03 - apex[0] - dip[0]
    assert gait_metrics(result).vertical_excursion_m == pytest.approx(expected, abs=1e-6)


def test_kinked_auto_surface_vertical_excursion_is_the_dip():
    surface = {"auto": {"height": 1.0, "dip": 0.03}, "allow_impulses": True}
    result, *_ = _lipm_walk(surface=surface)
    assert gait_metrics(result).vertical_excursion_m == pytest.approx(0.03, abs=1e-6)


def test_double_support_fraction_of_a_plan_is_its_dual_phases():
    result, *_ = _lipm_walk(dual=True)
    m = gait_metrics(result)
    a, b = m.window_s
    ds = [(s, e) for s, e in double_support_intervals(result) if a <= s and e <= b]
    assert len(ds) == len(m.steady_steps) - 1
    assert m.double_support_fraction == pytest.approx(sum(e - s for s, e in ds) / (b - a))
    assert 0.15 < m.double_support_fraction < 0.25


def test_given_trajectory_agrees_with_own_sampling():
    result, *_ = _lipm_walk(dual=True)
    own = gait_metrics(result)
    given = gait_metrics(result, result.sample(2000.0))
    assert given.lateral_excursion_m == pytest.approx(own.lateral_excursion_m, abs=1e-5)
    assert given.cadence_steps_per_min == own.cadence_steps_per_min


def test_steady_exclusion_and_short_walks():
    result, *_ = _lipm_walk(steps=5)
    m = gait_metrics(result)  # footholds 2 only: no steady step
    assert math.isnan(m.cadence_steps_per_min) and m.notes
    m = gait_metrics(result, steady=(1, 1))  # footholds 1–3: one stride
    assert m.stride_count == 1 and math.isfinite(m.lateral_excursion_m)
    m = gait_metrics(result, steady=(1, 2))  # footholds 1–2: a step but no stride
    assert math.isnan(m.lateral_excursion_m) and math.isfinite(m.cadence_steps_per_min)
    assert any("no full stride" in n for n in m.notes)
    with pytest.raises(ValueError):
        gait_metrics(result, steady=(-1, 0))


def test_rough_terrain_note():
    result = footplan.plan(footplan.default_scenario())
    assert any("terrain" in n for n in gait_metrics(result).notes)


# ---------------------------------------------------------------------------------------------
# human figures and the comparison


def test_human_references_hold_the_published_figures():
    assert human_value("vertical_excursion_m", 0.7) == pytest.approx(0.027)
    assert human_value("vertical_excursion_m", 1.6) == pytest.approx(0.048)
    assert human_value("lateral_excursion_m", 0.7) == pytest.approx(0.070)
    assert human_value("lateral_excursion_m", 1.6) == pytest.approx(0.039)
    assert human_value("lateral_excursion_m", 1.15) == pytest.approx(0.0545)  # interpolated
    assert human_value("lateral_excursion_m", 2.5) == pytest.approx(0.039)  # held
    assert human_value("double_support_fraction", 1.3) == pytest.approx(0.20)
    assert human_cadence(1.3) == pytest.approx(113.0, abs=1.0)
    assert human_step_length(1.3) == pytest.approx(0.70, abs=0.01)
    # the walk-ratio model is consistent: speed = cadence × step length
    for v in DEFAULT_SPEEDS:
        assert human_cadence(v) * human_step_length(v) / 60.0 == pytest.approx(v)
    assert all(ref.source for ref in HUMAN_REFERENCES.values())


def test_plan_walk_matches_speed_and_width():
    run = plan_walk(1.1)
    assert run.metrics.mean_forward_speed_m_s == pytest.approx(1.1, abs=1e-6)
    assert run.metrics.step_width_m == pytest.approx(0.10, abs=1e-9)
    assert run.apex_velocity_m_s < 1.1  # the pendulum is slowest over the foot
    assert run.step_length_m == pytest.approx(human_step_length(1.1))


@pytest.fixture(scope="module")
def comparison():
    return compare_human()


def test_compare_human_has_every_speed_and_metric(comparison):
    pairs = {(r.speed_m_s, r.metric) for r in comparison}
    assert pairs == {(v, m) for v in DEFAULT_SPEEDS for m in COMPARED_METRICS}
    assert len(comparison) == len(DEFAULT_SPEEDS) * len(COMPARED_METRICS)
    for r in comparison:
        _speed, metric, fp, hu, diff = r  # unpacks as the five documented fields
        assert diff == pytest.approx(fp - hu)
        assert r.controlled == (metric in CONTROLLED_METRICS)
        assert math.isfinite(fp) and math.isfinite(hu)
        if metric in ("mean_forward_speed_m_s", "step_length_m", "step_width_m"):
            assert abs(diff) < 1e-6


def test_compare_human_predictions(comparison):
    by = {(r.speed_m_s, r.metric): r.footplan for r in comparison}
    # the automatic surface's 3 cm dip, less what its blends cut off, sets the vertical
    # excursion; faster walks need wider blends (the width grows with ẋ²): a little less
    vertical = [by[(v, "vertical_excursion_m")] for v in DEFAULT_SPEEDS]
    assert all(0.027 < e < 0.03 for e in vertical)
    assert all(b < a for a, b in itertools.pairwise(vertical))
    # shorter steps in time at higher speed: less lateral sway, as in humans
    lateral = [by[(v, "lateral_excursion_m")] for v in DEFAULT_SPEEDS]
    assert all(b < a for a, b in itertools.pairwise(lateral))


def test_comparison_walk_excursion_is_the_dip_less_the_blends():
    run = plan_walk(1.2)
    apex, dip = blend_sag(run.plan, [4, 6, 8]), blend_sag(run.plan, [5, 7, 9])
    expected = 0.03 - apex[0] - dip[0]
    assert run.metrics.vertical_excursion_m == pytest.approx(expected, abs=1e-6)


def test_constant_surface_has_no_vertical_excursion():
    rows = compare_human((0.9,), surface="constant")
    vert = [r for r in rows if r.metric == "vertical_excursion_m"]
    assert vert[0].footplan == pytest.approx(0.0, abs=1e-12)
    assert vert[0].difference == pytest.approx(-human_value("vertical_excursion_m", 0.9))
