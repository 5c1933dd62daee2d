"""The caps on what one scenario may ask for (issue 16; README "Limits").

A scenario is read and planned in one process, so its size bounds the time and memory of the
run. Three caps keep a mistaken or hostile input from reading forever or exhausting memory,
each with one clear message (:class:`~footplan.errors.InputLimitError`) that names the field,
the cap and how to raise it:

=========================  ==================  ============================================
cap                        default             environment variable
=========================  ==================  ============================================
scenario or grid file      64 MB               ``FOOTPLAN_MAX_INPUT_MB`` (MB = 10⁶ bytes)
steps in a scenario        100,000             ``FOOTPLAN_MAX_STEPS``
height-grid cells          4,000,000 (2000²)   ``FOOTPLAN_MAX_GRID_CELLS``
=========================  ==================  ============================================

The caps are read from the environment at each use (a test or a long-running process may
change them); a value that is not a positive number is itself an input error naming the
variable. Below the caps nothing changes: a 10,000-step scenario loads as any other.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from footplan.errors import InputLimitError, ScenarioError


@dataclass(frozen=True)
class Cap:
    """One cap: its environment variable, default and unit (``"MB"``, ``"steps"``, …)."""

    variable: str
    default: float
    unit: str
    whole: bool = True

    def value(self) -> float:
        """The cap in force: the environment variable's value, else the default."""
        raw = os.environ.get(self.variable, "").strip()
        if not raw:
            return self.default
        try:
            value: float = int(raw) if self.whole else float(raw)
        except ValueError:
            value = 0.0
        if not 0.0 < value < math.inf:
            kind = "whole number" if self.whole else "number"
            raise ScenarioError(
                f"must be a positive {kind} of {self.unit}, not {raw!r}",
                location=f"environment variable {self.variable}",
                remedy=f"unset it for the default ({self.default:,g} {self.unit})",
            )
        return value

    def exceeded(self, size: float, *, what: str, location: str) -> InputLimitError:
        """The error for ``size`` (in this cap's unit) past the cap: ``what`` holds it (``"the
        scenario lists"``), where, and how to raise it (the variable set to the size asked
        for, rounded up)."""
        limit = self.value()
        needed = int(size) + (0 if float(size).is_integer() else 1)
        return InputLimitError(
            f"{what} {size:,g} {self.unit}, past the cap of {limit:,g} {self.unit}",
            location=location,
            size=size,
            limit=limit,
            variable=self.variable,
            remedy=f"make it smaller, or raise the cap: {self.variable}={needed} (README: Limits)",
        )


INPUT_FILE_MB = Cap("FOOTPLAN_MAX_INPUT_MB", 64, "MB", whole=False)
STEPS = Cap("FOOTPLAN_MAX_STEPS", 100_000, "steps")
GRID_CELLS = Cap("FOOTPLAN_MAX_GRID_CELLS", 4_000_000, "cells")


def max_input_bytes() -> int:
    """The size cap of a scenario or grid file, bytes (``FOOTPLAN_MAX_INPUT_MB`` · 10⁶)."""
    return round(INPUT_FILE_MB.value() * 1e6)


def check_step_count(count: int, *, location: str) -> None:
    """Raise :class:`InputLimitError` when a scenario lists more steps than ``STEPS``."""
    if count > STEPS.value():
        raise STEPS.exceeded(count, what="the scenario lists", location=location)


def check_grid_cells(rows: int, columns: int, *, location: str) -> None:
    """Raise :class:`InputLimitError` when a height grid has more cells than ``GRID_CELLS``."""
    if rows * columns > GRID_CELLS.value():
        raise GRID_CELLS.exceeded(
            rows * columns, what=f"the grid ({rows} × {columns}) has", location=location
        )
