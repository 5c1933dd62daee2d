"""Colours of the 3D views, shared by the browser viewer, the report's interactive view and
the animations: the figures' side and phase colours (left foot blue, right red, dual support
purple, CoM black) and a friction-use scale (green 0 % → yellow 50 % → red 100 % of the cone)."""

from __future__ import annotations

import itertools
import math

from footplan.viz.figures import COM_COLOUR, DUAL_COLOUR, GROUND_COLOUR, side_colour

__all__ = [
    "COM_COLOUR",
    "DUAL_COLOUR",
    "GROUND_COLOUR",
    "SIMULATION_COLOUR",
    "TRUNK_COLOUR",
    "phase_colour",
    "rgb",
    "side_colour",
    "use_colour",
]

TRUNK_COLOUR = "#8c8c8c"
SIMULATION_COLOUR = "#2ca02c"
UNLOADED_COLOUR = "#9e9e9e"
USE_SCALE = ((0.0, (26, 152, 80)), (0.5, (254, 224, 139)), (1.0, (215, 48, 39)))
"""Friction use (‖f_t‖ / μ f_n) → RGB, linear between these stops, dark red above 1."""


def rgb(colour: str) -> tuple[int, int, int]:
    """``"#rrggbb"`` as integers 0-255."""
    c = colour.lstrip("#")
    return int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16)


def hex_colour(value: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*value)


def phase_colour(kind: str, side: str | None) -> str:
    """The CoM path's colour: the stance foot's in single support, purple on two feet."""
    return side_colour(side) if kind == "single" else DUAL_COLOUR


def use_colour(use: float) -> str:
    """The friction-use scale at ``use`` (grey for NaN: a foot carrying no load)."""
    if not math.isfinite(use):
        return UNLOADED_COLOUR
    if use > 1.0:
        return "#7f0000"
    use = max(use, 0.0)
    for (u0, c0), (u1, c1) in itertools.pairwise(USE_SCALE):
        if use <= u1:
            w = (use - u0) / (u1 - u0)
            mixed = tuple(round(a + w * (b - a)) for a, b in zip(c0, c1, strict=True))
            return hex_colour((mixed[0], mixed[1], mixed[2]))
    return hex_colour(USE_SCALE[-1][1])
