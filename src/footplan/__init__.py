"""footplan — 3D foot placement and CoM planning over very rough terrain.

The method is the prismatic-inverted-pendulum phase-space planner of Zhao & Sentis (Humanoids
2012); see ``SPEC.md`` in the docs for the equations. Typical use::

    import footplan
    scenario = footplan.load_scenario("examples/rough_blocks.toml")
    result = footplan.plan(scenario)            # method="exact" | "paper"
    trajectory = result.sample(1000.0)          # 1 kHz CoM samples
"""

from footplan._version import __version__
from footplan.errors import (
    FootplanError,
    InfeasiblePlanError,
    LateralPlacementError,
    LateralSpeedError,
    PendulumHeightError,
    ScenarioError,
    SurfaceCoverageError,
    TransitionError,
)
from footplan.io.scenario_file import load_scenario
from footplan.planning.pipeline import plan
from footplan.results.records import Plan, StepResult, TransitionResult
from footplan.results.trajectory import Trajectory
from footplan.scenario.model import Scenario, StepSpec
from footplan.scenario.schema import default_scenario, scenario_from_dict

__all__ = [
    "FootplanError",
    "InfeasiblePlanError",
    "LateralPlacementError",
    "LateralSpeedError",
    "PendulumHeightError",
    "Plan",
    "Scenario",
    "ScenarioError",
    "StepResult",
    "StepSpec",
    "SurfaceCoverageError",
    "Trajectory",
    "TransitionError",
    "TransitionResult",
    "__version__",
    "default_scenario",
    "load_scenario",
    "plan",
    "scenario_from_dict",
]
