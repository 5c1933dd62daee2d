"""Feasibility and margin maps of a sweep: a heat map over two of its parameters.

Data in: a sweep's columns (name → array, as :meth:`footplan.batch.SweepResults.columns` gives
them: one entry per run). :func:`map_cells` puts every run into the cell of its two parameter
values and aggregates each cell; :func:`sweep_map` draws the cells; :func:`sweep_section` is the
report's sweep section (a summary table and the maps as embedded PNG).

Axes: a parameter with at most :data:`MAX_LEVELS` distinct values gets one column (row) per
value; one with more (random draws) is cut into :data:`BINS` bins of equal width, labelled by
their centres. A cell holds every run with those two values, whatever the other parameters:
their outcomes are aggregated.

Metrics: ``failure`` (default) colours each cell by its most frequent outcome — feasible, or the
failure kind (``TransitionError``, ``SwingError`` …) — and writes the share of feasible runs
in it; ``feasible`` is that share as a colour (0 to 1); any numeric column (``min_friction_margin``,
``peak_velocity``, ``duration_s`` …) is aggregated over the cell's runs that have a value
(feasible runs) with ``agg`` = mean, min, max or median. A cell without any value is grey.
"""

from __future__ import annotations

import base64
import html
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from matplotlib.figure import Figure

MAX_LEVELS = 40
BINS = 20
AGGREGATES = ("mean", "min", "max", "median")
CATEGORICAL = ("failure",)
FEASIBLE_COLOUR = "#2e9e4f"
FAILURE_COLOURS = (
    "#d62728",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
    "#1f77b4",
    "#ffbb78",
)
EMPTY_COLOUR = "#dddddd"
NOT_METRICS = ("run", "message", "remedy")


@dataclass(frozen=True, kw_only=True)
class Axis:
    """One axis of a map: the parameter, its cells' labels and each run's cell index."""

    name: str
    labels: tuple[str, ...]
    index: NDArray[np.int64]
    binned: bool


@dataclass(frozen=True, kw_only=True)
class MapCells:
    """The cells of a map: ``value[iy, ix]`` (the metric's aggregate, or for ``failure`` the
    index of the cell's most frequent outcome in ``categories``; NaN for an empty cell), the
    runs per cell (``count``) and the share of feasible runs (``feasible_share``)."""

    x: Axis
    y: Axis | None
    metric: str
    agg: str
    value: NDArray[np.float64]
    count: NDArray[np.int64]
    feasible_share: NDArray[np.float64]
    categories: tuple[str, ...]


def metric_names(columns: Mapping[str, NDArray[Any]]) -> list[str]:
    """The metrics a map can show for these columns."""
    numeric = [
        n
        for n, c in columns.items()
        if n not in NOT_METRICS and c.dtype.kind in "fiu" and c.dtype != bool
    ]
    return ["failure", "feasible", *numeric]


def _label(value: Any) -> str:
    if isinstance(value, float | np.floating):
        return f"{float(value):.4g}"
    return str(value)


def _axis(name: str, column: NDArray[Any]) -> Axis:
    if column.dtype.kind in "fiu" and column.dtype != bool:
        finite = column[np.isfinite(column.astype(float))]
        levels = np.unique(finite)
        if len(levels) > MAX_LEVELS:
            lo, hi = float(levels[0]), float(levels[-1])
            edges = np.linspace(lo, hi, BINS + 1)
            index = np.clip(np.searchsorted(edges, column, side="right") - 1, 0, BINS - 1)
            centres = 0.5 * (edges[:-1] + edges[1:])
            return Axis(
                name=name,
                labels=tuple(_label(c) for c in centres),
                index=index.astype(np.int64),
                binned=True,
            )
        index = np.searchsorted(levels, column)
        return Axis(
            name=name,
            labels=tuple(_label(v) for v in levels),
            index=index.astype(np.int64),
            binned=False,
        )
    levels_list = sorted({str(v) for v in column})
    lookup = {v: i for i, v in enumerate(levels_list)}
    index = np.array([lookup[str(v)] for v in column], dtype=np.int64)
    return Axis(name=name, labels=tuple(levels_list), index=index, binned=False)


def map_cells(
    columns: Mapping[str, NDArray[Any]],
    *,
    x: str,
    y: str | None = None,
    metric: str = "failure",
    agg: str = "mean",
) -> MapCells:
    """The cells of the map of ``metric`` over ``x`` (and ``y``); ``ValueError`` naming a
    column, metric or aggregate that is not there."""
    for name in (x, y):
        if name is not None and name not in columns:
            raise ValueError(f"no column {name!r}")
    if metric not in metric_names(columns):
        raise ValueError(f"no metric {metric!r}")
    if agg not in AGGREGATES:
        raise ValueError(f"agg must be one of {', '.join(AGGREGATES)}, not {agg!r}")
    ax = _axis(x, columns[x])
    ay = _axis(y, columns[y]) if y is not None else None
    ny, nx = (len(ay.labels) if ay else 1), len(ax.labels)
    iy = ay.index if ay else np.zeros_like(ax.index)
    cell = iy * nx + ax.index
    count = np.bincount(cell, minlength=ny * nx)
    feasible = np.asarray(columns["feasible"], dtype=bool)
    share = np.full(ny * nx, np.nan)
    np.divide(
        np.bincount(cell, weights=feasible, minlength=ny * nx), count, out=share, where=count > 0
    )
    categories: tuple[str, ...] = ()
    value = np.full(ny * nx, np.nan)
    if metric == "failure":
        outcome = np.where(feasible, "feasible", np.asarray(columns["failure"], dtype=object))
        counts = Counter(str(o) for o in outcome)
        categories = tuple(sorted(counts, key=lambda c: (c != "feasible", -counts[c], c)))
        code = np.array([categories.index(str(o)) for o in outcome], dtype=np.int64)
        for c in np.flatnonzero(count):
            in_cell = code[cell == c]
            value[c] = float(np.bincount(in_cell).argmax())  # ties: the earlier category
    elif metric == "feasible":
        value = share.copy()
    else:
        data = np.asarray(columns[metric], dtype=float)
        reduce: Any = {"mean": np.mean, "min": np.min, "max": np.max, "median": np.median}[agg]
        order = np.argsort(cell, kind="stable")
        bounds = np.searchsorted(cell[order], np.arange(ny * nx + 1))
        for k in range(ny * nx):
            chunk = data[order[bounds[k] : bounds[k + 1]]]
            chunk = chunk[np.isfinite(chunk)]
            if chunk.size:
                value[k] = float(reduce(chunk))
    return MapCells(
        x=ax,
        y=ay,
        metric=metric,
        agg=agg,
        value=value.reshape(ny, nx),
        count=count.reshape(ny, nx),
        feasible_share=share.reshape(ny, nx),
        categories=categories,
    )


def sweep_map(
    columns: Mapping[str, NDArray[Any]],
    *,
    x: str,
    y: str | None = None,
    metric: str = "failure",
    agg: str = "mean",
    title: str = "",
) -> Figure:
    """The map of ``metric`` over ``x`` and ``y`` (see the module docstring) as a Figure."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    cells = map_cells(columns, x=x, y=y, metric=metric, agg=agg)
    ny, nx = cells.value.shape
    fig = Figure(
        figsize=(min(4.0 + 0.45 * nx, 14.0), min(2.6 + 0.38 * ny, 10.0)), layout="constrained"
    )
    ax = fig.add_subplot()
    ax.set_facecolor(EMPTY_COLOUR)
    masked = np.ma.masked_invalid(cells.value)
    if metric == "failure":
        failures = iter(FAILURE_COLOURS * (1 + len(cells.categories) // len(FAILURE_COLOURS)))
        colours = [FEASIBLE_COLOUR if c == "feasible" else next(failures) for c in cells.categories]
        cmap = ListedColormap(colours)
        ax.imshow(
            masked,
            cmap=cmap,
            vmin=-0.5,
            vmax=len(colours) - 0.5,
            origin="lower",
            aspect="auto",
            interpolation="nearest",
        )
        handles = [Patch(color=c, label=n) for c, n in zip(colours, cells.categories, strict=True)]
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        if nx * ny <= 900 and int(cells.count.max(initial=0)) > 1:
            for (iy, ix), share in np.ndenumerate(cells.feasible_share):
                if math.isfinite(share):
                    ax.text(ix, iy, f"{share:.0%}", ha="center", va="center", fontsize=6.5)
        label = "most frequent outcome" + (
            " (text: share of feasible runs)" if int(cells.count.max(initial=0)) > 1 else ""
        )
    else:
        image = ax.imshow(
            masked,
            cmap="viridis",
            origin="lower",
            aspect="auto",
            interpolation="nearest",
            vmin=0.0 if metric == "feasible" else None,
            vmax=1.0 if metric == "feasible" else None,
        )
        label = "share of feasible runs" if metric == "feasible" else f"{metric} ({agg})"
        fig.colorbar(image, ax=ax, label=label)
    _ticks(ax, cells.x, "x")
    if cells.y is not None:
        _ticks(ax, cells.y, "y")
    else:
        ax.set_yticks([])
    ax.set_title((title + "\n" if title else "") + label, fontsize=10)
    return fig


def _ticks(ax: Any, axis: Axis, which: str) -> None:
    n = len(axis.labels)
    step = max(1, math.ceil(n / 16))
    positions = list(range(0, n, step))
    labels = [axis.labels[i] for i in positions]
    name = axis.name + (" (binned)" if axis.binned else "")
    if which == "x":
        ax.set_xticks(positions, labels, rotation=45 if n > 8 else 0, fontsize=8)
        ax.set_xlabel(name)
    else:
        ax.set_yticks(positions, labels, fontsize=8)
        ax.set_ylabel(name)


def _png(fig: Figure, dpi: float) -> str:
    from footplan.viz import figure_bytes

    return base64.b64encode(figure_bytes(fig, "png", dpi)).decode("ascii")


def sweep_section(
    columns: Mapping[str, NDArray[Any]],
    *,
    name: str,
    parameters: Sequence[str],
    run_count: int,
    dpi: float,
) -> str:
    """The report's sweep section: runs and outcomes, then the outcome map and the map of the
    least vertical load (the margin against a foot leaving the ground) over the first two
    parameters (HTML, figures embedded)."""
    feasible = np.asarray(columns["feasible"], dtype=bool)
    failures = Counter(str(f) for f, ok in zip(columns["failure"], feasible, strict=True) if not ok)
    rows = [("runs in the table", f"{feasible.size} of {run_count}")]
    rows.append(
        ("feasible", f"{int(feasible.sum())} ({feasible.mean():.1%})" if feasible.size else "0")
    )
    rows += [(kind, str(n)) for kind, n in failures.most_common()]
    rows.append(("parameters", ", ".join(parameters)))
    table = "".join(
        f'<tr><td class="l">{html.escape(k)}</td><td>{html.escape(v)}</td></tr>' for k, v in rows
    )
    parts = [
        f'<div class="scroll"><table><tr><th class="l">sweep {html.escape(name)}</th><th>'
        f"</th></tr>{table}</table></div>"
    ]
    if feasible.size and parameters:
        x = parameters[0]
        y = parameters[1] if len(parameters) > 1 else None
        for metric, agg in (("failure", "mean"), ("min_load", "min")):
            fig = sweep_map(columns, x=x, y=y, metric=metric, agg=agg, title=name)
            what = "outcome" if metric == "failure" else "least vertical load (fraction of M·g)"
            parts.append(
                f'<figure><img alt="sweep {metric}" src="data:image/png;base64,{_png(fig, dpi)}">'
                f"<figcaption><b>{html.escape(what)}</b> over {html.escape(x)}"
                + (f" × {html.escape(y)}" if y else "")
                + " (each cell aggregates the runs with those values).</figcaption></figure>"
            )
    return "\n".join(parts)
