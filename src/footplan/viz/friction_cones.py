"""Friction cones at the footholds, and how much of them a force uses (numpy only).

A foot's ground force f lies inside its friction cone iff its tangential part is at most μ times
its normal part (``docs/method.md`` §6): ‖f − (n·f) n‖ ≤ μ (n·f). The cone drawn at a foothold
has its apex at the foothold, its axis along the contact normal n and half-angle atan μ. The
*friction use* ‖f_t‖ / (μ f_n) is 0 for a force along the normal and 1 on the cone's surface;
the margin the planner reports, μ f_n − ‖f_t‖ (N), is ≥ 0 exactly when the use is ≤ 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from footplan.viz.terrain_mesh import TriangleMesh

FloatArray = NDArray[np.float64]

CONE_HEIGHT_M = 0.15
"""Height of a drawn cone along its normal (m; a drawing size, not a physical one)."""


def orthonormal_basis(normal: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(n̂, e₁, e₂): the unit normal and two unit vectors completing a right-handed frame."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return n, e1, np.cross(n, e1)


def friction_cone(
    apex: FloatArray,
    normal: FloatArray,
    friction: float,
    *,
    height_m: float = CONE_HEIGHT_M,
    segments: int = 24,
) -> TriangleMesh:
    """The cone {apex + s n + ρ (cos φ e₁ + sin φ e₂) : 0 ≤ s ≤ height, ρ ≤ μ s} as an open
    triangle fan (apex, then ``segments`` rim points at s = height, ρ = μ·height)."""
    if friction <= 0.0 or segments < 3:
        raise ValueError("friction must be positive and segments at least 3")
    n, e1, e2 = orthonormal_basis(normal)
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    radius = friction * height_m
    rim = (
        np.asarray(apex, dtype=float)
        + height_m * n
        + radius * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    )
    vertices = np.vstack((apex, rim))
    k = np.arange(segments)
    faces = np.column_stack((np.zeros(segments, dtype=np.int64), 1 + k, 1 + (k + 1) % segments))
    return TriangleMesh(vertices=vertices, faces=faces.astype(np.int64))


def friction_use(force: FloatArray, normal: FloatArray, friction: FloatArray) -> FloatArray:
    """‖f_t‖ / (μ f_n) per row of ``force`` (n × 3) with its ``normal`` (n × 3) and μ (n);
    NaN where the normal force is not positive (a foot in the air)."""
    fn = np.einsum("ij,ij->i", force, normal)
    ft = np.linalg.norm(force - fn[:, None] * normal, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(fn > 0.0, ft / (friction * np.where(fn > 0.0, fn, 1.0)), np.nan)
