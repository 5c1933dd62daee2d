"""The ``footplan`` command line. Exit codes: 0 ok, 1 infeasible plan, 2 invalid input."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from typing import Annotated, TextIO

import typer
from rich.table import Table

from footplan._version import __version__
from footplan.cli.console import OK, cell, error, fail, out_console, say, warn
from footplan.cli.options import SEED_MAX, nonempty_path
from footplan.errors import FootplanDeprecationWarning, FootplanError
from footplan.planning.pipeline import DEFAULT_TIME_STEP, METHODS, plan
from footplan.results.records import Plan
from footplan.scenario.model import Scenario

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Plan 3D footholds and CoM motion for legged robots on very rough terrain.",
    pretty_exceptions_enable=False,
)

ScenarioArg = Annotated[
    Path | None,
    typer.Argument(
        parser=nonempty_path,
        help="Scenario file (.toml, .yaml, .json); the built-in default if omitted.",
    ),
]
MethodOpt = Annotated[
    str, typer.Option("--method", help="'exact' (closed forms) or 'paper' (Eqs. 15-16).")
]
TimeStepOpt = Annotated[
    float, typer.Option("--time-step", help="Time step ε of the paper method, s.")
]


def _load(path: Path | None) -> Scenario:
    from footplan.io.scenario_file import load_scenario
    from footplan.scenario.schema import default_scenario

    return default_scenario() if path is None else load_scenario(path)


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise error(f"--method must be one of {', '.join(METHODS)}, not {method!r}")


def summary_tables(result: Plan) -> list[Table]:
    steps = Table(
        title=cell(
            f"{result.scenario.name}: {len(result.steps)} steps, "
            f"{result.duration_s:.3f} s ({result.method} method)"
        )
    )
    steps.caption = "foot x, y, z and width in m; apex t in s; apex vx, vy in m/s"
    for col in ("k", "side", "x", "y", "z", "apex t", "apex vx", "apex vy", "width"):
        steps.add_column(col, justify="right")
    for s in result.steps:
        x, y, z = s.foot_position_world
        steps.add_row(
            str(s.index),
            s.side,
            f"{x:.3f}",
            f"{y:.4f}" + ("" if s.y_solved else "*"),
            f"{z:.3f}",
            f"{s.apex_time_s:.4f}",
            f"{s.apex_velocity:.3f}",
            f"{s.apex_com_velocity_y:+.0e}",
            "" if s.step_width is None else f"{s.step_width:.4f}",
        )
    trans = Table(title="transitions")
    trans.caption = (
        "switch: curve crossing (instant) or mid dual phase; x in m, t in s, v in m/s; "
        "|τ| max: internal force between the feet, N"
    )
    for col in (
        "from → to",
        "switch x",
        "switch t",
        "peak vx",
        "instant vx",
        "dual t",
        "dual x",
        "|τ| max",
    ):
        trans.add_column(col, justify="right")
    for t in result.transitions:
        ds = t.dual_support
        trans.add_row(
            f"{t.from_step} → {t.to_step}",
            f"{t.switch_x:.4f}",
            f"{t.switch_time_s:.4f}",
            f"{t.peak_velocity:.4f}",
            f"{t.instant_switch_velocity:.4f}",
            "—" if ds is None else f"{ds.start_time_s:.3f}–{ds.end_time_s:.3f}",
            "—" if ds is None else f"{ds.start_x:.3f}–{ds.end_x:.3f}",
            "—" if ds is None else f"{ds.max_internal_force:.1f}",
        )
    return [steps, trans]


@app.command("plan")
def plan_command(
    scenario: ScenarioArg = None,
    out: Annotated[
        Path, typer.Option("--out", parser=nonempty_path, help="Output directory.")
    ] = Path("out"),
    method: MethodOpt = "exact",
    time_step: TimeStepOpt = DEFAULT_TIME_STEP,
    rate: Annotated[float, typer.Option("--rate", help="Trajectory sample rate, Hz.")] = 1000.0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary table.")] = False,
    fmt: Annotated[
        str, typer.Option("--format", help="Trajectory file format: csv, npz or parquet.")
    ] = "csv",
    progress: Annotated[
        bool | None,
        typer.Option(
            "--progress/--no-progress",
            help="Progress bar on stderr for work past 2 s (default: when stderr is a terminal).",
        ),
    ] = None,
) -> None:
    """Plan a walk and write DIR/plan.json and DIR/trajectory.csv (or .npz, .parquet)."""
    from footplan.cli.progress import ProgressBar, progress_wanted
    from footplan.io.export import write_plan
    from footplan.io.trajectory_file import FORMATS

    _check_method(method)
    if fmt not in FORMATS:
        raise error(f"--format must be one of {', '.join(FORMATS)}")
    if not 1.0 <= rate <= 100_000.0:
        raise error("--rate must be within [1, 100000] Hz")
    try:
        with ProgressBar(enabled=progress_wanted(progress)) as bar:
            result = plan(_load(scenario), method=method, time_step=time_step, progress=bar.stage)
            paths = write_plan(
                result, out, rate_hz=rate, scenario_source=scenario, fmt=fmt, progress=bar.rows
            )
    except FootplanError as err:
        raise fail(err) from None
    if not quiet:
        for table in summary_tables(result):
            out_console.print(table)
        say("* y given in the scenario; other y solved for zero lateral apex speed")
        say(
            f"planned in {result.diagnostics.compute_time_s * 1e3:.3f} ms; wrote "
            f"{paths['plan']} and {paths['trajectory']} ({rate:g} Hz)"
        )


@app.command("check")
def check_command(
    scenario: Annotated[
        Path,
        typer.Argument(parser=nonempty_path, help="Scenario file to validate and plan."),
    ],
    method: MethodOpt = "exact",
    time_step: TimeStepOpt = DEFAULT_TIME_STEP,
) -> None:
    """Validate a scenario and report whether it is feasible, writing nothing."""
    _check_method(method)
    try:
        sc = _load(scenario)
        result = plan(sc, method=method, time_step=time_step)
    except FootplanError as err:
        raise fail(err) from None
    duals = sum(t.dual_support is not None for t in result.transitions)
    d = result.diagnostics
    legs = d.leg_length_range
    extra = (
        ""
        if d.foothold_iterations == 1
        else f", footholds settled in {d.foothold_iterations} plans"
    )
    say(
        OK,
        f": {scenario} is valid and feasible: {len(result.steps)} steps, "
        f"{result.duration_s:.3f} s, {duals} dual-support phases, lateral apex speed ≤ "
        f"{d.max_lateral_apex_speed:.1e} m/s, legs {legs[0]:.3f}–{legs[1]:.3f} m in contact"
        f"{extra}",
    )


@app.command("generate")
def generate_command(
    kind: Annotated[str, typer.Argument(help="rough | stairs | slope")],
    steps: Annotated[int, typer.Option("--steps", help="Number of steps (≥ 2).")] = 8,
    seed: Annotated[
        int, typer.Option("--seed", help="Random seed ≥ 0 (recorded in the file).")
    ] = 2012,
) -> None:
    """Print a generated scenario as TOML (redirect it to a file)."""
    from footplan.io.toml_writer import to_toml
    from footplan.scenario.generators import KINDS, generate

    if kind not in KINDS:
        raise error(f"unknown kind {kind!r}: use one of {', '.join(KINDS)}")
    if not 2 <= steps <= 10_000:
        raise error("--steps must be within [2, 10000]")
    if not 0 <= seed <= SEED_MAX:
        raise error(f"--seed must be a whole number within [0, 2^63 - 1], not {seed}")
    data = generate(kind, steps, seed)
    header = f"footplan {__version__}: `footplan generate {kind} --steps {steps} --seed {seed}`"
    sys.stdout.write(to_toml(data, header))


def _version(value: bool) -> None:
    if value:
        say(f"footplan {__version__}")
        raise typer.Exit(0)


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """Deprecations of scenario names as one ``warning:`` line; others as Python shows them."""
    if issubclass(category, FootplanDeprecationWarning):
        warn(str(message))
    else:
        _PYTHON_SHOWWARNING(message, category, filename, lineno, file, line)


_PYTHON_SHOWWARNING = warnings.showwarning


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Show version.")
    ] = False,
) -> None:
    """footplan: 3D foot placement planning on very rough terrain."""
    warnings.showwarning = _show_warning


def _register_extras() -> None:
    from footplan.cli.batch import register as register_batch
    from footplan.cli.figures import register
    from footplan.cli.replan import register as register_replan
    from footplan.cli.sim import register as register_sim
    from footplan.cli.view import register as register_view

    register(app)
    register_view(app)
    register_sim(app)
    register_replan(app)
    register_batch(app)


_register_extras()


def main() -> None:
    try:
        app()
    except KeyboardInterrupt:
        sys.exit(130)
