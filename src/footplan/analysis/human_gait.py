"""Published human walking figures (``docs/method.md`` §9) and a comparison of footplan walks with
them.

Sources
-------
* CoM excursions: M. S. Orendurff, A. D. Segal, G. K. Klute, J. S. Berge, E. S. Rohr,
  N. J. Kadel, "The effect of walking speed on center of mass displacement", J. Rehabil. Res.
  Dev. 41(6A):829–834, 2004. Vertical peak-to-peak excursion about 2.7 cm at 0.7 m/s rising to
  4.8 cm at 1.6 m/s; lateral about 7.0 cm at 0.7 m/s falling to 3.9 cm at 1.6 m/s. Only these
  end points are stored; values in between are *linear interpolations*, not measurements, and
  values outside [0.7, 1.6] m/s are held at the nearest end point.
* Standard gait tables (e.g. J. Perry, "Gait Analysis", 1992; M. Whittle, "Gait Analysis: an
  introduction"): double support about 20 % of the gait cycle at normal speed; at about
  1.3 m/s, about 113 steps/min and 0.7 m steps; step width about 0.08–0.12 m. These are single
  typical values at normal speed; away from ~1.3 m/s they are only indicative (in humans double
  support shrinks as speed rises).
* Cadence and step length at other speeds: the *walk ratio* (step length / cadence) is nearly
  constant across speeds in healthy adults (N. Sekiya, H. Nagasaki, Gait & Posture 7(3):225–227,
  1998). footplan anchors it at the 1.3 m/s point above, W = 0.70 m / 113 steps/min, which gives
  step length L(v) = √(60 W v) and cadence 60 v / L(v). This is a model, labelled as such.

The comparison (:func:`compare_human`)
--------------------------------------
For each target speed v* a straight walk on flat ground is planned:

* ``n_steps`` (default 10) footholds at z = 0, step length L(v*) from the walk-ratio relation
  (or a fixed ``step_length``); all apex velocities equal, so the walk is periodic from the first
  step and the metrics' steady window (footholds 2 … N−3) sees a steady gait.
* CoM surface: ``"auto"`` (default) — the authors' automatic surface at ``com_height`` (1.0 m,
  roughly a human CoM height) over the feet with a ``dip`` (3 cm) half-way between apexes; or
  ``"constant"`` — a constant height, the linear inverted pendulum, with no vertical motion.
* Dual support enabled with the scenario default fraction 0.2 of the step duration.
* The swing-foot speed limit is lifted to 50 m/s (the swing foot does not affect the CoM, and
  the robot-oriented default limit would reject the short swings of fast walking).
* Apex velocity: found by secant iterations so that the mean forward speed over the steady
  window equals v* (to 1e-9 m/s); the PIPM is slowest at the apex, so it is below v*.
* Lateral: foot 0 at y = −w/2 and the CoM at apex 0 offset laterally so that the steady step
  width equals ``step_width`` (default 0.10 m, the middle of the human range); the width is
  affine in that offset, so one secant step solves it. The lateral foot placement rule (zero
  lateral speed at every apex, ``docs/method.md`` §7) then places every other foot.

Nothing is tuned to match the human excursions or double-support time. Step length, step width,
cadence, mean speed and (through the fraction 0.2) double support are *set by the scenario* —
rows for them have ``controlled=True`` and their differences only show how well the setting
was met. The excursions are what the model predicts given those settings.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from footplan.analysis.gait_metrics import DEFAULT_STEADY, GaitMetrics, gait_metrics

if TYPE_CHECKING:
    from footplan.results.records import Plan

ORENDURFF_2004 = (
    "Orendurff M.S. et al., The effect of walking speed on center of mass displacement, "
    "J. Rehabil. Res. Dev. 41(6A):829-834, 2004"
)
GAIT_TABLES = "standard gait tables (Perry 1992; Whittle), normal adult walking at ~1.3 m/s"
WALK_RATIO_SOURCE = (
    "walk-ratio model (Sekiya & Nagasaki, Gait & Posture 7(3):225-227, 1998) anchored at "
    "113 steps/min and 0.70 m at 1.3 m/s"
)
SOURCES = (ORENDURFF_2004, GAIT_TABLES, WALK_RATIO_SOURCE)
CITATION = (
    "Human figures: Orendurff et al., J. Rehabil. Res. Dev. 41(6A), 2004 (CoM excursions); "
    "standard gait tables (double support, cadence, step length and width at ~1.3 m/s); "
    "walk ratio of Sekiya & Nagasaki 1998 for cadence and step length at other speeds."
)

NORMAL_SPEED_M_S = 1.3
NORMAL_CADENCE = 113.0  # steps/min at NORMAL_SPEED_M_S
NORMAL_STEP_LENGTH_M = 0.70
WALK_RATIO = NORMAL_STEP_LENGTH_M / NORMAL_CADENCE  # m per (step/min)
STEP_WIDTH_RANGE_M = (0.08, 0.12)
DEFAULT_SPEEDS = (0.7, 0.9, 1.1, 1.3, 1.6)


def human_step_length(speed_m_s: float) -> float:
    """Step length (m) at ``speed_m_s`` from the constant walk ratio: L = √(60 W v)."""
    return math.sqrt(60.0 * WALK_RATIO * speed_m_s)


def human_cadence(speed_m_s: float) -> float:
    """Cadence (steps/min) at ``speed_m_s`` from the constant walk ratio: 60 v / L(v)."""
    return 60.0 * speed_m_s / human_step_length(speed_m_s)


@dataclass(frozen=True)
class HumanReference:
    """One human figure as a function of walking speed.

    ``speeds_m_s``/``values`` are the published points (SI units: m, steps/min, fraction);
    :meth:`at` interpolates linearly between them and holds the end values outside. A
    ``model`` (speed → value) replaces the points when given. ``basis`` says what the number
    is: ``"measured"`` (published end points, interpolated), ``"typical"`` (one value at
    normal speed) or ``"model"``; ``range`` is a published range when there is one.
    """

    metric: str
    speeds_m_s: tuple[float, ...]
    values: tuple[float, ...]
    source: str
    basis: Literal["measured", "typical", "model", "target"]
    range: tuple[float, float] | None = None
    model: Callable[[float], float] | None = field(default=None, compare=False)

    def at(self, speed_m_s: float) -> float:
        """The human value at ``speed_m_s`` (m/s)."""
        if self.model is not None:
            return float(self.model(speed_m_s))
        return float(np.interp(speed_m_s, self.speeds_m_s, self.values))

    def measured_range(self) -> tuple[float, float]:
        """Speeds (m/s) covered by the published points."""
        return (min(self.speeds_m_s), max(self.speeds_m_s))


HUMAN_REFERENCES: dict[str, HumanReference] = {
    "vertical_excursion_m": HumanReference(
        "vertical_excursion_m", (0.7, 1.6), (0.027, 0.048), ORENDURFF_2004, "measured"
    ),
    "lateral_excursion_m": HumanReference(
        "lateral_excursion_m", (0.7, 1.6), (0.070, 0.039), ORENDURFF_2004, "measured"
    ),
    "double_support_fraction": HumanReference(
        "double_support_fraction", (NORMAL_SPEED_M_S,), (0.20,), GAIT_TABLES, "typical"
    ),
    "cadence_steps_per_min": HumanReference(
        "cadence_steps_per_min",
        (NORMAL_SPEED_M_S,),
        (NORMAL_CADENCE,),
        WALK_RATIO_SOURCE,
        "model",
        model=human_cadence,
    ),
    "step_length_m": HumanReference(
        "step_length_m",
        (NORMAL_SPEED_M_S,),
        (NORMAL_STEP_LENGTH_M,),
        WALK_RATIO_SOURCE,
        "model",
        model=human_step_length,
    ),
    "step_width_m": HumanReference(
        "step_width_m",
        (NORMAL_SPEED_M_S,),
        (0.10,),
        GAIT_TABLES,
        "typical",
        range=STEP_WIDTH_RANGE_M,
    ),
    "mean_forward_speed_m_s": HumanReference(
        "mean_forward_speed_m_s",
        (0.0, 10.0),
        (0.0, 10.0),
        "the target walking speed",
        "model",
        model=float,
    ),
}
"""Human figures by :class:`~footplan.gait_metrics.GaitMetrics` field name."""

COMPARED_METRICS = tuple(HUMAN_REFERENCES)

CONTROLLED_METRICS = frozenset(
    {
        "cadence_steps_per_min",
        "step_length_m",
        "step_width_m",
        "mean_forward_speed_m_s",
        "double_support_fraction",
    }
)
"""Metrics the comparison scenario sets (directly or through its dual-support fraction)."""


def human_value(metric: str, speed_m_s: float) -> float:
    """The human figure for ``metric`` (a GaitMetrics field name) at ``speed_m_s``."""
    return HUMAN_REFERENCES[metric].at(speed_m_s)


# --------------------------------------------------------------------------------------------
# planning human-like walks


SurfaceChoice = Literal["auto", "constant"]


@dataclass(frozen=True)
class WalkRun:
    """One planned comparison walk: the scenario used, the plan and its metrics."""

    target_speed_m_s: float
    apex_velocity_m_s: float
    step_length_m: float
    scenario: dict[str, Any]
    plan: Plan
    metrics: GaitMetrics
    speed_iterations: int


def walk_scenario(
    *,
    apex_velocity: float,
    step_length: float,
    n_steps: int = 10,
    surface: SurfaceChoice = "auto",
    com_height: float = 1.0,
    dip: float = 0.03,
    step_width: float = 0.10,
    lateral_offset: float | None = None,
    dual_fraction: float = 0.2,
    name: str = "human-comparison",
) -> dict[str, Any]:
    """The flat-ground scenario dictionary of a comparison walk (see the module docstring).

    ``lateral_offset`` (m) is the CoM's lateral distance from foot 0 (toward the midline) at
    apex 0; ``None`` takes the linear-pendulum estimate for ``step_width``.
    """
    if n_steps < 5:
        raise ValueError("a comparison walk needs at least 5 steps")
    xs = [k * step_length for k in range(n_steps)]
    if lateral_offset is None:
        omega = math.sqrt(9.81 / com_height)
        half_step_time = 0.5 * step_length / apex_velocity
        lateral_offset = 0.5 * step_width / math.cosh(omega * half_step_time)
    y0 = -0.5 * step_width
    steps: list[dict[str, Any]] = [{"x": x, "z": 0.0, "apex_velocity": apex_velocity} for x in xs]
    steps[0]["y"] = y0
    com_surface: dict[str, Any]
    if surface == "auto":
        com_surface = {"auto": {"height": com_height, "dip": dip}}
    elif surface == "constant":
        com_surface = {"points": [[xs[0] - 1.0, com_height], [xs[-1] + 1.0, com_height]]}
    else:
        raise ValueError(f"surface must be 'auto' or 'constant', not {surface!r}")
    return {
        "name": name,
        "steps": steps,
        "com_surface": com_surface,
        "lateral": {
            "com_y": y0 + lateral_offset,
            "com_vy": 0.0,
            "first_side": "right",
            "min_step_width": 0.0,
            "max_step_width": 0.6,
        },
        "dual_support": {"enabled": dual_fraction > 0.0, "fraction": max(dual_fraction, 0.05)},
        # the swing foot does not move the CoM: lift the robot's foot-speed limit so that fast
        # human-like steps are not rejected for a reason unrelated to the compared metrics
        "swing": {"max_speed": 50.0},
    }


def _steady_speed(plan: Plan, steady: tuple[int, int]) -> float:
    """Mean forward speed (m/s) over the steady window, from apex positions and times."""
    a, b = steady[0], len(plan.steps) - 1 - steady[1]
    sa, sb = plan.steps[a], plan.steps[b]
    return (sb.foot_position_world[0] - sa.foot_position_world[0]) / (
        sb.apex_time_s - sa.apex_time_s
    )


def _steady_width(plan: Plan, steady: tuple[int, int]) -> float:
    ys = [s.foot_position_world[1] for s in plan.steps[steady[0] : len(plan.steps) - steady[1]]]
    return float(np.mean(np.abs(np.diff(ys))))


def plan_walk(
    speed_m_s: float,
    *,
    step_length: float | None = None,
    n_steps: int = 10,
    surface: SurfaceChoice = "auto",
    com_height: float = 1.0,
    dip: float = 0.03,
    step_width: float = 0.10,
    dual_fraction: float = 0.2,
    steady: tuple[int, int] = DEFAULT_STEADY,
    tolerance_m_s: float = 1e-9,
    max_iterations: int = 30,
) -> WalkRun:
    """Plan a flat walk whose steady mean forward speed is ``speed_m_s`` (m/s).

    Secant iterations on the (common) apex velocity match the speed; one secant step on the
    initial lateral CoM offset sets the steady step width. ``step_length`` ``None`` uses the
    human walk-ratio relation :func:`human_step_length`.
    """
    from footplan.planning.pipeline import plan as make_plan
    from footplan.scenario.schema import scenario_from_dict

    if not speed_m_s > 0.0:
        raise ValueError("speed must be positive")
    length = human_step_length(speed_m_s) if step_length is None else step_length
    common: dict[str, Any] = {
        "step_length": length,
        "n_steps": n_steps,
        "surface": surface,
        "com_height": com_height,
        "dip": dip,
        "step_width": step_width,
        "dual_fraction": dual_fraction,
        "name": f"human-comparison-{speed_m_s:g}",
    }

    def run(v_apex: float, offset: float | None = None) -> tuple[dict[str, Any], Plan]:
        d = walk_scenario(apex_velocity=v_apex, lateral_offset=offset, **common)
        return d, make_plan(scenario_from_dict(d, source=d["name"]))

    # speed: the sagittal motion does not depend on the lateral offset
    v0, v1 = 0.85 * speed_m_s, 0.95 * speed_m_s
    f0 = _steady_speed(run(v0)[1], steady) - speed_m_s
    _, p1 = run(v1)
    f1 = _steady_speed(p1, steady) - speed_m_s
    iterations = 2
    while abs(f1) > tolerance_m_s and iterations < max_iterations:
        if f1 == f0:
            break
        v0, v1 = v1, max(v1 - f1 * (v1 - v0) / (f1 - f0), 1e-3)
        f0 = f1
        _, p1 = run(v1)
        f1 = _steady_speed(p1, steady) - speed_m_s
        iterations += 1
    if abs(f1) > 1e-6:
        from footplan.errors import InfeasiblePlanError

        raise InfeasiblePlanError(
            f"no apex velocity gives a mean forward speed of {speed_m_s} m/s with "
            f"{length:.3f} m steps (residual {f1:.2e} m/s)",
            remedy="choose another speed or step length",
        )
    # step width: affine in the lateral offset
    d_a, p_a = run(v1)
    offset_a = d_a["lateral"]["com_y"] - d_a["steps"][0]["y"]
    offset_b = 1.2 * offset_a
    w_a = _steady_width(p_a, steady)
    w_b = _steady_width(run(v1, offset_b)[1], steady)
    offset = offset_a + (step_width - w_a) * (offset_b - offset_a) / (w_b - w_a)
    d_final, p_final = run(v1, offset)
    return WalkRun(
        target_speed_m_s=speed_m_s,
        apex_velocity_m_s=v1,
        step_length_m=length,
        scenario=d_final,
        plan=p_final,
        metrics=gait_metrics(p_final, steady=steady),
        speed_iterations=iterations,
    )


# --------------------------------------------------------------------------------------------
# the comparison


@dataclass(frozen=True)
class ComparisonRow:
    """One (speed, metric) comparison, SI units (m, steps/min, fraction, m/s).

    ``difference`` is footplan − human. ``controlled`` is true when the comparison scenario
    sets this metric (its difference only shows how well the setting was met);
    ``human_basis`` is ``"measured"``, ``"typical"`` or ``"model"`` (see :class:`HumanReference`).
    """

    speed_m_s: float
    metric: str
    footplan: float
    human: float
    difference: float
    controlled: bool
    human_basis: str

    def __iter__(self) -> Any:
        """Unpacks as (speed, metric, footplan value, human value, difference)."""
        return iter((self.speed_m_s, self.metric, self.footplan, self.human, self.difference))


def comparison_rows(runs: Sequence[WalkRun]) -> list[ComparisonRow]:
    """Rows for every run and every metric of :data:`HUMAN_REFERENCES`."""
    rows: list[ComparisonRow] = []
    for run in runs:
        values = run.metrics.as_dict()
        for metric, ref in HUMAN_REFERENCES.items():
            fp = float(values[metric])  # type: ignore[arg-type]
            hu = ref.at(run.target_speed_m_s)
            rows.append(
                ComparisonRow(
                    run.target_speed_m_s,
                    metric,
                    fp,
                    hu,
                    fp - hu,
                    metric in CONTROLLED_METRICS,
                    ref.basis,
                )
            )
    return rows


def compare_human(
    speeds: Sequence[float] = DEFAULT_SPEEDS,
    *,
    surface: SurfaceChoice = "auto",
    step_length: float | None = None,
    com_height: float = 1.0,
    dip: float = 0.03,
    step_width: float = 0.10,
    n_steps: int = 10,
) -> list[ComparisonRow]:
    """Plan flat-ground walks at ``speeds`` (m/s) and compare their gait metrics with humans.

    Scenario choices (module docstring): ``n_steps`` footholds on flat ground, step length from
    the human walk-ratio relation (or fixed ``step_length``, m), equal apex velocities found by
    secant iterations so that the steady mean forward speed equals the target, the automatic
    CoM surface at ``com_height`` (m) with a ``dip`` (m) — or ``surface="constant"`` — dual
    support 20 % of the step, steady step width ``step_width`` (m). Returns one
    :class:`ComparisonRow` per speed and metric (speed-major order). The planner is not tuned
    to the human numbers.
    """
    runs = [
        plan_walk(
            v,
            step_length=step_length,
            n_steps=n_steps,
            surface=surface,
            com_height=com_height,
            dip=dip,
            step_width=step_width,
        )
        for v in speeds
    ]
    return comparison_rows(runs)
