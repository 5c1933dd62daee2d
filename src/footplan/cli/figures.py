"""Figure, report and gait-metric commands of the ``footplan`` command line.

:func:`register` adds to a Typer app:

* ``plot PLAN_DIR_OR_SCENARIO --out DIR [--svg]`` — every figure as PNG (and SVG);
* ``report PLAN_DIR_OR_SCENARIO --out DIR`` — one self-contained HTML page (with an
  interactive 3D view when the ``viz`` extra is installed);
* ``gait-metrics PLAN_DIR_OR_SCENARIO`` — the gait metrics as a table (or ``--json``);
* ``compare-human [--out DIR]`` — flat-ground walks against human figures, with the source.

PLAN_DIR_OR_SCENARIO is either a scenario file (.toml, .yaml/.yml, .json), planned with
``--method`` (default exact), or a directory written by ``footplan plan``, read back by
:func:`footplan.io.plan_dir.load_plan`: its trajectory and scenario copy must be the ones its
plan.json lists, and the copy re-planned with the recorded method must give the recorded plan;
anything else is refused (exit 2) with the command that rebuilds the directory.

Exit codes as everywhere in footplan: 0 ok, 1 infeasible plan, 2 invalid input; errors are one
message (and a fix) on stderr, never a traceback.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.table import Table

from footplan.cli.console import cell, error, fail, out_console, say
from footplan.cli.options import nonempty_path
from footplan.errors import FootplanError, ScenarioError

if TYPE_CHECKING:
    from footplan.analysis.human_gait import ComparisonRow
    from footplan.results.records import Plan


PlanArg = Annotated[
    Path,
    typer.Argument(
        parser=nonempty_path,
        help="A scenario file (.toml, .yaml, .json), or a directory written by 'footplan plan' "
        "that holds plan.json and the scenario copied as scenario.<ext>.",
        show_default=False,
        metavar="PLAN_DIR_OR_SCENARIO",
    ),
]
OutOpt = Annotated[Path, typer.Option("--out", parser=nonempty_path, help="Output directory.")]
MethodOpt = Annotated[
    str | None,
    typer.Option(
        "--method",
        help="'exact' or 'paper'. Default: the method in plan.json for a plan directory, "
        "else exact.",
        show_default=False,
    ),
]
DpiOpt = Annotated[int, typer.Option("--dpi", help="Resolution of the PNG figures, dots/inch.")]


def load_plan(path: Path, method: str | None = None) -> Plan:
    """:func:`footplan.io.plan_dir.load_plan` (a scenario file or a plan directory)."""
    from footplan.io.plan_dir import load_plan as load

    return load(path, method)


def _usage(message: str) -> typer.Exit:
    return error(message)


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ScenarioError("exists and is not a directory", location=f"--out {out}")


def _check_dpi(dpi: int) -> None:
    if not 20 <= dpi <= 600:
        raise _usage("--dpi must be within [20, 600]")


def _fmt(value: float, digits: int) -> str:
    if not math.isfinite(value):
        return "—"
    if abs(value) < 0.5 * 10.0**-digits:
        value = 0.0  # no "-0.000"
    return f"{value:.{digits}f}"


SHORT_LABELS = {
    "vertical_excursion_m": "vertical excursion",
    "lateral_excursion_m": "lateral excursion",
    "double_support_fraction": "double support",
    "cadence_steps_per_min": "cadence",
    "step_length_m": "step length",
    "step_width_m": "step width",
    "mean_forward_speed_m_s": "mean speed",
}


def metrics_table(result: Plan, steady: tuple[int, int]) -> tuple[Table, list[str]]:
    """The gait metrics of ``result`` as a rich table, and the metrics' notes."""
    from footplan.analysis.gait_metrics import METRIC_LABELS, gait_metrics

    m = gait_metrics(result, steady=steady)
    values = m.as_dict()
    table = Table(
        title=cell(
            f"gait metrics — {result.scenario.name} "
            f"(steady footholds {m.steady_steps[0] if m.steady_steps else '-'}–"
            f"{m.steady_steps[-1] if m.steady_steps else '-'}, "
            f"{m.stride_count} strides)"
        )
    )
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for name, (label, unit, factor) in METRIC_LABELS.items():
        v = values[name]
        assert isinstance(v, int | float)
        table.add_row(label, _fmt(float(v) * factor, 2 if unit != "m" else 3), unit)
    return table, list(m.notes)


def comparison_table(rows: list[ComparisonRow], surface: str) -> Table:
    """The human comparison as a rich table (metric-major), citing its sources."""
    from footplan.analysis.gait_metrics import METRIC_LABELS
    from footplan.analysis.human_gait import CITATION

    table = Table(title=f"footplan (flat ground, {surface} CoM surface) vs human walking")
    for col in ("metric", "unit", "v (m/s)", "footplan", "human", "diff.", "human figure"):
        table.add_column(
            col, justify="left" if col in ("metric", "unit", "human figure") else "right"
        )
    metrics = list(dict.fromkeys(r.metric for r in rows))
    for metric in metrics:
        _, unit, factor = METRIC_LABELS[metric]
        digits = 3 if unit == "m" else 2
        sel = sorted((r for r in rows if r.metric == metric), key=lambda r: r.speed_m_s)
        for i, r in enumerate(sel):
            basis = r.human_basis + (" (set)" if r.controlled else "")
            table.add_row(
                SHORT_LABELS.get(metric, metric) if i == 0 else "",
                unit if i == 0 else "",
                f"{r.speed_m_s:.2f}",
                _fmt(r.footplan * factor, digits),
                _fmt(r.human * factor, digits),
                _fmt(r.difference * factor, digits),
                basis,
                end_section=i == len(sel) - 1,
            )
    table.caption = (
        CITATION + " Human excursions between 0.7 and 1.6 m/s are linear interpolations of the "
        "published end points. diff. = footplan − human. (set): the comparison walk is built "
        "to match this figure, so its difference only shows how well that was achieved."
    )
    return table


def _write_comparison_csv(rows: list[ComparisonRow], path: Path) -> None:
    from footplan.viz import atomic_write_bytes

    lines = ["speed_m_s,metric,footplan,human,difference,controlled,human_basis"]
    lines += [
        f"{r.speed_m_s:g},{r.metric},{r.footplan:.9g},{r.human:.9g},{r.difference:.9g},"
        f"{str(r.controlled).lower()},{r.human_basis}"
        for r in rows
    ]
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode("utf-8"))


def register(app: typer.Typer) -> None:
    """Add the ``plot``, ``report``, ``gait-metrics`` and ``compare-human`` commands."""

    @app.command("plot")
    def plot_command(
        plan_source: PlanArg,
        out: OutOpt = Path("figures"),
        svg: Annotated[bool, typer.Option("--svg", help="Also write SVG files.")] = False,
        method: MethodOpt = None,
        dpi: DpiOpt = 120,
    ) -> None:
        """Write every figure of a plan (phase portraits, paths, profiles, forces, 3D) to DIR."""
        from footplan.viz import save_all

        _check_dpi(dpi)
        try:
            _check_out(out)
            result = load_plan(plan_source, method)
            formats = ("png", "svg") if svg else ("png",)
            paths = save_all(result, out, formats=formats, dpi=dpi)
        except FootplanError as err:
            raise fail(err) from None
        say(f"wrote {len(paths)} figures to {out}: " + ", ".join(p.name for p in paths))

    @app.command("report")
    def report_command(
        plan_source: PlanArg,
        out: OutOpt = Path("report"),
        method: MethodOpt = None,
        dpi: DpiOpt = 110,
        interactive: Annotated[
            bool | None,
            typer.Option(
                "--interactive/--no-interactive",
                help="Include the interactive 3D view (plotly.js inlined, about 5 MB; the viz "
                "extra). Default: when plotly is installed.",
                show_default=False,
            ),
        ] = None,
        sweep: Annotated[
            Path | None, typer.Option("--sweep", help="Add the maps of this sweep's results.")
        ] = None,
    ) -> None:
        """Write DIR/report.html: tables, margins, gait metrics, figures and a 3D view."""
        from footplan.cli.batch import report_section
        from footplan.viz.report import write_report

        _check_dpi(dpi)
        try:
            _check_out(out)
            extra = [] if sweep is None else [report_section(sweep, dpi=dpi)]
            result = load_plan(plan_source, method)
            from footplan.sim.report_section import simulation_section  # the simulation's, if any

            sections = [simulation_section(plan_source), *extra]
            path = write_report(
                result,
                out,
                dpi=dpi,
                interactive=interactive,
                extra_sections=[s for s in sections if s],
            )
        except FootplanError as err:
            raise fail(err) from None
        say(f"wrote {path}")

    @app.command("gait-metrics")
    def gait_metrics_command(
        plan_source: PlanArg,
        method: MethodOpt = None,
        skip_first: Annotated[
            int, typer.Option("--skip-first", help="Footholds excluded at the start.")
        ] = 2,
        skip_last: Annotated[
            int, typer.Option("--skip-last", help="Footholds excluded at the end.")
        ] = 2,
        as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead.")] = False,
    ) -> None:
        """Print the gait metrics (excursions, cadence, step length/width, double support...)."""
        from footplan.analysis.gait_metrics import gait_metrics

        if skip_first < 0 or skip_last < 0:
            raise _usage("--skip-first and --skip-last must be non-negative")
        try:
            result = load_plan(plan_source, method)
        except FootplanError as err:
            raise fail(err) from None
        steady = (skip_first, skip_last)
        if as_json:
            from footplan.io.json_text import strict_dumps

            values: dict[str, Any] = gait_metrics(result, steady=steady).as_dict()
            typer.echo(strict_dumps(values))  # strict JSON: NaN (no such metric) is null
            return
        table, notes = metrics_table(result, steady)
        out_console.print(table)
        for note in notes:
            say(f"note: {note}")

    @app.command("compare-human")
    def compare_human_command(
        out: Annotated[
            Path | None,
            typer.Option(
                "--out", parser=nonempty_path, help="Also write human_comparison.png and .csv here."
            ),
        ] = None,
        surface: Annotated[
            str, typer.Option("--surface", help="CoM surface: 'auto' (with a dip) or 'constant'.")
        ] = "auto",
        speeds: Annotated[
            str, typer.Option("--speeds", help="Comma-separated walking speeds, m/s.")
        ] = "0.7,0.9,1.1,1.3,1.6",
        dpi: DpiOpt = 120,
    ) -> None:
        """Plan flat walks at human speeds and compare their gait metrics with human data."""
        from footplan.analysis.human_gait import compare_human

        if surface not in ("auto", "constant"):
            raise _usage("--surface must be 'auto' or 'constant'")
        try:
            speed_list = [float(s) for s in speeds.split(",") if s.strip()]
        except ValueError:
            raise _usage(f"--speeds must be comma-separated numbers, not {speeds!r}") from None
        if not speed_list or not all(0.2 <= v <= 3.0 for v in speed_list):
            raise _usage("--speeds must be one or more speeds within [0.2, 3.0] m/s")
        _check_dpi(dpi)
        try:
            if out is not None:
                _check_out(out)
            rows = compare_human(speed_list, surface=surface)  # type: ignore[arg-type]
            if out is not None:
                from footplan.viz import human_comparison, save_figure

                save_figure(
                    human_comparison(rows, surface=surface), out / "human_comparison.png", dpi
                )
                _write_comparison_csv(rows, out / "human_comparison.csv")
        except FootplanError as err:
            raise fail(err) from None
        out_console.print(comparison_table(rows, surface))
        if out is not None:
            say(f"wrote {out / 'human_comparison.png'} and {out / 'human_comparison.csv'}")
