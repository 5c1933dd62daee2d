"""Run a plan in MuJoCo (``docs/simulation.md``): build the model, set the body on the plan's
initial state, step physics and controller together, log, and stop at the plan's end or a fall.

Each step of ``time_step_s``: ``mj_step1`` (kinematics, contacts, bias forces at time t), the
controller's torques from that state, ``mj_step2`` (contact forces at t, integration to
t + dt). The contact forces logged at t are the ones the engine solved for that state.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from footplan.extras import require
from footplan.sim.balance import balance_gains
from footplan.sim.controller import Command, Controller, LegState, SensedState
from footplan.sim.metrics import SimulationLog, SimulationMetrics, simulation_metrics
from footplan.sim.mjcf import BipedModel, biped_model
from footplan.sim.reference import SIDES, PlanReference, Reference, ReferenceTable
from footplan.sim.replanning import (
    ReplanRecord,
    replan_from_measurement,
    single_support_step,
    too_late,
)
from footplan.sim.settings import SimulationSettings, check_push

if TYPE_CHECKING:
    from footplan.results.records import Plan

FloatArray = NDArray[np.float64]
INIT_ITERATIONS = 6


def load_mujoco() -> ModuleType:
    """``import mujoco``, or :class:`~footplan.errors.MissingDependencyError` (exit 2) naming
    ``pip install 'footplan[sim]'``.

    Offscreen rendering is chosen when MuJoCo is first imported: unless ``MUJOCO_GL`` is set
    it is set to ``egl`` here (:mod:`footplan.sim.video` picks a working one first)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    return require("mujoco", extra="sim", feature="footplan simulate")


@dataclass(frozen=True, kw_only=True)
class SimulationResult:
    """A finished run: its settings, metrics, log, the model it ran, and the video frames'
    joint positions (``frame_qpos``, one row per frame at ``settings.video_fps``; empty
    without a video). ``push_delta_v`` is the CoM velocity change the push made (m/s);
    ``replan`` what the replanning after it did, ``replanned_plan`` the plan the controller
    switched to (``None``: it kept the original)."""

    settings: SimulationSettings
    metrics: SimulationMetrics
    log: SimulationLog
    model: BipedModel
    frame_qpos: FloatArray
    frame_times_s: FloatArray
    push_delta_v: tuple[float, float, float] | None
    replan: ReplanRecord
    replanned_plan: Plan | None = None


@dataclass(frozen=True)
class _Ids:
    trunk_body: int
    trunk_geom: int
    foot_bodies: tuple[int, int]
    thigh_bodies: tuple[int, int]
    foot_geoms: tuple[int, int]
    hip_dofs: tuple[int, int]
    leg_dofs: tuple[tuple[int, ...], tuple[int, ...]]
    hip_qpos: tuple[int, int]
    leg_qpos: tuple[int, int]
    ankle_qpos: tuple[int, int]
    ankle_dofs: tuple[int, int]


def _ids(mj: Any, m: Any) -> _Ids:
    def body(name: str) -> int:
        return int(mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, name))

    def geom(name: str) -> int:
        return int(mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, name))

    def joint(name: str) -> int:
        return int(mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, name))

    hips = [joint(f"{s}_hip") for s in SIDES]
    legs = [joint(f"{s}_leg") for s in SIDES]
    ankles = [joint(f"{s}_ankle_x") for s in SIDES]
    hip_dofs = tuple(int(m.jnt_dofadr[j]) for j in hips)
    leg_dofs = tuple(
        (h, h + 1, h + 2, int(m.jnt_dofadr[j])) for h, j in zip(hip_dofs, legs, strict=True)
    )
    return _Ids(
        trunk_body=body("trunk"),
        trunk_geom=geom("trunk"),
        foot_bodies=(body("left_foot"), body("right_foot")),
        thigh_bodies=(body("left_thigh"), body("right_thigh")),
        foot_geoms=(geom("left_foot"), geom("right_foot")),
        hip_dofs=(hip_dofs[0], hip_dofs[1]),
        leg_dofs=(leg_dofs[0], leg_dofs[1]),
        hip_qpos=(int(m.jnt_qposadr[hips[0]]), int(m.jnt_qposadr[hips[1]])),
        leg_qpos=(int(m.jnt_qposadr[legs[0]]), int(m.jnt_qposadr[legs[1]])),
        ankle_qpos=(int(m.jnt_qposadr[ankles[0]]), int(m.jnt_qposadr[ankles[1]])),
        ankle_dofs=(int(m.jnt_dofadr[ankles[0]]), int(m.jnt_dofadr[ankles[1]])),
    )


def quat_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """The unit quaternion (w, x, y, z) of the shortest rotation taking unit ``a`` to ``b``."""
    c = float(a @ b)
    axis = np.cross(a, b)
    if c < -1.0 + 1e-12:  # opposite: any perpendicular axis
        perp = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(perp) < 1e-6:
            perp = np.cross(a, [0.0, 1.0, 0.0])
        out: FloatArray = np.concatenate(([0.0], perp / np.linalg.norm(perp)))
        return out
    q = np.concatenate(([1.0 + c], axis))
    return np.asarray(q / np.linalg.norm(q), dtype=np.float64)


def _dof_index(dofs: tuple[int, ...]) -> slice | NDArray[np.int64]:
    """A slice when ``dofs`` are consecutive, else the index array."""
    if list(dofs) == list(range(dofs[0], dofs[0] + len(dofs))):
        return slice(dofs[0], dofs[0] + len(dofs))
    return np.array(dofs)


class _Sim:
    """The MuJoCo model and data with the sensing the controller needs."""

    def __init__(self, mj: Any, model: BipedModel, settings: SimulationSettings) -> None:
        self.mj = mj
        self.m = mj.MjModel.from_xml_string(model.xml)
        self.d = mj.MjData(self.m)
        self.ids = _ids(mj, self.m)
        self.model = model
        self.radius = model.foot_radius_m
        self.inertia_body = np.diag(model.trunk_inertia)
        self._jacp = np.zeros((3, self.m.nv))
        self._jacr = np.zeros((3, self.m.nv))
        self._full_m = np.zeros((self.m.nv, self.m.nv))
        self._f6 = np.zeros(6)
        self.settings = settings
        # a leg's four dofs (hip ball, prismatic) are contiguous in the model: slices are views,
        # no copies (sensing runs every step)
        self._dofs = [_dof_index(self.ids.leg_dofs[s]) for s in range(2)]
        self._blocks = [(i, i) if isinstance(i, slice) else np.ix_(i, i) for i in self._dofs]
        self.trunk_touch = False

    # --- state ---------------------------------------------------------------------------
    def foot_jacobian(self, side: int) -> FloatArray:
        out: FloatArray = np.zeros((3, self.m.nv))
        self.mj.mj_jacBody(self.m, self.d, out, None, self.ids.foot_bodies[side])
        return out

    def com(self) -> tuple[FloatArray, FloatArray]:
        self.mj.mj_subtreeVel(self.m, self.d)
        b = self.ids.trunk_body
        return self.d.subtree_com[b].copy(), self.d.subtree_linvel[b].copy()

    def angular_momentum(self) -> FloatArray:
        """The whole body's angular momentum about its CoM (world, kg·m²/s)."""
        mj, m, d = self.mj, self.m, self.d
        c, _ = self.com()
        total = np.zeros(3)
        for b in range(1, m.nbody):
            self.mj.mj_jacBody(m, d, self._jacp, self._jacr, b)
            v = self._jacp @ d.qvel
            w = self._jacr @ d.qvel
            rot = d.ximat[b].reshape(3, 3)
            inertia = rot @ np.diag(m.body_inertia[b]) @ rot.T
            total += m.body_mass[b] * np.cross(d.xipos[b] - c, v) + inertia @ w
        _ = mj
        return total

    def contacts(self) -> tuple[tuple[bool, bool], bool]:
        """Which feet touch the ground, and whether the trunk does."""
        n = self.d.ncon
        if not n:
            return (False, False), False
        geoms = set(self.d.contact.geom[:n].ravel().tolist())
        left, right = self.ids.foot_geoms
        return (left in geoms, right in geoms), self.ids.trunk_geom in geoms

    def contact_forces(self) -> FloatArray:
        """The ground force on each foot (world, N) at the state of the last ``mj_step1``."""
        out = np.zeros((2, 3))
        n = self.d.ncon
        if not n:
            return out
        geoms = self.d.contact.geom[:n]
        frames = self.d.contact.frame[:n]
        for i in range(n):
            g1, g2 = int(geoms[i, 0]), int(geoms[i, 1])
            for side in range(2):
                fg = self.ids.foot_geoms[side]
                if fg not in (g1, g2):
                    continue
                self.mj.mj_contactForce(self.m, self.d, i, self._f6)
                f = frames[i].reshape(3, 3).T @ self._f6[:3]  # on geom2, from geom1
                out[side] += f if g2 == fg else -f
        return out

    def sense(self, t: float, noise: tuple[FloatArray, FloatArray] | None) -> SensedState:
        d = self.d
        c, v = self.com()
        if noise is not None:
            c, v = c + noise[0], v + noise[1]
        rot = d.xmat[self.ids.trunk_body].reshape(3, 3).copy()
        omega = rot @ d.qvel[3:6]
        inertia = rot @ self.inertia_body @ rot.T
        self.mj.mj_fullM(self.m, d, self._full_m)
        touch, self.trunk_touch = self.contacts()
        legs = []
        qvel, qpos, xpos, xmat, bias = d.qvel, d.qpos, d.xpos, d.xmat, d.qfrc_bias
        ids = self.ids
        for side in range(2):
            jac = self.foot_jacobian(side)
            dofs = self._dofs[side]
            hip = ids.hip_qpos[side]
            thigh = xmat[ids.thigh_bodies[side]]
            legs.append(
                LegState(
                    foot_position=xpos[ids.foot_bodies[side]].copy(),
                    foot_velocity=jac @ qvel,
                    in_contact=touch[side],
                    jacobian=jac[:, dofs],
                    bias=bias[dofs].copy(),
                    mass=self._full_m[self._blocks[side]].copy(),
                    twist_angle=2.0 * math.atan2(float(qpos[hip + 3]), float(qpos[hip])),
                    twist_rate=float(qvel[ids.hip_dofs[side] + 2]),
                    axis_up=np.array([thigh[2], thigh[5], thigh[8]]),
                )
            )
        return SensedState(
            time_s=t,
            com_position=c,
            com_velocity=v,
            trunk_rotation=rot,
            trunk_angular_velocity=omega,
            trunk_inertia=inertia,
            legs=(legs[0], legs[1]),
        )

    def apply(self, command: Command) -> None:
        self.d.ctrl[:] = command.torques.ravel()

    # --- initial state -------------------------------------------------------------------
    def place(
        self,
        com: FloatArray,
        com_velocity: FloatArray,
        feet: FloatArray,
        feet_velocity: FloatArray,
    ) -> None:
        """Put the whole-body CoM at ``com`` with velocity ``com_velocity``, trunk upright, and
        the foot centres at ``feet`` with ``feet_velocity`` (2 × 3 each), by fixed-point
        iteration on the trunk's position and velocity."""
        mj, m, d, ids = self.mj, self.m, self.d, self.ids
        trunk = com.copy()
        trunk_v = com_velocity.copy()
        down = np.array([0.0, 0.0, -1.0])
        for _ in range(INIT_ITERATIONS):
            d.qpos[:] = m.qpos0
            d.qvel[:] = 0.0
            d.qpos[0:3] = trunk
            d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
            for side in range(2):
                hip = trunk + np.asarray(self.model.hips_trunk[side])
                leg = feet[side] - hip
                length = float(np.linalg.norm(leg))
                a = ids.hip_qpos[side]
                d.qpos[a : a + 4] = quat_between(down, leg / length)
                d.qpos[ids.leg_qpos[side]] = length
                b = ids.ankle_qpos[side]
                d.qpos[b : b + 2] = 0.0
            d.qvel[0:3] = trunk_v
            mj.mj_forward(m, d)
            for side in range(2):
                jac = self.foot_jacobian(side)
                dofs = list(ids.leg_dofs[side])
                rest = jac[:, :6] @ d.qvel[:6]
                d.qvel[dofs] = np.linalg.lstsq(
                    jac[:, dofs], feet_velocity[side] - rest, rcond=None
                )[0]
            mj.mj_forward(m, d)
            c, v = self.com()
            trunk += com - c
            trunk_v += com_velocity - v
            # no angular momentum about the CoM (the plan's forces pass through it): the trunk
            # turns against the legs' motion
            d.qvel[3:6] = 0.0
            mj.mj_forward(m, d)
            d.qvel[3:6] = -np.linalg.solve(self.inertia_body, self.angular_momentum())
        mj.mj_forward(m, d)


def stance_height(table: ReferenceTable) -> float:
    """The median height of the CoM above the foot in single support (m), for the balance
    design."""
    one = table.contact.sum(axis=1) == 1
    side = np.argmax(table.contact, axis=1)
    rows = np.flatnonzero(one)
    h = table.com_position[rows, 2] - table.foot_position[rows, side[rows], 2]
    return float(np.median(h)) if h.size else 1.0


def simulate(
    plan: Plan,
    settings: SimulationSettings | None = None,
    *,
    reference: Reference | None = None,
) -> SimulationResult:
    """Simulate the biped walking ``plan`` (``docs/simulation.md``) and measure how well it
    follows it. ``reference`` replaces the plan's own reference (a :class:`PlanReference`)."""
    settings = settings or SimulationSettings()
    check_push(settings.push, plan.duration_s)
    mj = load_mujoco()
    dt = settings.time_step_s
    plan_ref = PlanReference(plan, dt)
    ref: Reference = reference if reference is not None else plan_ref
    model = biped_model(plan, plan_ref.table, settings)
    sim = _Sim(mj, model, settings)
    mass = model.total_mass_kg
    balance = balance_gains(
        mass_kg=mass,
        inertia_xx=model.trunk_inertia[0],
        inertia_yy=model.trunk_inertia[1],
        height_m=stance_height(plan_ref.table),
        gravity=plan.scenario.gravity,
    )
    controller = Controller(
        ref,
        gains=settings.gains,
        mass_kg=mass,
        balance=balance,
    )
    rng = np.random.default_rng(settings.seed) if settings.seed is not None else None
    r0 = ref.at(0.0)
    com0, vel0 = r0.com_position.copy(), r0.com_velocity.copy()
    if rng is not None:
        com0 += rng.normal(0.0, settings.initial_error_m, 3)
        vel0 += rng.normal(0.0, settings.initial_velocity_error_m_s, 3)
    feet0 = r0.foot_position
    sim.place(com0, vel0, feet0, r0.foot_velocity)

    n_steps = int(np.floor(plan.duration_s / dt + 1e-9))
    log_every = max(1, round(1.0 / (settings.log_rate_hz * dt)))
    log = _LogBuffer(n_steps // log_every + 2, sim.m.nq)
    frame_every = max(1, round(1.0 / (settings.video_fps * dt))) if settings.video_fps > 0 else 0
    frames: list[FloatArray] = []
    frame_times: list[float] = []
    push = settings.push
    push_step = -1 if push is None else round(push.time_s / dt)
    push_dv: tuple[float, float, float] | None = None
    replan_record = ReplanRecord(enabled=push is not None and settings.replan)
    replan_step = push_step + 1 + math.ceil(settings.replan_delay_s / dt - 1e-9)
    replan_pending = replan_record.enabled
    replanned: Plan | None = None
    v_before = np.zeros(3)
    fall_time: float | None = None
    fall_reason = ""
    wall0 = time.perf_counter()
    step = 0
    while step <= n_steps:
        t = step * dt
        mj.mj_step1(sim.m, sim.d)
        noise = None
        if rng is not None:
            noise = (
                rng.normal(0.0, settings.sensor_noise_m, 3),
                rng.normal(0.0, settings.sensor_noise_m_s, 3),
            )
        state = sim.sense(t, noise)
        if replan_pending and step >= replan_step:
            k = single_support_step(plan, t)
            if k is not None and k == len(plan.scenario.steps) - 1:
                replan_record, replan_pending = too_late(t, k), False
            elif k is not None:  # (None: a dual phase; wait for the next single support)
                c, v = state.com_position, state.com_velocity
                measured = (float(c[0]), float(v[0]), float(c[1]), float(v[1]))
                outcome = replan_from_measurement(plan, time_s=t, step=k, com_state=measured)
                replan_record, replan_pending = outcome.record, False
                if outcome.plan is not None:
                    replanned = outcome.plan
                    plan_ref = PlanReference(replanned, dt)
                    controller.replace_reference(plan_ref)
                    n_steps = int(np.floor(replanned.duration_s / dt + 1e-9))
                    log.reserve(n_steps // log_every + 2)
        cmd = controller.command(state)
        sim.apply(cmd)
        if push is not None and step == push_step:
            v_before = sim.com()[1]
            impulse = mass * np.array([push.delta_vx, push.delta_vy, 0.0]) / dt
            sim.d.xfrc_applied[sim.ids.trunk_body, 0:3] = impulse
        elif push is not None and step == push_step + 1:
            sim.d.xfrc_applied[sim.ids.trunk_body, 0:3] = 0.0
            push_dv = tuple(float(x) for x in sim.com()[1] - v_before)  # type: ignore[assignment]
        if frame_every and step % frame_every == 0:
            frames.append(sim.d.qpos.copy())
            frame_times.append(t)
        mj.mj_step2(sim.m, sim.d)
        trunk_down = sim.trunk_touch
        ref_t = plan_ref.at(t)
        if step % log_every == 0 or step == n_steps:
            true_c, true_v = sim.com()  # the log holds the true state, not the sensed one
            log.add(
                t=t,
                com=true_c,
                com_velocity=true_v,
                ref=ref_t,
                qpos=sim.d.qpos,
                feet=np.array([state.legs[i].foot_position for i in range(2)]),
                contact=np.array([state.legs[i].in_contact for i in range(2)]),
                force=sim.contact_forces(),
                cmd=cmd,
            )
        fall_reason = _fallen(
            sim, state, ref_t.com_position, trunk_down=trunk_down, settings=settings
        )
        if fall_reason:
            fall_time = t
            break
        step += 1
    step = min(step, n_steps)
    wall = time.perf_counter() - wall0
    data = log.freeze(foot_radius_m=model.foot_radius_m)
    metrics = simulation_metrics(
        data,
        mass_kg=mass,
        gravity=plan.scenario.gravity,
        fall_time_s=fall_time,
        fall_reason=fall_reason,
        sim_time_s=step * dt,
        wall_time_s=wall,
    )
    return SimulationResult(
        settings=settings,
        metrics=metrics,
        log=data,
        model=model,
        frame_qpos=np.array(frames) if frames else np.zeros((0, sim.m.nq)),
        frame_times_s=np.array(frame_times),
        push_delta_v=push_dv,
        replan=replan_record,
        replanned_plan=replanned,
    )


def _fallen(
    sim: _Sim,
    state: SensedState,
    com_ref: FloatArray,
    *,
    trunk_down: bool,
    settings: SimulationSettings,
) -> str:
    """Why the body has fallen ('' if it has not): the trunk touched the ground, or the CoM is
    more than ``settings.fall_com_error_m`` from ``com_ref``, or the trunk tilts more than
    ``settings.fall_tilt_rad``."""
    s = settings
    if trunk_down:
        return "the trunk touched the ground"
    dx, dy, dz = (sim.d.subtree_com[sim.ids.trunk_body] - com_ref).tolist()
    err = math.sqrt(dx * dx + dy * dy + dz * dz)
    if err > s.fall_com_error_m:
        return f"the CoM was {err:.3f} m from the plan"
    tilt = math.acos(min(1.0, max(-1.0, float(state.trunk_rotation[2, 2]))))
    if tilt > s.fall_tilt_rad:
        return f"the trunk tilted {tilt:.2f} rad"
    return ""


class _LogBuffer:
    """Preallocated rows of the log (see :class:`~footplan.sim.metrics.SimulationLog`)."""

    def __init__(self, rows: int, nq: int) -> None:
        self.n = 0
        self.t = np.zeros(rows)
        self.com = np.zeros((rows, 3))
        self.com_v = np.zeros((rows, 3))
        self.com_ref = np.zeros((rows, 3))
        self.com_v_ref = np.zeros((rows, 3))
        self.quat = np.zeros((rows, 4))
        self.feet = np.zeros((rows, 2, 3))
        self.feet_ref = np.zeros((rows, 2, 3))
        self.contact = np.zeros((rows, 2), dtype=bool)
        self.contact_ref = np.zeros((rows, 2), dtype=bool)
        self.loaded = np.zeros((rows, 2), dtype=bool)
        self.force = np.zeros((rows, 2, 3))
        self.force_ref = np.zeros((rows, 2, 3))
        self.force_cmd = np.zeros((rows, 2, 3))
        self.normal = np.zeros((rows, 2, 3))
        self.torque = np.zeros((rows, 2, 4))
        self.clipped = np.zeros(rows, dtype=np.int64)

    def reserve(self, rows: int) -> None:
        """Room for at least ``rows`` rows (a replanned plan may last longer)."""
        have = self.t.shape[0]
        if rows <= have:
            return
        for name, value in list(vars(self).items()):
            if isinstance(value, np.ndarray):
                grown = np.zeros((rows, *value.shape[1:]), dtype=value.dtype)
                grown[:have] = value
                setattr(self, name, grown)

    def add(
        self,
        *,
        t: float,
        com: FloatArray,
        com_velocity: FloatArray,
        ref: Any,
        qpos: FloatArray,
        feet: FloatArray,
        contact: NDArray[np.bool_],
        force: FloatArray,
        cmd: Command,
    ) -> None:
        i = self.n
        self.t[i] = t
        self.com[i], self.com_v[i] = com, com_velocity
        self.com_ref[i], self.com_v_ref[i] = ref.com_position, ref.com_velocity
        self.quat[i] = qpos[3:7]
        self.feet[i] = feet
        self.feet_ref[i] = ref.foot_position
        self.contact[i], self.contact_ref[i], self.loaded[i] = contact, ref.contact, cmd.loaded
        self.force[i], self.force_ref[i], self.force_cmd[i] = force, ref.force, cmd.forces
        self.normal[i] = ref.normal
        self.torque[i] = cmd.torques
        self.clipped[i] = cmd.clipped
        self.n += 1

    def freeze(self, *, foot_radius_m: float) -> SimulationLog:
        n = self.n
        return SimulationLog(
            time_s=self.t[:n],
            com_position=self.com[:n],
            com_velocity=self.com_v[:n],
            com_position_plan=self.com_ref[:n],
            com_velocity_plan=self.com_v_ref[:n],
            trunk_quaternion=self.quat[:n],
            foot_position=self.feet[:n],
            foot_position_plan=self.feet_ref[:n],
            contact=self.contact[:n],
            contact_plan=self.contact_ref[:n],
            loaded=self.loaded[:n],
            force=self.force[:n],
            force_plan=self.force_ref[:n],
            force_command=self.force_cmd[:n],
            normal=self.normal[:n],
            torque=self.torque[:n],
            clipped=self.clipped[:n],
            foot_radius_m=foot_radius_m,
        )
