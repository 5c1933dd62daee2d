"""footplan — 3D foot placement and CoM planning over very rough terrain.

The method is the prismatic-inverted-pendulum phase-space planner of Zhao & Sentis (Humanoids
2012); ``docs/method.md`` gives the equations. Typical use::

    import footplan
    scenario = footplan.load_scenario("examples/rough_blocks_random.toml")
    result = footplan.plan(scenario)            # method="exact" | "paper"
    trajectory = result.sample(1000.0)          # 1 kHz CoM, forces and feet
    pushed = footplan.replan(result, time_s=1.892, com_state=(1.2852, 0.984, 0.016, 0.113))

The package is a computing core (``scenario``, ``terrain``, ``dynamics``, ``motion``,
``contact``, ``results``, ``planning``, ``analysis``, ``kernels``) and edges that talk to the
world (``io``, ``viz``, ``batch``, ``cli``); this module is the public vocabulary.
"""

from typing import TYPE_CHECKING, Any

from footplan._version import __version__
from footplan.errors import (
    AddressError,
    DualSupportTooLongError,
    FootplanDeprecationWarning,
    FootplanError,
    FrictionError,
    InfeasiblePlanError,
    InputFileError,
    InputLimitError,
    Interval,
    KinkedSurfaceError,
    LateralPlacementError,
    LateralSpeedError,
    LegLengthError,
    MissingDependencyError,
    NotRecoverableError,
    OutputError,
    PendulumHeightError,
    PlanDirectoryError,
    ReplanInputError,
    SampleLimitError,
    ScenarioError,
    SimulationSetupError,
    SurfaceCoverageError,
    SweepError,
    SwingError,
    TerrainClearanceError,
    TransitionError,
    VerticalLoadError,
)
from footplan.io.scenario_file import load_scenario
from footplan.planning.pipeline import plan
from footplan.planning.replan import replan
from footplan.results.records import (
    DualSupportResult,
    Plan,
    PlanDiagnostics,
    StepResult,
    TransitionResult,
)
from footplan.results.trajectory import Trajectory
from footplan.scenario.model import Scenario, StepSpec
from footplan.scenario.schema import default_scenario, scenario_from_dict

__all__ = [
    "AddressError",
    "DualSupportResult",
    "DualSupportTooLongError",
    "FootplanDeprecationWarning",
    "FootplanError",
    "FrictionError",
    "InfeasiblePlanError",
    "InputFileError",
    "InputLimitError",
    "Interval",
    "KinkedSurfaceError",
    "LateralPlacementError",
    "LateralSpeedError",
    "LegLengthError",
    "MissingDependencyError",
    "NotRecoverableError",
    "OutputError",
    "PendulumHeightError",
    "Plan",
    "PlanDiagnostics",
    "PlanDirectoryError",
    "ReplanInputError",
    "SampleLimitError",
    "Scenario",
    "ScenarioError",
    "SimulationSetupError",
    "StepResult",
    "StepSpec",
    "SurfaceCoverageError",
    "SweepError",
    "SwingError",
    "TerrainClearanceError",
    "Trajectory",
    "TransitionError",
    "TransitionResult",
    "VerticalLoadError",
    "__version__",
    "default_scenario",
    "load_scenario",
    "plan",
    "replan",
    "scenario_from_dict",
    "sweep",
]

if TYPE_CHECKING:
    from footplan.batch import sweep


def __getattr__(name: str) -> Any:
    """``footplan.sweep`` (:func:`footplan.batch.sweep`: many plans, ``docs/batch.md``),
    imported on first use so that ``import footplan`` stays light."""
    if name == "sweep":
        from footplan.batch import sweep

        return sweep
    raise AttributeError(f"module 'footplan' has no attribute {name!r}")
