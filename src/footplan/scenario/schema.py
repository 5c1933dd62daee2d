"""The scenario schema (pydantic), validated once at the boundary (``docs/method.md`` §2).

``scenario_from_dict`` turns a mapping (parsed TOML, YAML or JSON) into a frozen
:class:`~footplan.scenario.Scenario`, or raises one :class:`ScenarioError` that lists every
problem as ``field: what is wrong``.
"""

from __future__ import annotations

import math
import warnings
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from footplan.errors import FootplanDeprecationWarning, ScenarioError
from footplan.scenario.generators import rough_blocks
from footplan.scenario.limits import check_grid_cells, check_step_count
from footplan.scenario.model import (
    AutoSurface,
    ComSurfaceSettings,
    DualSupportOverride,
    DualSupportSettings,
    LateralSettings,
    LegSettings,
    ReplanSettings,
    Scenario,
    StepSpec,
    SwingSettings,
    blend_room,
    polyline_x,
)
from footplan.terrain import Block, HeightGrid, Ramp, Terrain, terrain_of


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


# Numbers must be numbers: an integer is a float, but a bool (``apex_velocity = true``) or a
# string (``x = "0.6"``) is refused, as is anything but true/false for a switch. Every number
# and switch of the schema, in lists, tuples and nested tables too, is one of these two.
Real = Annotated[float, Strict()]
Flag = Annotated[bool, Strict()]

# Coordinates beyond ±10 km are a unit mistake, not a walk; bounding them keeps cosh/sinh finite.
Coordinate = Annotated[Real, Field(ge=-1e4, le=1e4)]


Friction = Annotated[Real, Field(gt=0.0, le=10.0)]


def _renamed(data: Any, old: str, new: str, where: str) -> Any:
    """Accept the key ``old`` (deprecated) as ``new``, with a deprecation warning."""
    if isinstance(data, dict) and old in data:
        if new in data:
            raise ValueError(f"give '{new}' only ('{old}' is its deprecated name)")
        warnings.warn(
            f"{where}{old} is deprecated: name it {where}{new} (the old name is accepted until "
            "the next release)",
            FootplanDeprecationWarning,
            stacklevel=2,
        )
        data = {(new if k == old else k): v for k, v in data.items()}
    return data


class DualOverrideModel(_Model):
    enabled: Flag | None = None
    fraction: Real | None = Field(default=None, gt=0.0, lt=1.0)
    duration_s: Real | None = Field(default=None, gt=0.0, le=10.0)

    @model_validator(mode="before")
    @classmethod
    def _old_duration(cls, data: Any) -> Any:
        return _renamed(data, "duration", "duration_s", "steps[].dual_support.")

    @model_validator(mode="after")
    def _one_length(self) -> DualOverrideModel:
        if self.fraction is not None and self.duration_s is not None:
            raise ValueError("give 'fraction' or 'duration_s', not both")
        return self

    def to_override(self) -> DualSupportOverride:
        return DualSupportOverride(**self.model_dump())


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
    z: Coordinate | None = None
    apex_velocity: Real = Field(ge=1e-3, le=20.0)
    y: Coordinate | None = None
    friction: Friction | None = None
    normal: tuple[Real, Real, Real] | None = None
    dual_support: DualOverrideModel | None = None

    _normal = field_validator("normal")(_unit_normal)

    def to_step(self) -> StepSpec:
        return StepSpec(
            x=self.x,
            z=self.z,
            apex_velocity=self.apex_velocity,
            y=self.y,
            friction=self.friction,
            normal=self.normal,
            dual_support=None if self.dual_support is None else self.dual_support.to_override(),
        )


class AutoSurfaceModel(_Model):
    height: Real = Field(default=1.1, ge=0.05, le=10.0)
    dip: Real = Field(default=0.03, ge=-1.0, le=1.0)


class ComSurfaceModel(_Model):
    points: list[tuple[Coordinate, Coordinate]] | None = None
    auto: AutoSurfaceModel | None = None
    min_clearance: Real = Field(default=0.3, ge=0.0, le=5.0)
    blend: Any = None  # "auto", a width (m) or a list of widths; checked by _blend
    min_load: Real = Field(default=0.2, ge=0.0, lt=1.0)
    max_load: Real = Field(default=2.0, gt=1.0, le=20.0)
    allow_impulses: Flag = False

    @field_validator("blend")
    @classmethod
    def _blend(cls, v: Any) -> Any:
        if v is None or v == "auto":
            return v
        items = v if isinstance(v, list) else [v]
        for i, w in enumerate(items):
            where = f"[{i}] " if isinstance(v, list) else ""
            if isinstance(w, bool) or not isinstance(w, int | float):
                raise ValueError(
                    f'{where}must be "auto", a width in m or a list of widths, not {w!r}'
                )
            if not math.isfinite(w) or w < 0.0 or w > 10.0:
                raise ValueError(f"{where}a blend width must be within [0, 10] m, not {w!r}")
        return [float(w) for w in v] if isinstance(v, list) else float(v)

    @field_validator("allow_impulses")
    @classmethod
    def _impulses(cls, v: bool, info: ValidationInfo) -> bool:
        blend = info.data.get("blend")  # (validated before: it is declared first)
        if v and blend is not None and blend != "auto":
            widths = blend if isinstance(blend, list) else [blend]
            if any(w > 0.0 for w in widths):
                raise ValueError(
                    "true keeps the surface's kinks: it needs com_surface.blend = 0 (or no "
                    "blend); a blended surface has no impulses to allow"
                )
        if v and blend == "auto":
            raise ValueError('true keeps the kinks: it cannot go with com_surface.blend = "auto"')
        return v

    def blend_setting(self) -> float | tuple[float, ...] | str:
        """The blend widths as the planner takes them (no blend given: "auto", or 0 — the
        kinks — when impulses are allowed)."""
        if self.blend is None:
            return 0.0 if self.allow_impulses else "auto"
        return tuple(self.blend) if isinstance(self.blend, list) else self.blend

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
        if self.points is not None and self.auto is not None:
            raise ValueError("give one of 'points' or 'auto', not both")
        return self


class LateralModel(_Model):
    com_y: Coordinate = 0.0
    com_vy: Real = Field(default=0.0, ge=-10.0, le=10.0)
    min_step_width: Real = Field(default=0.0, ge=-1.0, le=5.0)
    max_step_width: Real = Field(default=0.6, gt=0.0, le=5.0)
    max_com_speed_y: Real = Field(default=1.0, gt=0.0)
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
    enabled: Flag = True
    fraction: Real = Field(default=0.2, gt=0.0, lt=1.0)
    duration_s: Real | None = Field(default=None, gt=0.0, le=10.0)
    model: Literal["dynamic", "quintic"] = "dynamic"
    quintic_window: Real = Field(default=0.4, gt=0.0, lt=1.0)

    @model_validator(mode="before")
    @classmethod
    def _old_duration(cls, data: Any) -> Any:
        return _renamed(data, "duration", "duration_s", "dual_support.")


Interval2 = tuple[Coordinate, Coordinate]


def _ordered(v: tuple[float, float]) -> tuple[float, float]:
    if not v[1] > v[0]:
        raise ValueError(f"the interval [{v[0]}, {v[1]}] must have its end after its start")
    return v


class BlockModel(_Model):
    x: Interval2
    top: Coordinate
    y: Interval2 | None = None
    friction: Friction | None = None

    _x = field_validator("x")(_ordered)


class RampModel(_Model):
    x: Interval2
    z: Interval2
    y: Interval2 | None = None
    friction: Friction | None = None

    @field_validator("x")
    @classmethod
    def _x_order(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _ordered(v)


class GridModel(_Model):
    x0: Coordinate
    y0: Coordinate
    dx: Real = Field(gt=0.0, le=100.0)
    dy: Real = Field(gt=0.0, le=100.0)
    heights: list[list[Coordinate]] | None = None
    file: str | None = None
    friction: Friction | None = None

    @model_validator(mode="after")
    def _shape(self) -> GridModel:
        if self.heights is None:
            raise ValueError(
                "give 'heights' (rows along x, columns along y) or a 'file' (.csv or .npy) "
                "in a scenario file"
            )
        if len(self.heights) < 2 or any(len(r) != len(self.heights[0]) for r in self.heights):
            raise ValueError("'heights' must be a rectangular array of at least 2 × 2")
        if len(self.heights[0]) < 2:
            raise ValueError("'heights' must be a rectangular array of at least 2 × 2")
        return self


class TerrainModel(_Model):
    base_height: Coordinate = 0.0
    lateral_slope: Real = Field(default=0.0, ge=-5.0, le=5.0)
    friction: Friction | None = None
    blocks: list[BlockModel] = []
    ramps: list[RampModel] = []
    grid: GridModel | None = None

    def to_terrain(self) -> Terrain:
        inf = math.inf
        return terrain_of(
            base_height=self.base_height,
            lateral_slope=self.lateral_slope,
            friction=self.friction,
            blocks=tuple(Block(b.x, b.top, b.y or (-inf, inf), b.friction) for b in self.blocks),
            ramps=tuple(Ramp(r.x, r.z, r.y or (-inf, inf), r.friction) for r in self.ramps),
            grid=None
            if self.grid is None or self.grid.heights is None
            else HeightGrid(
                self.grid.x0,
                self.grid.y0,
                self.grid.dx,
                self.grid.dy,
                tuple(tuple(row) for row in self.grid.heights),
                self.grid.friction,
            ),
        )


class SwingModel(_Model):
    clearance: Real = Field(default=0.1, ge=0.0, le=2.0)
    max_speed: Real = Field(default=10.0, gt=0.0, le=50.0)
    contact_radius: Real = Field(default=0.05, ge=0.0, le=1.0)


class LegsModel(_Model):
    max_length: Real | None = Field(default=None, gt=0.0, le=10.0)
    min_length: Real | None = Field(default=None, ge=0.0, le=10.0)
    hip_offset: tuple[Real, Real, Real] = (0.0, 0.0, 0.0)
    hip_width: Real = Field(default=0.0, ge=0.0, le=2.0)

    @model_validator(mode="after")
    def _bounds(self) -> LegsModel:
        if (
            self.max_length is not None
            and self.min_length is not None
            and self.min_length >= self.max_length
        ):
            raise ValueError("min_length must be below max_length")
        return self


class ReplanModel(_Model):
    reach: tuple[Real, Real] = (-0.2, 0.3)
    min_touchdown_delay_s: Real = Field(default=0.02, ge=0.0, le=1.0)

    @field_validator("reach")
    @classmethod
    def _reach(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not all(math.isfinite(w) and -5.0 <= w <= 5.0 for w in v):
            raise ValueError(f"reach must be two shifts within [-5, 5] m, not {list(v)}")
        if not v[0] <= 0.0 <= v[1]:
            raise ValueError(
                f"reach = [{v[0]}, {v[1]}] must contain 0 (the planned foothold): "
                "[shortest shift, longest shift] in m"
            )
        return v


class ScenarioModel(_Model):
    name: str = "scenario"
    generator: dict[str, Any] | None = None  # provenance of generated files; not used
    gravity: Real = Field(default=9.81, gt=0.0, le=100.0)
    mass: Real = Field(default=60.0, gt=0.0, le=1e5)
    friction: Friction = 0.6
    normal: tuple[Real, Real, Real] = (0.0, 0.0, 1.0)
    steps: list[StepModel] = Field(min_length=2)
    com_surface: ComSurfaceModel | None = None
    lateral: LateralModel = LateralModel()
    dual_support: DualSupportModel = DualSupportModel()
    terrain: TerrainModel | None = None
    swing: SwingModel = SwingModel()
    legs: LegsModel = LegsModel()
    replan: ReplanModel = ReplanModel()

    _normal = field_validator("normal")(_unit_normal)

    @model_validator(mode="after")
    def _steps(self) -> ScenarioModel:
        if self.steps[0].y is None:
            raise ValueError("steps[0].y is required (the lateral position of the first foot)")
        if self.terrain is None:
            missing = [k for k, st in enumerate(self.steps) if st.z is None]
            if missing:
                raise ValueError(
                    f"steps{missing}: z is missing and there is no [terrain] to read it from"
                )
        for k in range(1, len(self.steps)):
            if self.steps[k].x - self.steps[k - 1].x > 100.0:
                raise ValueError(
                    f"steps[{k}].x is {self.steps[k].x - self.steps[k - 1].x:.1f} m after "
                    f"steps[{k - 1}].x; a step longer than 100 m is not a walk"
                )
            if not self.steps[k].x > self.steps[k - 1].x:
                raise ValueError(
                    f"steps[{k}].x = {self.steps[k].x} must be greater than "
                    f"steps[{k - 1}].x = {self.steps[k - 1].x} (footholds go forward)"
                )
        self._check_blends()
        return self

    def _check_blends(self) -> None:
        """Blend widths: one per interior point of the polyline, and fitting between points."""
        cs = self.com_surface or ComSurfaceModel()
        if cs.blend is None or cs.blend == "auto":
            return
        surface = ComSurfaceSettings(
            points=None if cs.points is None else tuple((x, z) for x, z in cs.points)
        )
        xs = polyline_x(surface, [s.to_step() for s in self.steps])
        corners = len(xs) - 2
        if isinstance(cs.blend, list) and len(cs.blend) != corners:
            raise ValueError(
                f"com_surface.blend lists {len(cs.blend)} widths, but the CoM surface has "
                f"{corners} interior points (one width each)"
            )
        widths = cs.blend if isinstance(cs.blend, list) else [cs.blend] * corners
        problems = blend_room(xs, widths)
        if problems:
            raise ValueError(
                "com_surface.blend: " + "; ".join(problems) + ' (narrow them, or use "auto")'
            )

    def to_scenario(self) -> Scenario:
        cs = self.com_surface or ComSurfaceModel()
        ds = self.dual_support
        return Scenario(
            steps=tuple(s.to_step() for s in self.steps),
            name=self.name,
            gravity=self.gravity,
            mass=self.mass,
            friction=self.friction,
            normal=self.normal,
            com_surface=ComSurfaceSettings(
                points=None if cs.points is None else tuple((x, z) for x, z in cs.points),
                auto=None if cs.auto is None else AutoSurface(**cs.auto.model_dump()),
                min_clearance=cs.min_clearance,
                blend=cs.blend_setting(),  # type: ignore[arg-type]
                min_load=cs.min_load,
                max_load=cs.max_load,
                allow_impulses=cs.allow_impulses,
            ),
            lateral=LateralSettings(**self.lateral.model_dump()),
            dual_support=DualSupportSettings(**ds.model_dump()),
            terrain=None if self.terrain is None else self.terrain.to_terrain(),
            swing=SwingSettings(**self.swing.model_dump()),
            legs=LegSettings(**self.legs.model_dump()),
            replan=ReplanSettings(**self.replan.model_dump()),
        )


def _field_path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            # a key with a newline or another control character is quoted (repr escapes it)
            out += ("." if out else "") + (part if part.isprintable() else repr(part))
    return out or "(top level)"


def format_validation_error(err: ValidationError) -> str:
    lines = []
    for e in err.errors(include_url=False):
        msg = e["msg"].removeprefix("Value error, ")
        # the whole-scenario checks name their own fields (steps[k].x, com_surface.blend, …)
        lines.append(f"{_field_path(tuple(e['loc']))}: {msg}" if e["loc"] else msg)
    return "\n  ".join(lines)


def _check_caps(data: dict[str, Any], source: str) -> None:
    """The caps of :mod:`footplan.scenario.limits` on the raw mapping, before the (per-item)
    validation: the number of steps and of inline grid cells."""
    steps = data.get("steps")
    if isinstance(steps, list):
        check_step_count(len(steps), location=f"{source}: steps")
    terrain = data.get("terrain")
    grid = terrain.get("grid") if isinstance(terrain, dict) else None
    heights = grid.get("heights") if isinstance(grid, dict) else None
    if isinstance(heights, list | tuple) and heights:
        columns = max(len(row) if isinstance(row, list | tuple) else 1 for row in heights)
        check_grid_cells(len(heights), columns, location=f"{source}: terrain.grid.heights")


def scenario_from_dict(data: Any, *, source: str = "scenario") -> Scenario:
    """Validate a parsed scenario mapping; raise :class:`ScenarioError` naming source and fields."""
    if not isinstance(data, dict):
        raise ScenarioError(
            f"the scenario must be a table/mapping at the top level, not {type(data).__name__}",
            location=source,
        )
    _check_caps(data, source)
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


# The built-in default: the authors' very rough random blocks (``docs/method.md`` §9), 8 steps,
# seed 2012 — the same scenario as examples/rough_blocks_random.toml.
DEFAULT_SCENARIO: dict[str, Any] = rough_blocks(8, 2012)


def default_scenario() -> Scenario:
    """The built-in scenario used when no file is given."""
    return scenario_from_dict(DEFAULT_SCENARIO, source="<built-in default>")
