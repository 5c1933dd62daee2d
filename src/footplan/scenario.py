"""The scenario: what the designer gives (SPEC §2), as frozen dataclasses.

A :class:`Scenario` is built from a file or a dictionary by :mod:`footplan.schema`, which
validates it once; the solvers trust it. Units are SI (m, s, kg, m/s²).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

Side = Literal["left", "right"]


@dataclass(frozen=True)
class StepSpec:
    """One foothold and its apex keyframe.

    ``x`` and ``z`` are the sagittal position and height of the foothold (its CoP) in the world
    frame; ``y`` its lateral position, ``None`` when the planner solves it (SPEC §7);
    ``apex_velocity`` the forward CoM speed v_k > 0 when the CoM passes over the foot (x = x_k).
    """

    x: float
    z: float
    apex_velocity: float
    y: float | None = None


@dataclass(frozen=True)
class SurfacePoints:
    """A piecewise-linear CoM surface z = h(x) through ``points`` (x strictly increasing)."""

    points: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class AutoSurface:
    """The authors' automatic surface (SPEC §2.3).

    Apex height over foot k is z_k + ``height``; between two apexes two straight lines through a
    kink at the sagittal mid-point, lowered by ``dip`` below the mean of the two apex heights.
    """

    height: float = 1.1
    dip: float = 0.03


SurfaceSpec = SurfacePoints | AutoSurface


@dataclass(frozen=True)
class LateralSettings:
    """Initial lateral state at apex 0 and the bounds of the lateral solve (SPEC §7).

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


@dataclass(frozen=True)
class DualSupportSettings:
    """Dual-support (multi-contact) transitions, SPEC §6. The core planner honours ``enabled``."""

    enabled: bool = False
    fraction: float = 0.2
    duration_s: float | None = None


@dataclass(frozen=True)
class Scenario:
    """A whole planning request."""

    steps: tuple[StepSpec, ...]
    name: str = "scenario"
    gravity: float = 9.81
    mass: float = 60.0
    com_surface: SurfaceSpec = field(default_factory=AutoSurface)
    lateral: LateralSettings = field(default_factory=LateralSettings)
    dual_support: DualSupportSettings = field(default_factory=DualSupportSettings)

    @property
    def step_count(self) -> int:
        return len(self.steps)
