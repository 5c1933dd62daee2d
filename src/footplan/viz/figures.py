"""The figures of a plan, each a :class:`matplotlib.figure.Figure`.

Every function takes a :class:`~footplan.result.Plan` and optionally its
:class:`~footplan.trajectory.Trajectory` (sampled at 500 Hz when not given) and returns a new
Figure. Figures are built with the object-oriented API and rendered by the Agg canvas when
saved: ``pyplot`` is never imported, so the caller's matplotlib backend and global state are
untouched, and matplotlib itself is imported only when a figure is made.

Conventions in every figure: left foot blue, right foot red, dual support (both feet) purple,
CoM black; SI units (m, s, m/s, m/s², N).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from footplan.dynamics.surface import surface_arrays
from footplan.viz.plot_data import (
    DEFAULT_RATE_HZ,
    FloatArray,
    foot_forces,
    instant_switch_curves,
    run_slice,
    runs,
    schedule,
    swing_paths,
    terrain_height,
    terrain_of,
    trajectory_of,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from footplan.analysis.human_gait import ComparisonRow
    from footplan.results.records import Plan
    from footplan.results.trajectory import Trajectory

LEFT_COLOUR = "#1f5fbf"
RIGHT_COLOUR = "#d62728"
DUAL_COLOUR = "#7b3294"
COM_COLOUR = "#111111"
GROUND_COLOUR = "#b8b0a4"
BLEND_COLOUR = "#e08a1e"  # the CoM surface's parabolic blends
SHADE = {"left": "#e1eaf8", "right": "#fae1e1", "dual": "#d9c6e6", "blend": "#d9c6e6"}
FOOT_LENGTH_M = 0.20
FOOT_WIDTH_M = 0.08


def side_colour(side: str | None) -> str:
    """Blue for the left foot, red for the right, purple for both."""
    if side == "left":
        return LEFT_COLOUR
    if side == "right":
        return RIGHT_COLOUR
    return DUAL_COLOUR


def _new_figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _title(plan: Plan, what: str) -> str:
    return f"{what} — {plan.scenario.name} ({plan.method} method, {len(plan.steps)} steps)"


def _legend_handles(entries: Sequence[tuple[str, dict[str, Any]]]) -> list[Any]:
    from matplotlib.lines import Line2D

    return [Line2D([], [], label=label, **style) for label, style in entries]


def _shade_schedule(ax: Axes, plan: Plan, traj: Trajectory) -> None:
    """Contact schedule as full-height background bands, one collection per colour."""
    bands: dict[str, list[tuple[float, float]]] = {}
    for span in schedule(plan, traj):
        key = span.side if span.kind == "single" else span.kind
        colour = SHADE.get(key or "dual", "#eeeeee")
        bands.setdefault(colour, []).append((span.start_s, span.end_s - span.start_s))
    for colour, ranges in bands.items():
        ax.broken_barh(
            ranges, (0.0, 1.0), transform=ax.get_xaxis_transform(), color=colour, lw=0, zorder=0
        )


def _schedule_patches(plan: Plan) -> list[Any]:
    from matplotlib.patches import Patch

    kinds = {("single", s.side) for s in plan.steps}
    patches = [
        Patch(color=SHADE[side], label=f"single support, {side} foot")
        for side in ("left", "right")
        if ("single", side) in kinds
    ]
    dual_kinds = {getattr(ph, "kind", "single") for ph in getattr(plan, "phases", ())}
    if "dual" in dual_kinds:
        patches.append(Patch(color=SHADE["dual"], label="dual support"))
    if "blend" in dual_kinds:
        patches.append(Patch(color=SHADE["blend"], label="two feet (quintic blend)"))
    return patches


# --------------------------------------------------------------------------------------------
# phase portraits


def sagittal_phase_portrait(plan: Plan, trajectory: Trajectory | None = None) -> Figure:
    """Sagittal phase portrait x (m) vs ẋ (m/s), in the manner of the paper's Fig. 2(b).

    Solid: each foot's planned single-support phase curve (left blue, right red). Purple: the
    dual-support arcs, from the trajectory samples in two-foot phases. Dashed: where each
    pendulum curve would have continued to meet the next one in an instant switch (× marks that
    crossing), shown when the plan has dual support. Circles: apexes (x_k, v_k), numbered by
    step; diamonds: the planned switch points (the middle of dual support, load ratio 0.5).
    """
    traj = trajectory_of(plan, trajectory, DEFAULT_RATE_HZ)
    fig = _new_figure(10.0, 5.2)
    ax = fig.add_subplot()
    two_kinds = {r.kind for r in runs(plan, traj)} - {"single"}
    has_two = bool(two_kinds)
    # planned single-support curves, over the single-support phases only
    x_ends: dict[int, tuple[float, float]] = {}
    for span in schedule(plan, traj):
        if span.kind != "single" or span.step >= len(plan.stances):
            continue
        apex = plan.steps[span.step].apex_time_s
        ts = np.linspace(span.start_s, span.end_s, 300) - apex
        x, v, _ = plan.stances[span.step].state_at(ts)
        ax.plot(x, v, color=side_colour(plan.steps[span.step].side), lw=2.2, zorder=3)
        x_ends[span.step] = (float(x[0]), float(x[-1]))
    # dual support arcs
    x_all, v_all = traj.com_position[:, 0], traj.com_velocity[:, 0]
    for r in runs(plan, traj):
        if r.kind != "single":
            sl = run_slice(r, len(traj))
            ax.plot(x_all[sl], v_all[sl], color=DUAL_COLOUR, lw=2.8, zorder=4)
    # the instant-switch continuations
    shown_instant = False
    if has_two:
        for k in range(len(plan.steps) - 1):
            curves = instant_switch_curves(plan, k)
            if curves is None:
                continue
            xf, vf, xb, vb, xc, vc = curves
            x_end = x_ends.get(k, (xf[0], xf[-1]))[1]
            x_start = x_ends.get(k + 1, (xb[-1], xb[-1]))[0]
            keep_f, keep_b = xf >= x_end, xb <= x_start
            ax.plot(
                xf[keep_f],
                vf[keep_f],
                color=side_colour(plan.steps[k].side),
                lw=1.0,
                ls=(0, (4, 3)),
                alpha=0.8,
                zorder=2,
            )
            ax.plot(
                xb[keep_b],
                vb[keep_b],
                color=side_colour(plan.steps[k + 1].side),
                lw=1.0,
                ls=(0, (4, 3)),
                alpha=0.8,
                zorder=2,
            )
            ax.plot([xc], [vc], marker="x", ms=7, mew=1.6, color="0.35", zorder=5)
            shown_instant = True
    # apexes and switches
    v_top = 1.15 * max(float(np.nanmax(v_all)), max(s.apex_velocity for s in plan.steps))
    for s in plan.steps:
        fx = s.foot_position_world[0]
        ax.plot(
            [fx],
            [s.apex_velocity],
            marker="o",
            ms=8,
            mfc="white",
            mew=2,
            mec=side_colour(s.side),
            zorder=6,
        )
        low = s.apex_velocity < 0.12 * v_top  # no room below: label beside the marker
        ax.annotate(
            str(s.index),
            (fx, s.apex_velocity),
            xytext=(-9, 0) if low else (0, -9),
            textcoords="offset points",
            ha="right" if low else "center",
            va="center" if low else "top",
            fontsize=9,
            color=side_colour(s.side),
            fontweight="bold",
        )
    for t in plan.transitions:
        ax.plot([t.switch_x], [t.switch_velocity], marker="D", ms=6, color="black", zorder=7)
    ax.set_xlabel("CoM sagittal position x (m)")
    ax.set_ylabel(r"CoM sagittal velocity $\dot{x}$ (m/s)")
    ax.set_title(_title(plan, "Sagittal phase portrait"))
    ax.set_ylim(0.0, v_top)
    ax.grid(True, alpha=0.3)
    entries: list[tuple[str, dict[str, Any]]] = [
        ("single support, left foot", {"color": LEFT_COLOUR, "lw": 2.2}),
        ("single support, right foot", {"color": RIGHT_COLOUR, "lw": 2.2}),
    ]
    if "dual" in two_kinds:
        entries.append(("dual support", {"color": DUAL_COLOUR, "lw": 2.8}))
    if "blend" in two_kinds:
        entries.append(("two feet: quintic blend (kinematic)", {"color": DUAL_COLOUR, "lw": 2.8}))
    if shown_instant:
        entries.append(
            (
                "pendulum curve continued (instant switch)",
                {"color": "0.4", "lw": 1.0, "ls": (0, (4, 3))},
            )
        )
        entries.append(
            (
                "instant-switch crossing",
                {"color": "0.35", "marker": "x", "ls": "", "ms": 7, "mew": 1.6},
            )
        )
    entries.append(
        (
            "apex (x_k, v_k), step k",
            {"color": "0.3", "marker": "o", "mfc": "white", "ls": "", "ms": 8},
        )
    )
    switch_label = "switch (middle of dual support)" if "dual" in two_kinds else "switch"
    entries.append((switch_label, {"color": "black", "marker": "D", "ls": "", "ms": 6}))
    ax.legend(
        handles=_legend_handles(entries), loc="lower center", ncols=3, fontsize=8, framealpha=0.9
    )
    return fig


def lateral_phase_portrait(plan: Plan, trajectory: Trajectory | None = None) -> Figure:
    """Lateral phase portrait y (m) vs ẏ (m/s), in the manner of the paper's Fig. 2(d).

    Each single-support arc is coloured by its stance foot, dual-support arcs purple; circles
    are the CoM at each apex (ẏ = 0 when the lateral rule placed the foot), triangles the
    footholds' y on the ẏ = 0 axis, diamonds the switch points; arrowheads show the direction
    of time.
    """
    traj = trajectory_of(plan, trajectory, DEFAULT_RATE_HZ)
    fig = _new_figure(8.5, 5.6)
    ax = fig.add_subplot()
    y, vy = traj.com_position[:, 1], traj.com_velocity[:, 1]
    has_two = False
    for r in runs(plan, traj):
        sl = run_slice(r, len(traj))
        if r.kind == "single":
            ax.plot(y[sl], vy[sl], color=side_colour(r.side), lw=1.8, zorder=3)
            _direction_arrow(ax, y[r.i0 : r.i1], vy[r.i0 : r.i1], side_colour(r.side))
        else:
            has_two = True
            ax.plot(y[sl], vy[sl], color=DUAL_COLOUR, lw=2.6, zorder=4)
    ax.axhline(0.0, color="0.5", lw=0.8, zorder=1)
    for s in plan.steps:
        c = side_colour(s.side)
        ax.plot(
            [s.foot_position_world[1]], [0.0], marker="^", ms=10, color=c, mec="white", zorder=6
        )
        ax.plot(
            [s.apex_com_position[1]],
            [s.apex_com_velocity_y],
            marker="o",
            ms=7,
            mfc="white",
            mec=c,
            mew=1.8,
            zorder=6,
        )
    for t in plan.transitions:
        ax.plot(
            [t.switch_com_position[1]],
            [t.switch_com_velocity_y],
            marker="D",
            ms=5,
            color="black",
            zorder=7,
        )
    _label_footholds_lateral(ax, plan)
    ax.set_xlabel("CoM lateral position y (m, + left)")
    ax.set_ylabel(r"CoM lateral velocity $\dot{y}$ (m/s)")
    ax.set_title(_title(plan, "Lateral phase portrait"))
    ax.grid(True, alpha=0.3)
    entries: list[tuple[str, dict[str, Any]]] = [
        ("single support, left foot", {"color": LEFT_COLOUR, "lw": 1.8}),
        ("single support, right foot", {"color": RIGHT_COLOUR, "lw": 1.8}),
    ]
    if has_two:
        entries.append(("dual support", {"color": DUAL_COLOUR, "lw": 2.6}))
    entries += [
        ("foothold y (left / right)", {"color": "0.3", "marker": "^", "ls": "", "ms": 9}),
        ("CoM at apex", {"color": "0.3", "marker": "o", "mfc": "white", "ls": "", "ms": 7}),
        ("switch", {"color": "black", "marker": "D", "ls": "", "ms": 5}),
    ]
    ax.legend(handles=_legend_handles(entries), loc="upper left", fontsize=8, framealpha=0.9)
    return fig


def _direction_arrow(ax: Axes, xs: FloatArray, ys: FloatArray, colour: str) -> None:
    """An arrowhead a third of the way along a curve, showing the direction of time."""
    n = xs.size
    if n < 6:
        return
    i = n // 3
    ax.annotate(
        "",
        xy=(float(xs[i + 1]), float(ys[i + 1])),
        xytext=(float(xs[i]), float(ys[i])),
        arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 0, "mutation_scale": 14},
        zorder=5,
    )


def _label_footholds_lateral(ax: Axes, plan: Plan) -> None:
    """Foothold numbers under the triangles, grouped when several feet share a y."""
    groups: dict[tuple[str, int], list[int]] = {}
    for s in plan.steps:
        key = (s.side, round(s.foot_position_world[1] / 0.01))
        groups.setdefault(key, []).append(s.index)
    for (side, _), ks in groups.items():
        y = float(np.mean([plan.steps[k].foot_position_world[1] for k in ks]))
        text = ",".join(str(k) for k in ks)
        ax.annotate(
            f"foot {text}",
            (y, 0.0),
            xytext=(0, -12),
            textcoords="offset points",
            ha="center",
            va="top",
            fontsize=7.5,
            color=side_colour(side),
        )


# --------------------------------------------------------------------------------------------
# geometric paths


def _overlay_dual(
    ax: Axes, plan: Plan, traj: Trajectory, path: tuple[FloatArray, FloatArray]
) -> bool:
    xs, ys = path
    shown = False
    for r in runs(plan, traj):
        if r.kind != "single":
            sl = run_slice(r, len(traj))
            ax.plot(xs[sl], ys[sl], color=DUAL_COLOUR, lw=3.2, zorder=5, solid_capstyle="butt")
            shown = True
    return shown


def _final_feet(plan: Plan, swings: dict[str, FloatArray]) -> dict[str, tuple[float, float, float]]:
    """Where a swing path ends away from every foothold (the foot set down after the walk)."""
    feet = np.array([s.foot_position_world for s in plan.steps])
    out: dict[str, tuple[float, float, float]] = {}
    for side, path in swings.items():
        end = path[-1]
        if not np.all(np.isfinite(end)):
            continue
        if np.min(np.linalg.norm(feet - end, axis=1)) > 1e-6:
            out[side] = (float(end[0]), float(end[1]), float(end[2]))
    return out


def com_paths(plan: Plan, trajectory: Trajectory | None = None) -> Figure:
    """CoM geometric paths: side view x–z over the ground and top view x–y with footprints.

    Side view: the terrain profile under the CoM path when the plan has a terrain, otherwise
    schematic foothold blocks (0.2 m long) at each foothold height; footholds numbered by step;
    thin grey legs from each foothold to the CoM at its apex; the CoM surface h(x) dashed, its
    blends (the smoothed corners, ``docs/method.md`` §10) orange;
    swing-foot paths when the trajectory has them. Top view: footprints (0.20 × 0.08 m,
    centred on the CoP), the CoM path, the centre of pressure (virtual in dual support).
    """
    from matplotlib.patches import Rectangle

    traj = trajectory_of(plan, trajectory, DEFAULT_RATE_HZ)
    pos = traj.com_position
    feet = np.array([s.foot_position_world for s in plan.steps])
    sides = [s.side for s in plan.steps]
    fig = _new_figure(11.0, 7.6)
    ax, ax2 = fig.subplots(2, 1, height_ratios=(1.55, 1.0))
    swings = swing_paths(traj)

    # ---- side view
    x_lo = min(float(pos[:, 0].min()), float(feet[:, 0].min())) - 0.3
    x_hi = max(float(pos[:, 0].max()), float(feet[:, 0].max())) + 0.3
    floor = float(feet[:, 2].min()) - 0.25
    terrain = terrain_of(plan)
    drew_terrain = False
    terrain_lines: list[str] = []
    if terrain is not None:
        xs = np.linspace(x_lo, x_hi, 600)
        ys = np.interp(xs, pos[:, 0], pos[:, 1])
        zs = terrain_height(terrain, xs, ys)
        if zs is not None:
            floor = min(floor, float(zs.min()) - 0.15)
            ax.fill_between(xs, floor, zs, color=GROUND_COLOUR, alpha=0.6, lw=0, zorder=1)
            ax.plot(xs, zs, color="#6b5f50", lw=1.2, zorder=2)
            drew_terrain = True
            # a laterally varying terrain: its profile under each foot line too
            for side in ("left", "right"):
                ys_side = [f[1] for f, sd in zip(feet, sides, strict=True) if sd == side]
                if not ys_side:
                    continue
                z_side = terrain_height(terrain, xs, np.full(xs.shape, float(np.mean(ys_side))))
                if z_side is not None and float(np.max(np.abs(z_side - zs))) > 0.01:
                    ax.plot(xs, z_side, color=side_colour(side), lw=0.9, ls=":", zorder=2)
                    terrain_lines.append(side)
    if not drew_terrain:
        for x, _, z in feet:
            ax.add_patch(
                Rectangle(
                    (x - FOOT_LENGTH_M / 2, floor),
                    FOOT_LENGTH_M,
                    z - floor,
                    fc=GROUND_COLOUR,
                    ec="#6b5f50",
                    lw=0.8,
                    alpha=0.7,
                    zorder=1,
                )
            )
    hx = np.array(plan.surface.breakpoints_x)
    hz = np.array(plan.surface.breakpoints_z)
    keep = (hx >= x_lo) & (hx <= x_hi)
    sx = np.union1d(np.linspace(x_lo, x_hi, 1200), hx[keep])
    sz = surface_arrays(plan.surface, sx)[0]
    ax.plot(sx, sz, color="0.55", lw=1.0, ls="--", zorder=2)
    for blend in plan.surface.blends:  # the parabolic blends of the corners, over the path
        bx = np.linspace(max(blend.x_start, x_lo), min(blend.x_end, x_hi), 24)
        if bx[-1] > bx[0]:
            bz = surface_arrays(plan.surface, bx)[0]
            ax.plot(bx, bz, color=BLEND_COLOUR, lw=3.4, alpha=0.9, zorder=5)
    for s in plan.steps:
        fx, _, fz = s.foot_position_world
        ax.plot(
            [fx, s.apex_com_position[0]],
            [fz, s.apex_com_position[2]],
            color="0.65",
            lw=0.9,
            zorder=2,
        )
    for side, path in swings.items():
        ax.plot(path[:, 0], path[:, 2], color=side_colour(side), lw=1.1, alpha=0.9, zorder=3)
    ax.plot(pos[:, 0], pos[:, 2], color=COM_COLOUR, lw=1.8, zorder=4)
    dual = _overlay_dual(ax, plan, traj, (pos[:, 0], pos[:, 2]))
    for side, (fx, _, fz) in _final_feet(plan, swings).items():
        ax.plot(
            [fx - FOOT_LENGTH_M / 2, fx + FOOT_LENGTH_M / 2],
            [fz, fz],
            color=side_colour(side),
            lw=1.6,
            ls="--",
            zorder=6,
        )
    for k, (x, _, z) in enumerate(feet):
        c = side_colour(sides[k])
        ax.plot(
            [x - FOOT_LENGTH_M / 2, x + FOOT_LENGTH_M / 2],
            [z, z],
            color=c,
            lw=4,
            solid_capstyle="butt",
            zorder=6,
        )
        ax.annotate(
            str(k),
            (x, z),
            xytext=(0, -4),
            textcoords="offset points",
            ha="center",
            va="top",
            fontsize=9,
            color="white",
            fontweight="bold",
            zorder=7,
        )
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(floor, float(max(pos[:, 2].max(), hz[keep].max() if keep.any() else 0)) + 0.15)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m, forward)")
    ax.set_ylabel("z (m, up)")
    ax.set_title(_title(plan, "CoM path, side view (true scale)"))
    ax.grid(True, alpha=0.25)
    entries: list[tuple[str, dict[str, Any]]] = [
        ("CoM path", {"color": COM_COLOUR, "lw": 1.8}),
    ]
    if dual:
        entries.append(("CoM in dual support", {"color": DUAL_COLOUR, "lw": 3.2}))
    entries += [
        ("CoM surface h(x)", {"color": "0.55", "lw": 1.0, "ls": "--"}),
    ]
    if plan.surface.blends:
        entries.append(("its blends (corners smoothed)", {"color": BLEND_COLOUR, "lw": 3.4}))
    entries += [
        ("leg at apex", {"color": "0.65", "lw": 0.9}),
        ("left foothold (k)", {"color": LEFT_COLOUR, "lw": 4}),
        ("right foothold (k)", {"color": RIGHT_COLOUR, "lw": 4}),
    ]
    for side in swings:
        entries.append((f"{side} swing foot", {"color": side_colour(side), "lw": 1.1}))
    for side in terrain_lines:
        entries.append(
            (f"terrain under the {side} feet", {"color": side_colour(side), "lw": 0.9, "ls": ":"})
        )
    if _final_feet(plan, swings):
        entries.append(
            ("foot set down beside the last step", {"color": "0.3", "lw": 1.2, "ls": "--"})
        )
    from matplotlib.patches import Patch

    handles = _legend_handles(entries)
    handles.append(
        Patch(
            fc=GROUND_COLOUR,
            ec="#6b5f50",
            label="terrain under CoM" if drew_terrain else "foothold blocks (schematic)",
        )
    )
    ax.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.9
    )

    # ---- top view
    for k, (x, y, _) in enumerate(feet):
        c = side_colour(sides[k])
        ax2.add_patch(
            Rectangle(
                (x - FOOT_LENGTH_M / 2, y - FOOT_WIDTH_M / 2),
                FOOT_LENGTH_M,
                FOOT_WIDTH_M,
                fc=c,
                ec=c,
                alpha=0.35,
                lw=1.2,
                zorder=2,
            )
        )
        ax2.annotate(
            str(k),
            (x, y),
            ha="center",
            va="center",
            fontsize=8,
            color=c,
            fontweight="bold",
            zorder=6,
        )
    for side, path in swings.items():
        ax2.plot(path[:, 0], path[:, 1], color=side_colour(side), lw=1.0, alpha=0.9, zorder=3)
    for side, (fx, fy, _) in _final_feet(plan, swings).items():
        c = side_colour(side)
        ax2.add_patch(
            Rectangle(
                (fx - FOOT_LENGTH_M / 2, fy - FOOT_WIDTH_M / 2),
                FOOT_LENGTH_M,
                FOOT_WIDTH_M,
                fc="none",
                ec=c,
                lw=1.2,
                ls="--",
                zorder=2,
            )
        )
    ax2.plot(traj.cop[:, 0], traj.cop[:, 1], color="0.45", lw=1.0, ls=":", zorder=3)
    ax2.plot(pos[:, 0], pos[:, 1], color=COM_COLOUR, lw=1.8, zorder=4)
    _overlay_dual(ax2, plan, traj, (pos[:, 0], pos[:, 1]))
    y_lo = min(float(feet[:, 1].min()), float(pos[:, 1].min())) - 0.1
    y_hi = max(float(feet[:, 1].max()), float(pos[:, 1].max())) + 0.1
    ax2.set_xlim(x_lo, x_hi)
    ax2.set_ylim(y_lo, y_hi)
    ax2.set_xlabel("x (m, forward)")
    ax2.set_ylabel("y (m, left)")
    ax2.set_title("Top view (y axis stretched); footprints 0.20 × 0.08 m, numbered by step")
    ax2.grid(True, alpha=0.25)
    entries2: list[tuple[str, dict[str, Any]]] = [
        ("CoM path", {"color": COM_COLOUR, "lw": 1.8}),
        ("centre of pressure", {"color": "0.45", "lw": 1.0, "ls": ":"}),
    ]
    if dual:
        entries2.append(("CoM in dual support", {"color": DUAL_COLOUR, "lw": 3.2}))
    for side in swings:
        entries2.append((f"{side} swing foot", {"color": side_colour(side), "lw": 1.0}))
    footprints = [
        Patch(fc=LEFT_COLOUR, alpha=0.35, label="left footprint"),
        Patch(fc=RIGHT_COLOUR, alpha=0.35, label="right footprint"),
    ]
    ax2.legend(
        handles=[*_legend_handles(entries2), *footprints],
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=8,
        framealpha=0.9,
    )
    return fig


# --------------------------------------------------------------------------------------------
# time profiles


def time_profiles(plan: Plan, trajectory: Trajectory | None = None) -> Figure:
    """CoM position, velocity and acceleration (rows) of x, y, z (columns) against time.

    The background shows the contact schedule: single support on the left foot (blue), on the
    right foot (red), dual support (purple). Dotted vertical lines mark the apexes. On a
    blended surface ż is continuous and z̈ = h'ẍ + h''ẋ² has its peaks on the blends; on a
    kinked one (``allow_impulses``) ż jumps at the kinks.
    """
    traj = trajectory_of(plan, trajectory, DEFAULT_RATE_HZ)
    fig = _new_figure(12.0, 8.0)
    axes = fig.subplots(3, 3, sharex=True)
    t = traj.time_s
    rows = (
        ("position", traj.com_position, "m"),
        ("velocity", traj.com_velocity, "m/s"),
        ("acceleration", traj.com_acceleration, "m/s²"),
    )
    names = ("x (forward)", "y (left)", "z (up)")
    for i, (what, data, unit) in enumerate(rows):
        for j in range(3):
            ax = axes[i, j]
            _shade_schedule(ax, plan, traj)
            ax.vlines(
                [s.apex_time_s for s in plan.steps],
                0.0,
                1.0,
                transform=ax.get_xaxis_transform(),
                colors="0.6",
                lw=0.6,
                ls=":",
                zorder=1,
            )
            ax.plot(t, data[:, j], color=COM_COLOUR, lw=1.3, zorder=3)
            ax.set_ylabel(f"{what} {names[j][0]} ({unit})")
            ax.grid(True, alpha=0.25)
            ax.set_xlim(float(t[0]), float(t[-1]))
            if i == 0:
                ax.set_title(f"CoM {names[j]}")
            if i == 2:
                ax.set_xlabel("time (s)")
    _annotate_steps(axes[0, 0], plan)
    fig.suptitle(_title(plan, "CoM time profiles"))
    fig.legend(
        handles=_schedule_patches(plan)
        + _legend_handles([("apex", {"color": "0.6", "lw": 0.8, "ls": ":"})]),
        loc="outside lower center",
        ncols=5,
        fontsize=9,
    )
    return fig


def vertical_load(plan: Plan, trajectory: Trajectory | None = None) -> Figure:
    """The total vertical ground force as a multiple of the weight, (g + z̈)/g, against time,
    with its bounds ``com_surface.min_load`` and ``max_load`` (dashed), the times the CoM is on
    a blend of the CoM surface (orange bands: there z̈ = h'ẍ + h''ẋ² has its curvature part),
    the least and largest load the plan reports (markers) and, on a kinked surface, every jump
    of ż (the impulse no finite force gives; ``docs/method.md`` §10)."""
    traj = trajectory_of(plan, trajectory, DEFAULT_RATE_HZ)
    sc = plan.scenario
    fig = _new_figure(11.0, 4.2)
    ax = fig.subplots()
    _shade_schedule(ax, plan, traj)
    t = traj.time_s
    x = traj.com_position[:, 0]
    on_blend = np.zeros(t.size, dtype=bool)
    for blend in plan.surface.blends:
        on_blend |= (x > blend.x_start) & (x < blend.x_end)
    for start, end in _true_runs(t, on_blend):
        ax.axvspan(start, end, color=BLEND_COLOUR, alpha=0.22, lw=0, zorder=1)
    load = 1.0 + traj.com_acceleration[:, 2] / sc.gravity
    ax.plot(t, load, color=COM_COLOUR, lw=1.3, zorder=3)
    bounds = sc.com_surface
    for value in (bounds.min_load, bounds.max_load):
        ax.axhline(value, color="#b03030", lw=1.0, ls="--", zorder=2)
    ax.axhline(1.0, color="0.6", lw=0.7, ls=":", zorder=2)
    d = plan.diagnostics
    if math.isfinite(d.min_load):
        ax.plot([d.min_load_time_s], [d.min_load], "v", color="#b03030", ms=7, zorder=4)
        ax.plot([d.max_load_time_s], [d.max_load], "^", color="#b03030", ms=7, zorder=4)
    for jump in d.vertical_velocity_jumps:
        ax.axvline(jump.time_s, color="#7a3fb0", lw=0.8, alpha=0.7, zorder=2)
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("vertical load (g + z̈)/g")
    ax.grid(True, alpha=0.25)
    _annotate_steps(ax, plan)
    what = "vertical ground load"
    if plan.surface.blends:
        what += f" — {len(plan.surface.blends)} blends"
    elif d.vertical_velocity_jumps:
        what += f" — kinked surface: {len(d.vertical_velocity_jumps)} jumps of ż (impulses)"
    ax.set_title(_title(plan, what))
    entries: list[tuple[str, dict[str, Any]]] = [
        ("(g + z̈)/g", {"color": COM_COLOUR, "lw": 1.3}),
        ("min_load / max_load", {"color": "#b03030", "lw": 1.0, "ls": "--"}),
    ]
    if on_blend.any():
        entries.append(("CoM on a blend", {"color": BLEND_COLOUR, "lw": 6, "alpha": 0.35}))
    if d.vertical_velocity_jumps:
        entries.append(("ż jump at a kink", {"color": "#7a3fb0", "lw": 0.8}))
    fig.legend(
        handles=_schedule_patches(plan) + _legend_handles(entries),
        loc="outside lower center",
        ncols=4,
        fontsize=9,
    )
    return fig


def _true_runs(t: FloatArray, mask: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """(start, end) times of each run of True in ``mask`` (samples at times ``t``)."""
    if not mask.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return [
        (float(t[a]), float(t[min(b, t.size) - 1]))
        for a, b in zip(edges[::2], edges[1::2], strict=True)
    ]


def _annotate_steps(ax: Axes, plan: Plan) -> None:
    """Step numbers at the top of an axis, at each apex time."""
    last = plan.steps[-1].index
    for s in plan.steps:
        ax.annotate(
            str(s.index),
            (s.apex_time_s, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(-2 if s.index == last else 2, -2),
            textcoords="offset points",
            ha="right" if s.index == last else "left",
            va="top",
            fontsize=7.5,
            color=side_colour(s.side),
            fontweight="bold",
        )


# --------------------------------------------------------------------------------------------
# contact forces


def contact_forces(plan: Plan, trajectory: Trajectory | None = None) -> Figure:
    """Ground forces per foot, internal force and friction against time.

    Rows: normal force n·f (N, body weight M g dashed); tangential force ‖f − (n·f)n‖ (N);
    internal force τ along the line between the feet in dual support (N, > 0 pushes the feet
    together); friction margin μ(n·f) − ‖f_t‖ (N, ≥ 0 inside the cone); friction coefficient
    needed ‖f_t‖/(n·f) against the available μ (dashed). Contact schedule shaded as in the
    time profiles.
    """
    traj = trajectory_of(plan, trajectory, DEFAULT_RATE_HZ)
    fig = _new_figure(11.0, 11.0)
    axes = fig.subplots(5, 1, sharex=True)
    t = traj.time_s
    sc = plan.scenario
    forces = {side: foot_forces(plan, traj, side) for side in ("left", "right")}
    margins = {"left": traj.friction_margin_left, "right": traj.friction_margin_right}
    for ax in axes:
        _shade_schedule(ax, plan, traj)
        ax.grid(True, alpha=0.25)
    weight = sc.mass * sc.gravity
    axes[0].axhline(weight, color="0.3", lw=0.9, ls="--", label=f"M g = {weight:.0f} N")
    for side in ("left", "right"):
        c = side_colour(side)
        f = forces[side]
        axes[0].plot(t, f.normal, color=c, lw=1.4, label=f"{side} foot")
        axes[1].plot(t, f.tangential, color=c, lw=1.4, label=f"{side} foot")
        axes[3].plot(t, margins[side], color=c, lw=1.4, label=f"{side} foot")
        axes[4].plot(t, f.required_mu, color=c, lw=1.4, label=f"{side} foot needs")
    mus = {sc.friction_of(k) for k in range(len(plan.steps))}
    for i, mu in enumerate(sorted(mus)):
        axes[4].axhline(
            mu,
            color="0.2",
            lw=1.0,
            ls="--",
            label=f"available μ = {mu:g}" if i == 0 or len(mus) < 4 else None,
        )
    two = np.asarray(traj.phase).astype(str) != "single"
    tau = np.where(two, traj.internal_force, np.nan)
    axes[2].plot(t, tau, color=DUAL_COLOUR, lw=1.6, label="internal force τ")
    axes[2].axhline(0.0, color="0.4", lw=0.8)
    axes[3].axhline(0.0, color="0.2", lw=1.0, ls="--", label="cone boundary")
    axes[0].set_ylabel("normal force (N)")
    axes[1].set_ylabel("tangential force (N)")
    axes[2].set_ylabel("internal force τ (N)")
    axes[3].set_ylabel("friction margin (N)\nμ f_n − ‖f_t‖")
    axes[4].set_ylabel("friction needed\n‖f_t‖ / f_n (–)")
    axes[4].set_xlabel("time (s)")
    axes[4].set_ylim(
        0.0,
        1.15
        * max(
            max(mus),
            float(
                np.nanmax(
                    np.concatenate([forces["left"].required_mu, forces["right"].required_mu, [0.0]])
                )
            ),
        ),
    )
    if not two.any():
        axes[2].text(
            0.5,
            0.5,
            "no dual support in this plan",
            transform=axes[2].transAxes,
            ha="center",
            va="center",
            color="0.4",
        )
    top = float(
        np.nanmax(np.concatenate([forces["left"].normal, forces["right"].normal, [weight]]))
    )
    axes[0].set_ylim(-0.04 * top, 1.22 * top)
    for ax in (axes[0], axes[1], axes[3], axes[4]):
        ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, framealpha=0.9)
    if two.any():
        axes[2].legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, framealpha=0.9)
    axes[0].set_xlim(float(t[0]), float(t[-1]))
    _annotate_steps(axes[0], plan)
    fig.suptitle(_title(plan, "Contact forces and friction"))
    fig.legend(handles=_schedule_patches(plan), loc="outside lower center", ncols=4, fontsize=9)
    return fig


# --------------------------------------------------------------------------------------------
# 3D


def view_3d(plan: Plan, trajectory: Trajectory | None = None) -> Figure:
    """A 3D view: terrain (when the plan has one) or foothold blocks, footholds (left blue,
    right red), the CoM path (dual support purple) and swing-foot paths when present.
    Axes are at true scale."""
    from mpl_toolkits.mplot3d.art3d import (  # type: ignore[import-untyped,unused-ignore]
        Poly3DCollection,
    )

    traj = trajectory_of(plan, trajectory, DEFAULT_RATE_HZ)
    pos = traj.com_position
    feet = np.array([s.foot_position_world for s in plan.steps])
    fig = _new_figure(11.0, 6.5)
    ax: Any = fig.add_subplot(projection="3d", computed_zorder=False)
    x_lo = min(float(pos[:, 0].min()), float(feet[:, 0].min())) - 0.3
    x_hi = max(float(pos[:, 0].max()), float(feet[:, 0].max())) + 0.3
    y_lo = min(float(feet[:, 1].min()), float(pos[:, 1].min())) - 0.3
    y_hi = max(float(feet[:, 1].max()), float(pos[:, 1].max())) + 0.3
    floor = float(feet[:, 2].min()) - 0.2
    terrain = terrain_of(plan)
    drew_terrain = False
    if terrain is not None:
        gx, gy = np.meshgrid(np.linspace(x_lo, x_hi, 161), np.linspace(y_lo, y_hi, 13))
        gz = terrain_height(terrain, gx, gy)
        if gz is not None:
            ax.plot_surface(
                gx,
                gy,
                gz,
                color=GROUND_COLOUR,
                alpha=0.55,
                lw=0,
                shade=True,
                rstride=1,
                cstride=1,
                edgecolor="none",
                zorder=1,
            )
            floor = min(floor, float(gz.min()))
            drew_terrain = True
    half_l, half_w = FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2
    for k, (x, y, z) in enumerate(feet):
        c = side_colour(plan.steps[k].side)
        top = [
            (x - half_l, y - half_w, z),
            (x + half_l, y - half_w, z),
            (x + half_l, y + half_w, z),
            (x - half_l, y + half_w, z),
        ]
        ax.add_collection3d(
            Poly3DCollection([top], facecolors=c, edgecolors=c, alpha=0.9, zorder=3)
        )
        if not drew_terrain:
            faces = _block_faces((x, y, z), floor, (half_l, half_w))
            ax.add_collection3d(
                Poly3DCollection(
                    faces,
                    facecolors=GROUND_COLOUR,
                    edgecolors="#6b5f50",
                    linewidths=0.4,
                    alpha=0.35,
                    zorder=2,
                )
            )
        outward = 0.12 if plan.steps[k].side == "left" else -0.12  # clear of the swing paths
        ax.text(
            x,
            y + outward,
            z + 0.02,
            str(k),
            color=c,
            fontsize=9,
            fontweight="bold",
            ha="center",
            va="center",
            zorder=8,
        )
    swings = swing_paths(traj)
    for side, path in swings.items():
        ax.plot(path[:, 0], path[:, 1], path[:, 2], color=side_colour(side), lw=1.0, zorder=4)
    ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], color=COM_COLOUR, lw=1.8, zorder=6)
    for r in runs(plan, traj):
        if r.kind != "single":
            sl = run_slice(r, len(traj))
            ax.plot(pos[sl, 0], pos[sl, 1], pos[sl, 2], color=DUAL_COLOUR, lw=3.0, zorder=7)
    for s in plan.steps:
        fx, fy, fz = s.foot_position_world
        cx, cy, cz = s.apex_com_position
        ax.plot([fx, cx], [fy, cy], [fz, cz], color="0.6", lw=0.8, zorder=5)
    z_hi = float(pos[:, 2].max()) + 0.1
    # true scale, with at least 1/4 of the x extent in depth so the view is not a sliver
    depth = max(y_hi - y_lo, 0.25 * (x_hi - x_lo))
    y_mid = 0.5 * (y_lo + y_hi)
    y_lo, y_hi = y_mid - depth / 2, y_mid + depth / 2
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    ax.set_zlim(floor, z_hi)
    ax.set_box_aspect((x_hi - x_lo, y_hi - y_lo, z_hi - floor), zoom=1.25)
    ax.view_init(elev=24, azim=-58)
    from matplotlib.ticker import MaxNLocator

    ax.yaxis.set_major_locator(MaxNLocator(4))
    ax.zaxis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel("x (m, forward)", labelpad=8)
    ax.set_ylabel("y (m, left)", labelpad=8)
    ax.set_zlabel("z (m, up)", labelpad=4)
    ax.set_title(_title(plan, "3D view (true scale)"))
    entries: list[tuple[str, dict[str, Any]]] = [
        ("CoM path", {"color": COM_COLOUR, "lw": 1.8}),
        ("CoM in dual support", {"color": DUAL_COLOUR, "lw": 3.0}),
        ("left foothold", {"color": LEFT_COLOUR, "lw": 5}),
        ("right foothold", {"color": RIGHT_COLOUR, "lw": 5}),
        ("leg at apex", {"color": "0.6", "lw": 0.8}),
    ]
    entries += [(f"{side} swing foot", {"color": side_colour(side), "lw": 1.0}) for side in swings]
    ax.legend(handles=_legend_handles(entries), loc="upper left", fontsize=8)
    return fig


def _block_faces(
    top: tuple[float, float, float], floor: float, half: tuple[float, float]
) -> list[list[tuple[float, float, float]]]:
    (x, y, z), (hl, hw) = top, half
    xs, ys = (x - hl, x + hl), (y - hw, y + hw)
    return [
        [(xs[0], ys[0], floor), (xs[1], ys[0], floor), (xs[1], ys[0], z), (xs[0], ys[0], z)],
        [(xs[0], ys[1], floor), (xs[1], ys[1], floor), (xs[1], ys[1], z), (xs[0], ys[1], z)],
        [(xs[0], ys[0], floor), (xs[0], ys[1], floor), (xs[0], ys[1], z), (xs[0], ys[0], z)],
        [(xs[1], ys[0], floor), (xs[1], ys[1], floor), (xs[1], ys[1], z), (xs[1], ys[0], z)],
    ]


# --------------------------------------------------------------------------------------------
# human comparison


def human_comparison(rows: Sequence[ComparisonRow], *, surface: str | None = None) -> Figure:
    """footplan (black dots) against the human figures (orange squares) over walking speed.

    One panel per metric the model predicts (the CoM excursions) and for double support (set
    only approximately, through the dual-support fraction); the metrics the comparison scenario
    sets exactly are summarised in the last panel with their largest difference, next to the
    sources. Y axes start at 0 so that differences are not magnified.
    """
    from footplan.analysis.gait_metrics import METRIC_LABELS
    from footplan.analysis.human_gait import CITATION, HUMAN_REFERENCES

    metrics = list(dict.fromkeys(r.metric for r in rows))
    plotted = [
        m
        for m in metrics
        if m == "double_support_fraction" or not any(r.controlled for r in rows if r.metric == m)
    ]
    summarised = [m for m in metrics if m not in plotted]
    n = len(plotted) + 1
    ncols = 2
    nrows = math.ceil(n / ncols)
    fig = _new_figure(11.0, 4.0 * nrows)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, metric in zip(axes, plotted, strict=False):
        label, unit, factor = METRIC_LABELS.get(metric, (metric, "", 1.0))
        sel = sorted((r for r in rows if r.metric == metric), key=lambda r: r.speed_m_s)
        v = [r.speed_m_s for r in sel]
        fp = [r.footplan * factor for r in sel]
        hu = [r.human * factor for r in sel]
        ref = HUMAN_REFERENCES.get(metric)
        basis: str = ref.basis if ref is not None else "reference"
        if basis == "measured" and ref is not None:
            lo, hi = ref.measured_range()
            basis = f"measured at {lo:g} and {hi:g} m/s, linear between"
        ax.plot(v, fp, "o-", color="black", lw=1.8, label="footplan")
        ax.plot(
            v, hu, "s--", color="#e08214", mfc="white", mew=1.5, lw=1.5, label=f"human ({basis})"
        )
        if ref is not None and ref.range is not None:
            ax.axhspan(
                ref.range[0] * factor,
                ref.range[1] * factor,
                color="#fdb863",
                alpha=0.25,
                lw=0,
                label="human range",
            )
        top = max([*fp, *hu, 0.0])
        ax.set_ylim(0.0, 1.25 * top if top > 0 else 1.0)
        note = " (set approx.)" if any(r.controlled for r in sel) else ""
        ax.set_title(label + note, fontsize=10.5)
        ax.set_xlabel("walking speed (m/s)")
        ax.set_ylabel(f"{label.split(' (')[0]} ({unit})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8.5, loc="lower left")
    text_ax = axes[len(plotted)]
    text_ax.axis("off")
    lines = ["Set by the comparison scenario (footplan − human, worst case):"]
    for metric in summarised:
        label, unit, factor = METRIC_LABELS.get(metric, (metric, "", 1.0))
        worst = max(abs(r.difference) for r in rows if r.metric == metric) * factor
        lines.append(f"  • {label}: {worst:.2g} {unit}")
    lines += ["", *_wrap(CITATION, 70)]
    text_ax.text(
        0.0, 1.0, "\n".join(lines), va="top", ha="left", fontsize=9, transform=text_ax.transAxes
    )
    for ax in axes[len(plotted) + 1 :]:
        ax.set_visible(False)
    where = f"flat ground, {surface} CoM surface" if surface else "flat ground"
    fig.suptitle(f"footplan ({where}) vs human walking — no tuning to the human data")
    return fig


def _wrap(text: str, width: int) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width)


# --------------------------------------------------------------------------------------------

FigureFunction = Callable[["Plan", "Trajectory | None"], "Figure"]

FIGURES: dict[str, FigureFunction] = {
    "phase_sagittal": sagittal_phase_portrait,
    "phase_lateral": lateral_phase_portrait,
    "com_paths": com_paths,
    "time_profiles": time_profiles,
    "vertical_load": vertical_load,
    "contact_forces": contact_forces,
    "view_3d": view_3d,
}
"""Every plan figure by the file stem :func:`footplan.viz.save_all` gives it."""
