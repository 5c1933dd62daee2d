"""Planners for the batch tests: module-level functions, so that worker processes (local or
Dask) can import them. Each plans with ``footplan.plan``, late, or making its worker process
die on chosen runs as a segfault or an out-of-memory kill would."""

from __future__ import annotations

import os
import time
from pathlib import Path

import footplan
from footplan.results.records import Plan
from footplan.scenario.model import Scenario

# the run that kills its worker: apex velocity 0.7 and dual-support fraction 0.2 (run 3 of the
# 3 × 2 grid of the tests)
DEADLY_APEX_VELOCITY = 0.7
DEADLY_FRACTION = 0.2


def _deadly(scenario: Scenario) -> bool:
    return (
        scenario.steps[0].apex_velocity == DEADLY_APEX_VELOCITY
        and scenario.dual_support.fraction == DEADLY_FRACTION
    )


def slow_plan(scenario: Scenario) -> Plan:
    """``footplan.plan`` 25 ms late: a sweep whose length does not depend on the machine."""
    time.sleep(0.025)
    return footplan.plan(scenario)


def crashing_plan(scenario: Scenario) -> Plan:
    """Kills its process (exit code 3) on the deadly run, every time."""
    if _deadly(scenario):
        os._exit(3)
    return footplan.plan(scenario)


def crashing_once_plan(scenario: Scenario) -> Plan:
    """Kills its process on the deadly run the first time only: the marker file named by
    ``FOOTPLAN_TEST_CRASH_MARKER`` remembers it across processes."""
    if _deadly(scenario):
        marker = Path(os.environ["FOOTPLAN_TEST_CRASH_MARKER"])
        if not marker.exists():
            marker.write_text("crashed once\n", encoding="utf-8")
            os._exit(3)
    return footplan.plan(scenario)
