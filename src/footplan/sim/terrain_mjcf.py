"""The scenario's terrain as MJCF geoms (``docs/simulation.md`` §1).

The terrain is h_T(x, y) = max(base, features) + s·y (``docs/method.md`` §9). Every feature is
a solid reaching below the base plane, so the union of the solids has the upper envelope max(·):

* the base plane z = base + s·y — an infinite MuJoCo plane tilted about x by atan s;
* a block (flat top) or a ramp (z₀ + a(x − x₀)) with the slope added — a box whose top face
  lies in the plane z = z_r + a(x − x_r) + s·y: normal n = (−a, −s, 1)/‖·‖, edges along
  v = (0, 1, s)/‖·‖ (so the x edges stay at x₀ and x₁ exactly) and u = v × n;
* a height grid — a MuJoCo height field on the grid's lattice refined 4 times per cell
  (footplan's bilinear heights, s·y added): triangles within a fraction of a millimetre of the
  bilinear cells;
* no terrain — a ground plane when every foothold is level at one height, else a pad (a box
  0.3 m square, tilted to the step's normal) under each foothold above a floor.

The whole ground is built ``drop_m`` (the foot's radius r) lower, along its normal: the foot is
a ball whose centre is the point the leg pivots about and the ground's force acts through, so
the ball's centre — the plan's point foot — rests on the planned foothold. (With the ground at
the planned height the force would act r above the foothold and tip the trunk by r·f_x.)

Every terrain geom has μ = S·μ_feature (``friction_scale`` S) and priority over the feet, so a
contact's μ is the terrain's; cones are elliptic (set in :mod:`footplan.sim.mjcf`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from footplan.terrain import Block, HeightGrid, Ramp

if TYPE_CHECKING:
    from footplan.results.records import Plan

PAD_HALF_M = 0.15
GRID_REFINE = 4  # height-field nodes per grid cell and axis
GRIP_M = 0.02  # torsional and rolling friction, m: the foot grips like a small sole
TERRAIN_RGBA = ("0.62 0.58 0.52 1", "0.55 0.52 0.47 1")


@dataclass(frozen=True, kw_only=True)
class SceneBounds:
    """The x and y range the scene must cover (m) and the lowest terrain level below it."""

    x: tuple[float, float]
    y: tuple[float, float]
    z_low: float


@dataclass(frozen=True, kw_only=True)
class TerrainXml:
    """MJCF text: ``assets`` (height fields), ``geoms`` (in the world body); ``count`` geoms."""

    assets: str
    geoms: str
    count: int


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def _geom_attrs(mu: float) -> str:
    return (
        f'friction="{mu:.9g} {GRIP_M} {GRIP_M}" priority="1" condim="6" contype="0" '
        'conaffinity="1" group="0"'
    )


def planar_box(
    name: str,
    *,
    x: tuple[float, float],
    y: tuple[float, float],
    plane: tuple[float, float, float, float],
    z_low: float,
    mu: float,
    rgba: str,
    drop_m: float = 0.0,
) -> str:
    """A box whose top face lies in z = z_r + a(x − x_r) + s·y over x ∈ ``x`` (exact edges),
    y ∈ ``y``, reaching down to about ``z_low``; ``plane`` = (z_r, x_r, a, s); the face moved
    ``drop_m`` down along its normal."""
    z_r, x_r, a, s = plane
    z_r -= drop_m * math.sqrt(1.0 + a * a + s * s)
    n = np.array([-a, -s, 1.0]) / math.sqrt(1.0 + a * a + s * s)
    v = np.array([0.0, 1.0, s]) / math.sqrt(1.0 + s * s)
    u = np.cross(v, n)
    u /= np.linalg.norm(u)
    xc, yc = 0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1])
    zc = z_r + a * (xc - x_r) + s * yc
    half_u = 0.5 * (x[1] - x[0]) / u[0]
    half_v = 0.5 * (y[1] - y[0]) * math.sqrt(1.0 + s * s)
    half_n = max(0.05, 0.5 * (zc - z_low))
    centre = np.array([xc, yc, zc]) - half_n * n
    return (
        f'<geom name="{name}" type="box" pos="{_fmt(*centre)}" '
        f'size="{_fmt(half_u, half_v, half_n)}" xyaxes="{_fmt(*u, *v)}" rgba="{rgba}" '
        f"{_geom_attrs(mu)}/>"
    )


def _plane(
    name: str, *, z: float, slope_y: float, bounds: SceneBounds, mu: float, drop_m: float
) -> str:
    c = 1.0 / math.sqrt(1.0 + slope_y * slope_y)
    z -= drop_m / c
    xc = 0.5 * (bounds.x[0] + bounds.x[1])
    hx = 0.5 * (bounds.x[1] - bounds.x[0])
    hy = 0.5 * (bounds.y[1] - bounds.y[0])
    return (
        f'<geom name="{name}" type="plane" pos="{_fmt(xc, 0.0, z)}" size="{_fmt(hx, hy, 0.1)}" '
        f'xyaxes="1 0 0 0 {_fmt(c, slope_y * c)}" material="ground" {_geom_attrs(mu)}/>'
    )


def _grid(
    index: int, grid: HeightGrid, *, slope_y: float, z_low: float, mu: float, drop_m: float
) -> tuple[str, str]:
    """A height field on the grid's lattice refined :data:`GRID_REFINE` times (footplan's
    bilinear heights at the finer nodes, s·y added), so that MuJoCo's triangles stay within a
    fraction of a millimetre of the bilinear cells. MuJoCo's rows run along y, columns along
    x, the first row at the largest y; elevations are normalised to [0, 1] and scaled."""
    nx0, ny0 = grid.array.shape
    nx, ny = (nx0 - 1) * GRID_REFINE + 1, (ny0 - 1) * GRID_REFINE + 1
    xs = grid.x0 + (grid.dx / GRID_REFINE) * np.arange(nx)
    ys = grid.y0 + (grid.dy / GRID_REFINE) * np.arange(ny)
    xx, yy = np.meshgrid(xs, ys)  # (ny, nx): row j (y), column i (x)
    xx = np.clip(xx, grid.x0 + 1e-9, grid.x_range[1] - 1e-9)  # inside the lattice
    yy = np.clip(yy, grid.y0 + 1e-9, grid.y0 + (ny0 - 1) * grid.dy - 1e-9)
    surf = grid.surface(xx.ravel(), yy.ravel())
    gx, gy = surf.slope_x.reshape(ny, nx), surf.slope_y.reshape(ny, nx) + slope_y
    # lowered by drop_m along the local normal: r / n_z vertically
    z = surf.height.reshape(ny, nx) + slope_y * yy - drop_m * np.sqrt(1.0 + gx * gx + gy * gy)
    z_min, z_max = float(z.min()), float(z.max())
    span = max(z_max - z_min, 1e-6)
    data = np.clip((z[::-1] - z_min) / span, 0.0, 1.0) + 0.0  # first row: the largest y
    hx, hy = 0.5 * (nx0 - 1) * grid.dx, 0.5 * (ny0 - 1) * grid.dy
    base = max(0.05, z_min - z_low)
    name = f"terrain_grid_{index}"
    asset = (
        f'<hfield name="{name}" nrow="{ny}" ncol="{nx}" size="{_fmt(hx, hy, span, base)}" '
        f'elevation="{" ".join(f"{v:.7f}" for v in data.ravel())}"/>'
    )
    geom = (
        f'<geom name="{name}" type="hfield" hfield="{name}" '
        f'pos="{_fmt(grid.x0 + hx, grid.y0 + hy, z_min)}" rgba="{TERRAIN_RGBA[0]}" '
        f"{_geom_attrs(mu)}/>"
    )
    return asset, geom


def terrain_xml(
    plan: Plan, *, friction_scale: float, bounds: SceneBounds, drop_m: float
) -> TerrainXml:
    """The geoms of ``plan``'s terrain (or of its footholds when it has none), ``drop_m``
    below the scenario's along the normal."""
    scenario = plan.scenario
    terrain = scenario.terrain
    geoms: list[str] = []
    assets: list[str] = []
    if terrain is None:
        zs = [s.foot_position_world[2] for s in plan.steps]
        level = all(abs(z - zs[0]) < 1e-9 for z in zs) and all(
            abs(s.normal[2] - 1.0) < 1e-12 for s in plan.steps
        )
        mu = scenario.friction * friction_scale
        if level:
            geoms.append(
                _plane("terrain_ground", z=zs[0], slope_y=0.0, bounds=bounds, mu=mu, drop_m=drop_m)
            )
        else:
            floor = bounds.z_low
            geoms.append(
                _plane("terrain_floor", z=floor, slope_y=0.0, bounds=bounds, mu=mu, drop_m=drop_m)
            )
            for s in plan.steps:
                geoms.append(
                    _pad(
                        s.index,
                        s,
                        z_low=floor - 0.05,
                        friction_scale=friction_scale,
                        drop_m=drop_m,
                    )
                )
        return TerrainXml(assets="", geoms="\n".join(geoms), count=len(geoms))
    slope = terrain.lateral_slope
    base_mu = (terrain.friction if terrain.friction is not None else scenario.friction) * (
        friction_scale
    )
    geoms.append(
        _plane(
            "terrain_base",
            z=terrain.base_height,
            slope_y=slope,
            bounds=bounds,
            mu=base_mu,
            drop_m=drop_m,
        )
    )
    for i, feature in enumerate(terrain.features):
        mu_f = terrain.friction_of(i)
        mu = (scenario.friction if mu_f is None else mu_f) * friction_scale
        rgba = TERRAIN_RGBA[i % 2]
        if isinstance(feature, Block | Ramp):
            y = tuple(
                min(max(v, bounds.y[0]), bounds.y[1]) for v in feature.y
            )  # unbounded → the scene
            if isinstance(feature, Block):
                plane = (feature.top, feature.x[0], 0.0, slope)
            else:
                plane = (feature.z[0], feature.x[0], feature.slope, slope)
            geoms.append(
                planar_box(
                    f"terrain_{i}",
                    x=feature.x,
                    y=(y[0], y[1]),
                    plane=plane,
                    z_low=bounds.z_low,
                    mu=mu,
                    rgba=rgba,
                    drop_m=drop_m,
                )
            )
        elif isinstance(feature, HeightGrid):
            asset, geom = _grid(i, feature, slope_y=slope, z_low=bounds.z_low, mu=mu, drop_m=drop_m)
            assets.append(asset)
            geoms.append(geom)
        else:
            raise TypeError(
                f"the simulator has no MJCF geometry for terrain feature {type(feature).__name__}"
            )
    return TerrainXml(assets="\n".join(assets), geoms="\n".join(geoms), count=len(geoms))


def _pad(index: int, step: object, *, z_low: float, friction_scale: float, drop_m: float) -> str:
    """A square pad tilted to the step's normal, its top centre at the foothold."""
    from footplan.results.records import StepResult

    assert isinstance(step, StepResult)
    x, y, z = step.foot_position_world
    nx, ny, nz = step.normal
    a, s = -nx / nz, -ny / nz  # the plane z = z_f + a (x − x_f) + s (y − y_f)
    return planar_box(
        f"terrain_pad_{index}",
        x=(x - PAD_HALF_M, x + PAD_HALF_M),
        y=(y - PAD_HALF_M, y + PAD_HALF_M),
        plane=(z - s * y, x, a, s),
        z_low=z_low,
        mu=step.friction * friction_scale,
        rgba=TERRAIN_RGBA[index % 2],
        drop_m=drop_m,
    )
