"""The CoM surface stage: the designer's polyline, its blend widths, its coverage
(``docs/method.md`` §2, §10).

Explicit widths are used as given; ``"auto"`` widths come from :mod:`footplan.planning.blends`.
A surface with kinks (every width 0) is the paper's idealised model: it is planned only with
``allow_impulses``.
"""

from __future__ import annotations

from footplan.dynamics.surface import ComSurface, build_surface, surface_points
from footplan.errors import SurfaceCoverageError, round_down, round_up
from footplan.scenario.model import Scenario


def corner_count(scenario: Scenario) -> int:
    """The number of interior corners of the scenario's polyline."""
    return len(surface_points(scenario.com_surface, scenario.steps)) - 2


def given_widths(scenario: Scenario) -> tuple[float, ...] | None:
    """The blend width of every interior corner when the scenario gives them (None: "auto")."""
    blend = scenario.com_surface.blend
    if blend == "auto":
        return None
    if isinstance(blend, tuple):
        return tuple(float(w) for w in blend)
    return (float(blend),) * corner_count(scenario)


def surface_with(scenario: Scenario, widths: tuple[float, ...]) -> ComSurface:
    """The scenario's surface with these blend widths; :class:`SurfaceCoverageError` unless it
    covers every foothold."""
    surface = build_surface(scenario.com_surface, scenario.steps, widths)
    for k, st in enumerate(scenario.steps):
        if not surface.covers(st.x, st.x):
            lo, hi = scenario.steps[0].x, scenario.steps[-1].x
            raise SurfaceCoverageError(
                f"step {k}: the CoM surface covers x in [{surface.x_min:.4f}, "
                f"{surface.x_max:.4f}] m but foothold {k} is at x = {st.x:.4f} m",
                step=k,
                remedy=(  # the ends rounded outwards: the printed points cover the steps
                    f"extend com_surface.points to cover x in [{round_down(lo)}, "
                    f"{round_up(hi)}] m (first point x <= {round_down(lo)}, last point "
                    f"x >= {round_up(hi)})"
                ),
            )
    return surface
