"""Simulation (the ``sim`` extra): a torque-controlled biped walks a plan in MuJoCo, and the
metrics say whether a body can execute it (``docs/simulation.md``).

    from footplan.sim import SimulationSettings, simulate
    result = simulate(plan, SimulationSettings(friction_scale=0.5))
    result.metrics.com_error_max_m, result.metrics.fell

An edge like ``viz``: ``import footplan`` never imports it, and MuJoCo is imported on the
first simulation.
"""

from footplan.sim.engine import SimulationResult, simulate
from footplan.sim.metrics import SimulationLog, SimulationMetrics
from footplan.sim.reference import PlanReference, Reference, ReferenceSample
from footplan.sim.settings import BodySettings, ControllerGains, Push, SimulationSettings

__all__ = [
    "BodySettings",
    "ControllerGains",
    "PlanReference",
    "Push",
    "Reference",
    "ReferenceSample",
    "SimulationLog",
    "SimulationMetrics",
    "SimulationResult",
    "SimulationSettings",
    "simulate",
]
