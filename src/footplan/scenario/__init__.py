"""What the designer gives: the scenario records, their validation (schema) and the generators of
the paper's terrain kinds."""

from footplan.scenario.model import (
    AutoSurface,
    ComSurfaceSettings,
    DualSupportOverride,
    DualSupportSettings,
    LateralSettings,
    LegSettings,
    Scenario,
    Side,
    StepSpec,
    SwingSettings,
)

__all__ = [
    "AutoSurface",
    "ComSurfaceSettings",
    "DualSupportOverride",
    "DualSupportSettings",
    "LateralSettings",
    "LegSettings",
    "Scenario",
    "Side",
    "StepSpec",
    "SwingSettings",
]
