"""The biped drawn on a plan: a trunk and, per leg, a thigh and a shank whose knee is solved by
two-link inverse kinematics from the hip to the planned foot (numpy only).

The planner's robot is a point mass on massless legs (``docs/method.md`` §3, §8): the legs are
*drawn*, not planned. The drawing keeps what the plan fixes and adds only what it does not:

* the hips are the planner's: hip = CoM + ``legs.hip_offset`` ± ``legs.hip_width``/2 laterally
  (:func:`footplan.contact.legs.hip_positions`), so the drawn hip-to-foot distance is the leg
  length the plan checks (``leg_length_left``/``_right`` of the samples, §8);
* the feet are the planned stance and swing feet;
* the knee is what the plan leaves free. With thigh length L₁, shank length L₂, hip H, foot F,
  d = ‖F − H‖ and u = (F − H)/d, the knee lies on the circle of points at L₁ from H and L₂ from
  F. Its distance along u from the hip and its distance from the hip-foot line are

      a = (L₁² − L₂² + d²) / (2d),    r = √(L₁² − a²),

  (then ‖K − H‖² = a² + r² = L₁² and ‖F − K‖² = (d − a)² + r² = L₂²), and the knee is put in
  the plane of the leg and the walking direction x̂, in front of the leg:

      K = H + a u + r b,    b = (x̂ − (x̂·u) u) / ‖x̂ − (x̂·u) u‖,

  so knees bend forward, as a human's do. A foot farther than L₁ + L₂ is out of reach: the
  knee is then put on the straight line at L₁ from the hip, and the frame is flagged
  (``overstretched``) rather than moving the foot — the picture shows what the plan asks.

Link lengths: L₁ = L₂ = ``legs.max_length``/2 when the scenario bounds the leg (a fully
stretched leg is then exactly the longest leg the plan allows), else half of
:data:`REACH_MARGIN` times the longest hip-to-foot distance of the walk (stance and swing), so
that no leg is ever fully stretched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.contact.legs import hip_positions
from footplan.scenario.model import LegSettings

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

REACH_MARGIN = 1.05
"""Default reach of a leg (thigh + shank) over the longest hip-to-foot distance of the walk."""
TRUNK_PER_LEG = 0.55
"""Trunk length (pelvis to shoulders) per leg reach, as in human proportions (drawing only)."""
FORWARD = np.array([1.0, 0.0, 0.0])
"""The walking direction the knees bend towards (world x, ``docs/method.md`` §1)."""


@dataclass(frozen=True, kw_only=True)
class BipedGeometry:
    """Lengths of the drawn biped (m) and where they come from (``source``)."""

    thigh_length_m: float
    shank_length_m: float
    trunk_length_m: float
    source: str

    @property
    def reach_m(self) -> float:
        """Thigh + shank: the longest hip-to-foot distance the drawn leg spans."""
        return self.thigh_length_m + self.shank_length_m


@dataclass(frozen=True, kw_only=True)
class LegChain:
    """One leg at n frames (world frame, m): hip, knee and foot (n × 3), and whether the foot
    was out of reach (the knee then lies straight on the hip-foot line)."""

    hip: FloatArray
    knee: FloatArray
    foot: FloatArray
    overstretched: BoolArray

    @property
    def reach_m(self) -> FloatArray:
        """‖foot − hip‖ per frame."""
        return np.asarray(np.linalg.norm(self.foot - self.hip, axis=1))


@dataclass(frozen=True, kw_only=True)
class BipedPoses:
    """The biped at n frames: CoM, pelvis (CoM + hip offset), shoulders (the trunk's top),
    both legs, and the geometry drawn."""

    time_s: FloatArray
    com: FloatArray
    pelvis: FloatArray
    shoulders: FloatArray
    left: LegChain
    right: LegChain
    geometry: BipedGeometry

    def __len__(self) -> int:
        return int(self.time_s.size)


def biped_geometry(legs: LegSettings, *, longest_leg_m: float) -> BipedGeometry:
    """Link lengths from ``legs.max_length``, else from the longest hip-to-foot distance (m)
    the walk needs (see the module docstring)."""
    if legs.max_length is not None:
        reach, source = float(legs.max_length), "legs.max_length"
    else:
        if not np.isfinite(longest_leg_m) or longest_leg_m <= 0.0:
            raise ValueError(f"longest_leg_m must be a positive length, not {longest_leg_m}")
        reach = REACH_MARGIN * float(longest_leg_m)
        source = f"default: {REACH_MARGIN:g} × the longest hip-to-foot distance"
    return BipedGeometry(
        thigh_length_m=0.5 * reach,
        shank_length_m=0.5 * reach,
        trunk_length_m=TRUNK_PER_LEG * reach,
        source=source,
    )


def two_link_knee(
    hip: FloatArray, foot: FloatArray, *, thigh_m: float, shank_m: float
) -> tuple[FloatArray, BoolArray]:
    """Knee positions (n × 3) of thigh ``thigh_m`` and shank ``shank_m`` from ``hip`` to
    ``foot`` (n × 3), bent towards +x, and whether each foot is out of reach.

    Closed form of the module docstring; a foot beyond L₁ + L₂ gets the knee on the straight
    hip-foot line at L₁ from the hip (flagged), one nearer than |L₁ − L₂| a fully folded knee.
    """
    delta = foot - hip
    d = np.linalg.norm(delta, axis=1)
    safe_d = np.where(d > 1e-12, d, 1.0)
    u = np.where(d[:, None] > 1e-12, delta / safe_d[:, None], np.array([0.0, 0.0, -1.0]))
    over = d > thigh_m + shank_m
    dc = np.clip(d, abs(thigh_m - shank_m), thigh_m + shank_m)
    dc = np.where(dc > 1e-12, dc, 1e-12)
    a = (thigh_m**2 - shank_m**2 + dc**2) / (2.0 * dc)
    r = np.sqrt(np.clip(thigh_m**2 - a**2, 0.0, None))
    bend = FORWARD - np.einsum("ij,j->i", u, FORWARD)[:, None] * u
    norm = np.linalg.norm(bend, axis=1)
    # a leg along x (never in a walk) bends towards +z instead
    up = np.array([0.0, 0.0, 1.0])
    fallback = up - np.einsum("ij,j->i", u, up)[:, None] * u
    bend = np.where(norm[:, None] > 1e-9, bend, fallback)
    bend /= np.linalg.norm(bend, axis=1)[:, None]
    knee = hip + np.where(over, thigh_m, a)[:, None] * u + np.where(over, 0.0, r)[:, None] * bend
    return knee, over


def biped_poses(
    legs: LegSettings,
    *,
    time_s: FloatArray,
    com: FloatArray,
    left_foot: FloatArray,
    right_foot: FloatArray,
    geometry: BipedGeometry | None = None,
    trunk_axis: FloatArray | None = None,
) -> BipedPoses:
    """The biped at the frames ``time_s`` from the CoM and feet (n × 3, world frame, m).

    ``geometry`` defaults to :func:`biped_geometry` for these frames; ``trunk_axis`` (n × 3
    unit vectors, pelvis to shoulders) to vertical — the plan's point mass has no
    orientation; a simulation's trunk has one.
    """
    com = np.asarray(com, dtype=float)
    hip_l, hip_r = hip_positions(legs, com)
    if geometry is None:
        longest = float(
            max(
                np.max(np.linalg.norm(left_foot - hip_l, axis=1)),
                np.max(np.linalg.norm(right_foot - hip_r, axis=1)),
            )
        )
        geometry = biped_geometry(legs, longest_leg_m=longest)
    chains = []
    for hip, foot in ((hip_l, left_foot), (hip_r, right_foot)):
        knee, over = two_link_knee(
            hip, foot, thigh_m=geometry.thigh_length_m, shank_m=geometry.shank_length_m
        )
        chains.append(LegChain(hip=hip, knee=knee, foot=np.asarray(foot), overstretched=over))
    pelvis = com + np.asarray(legs.hip_offset)
    axis = np.tile([0.0, 0.0, 1.0], (com.shape[0], 1)) if trunk_axis is None else trunk_axis
    return BipedPoses(
        time_s=np.asarray(time_s, dtype=float),
        com=com,
        pelvis=pelvis,
        shoulders=pelvis + geometry.trunk_length_m * axis,
        left=chains[0],
        right=chains[1],
        geometry=geometry,
    )
