"""The ground's forces on each foot along a plan's motion (``docs/method.md`` §6).

From sampled CoM kinematics: the net force F = M(p̈ + g e_z); in single support the stance foot
carries it; in a two-foot phase it is split at the load ratio s with the internal force that
maximises the worst friction margin (:func:`footplan.contact.forces.split_dual`). Also the
(virtual) CoP and the moment about the CoM that no point forces at the contacts can produce:
zero for the dynamic models, generally not for the quintic blend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.contact.forces import friction_margin, net_force, split_dual
from footplan.motion.kinematics import Kinematics
from footplan.motion.plan_motion import PlanMotion

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class ContactLoads:
    """Per sample (world frame, N, N·m): the ground force on each foot (0 in the air), the
    internal force τ along the line between the feet, the friction margins μ(n·f) − ‖f_t‖ (NaN
    in the air), the (virtual) centre of pressure and the moment residual."""

    cop: FloatArray
    force_left: FloatArray
    force_right: FloatArray
    internal_force: FloatArray
    friction_margin_left: FloatArray
    friction_margin_right: FloatArray
    moment_residual: FloatArray

    @property
    def friction_margin_min(self) -> FloatArray:
        """The smaller margin of the feet in contact."""
        return np.asarray(np.fmin(self.friction_margin_left, self.friction_margin_right))


def contact_loads(motion: PlanMotion, kin: Kinematics, *, iterations: int = 44) -> ContactLoads:
    """The loads at the samples ``kin`` of ``motion`` (``iterations`` bounds the internal-force
    solve, :func:`~footplan.contact.forces.split_dual`)."""
    feet = motion.footholds.position_world
    normals, mus = motion.footholds.normal, motion.footholds.friction
    left = motion.footholds.is_left
    n = len(kin)
    stance, pos = kin.stance_step, kin.position
    force = net_force(motion.mass, motion.gravity, kin.acceleration)
    f_left, f_right = np.zeros((n, 3)), np.zeros((n, 3))
    m_left, m_right = np.full(n, np.nan), np.full(n, np.nan)
    internal = np.zeros(n)
    residual = np.zeros(n)
    cop = feet[stance].copy()
    single = kin.phase == "single"
    k = stance[single]
    margin = friction_margin(force[single], normals[k], mus[k])
    _assign(left[k], single, force[single], margin, into=(f_left, f_right, m_left, m_right))
    residual[single] = np.linalg.norm(_cross(feet[k] - pos[single], force[single]), axis=1)
    two = ~single
    if two.any():
        k = stance[two]
        s = kin.load_ratio[two]
        q_t, q_l = feet[k], feet[k + 1]
        cop[two] = (1.0 - s)[:, None] * q_t + s[:, None] * q_l
        f_t, f_l, tau, m_t, m_l = split_dual(
            force[two],
            s,
            q_t,
            q_l,
            normal_trailing=normals[k],
            mu_trailing=mus[k],
            normal_leading=normals[k + 1],
            mu_leading=mus[k + 1],
            iterations=iterations,
        )
        _assign(left[k], two, f_t, m_t, into=(f_left, f_right, m_left, m_right))
        _assign(left[k + 1], two, f_l, m_l, into=(f_left, f_right, m_left, m_right))
        internal[two] = tau
        d = q_l - q_t
        d /= np.linalg.norm(d, axis=1)[:, None]
        residual[two] = np.abs(np.einsum("ij,ij->i", _cross(q_t - pos[two], force[two]), d))
    return ContactLoads(
        cop=cop,
        force_left=f_left,
        force_right=f_right,
        internal_force=internal,
        friction_margin_left=m_left,
        friction_margin_right=m_right,
        moment_residual=residual,
    )


def _assign(
    is_left: NDArray[np.bool_],
    mask: NDArray[np.bool_],
    force: FloatArray,
    margin: FloatArray,
    *,
    into: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> None:
    """Write the rows selected by ``mask`` into the left or right (force, margin) arrays."""
    f_left, f_right, m_left, m_right = into
    rows = np.flatnonzero(mask)
    lr, rr = rows[is_left], rows[~is_left]
    f_left[lr], m_left[lr] = force[is_left], margin[is_left]
    f_right[rr], m_right[rr] = force[~is_left], margin[~is_left]


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise a × b (np.cross costs more than the arithmetic on short arrays)."""
    return np.column_stack(
        (
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        )
    )
