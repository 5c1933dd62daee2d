"""The biped's torque controller (``docs/simulation.md`` §2): feed-forward planned forces, CoM and
trunk feedback through the contact forces, Jacobian-transpose stance legs, task-space swing legs.

Every control step, with e = c_ref − c and ė = ċ_ref − ċ (c the whole-body CoM):

* net force F = f_L^plan + f_R^plan + M (k_p e + k_d ė) (the plan's forces as feed-forward);
* moment about the CoM M = Σ r_i^plan × f_i^plan + I (k_pR e_R − k_dR ω), with e_R the trunk's
  rotation error from upright (e_R = −½ vee(R − Rᵀ)) and ω its angular velocity;
* F and M are shared among the feet that the plan has on the ground *and* that touch it
  (:func:`footplan.sim.distribution.distribute`, friction cones of the planned μ);
* a loaded leg: τ = −J_iᵀ f_i + b_i (J_i the foot centre's Jacobian in the leg's four joints,
  b_i their gravity and velocity forces: the ground then pushes the foot with f_i);
* a swing leg: τ = J_iᵀ Λ_i (p̈_ref + k_ps (p_ref − p) + k_ds (ṗ_ref − ṗ)) + b_i, with Λ_i =
  (J_i M_i⁻¹ J_iᵀ)⁻¹ the foot's inertia seen through the leg; near touch-down (and while a
  foot the plan has landed has not touched yet) the target sinks ``landing_depth_m`` into the
  ground, so the foot lands on time;
* a foot the plan lifts stays loaded while the other foot, due down, has not touched yet (at
  most :data:`MAX_LIFT_OFF_DELAY_S`); a foot the plan loads with less than
  :data:`MIN_LOAD_FRACTION` of the weight while the other carries more (the ends of a dual
  phase) is held on its foothold by its swing PD instead (a lightly loaded foot chatters on
  and off a soft contact) and its planned force goes to the other;
* through a dual phase the horizontal feedback passes continuously from the CoM PD (load
  shared equally) to the one-foot LQR (all the load on one foot), weighted by
  w = 2 max_i f_z,i / Σ f_z − 1 of the planned forces;
* the trunk's yaw ψ: the stance legs' twist motors (about the leg's axis, which moves no foot)
  give the trunk the moment I_zz (−k_pψ ψ − k_dψ ω_z), held by the feet's torsional grip; a
  swing leg's twist is held at zero by a PD.

The controller knows the plan only through its :class:`~footplan.sim.reference.Reference`;
:meth:`Controller.replace_reference` swaps it mid-run (for replanning).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from footplan.sim.balance import BalanceGains
from footplan.sim.distribution import distribute, solve_spd
from footplan.sim.reference import Reference, ReferenceSample
from footplan.sim.settings import ControllerGains

FloatArray = NDArray[np.float64]
MAX_LIFT_OFF_DELAY_S = 0.05
MIN_LOAD_FRACTION = 0.05  # a foot the plan loads less (of the weight) is held, not loaded
LANDING_PHASE = 0.8  # the swing fraction after which the target sinks into the ground
YAW_WEIGHT = 0.0  # yaw is the twist motors' (the forces' moment is left to pitch and roll)


@dataclass(frozen=True, kw_only=True)
class LegState:
    """One leg as sensed: foot centre position and velocity (world), whether the foot touches
    the ground, the foot centre's Jacobian (3 × 4: hip ball x, y, z, then the prismatic
    joint), the joints' bias forces (4,) and mass matrix (4 × 4), the leg's twist about its own
    axis relative to the trunk (rad) and its rate (rad/s), and that axis (world, foot to hip)."""

    foot_position: FloatArray
    foot_velocity: FloatArray
    in_contact: bool
    jacobian: FloatArray
    bias: FloatArray
    mass: FloatArray
    twist_angle: float
    twist_rate: float
    axis_up: FloatArray


@dataclass(frozen=True, kw_only=True)
class SensedState:
    """What the controller measures: whole-body CoM and its velocity, the trunk's rotation
    matrix, angular velocity (world) and inertia about the CoM (world), and the two legs."""

    time_s: float
    com_position: FloatArray
    com_velocity: FloatArray
    trunk_rotation: FloatArray
    trunk_angular_velocity: FloatArray
    trunk_inertia: FloatArray
    legs: tuple[LegState, LegState]


@dataclass(frozen=True, kw_only=True)
class Command:
    """Joint torques per leg (2 × 4: hip x, y, z in N·m, leg force in N), the ground forces the
    controller asks of each foot (2 × 3, zero when not loaded), which feet it loads, and how
    many forces it had to cut to their friction cone."""

    torques: FloatArray
    forces: FloatArray
    loaded: NDArray[np.bool_]
    clipped: int


def cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """a × b for 3-vectors (numpy's general ``cross`` costs ten times more per call)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


class Controller:
    """Turns a sensed state and the reference into joint torques (see the module docstring)."""

    def __init__(
        self,
        reference: Reference,
        *,
        gains: ControllerGains,
        mass_kg: float,
        balance: BalanceGains,
    ) -> None:
        self.reference = reference
        self.balance = balance
        self.gains = gains
        self.mass_kg = mass_kg
        self._planned_off = [-np.inf, -np.inf]
        self._was_planned = [True, True]
        self._weight_moment = gains.weight_moment * np.array([1.0, 1.0, YAW_WEIGHT])

    def replace_reference(self, reference: Reference) -> None:
        """Track ``reference`` from the next control step on (e.g. a plan made after a push)."""
        self.reference = reference
        self._was_planned = [True, True]

    def command(self, state: SensedState) -> Command:
        g = self.gains
        ref = self.reference.at(state.time_s)
        loaded = self._loaded(state, ref)
        e = state.com_position - ref.com_position
        de = state.com_velocity - ref.com_velocity
        rot = state.trunk_rotation
        # the tilt θ = −e_R = ½ vee(R − Rᵀ) and ω as floats (this runs every control step)
        tilt_x = 0.5 * float(rot[2, 1] - rot[1, 2])
        tilt_y = 0.5 * float(rot[0, 2] - rot[2, 0])
        tilt_z = 0.5 * float(rot[1, 0] - rot[0, 1])
        omega = state.trunk_angular_velocity
        w_x, w_y, w_z = float(omega[0]), float(omega[1]), float(omega[2])
        extra = -self.mass_kg * (g.com_kp * e + g.com_kd * de)
        n_loaded = int(loaded[0]) + int(loaded[1])
        w = self._one_foot_share(n_loaded, ref)
        if w > 0.0:  # on one point foot CoM and trunk share one force: the LQR
            kx, ky = self.balance.sagittal, self.balance.lateral
            lqr_x = -float(
                kx[0] * e[0] + kx[1] * de[0] + kx[2] * tilt_y + kx[3] * w_y
            )  # (e_x, ė_x, θ_y, θ̇_y)
            lqr_y = -float(
                ky[0] * e[1] + ky[1] * de[1] + ky[2] * tilt_x + ky[3] * w_x
            )  # (e_y, ė_y, θ_x, θ̇_x)
            extra[0] = (1.0 - w) * extra[0] + w * lqr_x
            extra[1] = (1.0 - w) * extra[1] + w * lqr_y
        force = ref.force
        net = force[0] + force[1] + extra
        arm = ref.foot_position - ref.com_position
        moment = cross3(arm[0], force[0]) + cross3(arm[1], force[1])
        feedback = np.array(
            [
                -g.trunk_kp * tilt_x - g.trunk_kd * w_x,
                -g.trunk_kp * tilt_y - g.trunk_kd * w_y,
                -g.trunk_kp * tilt_z - g.trunk_kd * w_z,
            ]
        )
        moment += state.trunk_inertia @ feedback
        forces = np.zeros((2, 3))
        clipped = 0
        idx = [i for i in range(2) if loaded[i]]
        if idx:
            points = np.array([state.legs[i].foot_position for i in idx]) - state.com_position
            share = distribute(
                net_force=net,
                moment=moment,
                points=points,
                planned=force[idx],
                normals=ref.normal[idx],
                friction=g.cone_safety * ref.friction[idx],
                weight_force=g.weight_force,
                weight_moment=self._weight_moment,
                weight_plan=g.weight_plan,
                min_normal_force=g.min_normal_force_n,
                grip_force_n=g.grip_force_n,
            )
            forces[idx] = share.forces
            clipped = share.clipped
        yaw = math.atan2(float(rot[1, 0]), float(rot[0, 0]))
        yaw_moment = float(state.trunk_inertia[2, 2]) * (-g.yaw_kp * yaw - g.yaw_kd * w_z)
        torques = np.empty((2, 4))
        for i in range(2):
            leg = state.legs[i]
            if loaded[i]:
                tau = leg.bias - leg.jacobian.T @ forces[i]
                # the twist motor turns the trunk against the foot's grip (reaction −τ a_up)
                tau[2] = -yaw_moment / (len(idx) * max(float(leg.axis_up[2]), 0.3))
            else:
                tau = self._swing(leg, ref, i) + leg.bias
                tau[2] = -g.twist_kp * leg.twist_angle - g.twist_kd * leg.twist_rate
            torques[i] = tau
        return Command(torques=torques, forces=forces, loaded=loaded, clipped=clipped)

    @staticmethod
    def _one_foot_share(n_loaded: int, ref: ReferenceSample) -> float:
        """1 on one loaded foot, 0 with the load shared equally, in between as the plan moves
        the load (so the balance law changes continuously through a dual phase)."""
        if n_loaded == 1:
            return 1.0
        if n_loaded == 0:
            return 0.0
        fz0, fz1 = max(float(ref.force[0, 2]), 0.0), max(float(ref.force[1, 2]), 0.0)
        total = fz0 + fz1
        if total <= 0.0:
            return 0.0
        return min(max(2.0 * max(fz0, fz1) / total - 1.0, 0.0), 1.0)

    def _loaded(self, state: SensedState, ref: ReferenceSample) -> NDArray[np.bool_]:
        """Feet the plan has down and that touch; a foot due up waits for the other to land."""
        t = state.time_s
        for i in range(2):
            if self._was_planned[i] and not ref.contact[i]:
                self._planned_off[i] = t
            self._was_planned[i] = bool(ref.contact[i])
        light = MIN_LOAD_FRACTION * self.mass_kg * 9.81
        planned_n = [float(ref.force[i] @ ref.normal[i]) for i in range(2)]
        loaded = np.array(
            [
                bool(ref.contact[i])
                and state.legs[i].in_contact
                and (planned_n[i] > light or planned_n[1 - i] <= light)
                for i in range(2)
            ]
        )
        for i in range(2):
            j = 1 - i
            if (
                not ref.contact[i]
                and state.legs[i].in_contact
                and ref.contact[j]
                and not state.legs[j].in_contact
                and t - self._planned_off[i] < MAX_LIFT_OFF_DELAY_S
            ):
                loaded[i] = True
        return loaded

    def _swing(self, leg: LegState, ref: ReferenceSample, i: int) -> FloatArray:
        g = self.gains
        n = ref.normal[i]
        target = ref.foot_position[i]
        vel, acc = ref.foot_velocity[i], ref.foot_acceleration[i]
        tau_s = ref.swing_phase[i]
        if ref.contact[i]:  # due down but not touching: reach for the ground
            target = target - g.landing_depth_m * n
        elif np.isfinite(tau_s) and tau_s > LANDING_PHASE:
            u = (tau_s - LANDING_PHASE) / (1.0 - LANDING_PHASE)
            target = target - g.landing_depth_m * (u * u * (3.0 - 2.0 * u)) * n
        a_cmd = (
            acc + g.swing_kp * (target - leg.foot_position) + g.swing_kd * (vel - leg.foot_velocity)
        )
        j = leg.jacobian
        # Jᵀ Λ a with Λ = (J M⁻¹ Jᵀ)⁻¹: two solves, no inverse
        out: FloatArray = j.T @ solve_spd(j @ solve_spd(leg.mass, j.T), a_cmd)
        return out
