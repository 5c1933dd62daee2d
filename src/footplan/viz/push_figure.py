"""Figures of push recovery (``docs/method.md`` §11): a nominal plan against the plan
replanned after a push, and a recovery map over a grid of pushes. matplotlib is imported only
when a figure is made; ``pyplot`` is never used (see :mod:`footplan.viz.figures`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from footplan.viz.figures import COM_COLOUR, side_colour

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from footplan.analysis.recovery_map import RecoveryMap
    from footplan.results.records import Plan

NOMINAL_COLOUR = "#9e9e9e"
PUSH_COLOUR = "#e66101"
RATE_HZ = 500.0

# outcome → colour of the recovery map (others: a shade of grey)
OUTCOME_COLOURS = {
    "as planned": "#1a9850",
    "timing": "#91cf60",
    "step_x": "#fee08b",
    "apex_velocity": "#fc8d59",
    "lateral spread": "#91bfdb",
    "not recoverable": "#d73027",
}


def push_figure(
    nominal: Plan, recovered: Plan, *, time_s: float, dv: tuple[float, float]
) -> Figure:
    """Left: the sagittal phase portrait (x, ẋ) of the nominal and the recovered CoM, the push
    an arrow at ``time_s``; right: the top view (x, y) of both CoM paths and footholds. The
    adjustments the recovery made are listed under the title."""
    from matplotlib.figure import Figure

    from footplan.results.replanning import outcome

    fig = Figure(figsize=(12.0, 5.0), layout="constrained")
    phase, top = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.3]})
    nom = nominal.sample(RATE_HZ)
    rec = recovered.sample(RATE_HZ)
    before = nom.time_s <= time_s
    after = nom.time_s >= time_s
    phase.plot(
        nom.com_position[:, 0],
        nom.com_velocity[:, 0],
        color=NOMINAL_COLOUR,
        lw=1.2,
        label="nominal",
    )
    phase.plot(nom.com_position[before, 0], nom.com_velocity[before, 0], color=COM_COLOUR, lw=1.2)
    phase.plot(
        rec.com_position[:, 0],
        rec.com_velocity[:, 0],
        color=COM_COLOUR,
        lw=1.6,
        label="recovered",
    )
    x0 = float(np.interp(time_s, nom.time_s, nom.com_position[:, 0]))
    v0 = float(np.interp(time_s, nom.time_s, nom.com_velocity[:, 0]))
    phase.annotate(
        "",
        xy=(x0, v0 + dv[0]),
        xytext=(x0, v0),
        arrowprops={"arrowstyle": "->", "color": PUSH_COLOUR, "lw": 2.0},
    )
    phase.plot([x0], [v0 + dv[0]], "o", color=PUSH_COLOUR, ms=5, label=f"push at {time_s:.3f} s")
    for s in nominal.steps:
        phase.axvline(s.foot_position_world[0], color=NOMINAL_COLOUR, lw=0.8, ls=":")
    for s in recovered.steps:
        phase.axvline(s.foot_position_world[0], color=side_colour(s.side), lw=0.8, ls="--")
    phase.set_xlabel("x (m)")
    phase.set_ylabel("ẋ (m/s)")
    phase.set_title("sagittal phase portrait")
    phase.legend(loc="best", fontsize=8)
    phase.grid(alpha=0.3)

    top.plot(
        nom.com_position[after, 0],
        nom.com_position[after, 1],
        color=NOMINAL_COLOUR,
        lw=1.2,
        label="nominal CoM",
    )
    top.plot(nom.com_position[before, 0], nom.com_position[before, 1], color=COM_COLOUR, lw=1.2)
    top.plot(
        rec.com_position[:, 0],
        rec.com_position[:, 1],
        color=COM_COLOUR,
        lw=1.6,
        label="recovered CoM",
    )
    y0 = float(np.interp(time_s, nom.time_s, nom.com_position[:, 1]))
    scale = 0.5  # s: the arrow shows the velocity change over half a second
    top.annotate(
        "",
        xy=(x0 + scale * dv[0], y0 + scale * dv[1]),
        xytext=(x0, y0),
        arrowprops={"arrowstyle": "->", "color": PUSH_COLOUR, "lw": 2.0},
    )
    for s in nominal.steps:
        x, y, _ = s.foot_position_world
        top.plot([x], [y], "s", mfc="none", mec=NOMINAL_COLOUR, ms=9)
    for s in recovered.steps:
        x, y, _ = s.foot_position_world
        top.plot([x], [y], "s", color=side_colour(s.side), ms=7)
        top.annotate(str(s.index), (x, y), textcoords="offset points", xytext=(5, 5), fontsize=8)
    top.plot([], [], "s", mfc="none", mec=NOMINAL_COLOUR, label="nominal footholds")
    top.plot([], [], "s", color=COM_COLOUR, label="recovered footholds (side colour)")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("top view")
    top.legend(loc="best", fontsize=8)
    top.grid(alpha=0.3)
    changes = "; ".join(str(a) for a in recovered.adjustments) or "no footholds or speeds changed"
    fig.suptitle(
        f"{nominal.scenario.name}: push Δẋ = {dv[0]:+.3f}, Δẏ = {dv[1]:+.3f} m/s at "
        f"t = {time_s:.3f} s — {outcome(recovered.adjustments)}\n{changes}",
        fontsize=10,
    )
    return fig


def recovery_map_figure(recovery: RecoveryMap) -> Figure:
    """The outcome of every push of the grid, one cell each (Δẋ across, Δẏ up)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    names = list(OUTCOME_COLOURS)
    for row in recovery.outcomes:
        for o in row:
            if o.outcome not in names:
                names.append(o.outcome)
    colours = [outcome_colour(n) for n in names]
    codes = np.array([[names.index(o.outcome) for o in row] for row in recovery.outcomes])
    fig = Figure(figsize=(7.5, 5.5), layout="constrained")
    ax = fig.subplots()
    dvx, dvy = np.asarray(recovery.dvx), np.asarray(recovery.dvy)
    ax.pcolormesh(
        _edges(dvx),
        _edges(dvy),
        codes,
        cmap=ListedColormap(colours),
        vmin=-0.5,
        vmax=len(names) - 0.5,
        edgecolors="white",
        linewidth=0.5,
    )
    ax.plot([0.0], [0.0], "k+", ms=10)
    ax.set_xlabel("push Δẋ (m/s)")
    ax.set_ylabel("push Δẏ (m/s)")
    x, vx, _, vy = recovery.state
    ax.set_title(
        f"recovery map: pushes at t = {recovery.time_s:.3f} s (step {recovery.step}, "
        f"x = {x:.3f} m, ẋ = {vx:.3f}, ẏ = {vy:+.3f} m/s)"
        + ("" if recovery.contacts else "\nsagittal and lateral only (no contact checks)"),
        fontsize=10,
    )
    used = sorted({int(c) for c in codes.ravel()})
    ax.legend(
        handles=[Patch(color=colours[i], label=names[i]) for i in used],
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=8,
    )
    return fig


def outcome_colour(name: str) -> str:
    """The colour of an outcome; a combination (``timing+lateral spread``) the mean of its
    parts' colours; grey for anything else."""
    parts = [OUTCOME_COLOURS[p] for p in name.split("+") if p in OUTCOME_COLOURS]
    if not parts:
        return "#bdbdbd"
    rgb = np.mean([[int(c[i : i + 2], 16) for i in (1, 3, 5)] for c in parts], axis=0)
    return "#" + "".join(f"{round(float(v)):02x}" for v in rgb)


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted cell centres."""
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate(([2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]))
