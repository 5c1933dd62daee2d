"""Simulation (the ``sim`` extra): a torque-controlled biped walks a plan in MuJoCo, and the
metrics say whether a body can execute it (``docs/simulation.md``).

    from footplan.sim import Push, SimulationSettings, simulate
    result = simulate(plan, SimulationSettings(friction_scale=0.5))
    result.metrics.com_error_max_m, result.metrics.fell
    result = simulate(plan, SimulationSettings(push=Push(time_s=2.2, delta_vx=0.3, delta_vy=0)))
    result.replan.replanned, result.replan.summary  # replanned from the measured CoM

An edge like ``viz``: ``import footplan`` never imports it, and MuJoCo is imported on the
first simulation.
"""

from footplan.sim.engine import SimulationResult, simulate
from footplan.sim.metrics import SimulationLog, SimulationMetrics
from footplan.sim.reference import PlanReference, Reference, ReferenceSample
from footplan.sim.replanning import ReplanRecord, ReplanSummary
from footplan.sim.settings import BodySettings, ControllerGains, Push, SimulationSettings

__all__ = [
    "BodySettings",
    "ControllerGains",
    "PlanReference",
    "Push",
    "Reference",
    "ReferenceSample",
    "ReplanRecord",
    "ReplanSummary",
    "SimulationLog",
    "SimulationMetrics",
    "SimulationResult",
    "SimulationSettings",
    "simulate",
]
