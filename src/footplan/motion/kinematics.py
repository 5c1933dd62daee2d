"""Evaluate a plan at arbitrary times: CoM motion, CoP, contact forces and margins."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from footplan.contact.forces import friction_margin, net_force, split_dual
from footplan.contact.legs import leg_lengths
from footplan.dynamics.surface import surface_arrays
from footplan.motion.schedule import BlendPhase, Phase, SinglePhase
from footplan.results.trajectory import Trajectory

if TYPE_CHECKING:
    from footplan.results.records import Plan


def phase_index(phases: Sequence[Phase], times: np.ndarray) -> np.ndarray:
    """Index of the phase holding each time (the later phase at a shared boundary)."""
    ends = np.array([p.end_time_s for p in phases[:-1]])
    return np.searchsorted(ends, times, side="right")


def kinematics_at(
    plan: Plan, times: Sequence[float] | np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CoM position, velocity and acceleration (n × 3) only — no contact forces."""
    t = np.asarray(times, dtype=float)
    pos, vel, acc = np.empty((t.size, 3)), np.empty((t.size, 3)), np.empty((t.size, 3))
    which = phase_index(plan.phases, t)
    for i in np.unique(which):
        mask = which == i
        p, v, a = _phase_kinematics(plan, plan.phases[int(i)], t[mask])
        pos[mask], vel[mask], acc[mask] = p, v, a
    return pos, vel, acc


def _phase_kinematics(
    plan: Plan, ph: Phase, ti: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x, vx, ax = ph.sagittal(ti)
    y, vy, ay = ph.lateral(ti)
    if isinstance(ph, BlendPhase):
        z, vz, az = ph.vertical(ti)
    else:
        z, slope = surface_arrays(plan.surface, x)
        vz, az = slope * vx, slope * ax
    return (
        np.column_stack((x, y, z)),
        np.column_stack((vx, vy, vz)),
        np.column_stack((ax, ay, az)),
    )


def sample_at(plan: Plan, times: Sequence[float] | np.ndarray, rate_hz: float) -> Trajectory:
    """Evaluate ``plan`` at ``times`` (s, within [0, duration]), forces included.

    Kinematics are evaluated phase by phase; the contact forces of all single-support samples,
    and the split of all two-contact samples, are then computed in one vectorised pass each.
    """
    t = np.asarray(times, dtype=float)
    n = t.size
    pos, vel, acc = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    load = np.full(n, np.nan)
    stance = np.empty(n, dtype=np.int64)
    phase_name = np.empty(n, dtype="<U6")
    which = phase_index(plan.phases, t)
    for i in np.unique(which):
        ph = plan.phases[int(i)]
        mask = which == i
        pos[mask], vel[mask], acc[mask] = _phase_kinematics(plan, ph, t[mask])
        phase_name[mask] = ph.kind
        stance[mask] = ph.step
        if not isinstance(ph, SinglePhase):
            load[mask] = ph.load_ratio(t[mask])
    return with_contacts(plan, rate_hz, t, pos, vel, acc, stance, phase_name, load)


def with_contacts(
    plan: Plan,
    rate_hz: float,
    t: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    acc: np.ndarray,
    stance: np.ndarray,
    phase_name: np.ndarray,
    load: np.ndarray,
    *,
    iterations: int = 44,
    swing_feet: bool = True,
) -> Trajectory:
    """Add the contact forces, CoP, internal force, margins and feet to sampled kinematics
    (``swing_feet=False``: feet in the air are left NaN, for checks that need only contacts)."""
    sc = plan.scenario
    n = t.size
    feet = np.array([s.foot_position_world for s in plan.steps])
    normals = np.array([sc.normal_of(k) for k in range(len(plan.steps))])
    mus = np.array([sc.friction_of(k) for k in range(len(plan.steps))])
    left = np.array([s.side == "left" for s in plan.steps])
    force = net_force(sc.mass, sc.gravity, acc)
    f_left, f_right = np.zeros((n, 3)), np.zeros((n, 3))
    m_left, m_right = np.full(n, np.nan), np.full(n, np.nan)
    internal = np.zeros(n)
    residual = np.zeros(n)
    cop = feet[stance].copy()
    single = phase_name == "single"
    k = stance[single]
    margin = friction_margin(force[single], normals[k], mus[k])
    _assign(left[k], single, force[single], margin, f_left, f_right, m_left, m_right)
    residual[single] = np.linalg.norm(_cross(feet[k] - pos[single], force[single]), axis=1)
    two = ~single
    if two.any():
        k = stance[two]
        s = load[two]
        q_t, q_l = feet[k], feet[k + 1]
        cop[two] = (1.0 - s)[:, None] * q_t + s[:, None] * q_l
        f_t, f_l, tau, m_t, m_l = split_dual(
            force[two],
            s,
            q_t,
            q_l,
            normals[k],
            mus[k],
            normals[k + 1],
            mus[k + 1],
            iterations=iterations,
        )
        _assign(left[k], two, f_t, m_t, f_left, f_right, m_left, m_right)
        _assign(left[k + 1], two, f_l, m_l, f_left, f_right, m_left, m_right)
        internal[two] = tau
        d = q_l - q_t
        d /= np.linalg.norm(d, axis=1)[:, None]
        residual[two] = np.abs(np.einsum("ij,ij->i", _cross(q_t - pos[two], force[two]), d))
    lp, lv, rp, rv, lc, rc = feet_at(plan, t, swing_feet=swing_feet)
    ll, lr = leg_lengths(plan, pos, lp, rp, lc, rc)
    return Trajectory(
        rate_hz,
        t,
        pos,
        vel,
        acc,
        stance,
        phase_name,
        cop,
        load,
        f_left,
        f_right,
        internal,
        m_left,
        m_right,
        residual,
        lp,
        lv,
        rp,
        rv,
        ll,
        lr,
    )


def feet_at(plan: Plan, t: np.ndarray, *, swing_feet: bool = True) -> tuple[np.ndarray, ...]:
    """(left position, left velocity, right position, right velocity, left in contact, right
    in contact): each foot stands on its foothold during its contact and follows its swing
    otherwise."""
    n = t.size
    out = {
        s: (np.full((n, 3), np.nan), np.zeros((n, 3)), np.zeros(n, dtype=bool))
        for s in ("left", "right")
    }
    for side, (pos, _, contact) in out.items():
        # one foot's contacts follow each other in time: the last to start before t holds it
        own = [st for st in plan.steps if st.side == side]
        if not own:
            continue
        starts = np.array([st.contact_start_time_s for st in own])
        ends = np.array([st.contact_end_time_s for st in own])
        i = np.searchsorted(starts, t, side="right") - 1
        on = (i >= 0) & (t <= ends[np.maximum(i, 0)])
        contact |= on
        pos[on] = np.array([st.foot_position_world for st in own])[i[on]]
    for w in plan.swings if swing_feet else ():
        pos, vel, contact = out[w.side]
        on = (t >= w.lift_off_time_s) & (t <= w.touch_down_time_s) & ~contact
        if on.any():
            p, v, _ = w.state_at(t[on])
            pos[on], vel[on] = p, v
    (lp, lv, lc), (rp, rv, rc) = out["left"], out["right"]
    return lp, lv, rp, rv, lc, rc


def _assign(
    is_left: np.ndarray,
    mask: np.ndarray,
    force: np.ndarray,
    margin: np.ndarray,
    f_left: np.ndarray,
    f_right: np.ndarray,
    m_left: np.ndarray,
    m_right: np.ndarray,
) -> None:
    """Write the rows selected by ``mask`` into the left or right arrays, per sample."""
    rows = np.flatnonzero(mask)
    lr, rr = rows[is_left], rows[~is_left]
    f_left[lr], m_left[lr] = force[is_left], margin[is_left]
    f_right[rr], m_right[rr] = force[~is_left], margin[~is_left]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a × b (np.cross costs more than the arithmetic on short arrays)."""
    return np.column_stack(
        (
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        )
    )
