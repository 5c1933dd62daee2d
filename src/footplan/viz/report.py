"""One self-contained HTML page per plan: summary, tables, margins, gait metrics, figures and
an interactive 3D view.

The page has inline CSS, the figures embedded as base64 PNG and no external reference of any
kind, so it can be mailed, archived or opened offline. Its one script is the interactive 3D
view (:mod:`footplan.viz.plotly3d`, plotly.js inlined; the ``viz`` extra): without plotly the
page says how to get it.
"""

from __future__ import annotations

import base64
import html
import inspect
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from footplan._version import __version__
from footplan.analysis.gait_metrics import METRIC_LABELS, GaitMetrics, gait_metrics
from footplan.viz import DEFAULT_DPI, atomic_write_bytes, figure_bytes
from footplan.viz.figures import FIGURES
from footplan.viz.plot_data import DEFAULT_RATE_HZ, foot_forces

if TYPE_CHECKING:
    from footplan.results.records import Plan
    from footplan.results.trajectory import Trajectory

REPORT_NAME = "report.html"

CSS = """
body{font-family:-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:2em auto;
max-width:1200px;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.6em;margin-bottom:0.2em}h2{font-size:1.25em;border-bottom:1px solid #ccc;
padding-bottom:0.2em;margin-top:1.8em}
.sub{color:#666;margin-top:0}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.88em}
th,td{border:1px solid #d5d5d5;padding:0.25em 0.55em;text-align:right;white-space:nowrap}
th{background:#f2f2f2}td.l,th.l{text-align:left}
tr:nth-child(even) td{background:#fafafa}
.left{color:#1f5fbf;font-weight:bold}.right{color:#d62728;font-weight:bold}
.ok{color:#1a7f37;font-weight:bold}.bad{color:#b42318;font-weight:bold}
.scroll{overflow-x:auto}
figure{margin:1.2em 0}figure img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{color:#444;font-size:0.9em;max-width:60em}
.note{color:#555;font-size:0.88em;max-width:60em}
"""


def _num(value: float | None, digits: int = 4) -> str:
    """Fixed-point text; "—" for missing values; no "-0.000" for tiny negatives."""
    if value is None or not math.isfinite(value):
        return "—"
    if abs(value) < 0.5 * 10.0**-digits:
        value = 0.0
    return f"{value:.{digits}f}"


def _margin(value: float, digits: int = 2) -> str:
    """A friction margin (N): rounding noise around 0 (a foot unloading) shown as 0."""
    if math.isfinite(value) and abs(value) < 1e-6:
        return f"{0.0:.{digits}f}"
    return _num(value, digits)


def _table(
    header: Sequence[str], rows: Iterable[Sequence[str]], *, left: int = 0, caption: str = ""
) -> str:
    """An HTML table; the first ``left`` columns are left-aligned. Cells are pre-escaped."""
    head = "".join(
        f'<th class="l">{html.escape(h)}</th>' if i < left else f"<th>{html.escape(h)}</th>"
        for i, h in enumerate(header)
    )
    body = []
    for row in rows:
        cells = "".join(
            f'<td class="l">{c}</td>' if i < left else f"<td>{c}</td>" for i, c in enumerate(row)
        )
        body.append(f"<tr>{cells}</tr>")
    cap = f'<p class="note">{html.escape(caption)}</p>' if caption else ""
    return f'<div class="scroll"><table><tr>{head}</tr>{"".join(body)}</table></div>{cap}'


def _side(side: str) -> str:
    return f'<span class="{side}">{side}</span>'


def _summary(plan: Plan) -> str:
    sc = plan.scenario
    d = plan.diagnostics
    auto = sc.com_surface.auto
    surface_text = (
        f"automatic: {auto.height:g} m over each foot, {auto.dip:g} m dip"
        if auto is not None
        else f"{len(plan.surface.breakpoints_x)} points (piecewise linear)"
    )
    ds = sc.dual_support
    if ds.enabled:
        length = f"{ds.duration_s:g} s" if ds.duration_s is not None else f"{ds.fraction:g} of step"
        ds_text = f"enabled, {length}, model {ds.model}"
    else:
        ds_text = "disabled (instant switches)"
    lat = sc.lateral
    distance = plan.steps[-1].foot_position_world[0] - plan.steps[0].foot_position_world[0]
    timings = ", ".join(f"{k} {v * 1e3:.2f} ms" for k, v in d.timings_s.items())
    rows = [
        ("scenario", html.escape(sc.name)),
        ("steps", str(len(plan.steps))),
        ("duration (apex 0 → last apex)", f"{plan.duration_s:.4f} s"),
        ("sagittal distance", f"{distance:.3f} m"),
        ("method", html.escape(d.method) + (f", ε = {d.time_step_s:g} s" if d.time_step_s else "")),
        ("mass, gravity", f"{sc.mass:g} kg, {sc.gravity:g} m/s²"),
        ("friction μ (default)", f"{sc.friction:g}"),
        ("CoM surface", html.escape(surface_text)),
        ("dual support", html.escape(ds_text)),
        (
            "lateral bounds",
            f"step width [{lat.min_step_width:g}, {lat.max_step_width:g}] m, "
            f"|ẏ| ≤ {lat.max_com_speed_y:g} m/s",
        ),
        ("compute time", f"{d.compute_time_s * 1e3:.3f} ms ({html.escape(timings)})"),
    ]
    return _table(("quantity", "value"), rows, left=2)


def _steps(plan: Plan) -> str:
    rows = []
    for s in plan.steps:
        x, y, z = s.foot_position_world
        rows.append(
            (
                str(s.index),
                _side(s.side),
                _num(x, 3),
                _num(y, 4) + ("" if s.y_solved else " *"),
                _num(z, 3),
                _num(s.apex_time_s),
                _num(s.apex_velocity, 3),
                _num(s.apex_com_position[1], 4),
                _num(s.apex_com_position[2], 3),
                f"{s.apex_com_velocity_y:+.1e}",
                _num(s.step_width, 4),
                _num(s.stance_start_time_s),
                _num(s.stance_end_time_s),
                _num(s.peak_com_speed_y, 3),
            )
        )
    header = (
        "k",
        "side",
        "foot x (m)",
        "foot y (m)",
        "foot z (m)",
        "apex t (s)",
        "apex ẋ (m/s)",
        "apex CoM y (m)",
        "apex CoM z (m)",
        "apex ẏ (m/s)",
        "step width (m)",
        "stance start (s)",
        "stance end (s)",
        "peak |ẏ| (m/s)",
    )
    return _table(
        header,
        rows,
        left=2,
        caption="* foot y given in the scenario; other foot y "
        "solved for zero lateral CoM speed at the apex. Step width is y_left − y_right "
        "of consecutive feet.",
    )


def _transitions(plan: Plan) -> str:
    rows = []
    for t in plan.transitions:
        ds = t.dual_support
        q = t.quintic
        rows.append(
            (
                f"{t.from_step} → {t.to_step}",
                _num(t.switch_x),
                _num(t.switch_time_s),
                _num(t.switch_velocity),
                _num(t.duration_s),
                _num(t.peak_velocity),
                _num(t.instant_switch_velocity),
                _num(ds.start_time_s) if ds else "—",
                _num(ds.end_time_s) if ds else "—",
                _num(ds.duration_s) if ds else "—",
                f"{_num(ds.start_x, 3)} – {_num(ds.end_x, 3)}" if ds else "—",
                _margin(ds.min_friction_margin) if ds else "—",
                _num(ds.max_internal_force, 2) if ds else "—",
                (f"{q.max_moment_residual:.2e}" if q else "—"),
            )
        )
    header = (
        "k → k+1",
        "switch x (m)",
        "switch t (s)",
        "switch ẋ (m/s)",
        "step duration (s)",
        "peak ẋ (m/s)",
        "instant-switch ẋ (m/s)",
        "dual start (s)",
        "dual end (s)",
        "dual duration (s)",
        "dual x range (m)",
        "dual min friction margin (N)",
        "max |internal force| (N)",
        "quintic moment residual (N·m)",
    )
    return _table(
        header,
        rows,
        left=1,
        caption="With dual support the switch is the middle of "
        "the dual phase (load ratio 0.5). Friction margin = μ f_n − ‖f_t‖ of the worse "
        "foot; it is 0 where a foot's load reaches zero at the ends of the dual phase.",
    )


def _margins(plan: Plan, traj: Trajectory) -> str:
    sc = plan.scenario
    d = plan.diagnostics
    lat = sc.lateral
    rows: list[tuple[str, str, str]] = []

    def status(ok: bool) -> str:
        return '<span class="ok">ok</span>' if ok else '<span class="bad">violated</span>'

    fm = d.min_friction_margin
    rows.append(
        (
            "min friction margin μ f_n − ‖f_t‖ (all contacts)",
            f"{_margin(fm)} N",
            status(fm >= -1e-6) + (" (0 where a foot unloads)" if abs(fm) < 1e-6 else ""),
        )
    )
    needed = [foot_forces(plan, traj, side) for side in ("left", "right")]
    loaded = 0.01 * sc.mass * sc.gravity  # feet carrying at least 1 % of body weight
    ratio = np.concatenate(
        [np.where(f.normal > loaded, f.required_mu / f.mu, np.nan) for f in needed]
    )
    if np.isfinite(ratio).any():
        worst = float(np.nanmax(ratio))
        rows.append(
            (
                "max friction use ‖f_t‖ / (μ f_n), feet with ≥ 1 % of M g",
                f"{100 * worst:.1f} %",
                status(worst <= 1.0 + 1e-9),
            )
        )
    single = np.asarray(traj.phase).astype(str) == "single"
    if single.any():
        m_single = float(np.nanmin(traj.friction_margin_min[single]))
        rows.append(
            (
                "min friction margin in single support",
                f"{m_single:.3g} N",
                status(m_single >= -1e-6),
            )
        )
    widths = [s.step_width for s in plan.steps if s.step_width is not None]
    if widths:
        lo, hi = min(widths), max(widths)
        slack = min(lo - lat.min_step_width, lat.max_step_width - hi)
        rows.append(
            (
                "step width range (bounds)",
                f"{lo:.4f} – {hi:.4f} m ([{lat.min_step_width:g}, {lat.max_step_width:g}])",
                status(slack >= -1e-9) + f" slack {slack:.4f} m",
            )
        )
    peak_vy = max(s.peak_com_speed_y for s in plan.steps)
    rows.append(
        (
            "peak lateral CoM speed |ẏ| (bound)",
            f"{peak_vy:.4f} m/s ({lat.max_com_speed_y:g})",
            status(peak_vy <= lat.max_com_speed_y + 1e-12),
        )
    )
    rows.append(("max lateral CoM speed at an apex", f"{d.max_lateral_apex_speed:.1e} m/s", ""))
    cs = sc.com_surface
    if math.isfinite(d.min_load):
        rows.append(
            (
                "least vertical ground load (g + z̈)/g (min_load)",
                f"{d.min_load:.3f} at t = {d.min_load_time_s:.3f} s, step {d.min_load_step} "
                f"({cs.min_load:g})",
                status(d.min_load >= cs.min_load - 1e-9),
            )
        )
        rows.append(
            (
                "largest vertical ground load (max_load)",
                f"{d.max_load:.3f} at t = {d.max_load_time_s:.3f} s, step {d.max_load_step} "
                f"({cs.max_load:g})",
                status(d.max_load <= cs.max_load + 1e-9),
            )
        )
    widths = [w for w in d.blend_widths if w > 0.0]
    rows.append(
        (
            "CoM surface corners blended (width range)",
            f"{len(widths)} of {len(d.blend_widths)}"
            + (f", {min(widths) * 100:.2f} – {max(widths) * 100:.2f} cm" if widths else ""),
            "kinks kept: allow_impulses (the paper's model)" if cs.allow_impulses else "",
        )
    )
    jumps = d.vertical_velocity_jumps
    jump_max = max((abs(j.jump_vz) for j in jumps), default=0.0)
    rows.append(
        (
            "vertical velocity jumps at surface kinks",
            f"{len(jumps)}, largest |Δż| {jump_max:.4f} m/s",
            '<span class="bad">impulses: not executable</span>' if jumps else "",
        )
    )
    tau = np.abs(traj.internal_force)
    rows.append(("max |internal force| between the feet", f"{float(np.max(tau)):.2f} N", ""))
    residual = float(np.max(traj.moment_residual)) if len(traj) else 0.0
    rows.append(
        ("max unrealisable moment about the CoM", f"{residual:.2e} N·m", status(residual < 1e-6))
    )
    rows += _newer_margins(plan)
    return _table(("margin", "value", "status"), rows, left=1)


def _newer_margins(plan: Plan) -> list[tuple[str, str, str]]:
    """Leg-length, CoM-clearance and swing-foot margins, when this footplan reports them."""
    d = plan.diagnostics
    rows: list[tuple[str, str, str]] = []
    legs = getattr(d, "leg_length_range", None)
    if isinstance(legs, tuple) and len(legs) == 2 and all(math.isfinite(v) for v in legs):
        bounds = getattr(plan.scenario, "legs", None)
        lo, hi = getattr(bounds, "min_length", None), getattr(bounds, "max_length", None)
        allowed = f" (bounds {_num(lo, 3)} – {_num(hi, 3)} m)" if lo or hi else ""
        rows.append(
            ("leg length range at contacts", f"{legs[0]:.3f} – {legs[1]:.3f} m{allowed}", "")
        )
    clearance = getattr(d, "min_com_terrain_clearance", None)
    if isinstance(clearance, float) and math.isfinite(clearance):
        rows.append(("min CoM height above the terrain", f"{clearance:.3f} m", ""))
    swings = getattr(plan, "swings", ()) or ()
    speeds = [float(getattr(w, "peak_speed", math.nan)) for w in swings]
    clears = [float(getattr(w, "min_clearance", math.nan)) for w in swings]
    if any(math.isfinite(v) for v in speeds):
        rows.append(("swing foot: peak speed", f"{np.nanmax(speeds):.2f} m/s", ""))
    if any(math.isfinite(v) for v in clears):
        rows.append(("swing foot: min terrain clearance", f"{np.nanmin(clears):.3f} m", ""))
    return rows


def _metrics(metrics: GaitMetrics) -> str:
    values = metrics.as_dict()
    rows = []
    for name, (label, unit, factor) in METRIC_LABELS.items():
        v = values.get(name)
        if isinstance(v, int | float):
            rows.append((html.escape(label), _num(float(v) * factor, 2), html.escape(unit)))
    steady = metrics.steady_steps
    caption = (
        f"Steady footholds {steady[0]}–{steady[-1]} (the first two and last two excluded by "
        f"default), window {metrics.window_s[0]:.3f}–{metrics.window_s[1]:.3f} s, "
        f"{metrics.stride_count} stride(s) of two steps (apex k → apex k+2)."
        if len(steady) >= 2
        else "No steady steps."
    )
    if metrics.notes:
        caption += " Notes: " + "; ".join(metrics.notes) + "."
    return _table(("metric", "value", "unit"), rows, left=1, caption=caption)


def _caption(name: str) -> str:
    doc = inspect.getdoc(FIGURES[name]) or ""
    paragraphs = [p.replace("\n", " ") for p in doc.split("\n\n")]
    return " ".join(paragraphs[:2])


def _figures(plan: Plan, traj: Trajectory, dpi: float) -> str:
    parts = []
    for name, make in FIGURES.items():
        fig = make(plan, traj)
        data = base64.b64encode(figure_bytes(fig, "png", dpi)).decode("ascii")
        caption = html.escape(_caption(name))
        parts.append(
            f'<figure id="{name}"><img alt="{name}" src="data:image/png;base64,{data}">'
            f"<figcaption><b>{name}</b>: {caption}</figcaption></figure>"
        )
    return "\n".join(parts)


def _interactive(plan: Plan, interactive: bool | None) -> str:
    """The interactive 3D view (``None``: when plotly is installed, else a note)."""
    from footplan.errors import MissingDependencyError
    from footplan.viz.plotly3d import interactive_html

    if interactive is False:
        return ""
    try:
        view = interactive_html(plan)
    except MissingDependencyError as err:
        if interactive:
            raise
        return (
            "<h2>Interactive 3D view</h2>"
            f'<p class="note">Not included: it needs plotly ({html.escape(str(err.remedy))}).</p>'
        )
    return (
        '<h2 id="interactive-3d">Interactive 3D view</h2><p class="note">Drag to orbit, scroll '
        "to zoom; play or move the time slider to see the biped walk (knees by two-link "
        "inverse kinematics from the planned hip to the planned foot). Arrows: ground force "
        "on each foot, 0.4 m per body weight, coloured by friction use ‖f_t‖ / (μ f_n) (green "
        "0 %, yellow 50 %, red 100 %); cones: friction cones at the footholds, coloured by "
        "their foot's largest friction use.</p>" + view
    )


def report_html(
    plan: Plan,
    *,
    trajectory: Trajectory | None = None,
    dpi: float = DEFAULT_DPI,
    interactive: bool | None = None,
    extra_sections: Sequence[str] = (),
) -> str:
    """The report page as a string (see :func:`write_report`); ``extra_sections`` (HTML) are
    appended, e.g. the simulation's (:func:`footplan.sim.report_section.simulation_section`)."""
    traj = trajectory if trajectory is not None else plan.sample(DEFAULT_RATE_HZ)
    metrics = gait_metrics(plan)
    name = html.escape(plan.scenario.name)
    sections = [
        "<h2>Scenario</h2>",
        _summary(plan),
        "<h2>Feasibility margins</h2>",
        _margins(plan, traj),
        "<h2>Steps</h2>",
        _steps(plan),
        "<h2>Transitions</h2>",
        _transitions(plan),
        "<h2>Gait metrics</h2>",
        _metrics(metrics),
        _interactive(plan, interactive),
        "<h2>Figures</h2>",
        _figures(plan, traj, dpi),
        *extra_sections,
    ]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>footplan report — {name}</title><style>{CSS}</style></head><body>"
        f"<h1>footplan report — {name}</h1>"
        f'<p class="sub">footplan {html.escape(__version__)}; prismatic inverted pendulum '
        "phase-space planner (Zhao &amp; Sentis, Humanoids 2012). SI units throughout; "
        "left foot blue, right foot red, dual support purple.</p>"
        + "\n".join(sections)
        + "</body></html>\n"
    )


def write_report(
    plan: Plan,
    out_dir: str | Path,
    *,
    trajectory: Trajectory | None = None,
    dpi: float = DEFAULT_DPI,
    interactive: bool | None = None,
    extra_sections: Sequence[str] = (),
) -> Path:
    """Write ``out_dir/report.html`` atomically and return its path.

    The page holds the scenario summary, the feasibility margins, the step and transition
    tables (dual-support times, friction margins, internal forces), the compute time, the gait
    metrics of :func:`footplan.gait_metrics.gait_metrics`, the interactive 3D view of
    :mod:`footplan.viz.plotly3d` (``interactive``: ``None`` when plotly is installed, ``True``
    always — :class:`~footplan.errors.MissingDependencyError` without it —, ``False`` never)
    and every figure of :data:`footplan.viz.FIGURES` embedded as a base64 PNG at ``dpi``.
    """
    from footplan.errors import OutputError

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out} exists and is not a directory")
    path = out / REPORT_NAME
    page = report_html(
        plan,
        trajectory=trajectory,
        dpi=dpi,
        interactive=interactive,
        extra_sections=extra_sections,
    )
    atomic_write_bytes(path, page.encode("utf-8"))
    return path
