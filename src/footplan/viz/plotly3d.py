"""The report's interactive 3D view: a plotly figure of a :class:`~footplan.viz.scene3d.Scene3D`
with an animation over time, as an HTML fragment that works offline (plotly.js inlined).

plotly is the ``viz`` extra (``pip install 'footplan[viz]'``) and is imported only here, when
the view is made. The figure holds the ground, the footholds and their friction cones (coloured
by the largest friction use of their foot), the CoM path coloured by phase, the swing-foot
paths and, animated (play/pause and a time slider), the biped and the ground-force arrows
(:data:`~footplan.viz.scene3d.ARROW_PER_BODY_WEIGHT_M` per body weight, coloured by friction
use). Axes are at true scale.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from footplan.extras import require
from footplan.viz.palette import (
    COM_COLOUR,
    GROUND_COLOUR,
    TRUNK_COLOUR,
    phase_colour,
    rgb,
    side_colour,
    use_colour,
)
from footplan.viz.scene3d import Scene3D, force_tips, readout, scene_3d
from footplan.viz.terrain_mesh import merge

if TYPE_CHECKING:
    from footplan.results.records import Plan

FEATURE = "the report's interactive 3D view"
MAX_FRAMES = 400
"""Most animation frames in a report (long walks get fewer frames per second)."""
FRAME_RATE_HZ = 20.0
DIV_ID = "footplan-view-3d"


def _plotly() -> Any:
    return require("plotly.graph_objects", extra="viz", feature=FEATURE)


def _none_joined(pieces: list[np.ndarray]) -> tuple[list[Any], list[Any], list[Any]]:
    """x, y, z lists of several polylines separated by None (one trace, gaps between)."""
    xs: list[Any] = []
    ys: list[Any] = []
    zs: list[Any] = []
    for p in pieces:
        xs += [*p[:, 0].tolist(), None]
        ys += [*p[:, 1].tolist(), None]
        zs += [*p[:, 2].tolist(), None]
    return xs, ys, zs


def _dynamic(go: Any, scene: Scene3D, i: int) -> list[Any]:
    """The traces that move, at frame i: trunk, left leg, right leg, CoM, two force arrows."""
    f = scene.frames
    p = f.poses
    traces = [
        go.Scatter3d(
            x=[p.pelvis[i, 0], p.shoulders[i, 0]],
            y=[p.pelvis[i, 1], p.shoulders[i, 1]],
            z=[p.pelvis[i, 2], p.shoulders[i, 2]],
            mode="lines",
            line={"color": TRUNK_COLOUR, "width": 14},
            name="biped: trunk",
        )
    ]
    for side, chain in (("left", p.left), ("right", p.right)):
        pts = np.vstack((p.pelvis[i], chain.hip[i], chain.knee[i], chain.foot[i]))
        traces.append(
            go.Scatter3d(
                x=pts[:, 0],
                y=pts[:, 1],
                z=pts[:, 2],
                mode="lines+markers",
                line={"color": side_colour(side), "width": 9},
                marker={"size": 3, "color": side_colour(side)},
                name=f"biped: {side} leg (knee by two-link IK)",
            )
        )
    traces.append(
        go.Scatter3d(
            x=[p.com[i, 0]],
            y=[p.com[i, 1]],
            z=[p.com[i, 2]],
            mode="markers",
            marker={"size": 6, "color": COM_COLOUR},
            name="CoM",
            text=["<br>".join(readout(scene, i))],
            hoverinfo="text",
        )
    )
    tips = force_tips(scene, i)
    for side, use in (("left", f.friction_use_left[i]), ("right", f.friction_use_right[i])):
        arrow = tips[side]
        if arrow is None:  # in the air: an empty arrow keeps the trace for the next frames
            xs, ys, zs = [None, None], [None, None], [None, None]
        else:
            (x0, y0, z0), (x1, y1, z1) = arrow
            xs, ys, zs = [x0, x1], [y0, y1], [z0, z1]
        traces.append(
            go.Scatter3d(
                x=xs,
                y=ys,
                z=zs,
                mode="lines+markers",
                line={"color": use_colour(float(use)), "width": 7},
                marker={"size": [0, 5], "color": use_colour(float(use)), "symbol": "diamond"},
                name=f"ground force on the {side} foot",
            )
        )
    return traces


def interactive_figure(scene: Scene3D) -> Any:
    """The plotly Figure of ``scene`` (animated over its frames)."""
    go = _plotly()
    g = scene.ground
    fig = go.Figure()
    fig.add_trace(
        go.Mesh3d(
            x=g.vertices[:, 0],
            y=g.vertices[:, 1],
            z=g.vertices[:, 2],
            i=g.faces[:, 0],
            j=g.faces[:, 1],
            k=g.faces[:, 2],
            intensity=g.vertices[:, 2],
            colorscale=[[0.0, "#6f6253"], [1.0, GROUND_COLOUR]],
            showscale=False,
            flatshading=True,
            lighting={"ambient": 0.75, "diffuse": 0.45, "specular": 0.02, "roughness": 0.9},
            name="terrain" if scene.ground_kind == "terrain" else "footholds (no terrain given)",
            showlegend=True,
            hoverinfo="skip",
        )
    )
    cones = merge([f.cone for f in scene.footholds])
    per_cone = len(scene.footholds[0].cone.faces)
    face_colours = [
        use_colour(f.peak_friction_use) for f in scene.footholds for _ in range(per_cone)
    ]
    fig.add_trace(
        go.Mesh3d(
            x=cones.vertices[:, 0],
            y=cones.vertices[:, 1],
            z=cones.vertices[:, 2],
            i=cones.faces[:, 0],
            j=cones.faces[:, 1],
            k=cones.faces[:, 2],
            facecolor=face_colours,
            opacity=0.45,
            name="friction cones (colour: peak friction use)",
            showlegend=True,
            hoverinfo="skip",
        )
    )
    feet = np.array([f.position for f in scene.footholds])
    fig.add_trace(
        go.Scatter3d(
            x=feet[:, 0],
            y=feet[:, 1],
            z=feet[:, 2],
            mode="markers+text",
            marker={"size": 5, "color": [side_colour(f.side) for f in scene.footholds]},
            text=[str(f.index) for f in scene.footholds],
            textposition="top center",
            hovertext=[
                f"step {f.index} ({f.side}): μ = {f.friction:g}, peak friction use "
                f"{100 * f.peak_friction_use:.0f} %"
                for f in scene.footholds
            ],
            hoverinfo="text",
            name="footholds (step index)",
        )
    )
    groups: dict[tuple[str, str | None], list[np.ndarray]] = {}
    labels: dict[tuple[str, str | None], str] = {}
    for piece in scene.com_path:
        key = (piece.kind, piece.side)
        groups.setdefault(key, []).append(piece.points)
        labels[key] = piece.label
    for key, pieces in groups.items():
        xs, ys, zs = _none_joined(pieces)
        fig.add_trace(
            go.Scatter3d(
                x=xs,
                y=ys,
                z=zs,
                mode="lines",
                line={"color": phase_colour(*key), "width": 6},
                name=f"CoM path: {labels[key]}",
                hoverinfo="skip",
            )
        )
    for side, path in scene.swing_paths.items():
        r, gr, b = rgb(side_colour(side))
        fig.add_trace(
            go.Scatter3d(
                x=path[:, 0],
                y=path[:, 1],
                z=path[:, 2],
                mode="lines",
                line={"color": f"rgba({r},{gr},{b},0.55)", "width": 3},
                name=f"{side} foot path",
                hoverinfo="skip",
            )
        )
    first_dynamic = len(fig.data)
    for trace in _dynamic(go, scene, 0):
        fig.add_trace(trace)
    dynamic = list(range(first_dynamic, len(fig.data)))
    frames = scene.frames
    fig.frames = [
        go.Frame(data=_dynamic(go, scene, i), traces=dynamic, name=f"{frames.time_s[i]:.3f}")
        for i in range(len(frames))
    ]
    step_args = {"frame": {"duration": 0, "redraw": True}, "mode": "immediate"}
    fig.update_layout(
        title={"text": f"Interactive 3D view — {scene.title}", "x": 0.01},
        height=720,
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        legend={"x": 0.8, "y": 0.95, "font": {"size": 11}},
        scene={
            "domain": {"x": [0.0, 0.8], "y": [0.08, 1.0]},
            "aspectmode": "data",
            "xaxis": {"title": {"text": "x (m, forward)"}},
            "yaxis": {"title": {"text": "y (m, left)"}},
            "zaxis": {"title": {"text": "z (m, up)"}},
            "camera": {"eye": {"x": 0.35, "y": -1.8, "z": 0.75}},
        },
        updatemenus=[
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.01,
                "y": 0.02,
                "xanchor": "left",
                "yanchor": "bottom",
                "showactive": False,
                "buttons": [
                    {
                        "label": "▶ play",
                        "method": "animate",
                        "args": [
                            None,
                            {
                                "frame": {
                                    "duration": 1000.0 / _rate(scene),
                                    "redraw": True,
                                },
                                "fromcurrent": True,
                                "transition": {"duration": 0},
                            },
                        ],
                    },
                    {
                        "label": "❚❚ pause",
                        "method": "animate",
                        "args": [[None], step_args],
                    },
                ],
            }
        ],
        sliders=[
            {
                "x": 0.16,
                "len": 0.82,
                "y": 0.02,
                "yanchor": "bottom",
                "currentvalue": {"prefix": "t = ", "suffix": " s"},
                "steps": [
                    {
                        "label": f"{t:.2f}",
                        "method": "animate",
                        "args": [[f"{t:.3f}"], step_args],
                    }
                    for t in frames.time_s
                ],
            }
        ],
    )
    return fig


def _rate(scene: Scene3D) -> float:
    times = scene.frames.time_s
    return float((times.size - 1) / (times[-1] - times[0])) if times.size > 1 else 1.0


def report_frame_rate(duration_s: float) -> float:
    """Frames per second of plan time in a report: :data:`FRAME_RATE_HZ`, fewer for walks
    longer than :data:`MAX_FRAMES` frames."""
    return min(FRAME_RATE_HZ, MAX_FRAMES / max(duration_s, 1e-9))


def interactive_html(plan: Plan, *, scene: Scene3D | None = None) -> str:
    """An HTML fragment (a div and inline scripts, plotly.js included) showing ``plan`` in 3D;
    raises :class:`~footplan.errors.MissingDependencyError` without plotly."""
    _plotly()
    require("plotly.io", extra="viz", feature=FEATURE)
    if scene is None:
        scene = scene_3d(plan, frame_rate_hz=report_frame_rate(plan.duration_s))
    fig = interactive_figure(scene)
    html: str = fig.to_html(
        full_html=False,
        include_plotlyjs=True,
        div_id=DIV_ID,
        auto_play=False,
        config={"displaylogo": False, "responsive": True},
    )
    return html
