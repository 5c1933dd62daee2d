"""The scenario schema (pydantic), validated once at the boundary (SPEC §2).

``scenario_from_dict`` turns a mapping (parsed TOML, YAML or JSON) into a frozen
:class:`~footplan.scenario.Scenario`, or raises one :class:`ScenarioError` that lists every
problem as ``field: what is wrong``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from footplan.errors import ScenarioError
from footplan.scenario import (
    AutoSurface,
    DualSupportOverride,
    DualSupportSettings,
    LateralSettings,
    Scenario,
    StepSpec,
    SurfacePoints,
)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


# Coordinates beyond ±10 km are a unit mistake, not a walk; bounding them keeps cosh/sinh finite.
Coordinate = Annotated[float, Field(ge=-1e4, le=1e4)]


Friction = Annotated[float, Field(gt=0.0, le=10.0)]


class DualOverrideModel(_Model):
    enabled: bool | None = None
    fraction: float | None = Field(default=None, gt=0.0, lt=1.0)
    duration: float | None = Field(default=None, gt=0.0, le=10.0)

    @model_validator(mode="after")
    def _one_length(self) -> DualOverrideModel:
        if self.fraction is not None and self.duration is not None:
            raise ValueError("give 'fraction' or 'duration', not both")
        return self


def _unit_normal(v: tuple[float, float, float] | None) -> tuple[float, float, float] | None:
    if v is None:
        return v
    norm = math.sqrt(sum(c * c for c in v))
    if norm < 1e-9:
        raise ValueError("the contact normal must be a non-zero vector")
    if v[2] / norm <= 0.0:
        raise ValueError("the contact normal must point up (positive z component)")
    return (v[0] / norm, v[1] / norm, v[2] / norm)


class StepModel(_Model):
    x: Coordinate
    z: Coordinate
    apex_velocity: float = Field(gt=0.0, le=20.0)
    y: Coordinate | None = None
    friction: Friction | None = None
    normal: tuple[float, float, float] | None = None
    dual_support: DualOverrideModel | None = None

    _normal = field_validator("normal")(_unit_normal)


class AutoSurfaceModel(_Model):
    height: float = Field(default=1.1, gt=0.0, le=10.0)
    dip: float = Field(default=0.03, ge=-1.0, le=1.0)


class ComSurfaceModel(_Model):
    points: list[tuple[Coordinate, Coordinate]] | None = None
    auto: AutoSurfaceModel | None = None

    @field_validator("points")
    @classmethod
    def _increasing(cls, v: list[tuple[float, float]] | None) -> list[tuple[float, float]] | None:
        if v is None:
            return v
        if len(v) < 2:
            raise ValueError("needs at least two [x, z] points")
        for i in range(1, len(v)):
            if not v[i][0] > v[i - 1][0]:
                raise ValueError(
                    f"x must increase strictly: point {i} has x = {v[i][0]} after {v[i - 1][0]}"
                )
        return v

    @model_validator(mode="after")
    def _one_form(self) -> ComSurfaceModel:
        if (self.points is None) == (self.auto is None):
            raise ValueError("give exactly one of 'points' or 'auto'")
        return self


class LateralModel(_Model):
    com_y: Coordinate = 0.0
    com_vy: float = Field(default=0.0, ge=-10.0, le=10.0)
    min_step_width: float = Field(default=0.0, ge=-1.0, le=5.0)
    max_step_width: float = Field(default=0.6, gt=0.0, le=5.0)
    max_com_speed_y: float = Field(default=1.0, gt=0.0)
    first_side: Literal["left", "right"] | None = None

    @model_validator(mode="after")
    def _bounds(self) -> LateralModel:
        if self.min_step_width > self.max_step_width:
            raise ValueError(
                f"min_step_width ({self.min_step_width}) must not exceed "
                f"max_step_width ({self.max_step_width})"
            )
        return self


class DualSupportModel(_Model):
    enabled: bool = True
    fraction: float = Field(default=0.2, gt=0.0, lt=1.0)
    duration: float | None = Field(default=None, gt=0.0, le=10.0)
    model: Literal["dynamic", "quintic"] = "dynamic"
    quintic_window: float = Field(default=0.4, gt=0.0, lt=1.0)


class ScenarioModel(_Model):
    name: str = "scenario"
    gravity: float = Field(default=9.81, gt=0.0, le=100.0)
    mass: float = Field(default=60.0, gt=0.0, le=1e5)
    friction: Friction = 0.6
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    steps: list[StepModel] = Field(min_length=2)
    com_surface: ComSurfaceModel | None = None
    lateral: LateralModel = LateralModel()
    dual_support: DualSupportModel = DualSupportModel()

    _normal = field_validator("normal")(_unit_normal)

    @model_validator(mode="after")
    def _steps(self) -> ScenarioModel:
        if self.steps[0].y is None:
            raise ValueError("steps[0].y is required (the lateral position of the first foot)")
        for k in range(1, len(self.steps)):
            if not self.steps[k].x > self.steps[k - 1].x:
                raise ValueError(
                    f"steps[{k}].x = {self.steps[k].x} must be greater than "
                    f"steps[{k - 1}].x = {self.steps[k - 1].x} (footholds go forward)"
                )
        return self

    def to_scenario(self) -> Scenario:
        surface: SurfacePoints | AutoSurface
        cs = self.com_surface
        if cs is not None and cs.points is not None:
            surface = SurfacePoints(tuple((float(x), float(z)) for x, z in cs.points))
        elif cs is not None and cs.auto is not None:
            surface = AutoSurface(cs.auto.height, cs.auto.dip)
        else:
            surface = AutoSurface()
        lat = self.lateral
        ds = self.dual_support
        return Scenario(
            steps=tuple(
                StepSpec(
                    s.x,
                    s.z,
                    s.apex_velocity,
                    s.y,
                    s.friction,
                    s.normal,
                    None
                    if s.dual_support is None
                    else DualSupportOverride(
                        s.dual_support.enabled, s.dual_support.fraction, s.dual_support.duration
                    ),
                )
                for s in self.steps
            ),
            name=self.name,
            gravity=self.gravity,
            mass=self.mass,
            friction=self.friction,
            normal=self.normal,
            com_surface=surface,
            lateral=LateralSettings(
                lat.com_y,
                lat.com_vy,
                lat.min_step_width,
                lat.max_step_width,
                lat.max_com_speed_y,
                lat.first_side,
            ),
            dual_support=DualSupportSettings(
                ds.enabled, ds.fraction, ds.duration, ds.model, ds.quintic_window
            ),
        )


def _field_path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + part
    return out or "(top level)"


def format_validation_error(err: ValidationError) -> str:
    lines = []
    for e in err.errors(include_url=False):
        msg = e["msg"].removeprefix("Value error, ")
        lines.append(f"{_field_path(tuple(e['loc']))}: {msg}")
    return "\n  ".join(lines)


def scenario_from_dict(data: Any, *, source: str = "scenario") -> Scenario:
    """Validate a parsed scenario mapping; raise :class:`ScenarioError` naming source and fields."""
    if not isinstance(data, dict):
        raise ScenarioError(
            f"the scenario must be a table/mapping at the top level, not {type(data).__name__}",
            location=source,
        )
    try:
        model = ScenarioModel.model_validate(data)
    except ValidationError as err:
        n = err.error_count()
        raise ScenarioError(
            f"{n} invalid field{'s' if n > 1 else ''}:\n  {format_validation_error(err)}",
            location=source,
            remedy="see the scenario schema in README.md",
        ) from None
    return model.to_scenario()


# The built-in default: rough terrain of 8 steps in the style of the authors' demo (SPEC §9):
# 0.6 m steps, heights changing by 0.1–0.3 m, apex 0.6 m/s slowing to 0.3 and 0.05 m/s.
DEFAULT_SCENARIO: dict[str, Any] = {
    "name": "default-rough-terrain",
    "steps": [
        {"x": -0.11, "y": -0.04, "z": 0.0, "apex_velocity": 0.6},
        {"x": 0.49, "z": 0.15, "apex_velocity": 0.6},
        {"x": 1.09, "z": 0.40, "apex_velocity": 0.6},
        {"x": 1.69, "z": 0.22, "apex_velocity": 0.6},
        {"x": 2.29, "z": -0.05, "apex_velocity": 0.6},
        {"x": 2.89, "z": 0.10, "apex_velocity": 0.6},
        {"x": 3.49, "z": 0.30, "apex_velocity": 0.3},
        {"x": 4.09, "z": 0.15, "apex_velocity": 0.05},
    ],
    "com_surface": {"auto": {"height": 1.1, "dip": 0.03}},
}


def default_scenario() -> Scenario:
    """The built-in scenario used when no file is given."""
    return scenario_from_dict(DEFAULT_SCENARIO, source="<built-in default>")
