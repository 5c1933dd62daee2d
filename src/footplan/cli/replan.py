"""Replanning commands of the ``footplan`` command line (``docs/method.md`` §11).

:func:`register` adds to a Typer app:

* ``replan PLAN_DIR --at T --com X,XD,Y,YD --out DIR [--horizon N]`` — the plan replanned from
  a measured CoM state: ``plan.json`` and ``trajectory.csv`` as ``footplan plan`` writes them,
  and the scenario, so that the directory can be replotted or replanned again;
* ``push SCENARIO_OR_PLAN_DIR --at T --dv DVX,DVY --out DIR`` — plans, pushes the CoM's
  velocity by (Δẋ, Δẏ) at T, replans; writes both plans (``nominal/``, ``recovered/``) and a
  figure (``push.png``: phase portrait and top view, nominal against recovered);
* ``push-map SCENARIO_OR_PLAN_DIR --at T --dv-range DVX0,DVX1,DVY0,DVY1 --out DIR`` — a grid
  of pushes, each replanned in this process: which are absorbed as planned, which need which
  adjustment, which are not recoverable (``recovery_map.json``, ``recovery_map.png``).

Exit codes as everywhere in footplan: 0 ok, 1 not recoverable or infeasible, 2 invalid input.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from footplan.cli.console import cell, fail, out_console, say
from footplan.cli.options import nonempty_path
from footplan.errors import FootplanError, ReplanInputError, ScenarioError

if TYPE_CHECKING:
    from footplan.results.records import Plan

SourceArg = Annotated[
    Path,
    typer.Argument(
        parser=nonempty_path,
        help="A directory written by 'footplan plan' (or 'footplan replan'), or a scenario "
        "file (.toml, .yaml, .json).",
        show_default=False,
        metavar="PLAN_DIR_OR_SCENARIO",
    ),
]
AtOpt = Annotated[
    float, typer.Option("--at", help="Time of the measured state or push, s.", show_default=False)
]
OutOpt = Annotated[
    Path, typer.Option("--out", parser=nonempty_path, help="Output directory.", show_default=False)
]
HorizonOpt = Annotated[
    int | None,
    typer.Option("--horizon", help="Plan only the next N steps (default: to the walk's end)."),
]
AdjustOpt = Annotated[
    str,
    typer.Option(
        "--adjust",
        help="Adjustments to try, in order, comma-separated: timing, step_x, apex_velocity "
        "('none': keep every planned quantity).",
    ),
]
RateOpt = Annotated[float, typer.Option("--rate", help="Trajectory sample rate, Hz.")]
DEFAULT_ADJUST = "timing,step_x,apex_velocity"
SYMBOLS = {
    "as planned": "=",
    "timing": "t",
    "step_x": "x",
    "apex_velocity": "v",
    "lateral spread": "y",
    "not recoverable": "·",
}


def numbers(text: str, count: int, option: str, names: str) -> tuple[float, ...]:
    """``count`` comma-separated finite numbers, or one :class:`ScenarioError` naming
    ``option``."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ScenarioError(
            f"must be {count} finite numbers {names} separated by commas, not {text!r}",
            location=option,
        )
    return values


def adjustments(text: str) -> tuple[str, ...]:
    """The ``--adjust`` list (``none`` or empty: no adjustment)."""
    if text.strip().lower() in ("", "none"):
        return ()
    return tuple(p.strip() for p in text.split(","))


OPTIONS = {"time_s": "--at", "com_state": "--com", "horizon": "--horizon", "adjust": "--adjust"}


def cli_error(err: FootplanError) -> FootplanError:
    """A replanning request's error named by its command-line option (``time_s`` → ``--at``,
    ``com_state`` → ``--com``, …)."""
    if isinstance(err, ReplanInputError) and err.field in OPTIONS:
        text = err.message.removeprefix(f"{err.field}: ")
        return ScenarioError(text, location=OPTIONS[err.field], remedy=err.remedy)
    return err


def _check_rate(rate: float) -> None:
    if not 1.0 <= rate <= 100_000.0:
        raise ScenarioError("must be within [1, 100000] Hz", location="--rate")


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ScenarioError("exists and is not a directory", location=f"--out {out}")


def replan_table(result: Plan) -> Table:
    """The replanned steps (from the stance step on) and what changed."""
    origin = result.replanned_from
    assert origin is not None
    nominal = {a.step: a for a in result.adjustments}
    table = Table(title=cell(f"{result.scenario.name}: replanned from t = {origin.time_s:.4f} s"))
    table.caption = (
        "foot x, y, z in m; apex t in s; apex vx in m/s; step k's apex is the plan's when the "
        "CoM had passed it"
    )
    for col in ("k", "side", "x", "y", "z", "apex t", "apex vx", "changed"):
        table.add_column(col, justify="right")
    for s in result.steps:
        if s.index < origin.step:
            continue
        x, y, z = s.foot_position_world
        changed = ", ".join(a.kind for a in result.adjustments if a.step == s.index)
        table.add_row(
            str(s.index),
            s.side,
            f"{x:.3f}",
            f"{y:.4f}",
            f"{z:.3f}",
            f"{s.apex_time_s:.4f}",
            f"{s.apex_velocity:.3f}",
            changed if s.index in nominal else "",
        )
    return table


def _report(result: Plan, seconds: float, wrote: str) -> None:
    from footplan.results.replanning import outcome

    out_console.print(replan_table(result))
    for a in result.adjustments:
        say(f"  adjusted {a}")
    say(f"outcome: {outcome(result.adjustments)}; replanned in {seconds * 1e3:.3f} ms; {wrote}")


def register(app: typer.Typer) -> None:
    """Add the ``replan``, ``push`` and ``push-map`` commands."""

    @app.command("replan")
    def replan_command(
        source: SourceArg,
        at: AtOpt,
        com: Annotated[
            str,
            typer.Option(
                "--com",
                help="The measured CoM X,XD,Y,YD: x (m), ẋ (m/s), y (m), ẏ (m/s).",
                show_default=False,
            ),
        ],
        out: OutOpt,
        horizon: HorizonOpt = None,
        adjust: AdjustOpt = DEFAULT_ADJUST,
        rate: RateOpt = 1000.0,
        quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary table.")] = False,
    ) -> None:
        """Replan a plan from a measured CoM state; write DIR/plan.json and trajectory.csv."""
        from footplan.io.export import write_plan
        from footplan.io.plan_dir import load_plan, scenario_source_of
        from footplan.planning.replan import replan

        try:
            state = numbers(com, 4, "--com", "X,XD,Y,YD")
            _check_rate(rate)
            _check_out(out)
            nominal = load_plan(source)
            tic = time.perf_counter()
            result = replan(
                nominal, time_s=at, com_state=state, horizon=horizon, adjust=adjustments(adjust)
            )
            seconds = time.perf_counter() - tic
            paths = write_plan(
                result, out, rate_hz=rate, scenario_source=scenario_source_of(source)
            )
        except FootplanError as err:
            raise fail(cli_error(err)) from None
        if not quiet:
            _report(result, seconds, f"wrote {paths['plan']} and {paths['trajectory']}")

    @app.command("push")
    def push_command(
        source: SourceArg,
        at: AtOpt,
        dv: Annotated[
            str,
            typer.Option(
                "--dv", help="The push DVX,DVY: the CoM velocity change, m/s.", show_default=False
            ),
        ],
        out: OutOpt,
        horizon: HorizonOpt = None,
        adjust: AdjustOpt = DEFAULT_ADJUST,
        rate: RateOpt = 1000.0,
        dpi: Annotated[int, typer.Option("--dpi", help="Resolution of the figure.")] = 120,
    ) -> None:
        """Plan, push the CoM at T, replan: DIR/nominal/, DIR/recovered/ and DIR/push.png."""
        from footplan.analysis.recovery_map import pushed_state
        from footplan.io.export import write_plan
        from footplan.io.plan_dir import load_plan, scenario_source_of
        from footplan.planning.replan import check_request, replan

        try:
            push = numbers(dv, 2, "--dv", "DVX,DVY")
            _check_rate(rate)
            _check_out(out)
            if not 20 <= dpi <= 600:
                raise ScenarioError("must be within [20, 600]", location="--dpi")
            nominal = load_plan(source)
            scenario_file = scenario_source_of(source)
            check_request(nominal, at, horizon, adjustments(adjust))
            state = pushed_state(nominal, at, (push[0], push[1]))
            write_plan(nominal, out / "nominal", rate_hz=rate, scenario_source=scenario_file)
            tic = time.perf_counter()
            result = replan(
                nominal, time_s=at, com_state=state, horizon=horizon, adjust=adjustments(adjust)
            )
            seconds = time.perf_counter() - tic
            paths = write_plan(
                result, out / "recovered", rate_hz=rate, scenario_source=scenario_file
            )
            figure = _push_figure(
                nominal, result, at, (push[0], push[1]), path=out / "push.png", dpi=dpi
            )
        except FootplanError as err:
            raise fail(cli_error(err)) from None
        _report(
            result,
            seconds,
            f"wrote {out / 'nominal'}, {paths['plan'].parent} and {figure}",
        )

    @app.command("push-map")
    def push_map_command(
        source: SourceArg,
        at: AtOpt,
        dv_range: Annotated[
            str,
            typer.Option(
                "--dv-range",
                help="The pushes DVX_MIN,DVX_MAX,DVY_MIN,DVY_MAX (m/s).",
                show_default=False,
            ),
        ],
        out: OutOpt,
        grid_size: Annotated[
            str, typer.Option("--grid", help="Pushes across NX,NY (each 1-101).")
        ] = "11,9",
        horizon: HorizonOpt = None,
        adjust: AdjustOpt = DEFAULT_ADJUST,
        contacts: Annotated[
            bool,
            typer.Option(
                "--contacts/--no-contacts",
                help="Check each recovery's contacts (load, friction, swings, legs).",
            ),
        ] = True,
        dpi: Annotated[int, typer.Option("--dpi", help="Resolution of the figure.")] = 120,
    ) -> None:
        """Replan a grid of pushes at T: which are absorbed as planned, which need which
        adjustment, which are not recoverable (DIR/recovery_map.json and .png)."""
        from footplan.analysis.recovery_map import grid, map_dict, recovery_map
        from footplan.io.atomic import atomic_write_text
        from footplan.io.json_text import strict_dumps
        from footplan.io.plan_dir import load_plan
        from footplan.planning.replan import check_request

        try:
            lo_x, hi_x, lo_y, hi_y = numbers(
                dv_range, 4, "--dv-range", "DVX_MIN,DVX_MAX,DVY_MIN,DVY_MAX"
            )
            if lo_x > hi_x or lo_y > hi_y:
                raise ScenarioError(
                    "each minimum must not exceed its maximum", location="--dv-range"
                )
            sizes = numbers(grid_size, 2, "--grid", "NX,NY")
            if not all(v == int(v) and 1 <= v <= 101 for v in sizes):
                raise ScenarioError("must be two whole numbers within [1, 101]", location="--grid")
            _check_out(out)
            if not 20 <= dpi <= 600:
                raise ScenarioError("must be within [20, 600]", location="--dpi")
            nominal = load_plan(source)
            check_request(nominal, at, horizon, adjustments(adjust))
            tic = time.perf_counter()
            recovery = recovery_map(
                nominal,
                time_s=at,
                dvx=grid(lo_x, hi_x, int(sizes[0])),
                dvy=grid(lo_y, hi_y, int(sizes[1])),
                adjust=adjustments(adjust),
                horizon=horizon,
                contacts=contacts,
            )
            seconds = time.perf_counter() - tic
            data = map_dict(recovery)
            atomic_write_text(out / "recovery_map.json", strict_dumps(data) + "\n")
            figure = _map_figure(recovery, out / "recovery_map.png", dpi)
        except FootplanError as err:
            raise fail(cli_error(err)) from None
        say(map_text(recovery), layout=True)
        counts = ", ".join(f"{k} {v}" for k, v in recovery.counts().items())
        say(
            f"{counts}; {len(recovery.dvx) * len(recovery.dvy)} pushes replanned in "
            f"{seconds:.2f} s (one process); wrote {out / 'recovery_map.json'} and {figure}"
        )


def map_text(recovery: object) -> str:
    """The recovery map as a grid of symbols (plain text, any terminal width): Δẋ across,
    Δẏ down the rows (largest first)."""
    from footplan.analysis.recovery_map import RecoveryMap

    assert isinstance(recovery, RecoveryMap)
    width = max(6, *(len(_symbol(o.outcome)) + 2 for row in recovery.outcomes for o in row))
    lines = [
        f"recovery map: pushes at t = {recovery.time_s:.3f} s (step {recovery.step}); "
        "Δẋ across, Δẏ down (m/s)",
        "Δẏ \\ Δẋ".rjust(8) + "".join(f"{v:>{width}.2f}" for v in recovery.dvx),
    ]
    for vy, row in reversed(list(zip(recovery.dvy, recovery.outcomes, strict=True))):
        lines.append(f"{vy:>8.2f}" + "".join(f"{_symbol(o.outcome):>{width}}" for o in row))
    lines.append(
        "= as planned, t timing, x step_x, v apex_velocity, y lateral spread (several: "
        "combined), · not recoverable"
    )
    return "\n".join(lines)


def _symbol(name: str) -> str:
    return "".join(SYMBOLS.get(part, "?") for part in name.split("+"))


def _push_figure(
    nominal: Plan, result: Plan, at: float, dv: tuple[float, float], *, path: Path, dpi: int
) -> Path:
    from footplan.viz import save_figure
    from footplan.viz.push_figure import push_figure

    return save_figure(push_figure(nominal, result, time_s=at, dv=dv), path, dpi)


def _map_figure(recovery: object, path: Path, dpi: int) -> Path:
    from footplan.analysis.recovery_map import RecoveryMap
    from footplan.viz import save_figure
    from footplan.viz.push_figure import recovery_map_figure

    assert isinstance(recovery, RecoveryMap)
    return save_figure(recovery_map_figure(recovery), path, dpi)
