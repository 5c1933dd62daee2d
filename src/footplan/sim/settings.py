"""What a simulation is asked to do (``docs/simulation.md``): the body, the controller's gains,
the robustness study (friction scale, push, seed), as frozen dataclasses checked once.

Units are SI; gains are per unit mass (s⁻², s⁻¹) so that they do not depend on the plan's mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from footplan.errors import SimulationSetupError


@dataclass(frozen=True, kw_only=True)
class Push:
    """A change of the CoM velocity by (``delta_vx``, ``delta_vy``) m/s at ``time_s``: an
    impulse M·Δv on the trunk during one physics step."""

    time_s: float
    delta_vx: float
    delta_vy: float

    @classmethod
    def parse(cls, text: str) -> Push:
        """``"T,DVX,DVY"`` (s, m/s, m/s), as ``footplan simulate --push`` takes it."""
        parts = [p.strip() for p in text.split(",")]
        try:
            if len(parts) != 3:
                raise ValueError
            t, dvx, dvy = (float(p) for p in parts)
        except ValueError:
            raise SimulationSetupError(
                f"must be three comma-separated numbers T,DVX,DVY, not {text!r}",
                location="--push",
                remedy="e.g. --push 2.0,0.3,0.0 (at t = 2 s, +0.3 m/s forward)",
            ) from None
        if not all(math.isfinite(v) for v in (t, dvx, dvy)):
            raise SimulationSetupError(
                f"must be finite numbers, not {text!r}", location="--push", remedy=None
            )
        return cls(time_s=t, delta_vx=dvx, delta_vy=dvy)


@dataclass(frozen=True, kw_only=True)
class BodySettings:
    """The biped (``docs/simulation.md`` §1): a box trunk of ``trunk_size_m`` (x, y, z), the
    plan's mass less the legs'; each leg an outer tube (``thigh_mass_kg``, its CoM
    ``thigh_com_m`` below the hip), a telescoping inner tube (``shank_mass_kg``) and a round
    foot of ``foot_radius_m`` (``foot_mass_kg``) free to turn on the tube's end."""

    trunk_size_m: tuple[float, float, float] = (0.25, 0.35, 0.60)
    thigh_mass_kg: float = 0.20
    thigh_com_m: float = 0.10
    shank_mass_kg: float = 0.03
    foot_mass_kg: float = 0.01
    foot_radius_m: float = 0.02
    hip_torque_limit_nm: float = 600.0
    leg_force_limit_n: float = 6000.0

    @property
    def leg_mass_kg(self) -> float:
        return self.thigh_mass_kg + self.shank_mass_kg + self.foot_mass_kg


@dataclass(frozen=True, kw_only=True)
class ControllerGains:
    """Feedback gains (``docs/simulation.md`` §2), per unit mass or inertia. CoM PD (with two
    feet down, and vertically always): δ = −M (com_kp e + com_kd ė) (s⁻², s⁻¹); trunk moment
    I (−trunk_kp θ − trunk_kd ω); yaw I_zz (−yaw_kp ψ − yaw_kd ψ̇); a swing leg's twist PD
    (N·m/rad, N·m·s/rad); swing foot p̈ = p̈_ref + swing_kp e + swing_kd ė; the weights of the
    force distribution (net force, moment about the CoM, closeness to the planned split); the
    cone the controller keeps its forces in, ``cone_safety`` μ (μ as planned: the controller
    does not know a scaled friction), and the least normal force of a loaded foot (N);
    ``landing_depth_m``: how far below the foothold a landing foot aims. The one-foot LQR is
    :mod:`footplan.sim.balance`'s."""

    com_kp: float = 100.0
    com_kd: float = 20.0
    trunk_kp: float = 150.0
    trunk_kd: float = 25.0
    swing_kp: float = 3600.0
    swing_kd: float = 120.0
    yaw_kp: float = 100.0
    yaw_kd: float = 20.0
    twist_kp: float = 5.0
    twist_kd: float = 0.5
    weight_force: float = 1.0
    weight_moment: float = 0.01
    weight_plan: float = 1e-4
    cone_safety: float = 0.9
    min_normal_force_n: float = 0.0
    grip_force_n: float = 50.0
    landing_depth_m: float = 0.004


@dataclass(frozen=True, kw_only=True)
class SimulationSettings:
    """One simulation run.

    ``time_step_s`` is the physics step (≤ 1 ms); the controller runs at every step.
    ``friction_scale`` S multiplies every terrain μ (the controller keeps planning with μ);
    ``push`` adds a CoM velocity change, after which, with ``replan`` (the default), the
    controller replans from the measured CoM at the first tick ``replan_delay_s`` or more
    after the push that lies in a single support (:mod:`footplan.sim.replanning`);
    ``seed`` (``None``: none) draws a random initial CoM error (``initial_error_m``,
    ``initial_velocity_error_m_s`` standard deviations per axis) and sensor noise on the
    sensed CoM (``sensor_noise_m``, ``sensor_noise_m_s``).
    ``fall_com_error_m`` / ``fall_tilt_rad``: the body has fallen when its CoM is that far from
    the plan, its trunk that tilted, or the trunk touches the ground. ``log_rate_hz``: rate of
    the log (simulation.csv); ``video_fps``: frames kept for the video.
    """

    time_step_s: float = 0.0005
    friction_scale: float = 1.0
    push: Push | None = None
    replan: bool = True
    replan_delay_s: float = 0.0
    seed: int | None = None
    initial_error_m: float = 0.005
    initial_velocity_error_m_s: float = 0.02
    sensor_noise_m: float = 0.0002
    sensor_noise_m_s: float = 0.002
    fall_com_error_m: float = 0.25
    fall_tilt_rad: float = 0.8
    log_rate_hz: float = 500.0
    video_fps: float = 0.0
    body: BodySettings = field(default_factory=BodySettings)
    gains: ControllerGains = field(default_factory=ControllerGains)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.friction_scale) and self.friction_scale > 0.0):
            raise SimulationSetupError(
                f"must be > 0, not {self.friction_scale:g}",
                location="--friction-scale",
                remedy="give a positive factor, e.g. --friction-scale 0.5 for half the friction",
            )
        if not (math.isfinite(self.replan_delay_s) and 0.0 <= self.replan_delay_s <= 1.0):
            raise SimulationSetupError(
                f"must be within [0, 1] s, not {self.replan_delay_s:g}",
                location="replan_delay_s",
                remedy="use 0 (the tick after the push, the default) up to a step's time",
            )
        if not (1e-5 <= self.time_step_s <= 1e-3):
            raise SimulationSetupError(
                f"must be within [1e-5, 1e-3] s, not {self.time_step_s:g}",
                location="time_step_s",
                remedy="use 0.0005 s (the default) or 0.001 s",
            )
        if not 1.0 <= self.log_rate_hz <= 1.0 / self.time_step_s:
            raise SimulationSetupError(
                f"must be within [1, {1.0 / self.time_step_s:g}] Hz, not {self.log_rate_hz:g}",
                location="log_rate_hz",
            )
        if self.video_fps != 0.0 and not 30.0 <= self.video_fps <= 1.0 / self.time_step_s:
            raise SimulationSetupError(
                f"must be 0 (no video) or within [30, {1.0 / self.time_step_s:g}], "
                f"not {self.video_fps:g}",
                location="video_fps",
            )


def check_push(push: Push | None, duration_s: float) -> None:
    """A push must fall inside the plan's time (0, duration): :class:`SimulationSetupError`."""
    if push is None:
        return
    if not 0.0 < push.time_s < duration_s:
        raise SimulationSetupError(
            f"time {push.time_s:g} s is outside the plan's time (0, {duration_s:.3f}) s",
            location="--push",
            remedy=f"push at a time within (0, {duration_s:.3f}), e.g. "
            f"--push {0.5 * duration_s:.2f},{push.delta_vx:g},{push.delta_vy:g}",
        )
