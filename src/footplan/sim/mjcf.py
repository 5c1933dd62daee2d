"""The MJCF model of a plan (``docs/simulation.md`` §1): the prismatic-pendulum biped on the
scenario's terrain, with the planned footholds and CoM path drawn as sites (no physics).

The biped: a free trunk (a box's inertia, mass M less the legs') and two legs, each a hip ball
joint (three torque motors), a prismatic leg (one force motor) and a round foot on a passive
ball joint, so that the foot turns on the leg's end instead of rolling on the ground: a point
foot. The hips are at CoM + ``legs.hip_offset`` ± ``legs.hip_width``/2 (the scenario's, as the
planner uses them). Pure text: nothing here imports MuJoCo.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from footplan.sim.reference import SIDES, ReferenceTable
from footplan.sim.settings import SimulationSettings
from footplan.sim.terrain_mjcf import SceneBounds, terrain_xml

if TYPE_CHECKING:
    from footplan.results.records import Plan

Point = tuple[float, float, float]
LEG_MARGIN_M = 0.15
SIDE_RGBA = {"left": "0.12 0.37 0.75 1", "right": "0.84 0.15 0.16 1"}
MARKER_RGBA = {"left": "0.12 0.37 0.75 0.6", "right": "0.84 0.15 0.16 0.6"}
COM_PATH_RGBA = "0.1 0.1 0.1 0.55"
COM_MARKER_STEP_S = 0.08


@dataclass(frozen=True, kw_only=True)
class BipedModel:
    """The MJCF text and the numbers the engine needs to set the body up.

    ``hips_trunk`` are the hip positions in the trunk frame (whose origin is the trunk's CoM);
    ``leg_range_m`` the prismatic joints' range (hip to foot centre); masses in kg, the trunk's
    principal inertia in kg·m². The ground is ``foot_radius_m`` below the scenario's, so that
    the foot's centre is the plan's foot point (:mod:`footplan.sim.terrain_mjcf`).
    """

    xml: str
    total_mass_kg: float
    trunk_mass_kg: float
    trunk_inertia: Point
    hips_trunk: tuple[Point, Point]
    leg_range_m: tuple[float, float]
    foot_radius_m: float
    terrain_geoms: int


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def hip_positions(plan: Plan) -> tuple[Point, Point]:
    """Left and right hip relative to the CoM (``docs/method.md`` §8: CoM + offset ± width/2)."""
    legs = plan.scenario.legs
    ox, oy, oz = legs.hip_offset
    half = 0.5 * legs.hip_width
    return (ox, oy + half, oz), (ox, oy - half, oz)


def leg_range(table: ReferenceTable, hips: tuple[Point, Point]) -> tuple[float, float]:
    """The prismatic range that holds every planned hip-to-foot distance, stance and swing,
    with a margin of :data:`LEG_MARGIN_M` (the foot's centre is the planned foot point)."""
    lengths = []
    for side in range(2):
        centre = table.foot_position[:, side]
        hip = table.com_position + np.asarray(hips[side])
        lengths.append(np.linalg.norm(centre - hip, axis=1))
    all_l = np.concatenate(lengths)
    return max(0.1, float(all_l.min()) - LEG_MARGIN_M), float(all_l.max()) + LEG_MARGIN_M


def scene_bounds(plan: Plan, table: ReferenceTable) -> SceneBounds:
    """x and y covered by the walk (1 m beyond on each side) and a level under the terrain."""
    pts = np.concatenate((table.com_position, table.foot_position.reshape(-1, 3)))
    x = (float(pts[:, 0].min()) - 1.0, float(pts[:, 0].max()) + 1.0)
    y = (float(pts[:, 1].min()) - 1.5, float(pts[:, 1].max()) + 1.5)
    terrain = plan.scenario.terrain
    z_low = float(table.foot_position[:, :, 2].min()) - 0.3
    if terrain is not None:
        levels = [terrain.base_height, z_low]
        xs = np.linspace(x[0], x[1], 200)
        for yy in (y[0], y[1]):
            levels.append(float(np.min(terrain.height(xs, np.full_like(xs, yy)))))
        z_low = min(v for v in levels if math.isfinite(v)) - 0.3
    return SceneBounds(x=x, y=y, z_low=z_low)


def _leg(side: str, hip: Point, *, settings: SimulationSettings, leg: tuple[float, float]) -> str:
    b = settings.body
    thigh_len, shank_len = 0.45, 0.55
    tube_len = max(shank_len, leg[1] - thigh_len + 0.05)  # drawn: reaches the outer tube
    i_thigh = b.thigh_mass_kg * thigh_len**2 / 12.0 + b.thigh_mass_kg * 0.04**2 / 4.0
    i_thigh_axial = 0.5 * b.thigh_mass_kg * 0.035**2
    i_shank = b.shank_mass_kg * shank_len**2 / 12.0
    i_shank_axial = 0.5 * b.shank_mass_kg * 0.02**2
    i_foot = 0.4 * b.foot_mass_kg * b.foot_radius_m**2
    rgba = SIDE_RGBA[side]
    ankle = 'damping="0.0005" armature="0.00002"'
    return f"""
    <body name="{side}_thigh" pos="{_fmt(*hip)}">
      <joint name="{side}_hip" type="ball" armature="0.0005"/>
      <inertial pos="0 0 {-b.thigh_com_m:.9g}" mass="{b.thigh_mass_kg:.9g}"
                diaginertia="{_fmt(i_thigh, i_thigh, i_thigh_axial)}"/>
      <geom name="{side}_thigh" type="capsule" fromto="0 0 0 0 0 {-thigh_len}" size="0.04"
            rgba="{rgba}" contype="0" conaffinity="0"/>
      <body name="{side}_shank">
        <joint name="{side}_leg" type="slide" axis="0 0 -1" limited="true"
               range="{_fmt(*leg)}" armature="0.0005"/>
        <inertial pos="0 0 0.2" mass="{b.shank_mass_kg:.9g}"
                  diaginertia="{_fmt(i_shank, i_shank, i_shank_axial)}"/>
        <geom name="{side}_shank" type="capsule" fromto="0 0 0 0 0 {tube_len:.6g}" size="0.022"
              rgba="0.75 0.75 0.78 1" contype="0" conaffinity="0"/>
        <body name="{side}_foot">
          <joint name="{side}_ankle_x" type="hinge" axis="1 0 0" {ankle}/>
          <joint name="{side}_ankle_y" type="hinge" axis="0 1 0" {ankle}/>
          <inertial pos="0 0 0" mass="{b.foot_mass_kg:.9g}"
                    diaginertia="{_fmt(i_foot, i_foot, i_foot)}"/>
          <geom name="{side}_foot" type="sphere" size="{b.foot_radius_m:.9g}" rgba="{rgba}"
                friction="0.01 0.0001 0.0001" condim="6" contype="1" conaffinity="0"/>
        </body>
      </body>
    </body>"""


def _markers(plan: Plan, table: ReferenceTable, drop_m: float) -> str:
    """Sites (no physics): a disc on the ground under every planned foothold (the ground is
    ``drop_m`` below it) and the planned CoM path."""
    out = []
    for s in plan.steps:
        n = np.asarray(s.normal)
        pos = np.asarray(s.foot_position_world) - (drop_m - 0.003) * n
        out.append(
            f'<site name="foothold_{s.index}" type="cylinder" pos="{_fmt(*pos)}" '
            f'size="0.06 0.002" zaxis="{_fmt(*n)}" rgba="{MARKER_RGBA[s.side]}"/>'
        )
    every = max(1, round(COM_MARKER_STEP_S / table.step_s))
    com = table.com_position[::every]
    for i in range(len(com) - 1):
        a, b = com[i], com[i + 1]
        out.append(
            f'<site name="com_path_{i}" type="capsule" fromto="{_fmt(*a, *b)}" size="0.006" '
            f'rgba="{COM_PATH_RGBA}"/>'
        )
    return "\n    ".join(out)


def biped_model(
    plan: Plan, table: ReferenceTable, settings: SimulationSettings, *, markers: bool = True
) -> BipedModel:
    """The MJCF model of ``plan`` (its reference tabulated in ``table``) under ``settings``."""
    b = settings.body
    total = plan.scenario.mass
    trunk_mass = total - 2.0 * b.leg_mass_kg
    if trunk_mass <= 0.5 * total:
        raise ValueError("the legs weigh more than half the plan's mass: lighten them")
    sx, sy, sz = b.trunk_size_m
    inertia = (
        trunk_mass * (sy * sy + sz * sz) / 12.0,
        trunk_mass * (sx * sx + sz * sz) / 12.0,
        trunk_mass * (sx * sx + sy * sy) / 12.0,
    )
    hips = hip_positions(plan)
    leg = leg_range(table, hips)
    bounds = scene_bounds(plan, table)
    terrain = terrain_xml(
        plan, friction_scale=settings.friction_scale, bounds=bounds, drop_m=b.foot_radius_m
    )
    g = plan.scenario.gravity
    legs = "".join(_leg(side, hips[i], settings=settings, leg=leg) for i, side in enumerate(SIDES))
    motors = []
    hip_limit = b.hip_torque_limit_nm
    for side in SIDES:
        for k, axis in enumerate("xyz"):
            gear = ["0"] * 6
            gear[k] = "1"
            motors.append(
                f'<motor name="{side}_hip_{axis}" joint="{side}_hip" gear="{" ".join(gear)}" '
                f'forcelimited="true" forcerange="{_fmt(-hip_limit, hip_limit)}"/>'
            )
        motors.append(
            f'<motor name="{side}_leg" joint="{side}_leg" forcelimited="true" '
            f'forcerange="{_fmt(-b.leg_force_limit_n, b.leg_force_limit_n)}"/>'
        )
    xml = f"""<mujoco model="footplan {plan.scenario.name}">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{settings.time_step_s:.9g}" gravity="0 0 {-g:.9g}" integrator="implicitfast"
          cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="1024" numslices="12" numstacks="6"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <default>
    <geom solref="0.004 2" solimp="0.95 0.99 0.001"/>
  </default>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.85 0.95" rgb2="0.35 0.45 0.6"
             width="256" height="256"/>
    <texture name="checker" type="2d" builtin="checker" rgb1="0.78 0.76 0.72"
             rgb2="0.68 0.66 0.62" width="256" height="256"/>
    <material name="ground" texture="checker" texrepeat="8 8" texuniform="true"/>
    {terrain.assets}
  </asset>
  <worldbody>
    <light name="sun" pos="{_fmt(0.5 * (bounds.x[0] + bounds.x[1]), 0.0, 6.0)}" dir="0.3 0.2 -1"
           directional="true" castshadow="true"/>
    {terrain.geoms}
    {_markers(plan, table, b.foot_radius_m) if markers else ""}
    <body name="trunk">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="{trunk_mass:.9g}" diaginertia="{_fmt(*inertia)}"/>
      <geom name="trunk" type="box" size="{_fmt(0.5 * sx, 0.5 * sy, 0.5 * sz)}"
            pos="0 0 {0.25 * sz:.9g}" rgba="0.85 0.85 0.88 1" contype="1" conaffinity="0"/>{legs}
    </body>
  </worldbody>
  <actuator>
    {chr(10).join("    " + m for m in motors).strip()}
  </actuator>
</mujoco>
"""
    return BipedModel(
        xml=xml,
        total_mass_kg=total,
        trunk_mass_kg=trunk_mass,
        trunk_inertia=inertia,
        hips_trunk=hips,
        leg_range_m=leg,
        foot_radius_m=b.foot_radius_m,
        terrain_geoms=terrain.count,
    )
