"""The planner as a pipeline of named stages (``docs/method.md`` §3–10).

``plan()`` resolves the footholds on the terrain (:mod:`footplan.planning.footholds`) around
:func:`plan_resolved`, which runs, each stage a function from the records before it to its own:

0. the blend widths of the CoM surface's corners: given, or ``"auto"`` (estimated, then
   widened where the load check finds a corner short and planned again, ``docs/method.md``
   §10; :mod:`footplan.planning.blends`); kinks are refused unless ``allow_impulses``;
1. **surface** — the blended CoM surface, checked to cover every foothold;
2. **phase_curves** — the forward and backward phase curves of every transition
   (:mod:`footplan.planning.curves`: exact, or the paper's Eqs. 15–16);
3. **transitions** — their crossings, the instant switches (:mod:`footplan.planning.transition`);
4. **dual_support** — the dual phase of every transition that has one, shot onto the next
   curve (:mod:`footplan.planning.dual_transition`), else the instant switch: the hand-overs;
5. **stances** — the apex times and each foot's single-support motion;
6. **lateral** — the lateral foot placement and its checks (:mod:`footplan.planning.lateral`);
7. **schedule** — the step results, contact phases (quintic blends if asked for) and
   footholds (:mod:`footplan.planning.schedule`);
8. **swings** — the swing feet (:mod:`footplan.planning.swing`);
9. **contacts** — vertical load, forces, friction, legs and CoM clearance on the check grid
   (:mod:`footplan.contact`);
10. **assemble** — transition results and diagnostics (:mod:`footplan.planning.assemble`).

Each stage is timed; ``plan.diagnostics.timings_s`` holds the times by stage name.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any, ParamSpec, TypeVar

import numpy as np

from footplan.contact.check_grid import check_kinematics, probe_grid
from footplan.contact.clearance import check_com_clearance
from footplan.contact.friction import check_friction
from footplan.contact.legs import check_legs, leg_lengths
from footplan.contact.loads import contact_loads
from footplan.contact.vertical_load import check_vertical_load
from footplan.dynamics.paper_curve import check_paper_nodes
from footplan.dynamics.surface import surface_points
from footplan.errors import InfeasiblePlanError, ScenarioError, VerticalLoadError
from footplan.motion.footholds import feet_at
from footplan.motion.plan_motion import PlanMotion
from footplan.planning.assemble import ContactChecks, SolvedStages, assemble_plan
from footplan.planning.blends import MARGIN, auto_widths, kinks_refused
from footplan.planning.curves import instant_switches, phase_curves, timeline
from footplan.planning.dual_transition import dual_handovers
from footplan.planning.footholds import plan_on_terrain
from footplan.planning.lateral import solve_lateral
from footplan.planning.quintic_blend import quintic_windows
from footplan.planning.schedule import contact_schedule
from footplan.planning.surface import given_widths, surface_with
from footplan.planning.swing import plan_swings
from footplan.results.records import Plan
from footplan.scenario.model import ComSurfaceSettings, Scenario, blend_room

METHODS = ("exact", "paper")
DEFAULT_TIME_STEP = 1e-4
CHECK_ITERATIONS = 36  # internal-force iterations on the check grid
MAX_WIDTH_ROUNDS = 6  # "auto" blends: plans made at most while the load check widens a corner

P = ParamSpec("P")
R = TypeVar("R")
StageProgress = Callable[[str, int, int], None]  # (stage just done, stages done, stages in all)


def plan(
    scenario: Scenario,
    method: str = "exact",
    time_step: float = DEFAULT_TIME_STEP,
    *,
    contacts: bool = True,
    progress: StageProgress | None = None,
) -> Plan:
    """Plan the walk of ``scenario``.

    ``method="exact"`` (default) uses the closed forms of ``docs/method.md`` §3 on every
    surface segment; ``method="paper"`` the paper's time stepping (Eqs. 15–16) with
    ε = ``time_step`` seconds. Dual-support phases, when enabled, are integrated by Chebyshev
    collocation in both cases.

    ``contacts=False`` stops after the core solve — footholds, hand-over times, CoM motion and
    the lateral placement, with their checks — for fast replanning: no swing feet, and no
    friction, leg-length or terrain-clearance checks (``sample()`` still derives the contact
    forces from the motion, unchecked).

    ``progress(stage, done, total)`` is called as each stage ends (for a progress bar).

    Raises :class:`~footplan.errors.InfeasiblePlanError` (a subclass naming the step, with a
    remedy) when no motion satisfies the scenario.
    """
    if method not in METHODS:
        raise ScenarioError(
            f"unknown method {method!r}", location="method", remedy="use 'exact' or 'paper'"
        )
    if method == "paper" and not 1e-7 <= time_step <= 0.05:
        raise ScenarioError(
            f"time step {time_step!r} s is outside [1e-7, 0.05] s",
            location="time_step",
            remedy="the paper used 1e-4 s",
        )
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            return plan_on_terrain(
                scenario,
                lambda resolved: plan_resolved(
                    resolved,
                    method=method,
                    time_step_s=time_step,
                    contacts=contacts,
                    progress=progress,
                ),
            )
    except (ArithmeticError, ValueError, FloatingPointError, np.linalg.LinAlgError) as err:
        raise InfeasiblePlanError(
            f"the dynamics of this scenario cannot be integrated in floating point "
            f"({type(err).__name__}: {err}); its numbers are outside the range of a walk",
            step=None,
            remedy="check the units and magnitudes of step lengths, heights and apex velocities",
        ) from None


class StageClock:
    """Runs stages and records how long each took (s), by name; tells ``progress`` (stage,
    stages done, ``total``) as each ends."""

    def __init__(self, progress: StageProgress | None = None, *, total: int = 0) -> None:
        self.timings_s: dict[str, float] = {}
        self.start = time.perf_counter()
        self.progress = progress
        self.total = total

    def run(self, name: str, stage: Callable[P, R], *args: P.args, **kwargs: P.kwargs) -> R:
        tic = time.perf_counter()
        out = stage(*args, **kwargs)
        self.timings_s[name] = time.perf_counter() - tic
        if self.progress is not None:
            self.progress(name, len(self.timings_s), max(self.total, len(self.timings_s)))
        return out

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self.start


def plan_resolved(
    scenario: Scenario,
    *,
    method: str,
    time_step_s: float,
    contacts: bool = True,
    progress: StageProgress | None = None,
) -> Plan:
    """Plan a scenario whose footholds all have their z (see :func:`plan`): the blend widths
    (given, or ``"auto"``: estimated, then widened where the plan's load check finds a corner
    short, ``docs/method.md`` §10), then the stages of the module docstring."""
    start = time.perf_counter()
    options: dict[str, Any] = {
        "method": method,
        "time_step_s": time_step_s,
        "contacts": contacts,
        "progress": progress,
    }
    widths = given_widths(scenario)
    if widths is not None:
        refused = kinks_refused(scenario, widths)
        if refused is not None:
            raise refused
        return _plan_stages(scenario, widths, **options)
    widths = auto_widths(scenario)
    polyline = [p[0] for p in surface_points(scenario.com_surface, scenario.steps)]
    last: VerticalLoadError | None = None
    for _ in range(MAX_WIDTH_ROUNDS):
        try:
            result = _plan_stages(scenario, widths, **options)
        except VerticalLoadError as err:
            if err.corner is None or err.required_width is None:
                raise
            wider = list(widths)
            wider[err.corner - 1] = max(wider[err.corner - 1], MARGIN * err.required_width)
            if blend_room(polyline, wider):
                raise
            widths, last = tuple(wider), err
            continue
        diagnostics = replace(result.diagnostics, compute_time_s=time.perf_counter() - start)
        return replace(result, diagnostics=diagnostics)
    assert last is not None  # (every round that did not return widened a corner)
    raise _widening_failed(last, widths)


def _widening_failed(err: VerticalLoadError, widths: tuple[float, ...]) -> VerticalLoadError:
    """The load error of the last plan, once widening blends stopped helping: near that corner
    the lines themselves (with the moving pivot of a dual phase) need about that load."""
    assert err.corner is not None
    return VerticalLoadError(
        f"{err.message}; widening the blend at com_surface point {err.corner} to "
        f"{widths[err.corner - 1]:.4f} m over {MAX_WIDTH_ROUNDS} plans did not bring it "
        "within bounds: the CoM surface's lines there ask for nearly that load themselves",
        step=err.step if err.step is not None else 0,
        time_s=err.time_s,
        load=err.load,
        bound=err.bound,
        corner=err.corner,
        remedy=(
            f"lower the apex velocities around step {err.step}, reshape the CoM surface near "
            "that point (a smaller change of slope), or relax com_surface.min_load / max_load"
        ),
    )


def _plan_stages(
    scenario: Scenario,
    widths: tuple[float, ...],
    *,
    method: str,
    time_step_s: float,
    contacts: bool,
    progress: StageProgress | None = None,
) -> Plan:
    """The stages of the module docstring on the surface with these blend widths."""
    clock = StageClock(progress, total=10 if contacts else 8)
    surface = clock.run("surface", surface_with, scenario, widths)
    if method == "paper":  # a node count past the cap is refused before the integration
        feet = [(st.x, st.foot_z, st.apex_velocity) for st in scenario.steps]
        check_paper_nodes(surface, feet, gravity=scenario.gravity, time_step=time_step_s)
    curves = clock.run(
        "phase_curves", phase_curves, surface, scenario, method=method, time_step_s=time_step_s
    )
    switches = clock.run(
        "transitions", instant_switches, surface, scenario, curves, time_step_s=time_step_s
    )
    handovers = clock.run("dual_support", dual_handovers, surface, scenario, curves, switches)
    times = clock.run("stances", timeline, curves, handovers)
    lateral = clock.run("lateral", solve_lateral, scenario, times)
    windows = quintic_windows(scenario, times.apex_times_s, switches)
    schedule = clock.run(
        "schedule", contact_schedule, scenario, surface, times, lateral, quintic_windows=windows
    )
    motion, checks = schedule.motion, ContactChecks.skipped()
    if contacts:
        swings = clock.run("swings", plan_swings, schedule.steps, scenario.terrain, scenario.swing)
        motion = replace(motion, swings=swings)
        checks = clock.run("contacts", check_contacts, motion, scenario.com_surface)
    stages = SolvedStages(
        scenario=scenario,
        switches=switches,
        timeline=times,
        lateral=lateral,
        steps=schedule.steps,
        motion=motion,
        quintic=schedule.quintic,
        checks=checks,
    )
    result = clock.run(
        "assemble",
        assemble_plan,
        stages,
        method=method,
        time_step_s=time_step_s,
        timings_s=clock.timings_s,
    )
    diagnostics = replace(
        result.diagnostics, compute_time_s=clock.elapsed_s, timings_s=dict(clock.timings_s)
    )
    return replace(result, diagnostics=diagnostics)


def check_contacts(motion: PlanMotion, settings: ComSurfaceSettings) -> ContactChecks:
    """Vertical load, forces, friction cones, leg lengths and CoM clearance on the check grid
    (one physical rule per check, :mod:`footplan.contact`)."""
    probe = probe_grid(motion)
    kin = check_kinematics(motion, probe)
    load = check_vertical_load(motion, kin, min_load=settings.min_load, max_load=settings.max_load)
    loads = contact_loads(motion, kin, iterations=CHECK_ITERATIONS)
    friction = check_friction(motion, kin, loads, probe=probe)
    lengths = leg_lengths(motion.legs, kin.position, feet_at(motion.footholds, (), kin.time_s))
    legs = check_legs(
        motion.legs,
        lengths,
        time_s=kin.time_s,
        stance_step=kin.stance_step,
        sides=motion.footholds.side,
    )
    clearance = check_com_clearance(motion.terrain, kin, settings.min_clearance)
    return ContactChecks(friction, legs, clearance, load)
