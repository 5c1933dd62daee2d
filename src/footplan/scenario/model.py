"""The scenario: what the designer gives (``docs/method.md`` §1), as frozen dataclasses.

A :class:`Scenario` is built from a file or a dictionary by :mod:`footplan.scenario.schema`,
which validates it once; the solvers trust it. Units are SI (m, s, kg, m/s²). Every field has
the name of the scenario file's key (``[com_surface] min_clearance`` is
``scenario.com_surface.min_clearance``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from footplan.terrain import Terrain

Side = Literal["left", "right"]


@dataclass(frozen=True, kw_only=True)
class DualSupportOverride:
    """Per-transition dual-support settings; ``None`` fields keep the scenario's."""

    enabled: bool | None = None
    fraction: float | None = None
    duration_s: float | None = None


@dataclass(frozen=True, kw_only=True)
class StepSpec:
    """One foothold and its apex keyframe.

    ``x`` and ``z`` are the sagittal position and height of the foothold (its CoP) in the world
    frame; ``y`` its lateral position, ``None`` when the planner solves it (``docs/method.md``
    §5); ``apex_velocity`` the forward CoM speed v_k > 0 when the CoM passes over the foot
    (x = x_k). ``z`` is ``None`` when it is read from the terrain at (x, y) — at the solved y
    for later steps. ``friction`` (μ) and ``normal`` (unit contact normal) default to the
    terrain's at the foothold, else the scenario's; ``dual_support`` overrides the dual-support
    phase of the transition *into* this step.
    """

    x: float
    z: float | None = None
    apex_velocity: float
    y: float | None = None
    friction: float | None = None
    normal: tuple[float, float, float] | None = None
    dual_support: DualSupportOverride | None = None

    @property
    def foot_z(self) -> float:
        """z of the foothold; the planner resolves omitted ones from the terrain first."""
        if self.z is None:
            raise ValueError("this step's z comes from the terrain: resolve the footholds first")
        return self.z


@dataclass(frozen=True, kw_only=True)
class AutoSurface:
    """The authors' automatic surface (``docs/method.md`` §1).

    Apex height over foot k is z_k + ``height``; between two apexes two straight lines through a
    kink at the sagittal mid-point, lowered by ``dip`` below the mean of the two apex heights.
    """

    height: float = 1.1
    dip: float = 0.03


BlendSetting = float | tuple[float, ...] | Literal["auto"]


@dataclass(frozen=True, kw_only=True)
class ComSurfaceSettings:
    """The CoM surface of motion z = h(x) (paper Eq. 7, ``docs/method.md`` §10).

    A polyline through ``points`` (x strictly increasing), or the ``auto`` construction (the
    default when neither is given), whose interior corners are blended: ``blend`` is one width
    (m) for every corner, a width per interior point, or ``"auto"`` — per corner the smallest
    width that keeps the total vertical ground force within [``min_load``, ``max_load``]·M·g
    at the plan's speed there. ``blend = 0`` keeps the kinks, which need vertical impulses no
    body can produce: it is refused unless ``allow_impulses`` (the paper's idealised model).
    ``min_clearance`` (m) is the least height of the CoM above the terrain.
    """

    points: tuple[tuple[float, float], ...] | None = None
    auto: AutoSurface | None = None
    min_clearance: float = 0.3
    blend: BlendSetting = "auto"
    min_load: float = 0.2
    max_load: float = 2.0
    allow_impulses: bool = False

    def __post_init__(self) -> None:
        if self.points is not None and self.auto is not None:
            raise ValueError("a CoM surface has points or an auto construction, not both")
        if self.points is None and self.auto is None:
            object.__setattr__(self, "auto", AutoSurface())


def polyline_x(settings: ComSurfaceSettings, steps: Sequence[StepSpec]) -> list[float]:
    """x of the CoM surface's polyline points: the given points, or, for the automatic
    surface, every foothold and every mid-point between two."""
    if settings.points is not None:
        return [p[0] for p in settings.points]
    xs = []
    for k, st in enumerate(steps):
        xs.append(st.x)
        if k + 1 < len(steps):
            xs.append(0.5 * (st.x + steps[k + 1].x))
    return xs


@dataclass(frozen=True, kw_only=True)
class LateralSettings:
    """Initial lateral state at apex 0 and the bounds of the lateral solve (``docs/method.md``
    §7).

    Step width is the signed lateral distance y_left − y_right between consecutive feet; it must
    lie in [``min_step_width``, ``max_step_width``]. ``max_com_speed_y`` bounds |ẏ| of the CoM.
    ``first_side`` is the side of step 0; ``None`` infers it from y_0 relative to ``com_y``.
    """

    com_y: float = 0.0
    com_vy: float = 0.0
    min_step_width: float = 0.0
    max_step_width: float = 0.6
    max_com_speed_y: float = 1.0
    first_side: Side | None = None


@dataclass(frozen=True, kw_only=True)
class DualSupportSettings:
    """Dual-support (multi-contact) transitions, ``docs/method.md`` §6.

    The phase lasts ``duration_s`` when given, else ``fraction`` of the step's duration with an
    instant switch (apex to apex). ``model`` is ``"dynamic"`` (the moving-pivot pendulum, forces
    realisable by the two feet) or ``"quintic"`` (the demo code's kinematic blend, for
    comparison). ``quintic_window`` is the blend window on each side of the switch, as a
    fraction of the single-support time on that side (the demo: 0.4).
    """

    enabled: bool = True
    fraction: float = 0.2
    duration_s: float | None = None
    model: Literal["dynamic", "quintic"] = "dynamic"
    quintic_window: float = 0.4


@dataclass(frozen=True, kw_only=True)
class SwingSettings:
    """Swing-foot trajectories (``docs/method.md`` §9): clearance over the terrain between the
    footholds (m), maximum foot speed (m/s), and the radius around each foothold where the foot
    is taking off or landing and the clearance does not apply (m)."""

    clearance: float = 0.1
    max_speed: float = 10.0
    contact_radius: float = 0.05


@dataclass(frozen=True, kw_only=True)
class LegSettings:
    """Leg-length bounds (m; ``None``: not checked) and the hip: CoM + ``hip_offset`` (world
    frame, m), each hip ±``hip_width``/2 laterally towards its side."""

    max_length: float | None = None
    min_length: float | None = None
    hip_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hip_width: float = 0.0


@dataclass(frozen=True, kw_only=True)
class ReplanSettings:
    """Replanning from a measured state (``docs/method.md`` §11): ``reach`` is the interval
    (m) of shifts x' − x_{k+1} of the next foothold from its planned x that the ``step_x``
    adjustment may use; ``min_touchdown_delay_s`` the least time after the measured instant at
    which an adjusted next foot may take load (the adjustments aim at the planned switch time,
    or this much later when that has passed)."""

    reach: tuple[float, float] = (-0.2, 0.3)
    min_touchdown_delay_s: float = 0.02


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A whole planning request."""

    steps: tuple[StepSpec, ...]
    name: str = "scenario"
    gravity: float = 9.81
    mass: float = 60.0
    friction: float = 0.6
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    com_surface: ComSurfaceSettings = field(default_factory=ComSurfaceSettings)
    lateral: LateralSettings = field(default_factory=LateralSettings)
    dual_support: DualSupportSettings = field(default_factory=DualSupportSettings)
    terrain: Terrain | None = None
    swing: SwingSettings = field(default_factory=SwingSettings)
    legs: LegSettings = field(default_factory=LegSettings)
    replan: ReplanSettings = field(default_factory=ReplanSettings)

    def friction_of(self, k: int) -> float:
        """μ of step k (its own, else the scenario's; terrain values are filled in when the
        footholds are resolved, :func:`footplan.planning.footholds.resolve_footholds`)."""
        mu = self.steps[k].friction
        return self.friction if mu is None else mu

    def normal_of(self, k: int) -> tuple[float, float, float]:
        """Unit contact normal of step k (its own, else the scenario's)."""
        n = self.steps[k].normal or self.normal
        norm = (n[0] ** 2 + n[1] ** 2 + n[2] ** 2) ** 0.5
        return (n[0] / norm, n[1] / norm, n[2] / norm)

    def dual_support_of(self, k: int) -> DualSupportSettings:
        """Settings of the transition k → k+1 (the override on step k+1 applied)."""
        base = self.dual_support
        o = self.steps[k + 1].dual_support
        if o is None:
            return base
        duration: float | None = o.duration_s
        if duration is None and o.fraction is None:
            duration = base.duration_s
        return DualSupportSettings(
            enabled=base.enabled if o.enabled is None else o.enabled,
            fraction=base.fraction if o.fraction is None else o.fraction,
            duration_s=duration,
            model=base.model,
            quintic_window=base.quintic_window,
        )


def blend_room(xs: Sequence[float], widths: Sequence[float]) -> list[str]:
    """What is wrong with blend ``widths`` of the interior corners of a polyline whose points
    are at ``xs``: blends that overlap, or that leave the surface's range (empty: they fit)."""
    half = [0.0, *(0.5 * w for w in widths), 0.0]
    problems = []
    for i in range(len(xs) - 1):
        if half[i] + half[i + 1] > xs[i + 1] - xs[i]:
            what = (
                f"the blends at points {i} and {i + 1}"
                if half[i] and half[i + 1]
                else f"the blend at point {i if half[i] else i + 1}"
            )
            end = i == 0 or i + 1 == len(xs) - 1
            where = "leaves the surface's range" if end and not (half[i] and half[i + 1]) else ""
            problems.append(
                f"{what} ({2 * half[i]:.4f} m and {2 * half[i + 1]:.4f} m wide) "
                f"{where or 'overlap'}: points {i} and {i + 1} are "
                f"{xs[i + 1] - xs[i]:.4f} m apart (x = {xs[i]:.4f} and {xs[i + 1]:.4f} m)"
            )
    return problems
