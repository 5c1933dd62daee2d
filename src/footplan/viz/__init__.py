"""Figures and an HTML report of a plan (matplotlib, imported only when a figure is made).

``import footplan`` never imports this package, and this package imports matplotlib lazily
inside the figure functions. Figures are rendered by the Agg canvas; ``pyplot`` is not used.

    from footplan import viz
    fig = viz.sagittal_phase_portrait(plan)           # a matplotlib Figure
    paths = viz.save_all(plan, "figures", formats=("png", "svg"))
    viz.report.write_report(plan, "report")           # one self-contained HTML page

The figures are listed in :data:`FIGURES` (file stem → function); see ``docs/figures.md``.
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from footplan.errors import OutputError
from footplan.io.atomic import atomic_write_bytes
from footplan.viz.figures import (
    FIGURES,
    com_paths,
    contact_forces,
    human_comparison,
    lateral_phase_portrait,
    sagittal_phase_portrait,
    time_profiles,
    view_3d,
)
from footplan.viz.plot_data import DEFAULT_RATE_HZ

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from footplan.results.records import Plan
    from footplan.results.trajectory import Trajectory

__all__ = [
    "DEFAULT_DPI",
    "FIGURES",
    "FORMATS",
    "atomic_write_bytes",
    "com_paths",
    "contact_forces",
    "figure_bytes",
    "human_comparison",
    "lateral_phase_portrait",
    "sagittal_phase_portrait",
    "save_all",
    "save_figure",
    "time_profiles",
    "view_3d",
]

DEFAULT_DPI = 120
FORMATS = ("png", "svg")


def figure_bytes(fig: Figure, fmt: str = "png", dpi: float = DEFAULT_DPI) -> bytes:
    """The figure rendered as ``fmt`` ("png" or "svg") at ``dpi`` dots per inch."""
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, metadata=_metadata(fmt))
    return buf.getvalue()


def _metadata(fmt: str) -> dict[str, str | None]:
    # reproducible files: no creation date; SVG without a random hash salt is set via rcParams
    if fmt == "svg":
        return {"Date": None, "Creator": "footplan"}
    return {"Software": "footplan (matplotlib)"}


def save_figure(fig: Figure, path: Path, dpi: float = DEFAULT_DPI) -> Path:
    """Render ``fig`` in the format named by ``path``'s suffix and write it atomically."""
    fmt = path.suffix.lstrip(".").lower()
    atomic_write_bytes(path, figure_bytes(fig, fmt, dpi))
    return path


def save_all(
    plan: Plan,
    out_dir: str | Path,
    formats: Sequence[str] = ("png",),
    *,
    trajectory: Trajectory | None = None,
    dpi: float = DEFAULT_DPI,
    names: Iterable[str] | None = None,
) -> list[Path]:
    """Write every figure of :data:`FIGURES` (or those in ``names``) into ``out_dir``.

    Files are ``<name>.<format>`` for each of ``formats`` ("png", "svg"), each written
    atomically; returns their paths in figure order. ``trajectory`` defaults to the plan
    sampled at 500 Hz (sampled once for all figures).
    """
    for fmt in formats:
        if fmt not in FORMATS:
            raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out} exists and is not a directory")
    traj = trajectory if trajectory is not None else plan.sample(DEFAULT_RATE_HZ)
    wanted = list(FIGURES) if names is None else list(names)
    unknown = [n for n in wanted if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure(s) {', '.join(unknown)}; known: {', '.join(FIGURES)}")
    paths: list[Path] = []
    for name in wanted:
        fig = FIGURES[name](plan, traj)
        for fmt in formats:
            paths.append(save_figure(fig, out / f"{name}.{fmt}", dpi))
    return paths
