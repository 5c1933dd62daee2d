"""The batch commands of the ``footplan`` command line (``docs/batch.md``).

:func:`register` adds to a Typer app:

* ``sweep SWEEP.toml --out DIR [--workers N | --scheduler ADDRESS] [--limit N] [--resume]`` —
  plan every run of a sweep, on local worker processes or a Dask cluster, into
  ``DIR/results.parquet`` and ``DIR/results.csv``, with a progress bar on stderr;
* ``sweep-plot DIR --x PARAM [--y PARAM] [--metric NAME] [--agg mean] --out FILE.png`` — a
  feasibility or margin map over two parameters.

:func:`report_section` is the sweep section ``footplan report --sweep DIR`` adds to a report.

Exit codes as everywhere in footplan: 0 ok (a sweep with infeasible runs included: they are
its results), 2 invalid input (the sweep file, the directory, the scheduler); 130 on Ctrl-C,
after the finished runs are written. Errors are one message and a fix, never a traceback.
"""

from __future__ import annotations

import difflib
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from footplan.cli.console import Label, err_console, fail, say, shown
from footplan.cli.options import nonempty_path
from footplan.errors import FootplanError, SweepError

if TYPE_CHECKING:
    from footplan.batch.sweep import SweepOutcome, SweepProgress


def _eta(progress: SweepProgress) -> str:
    left = progress.session_total - progress.session_runs
    rate = progress.plans_per_s
    if left == 0:
        return "done"
    if rate <= 0:
        return "ETA –"
    seconds = round(left / rate)
    return f"ETA {seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class _Bar:
    """The rich progress bar: runs done of all, plans per second, time, ETA (on stderr)."""

    def __init__(self, name: str) -> None:
        self.progress = Progress(
            TextColumn("{task.description}", markup=False),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"),
            TimeElapsedColumn(),
            TextColumn("{task.fields[eta]}"),
            console=err_console,
        )
        self.name = name
        self.task: Any = None

    def __call__(self, state: SweepProgress) -> None:
        rate, eta = f"{state.plans_per_s:.1f} plans/s", _eta(state)
        if self.task is None:
            self.progress.start()
            self.task = self.progress.add_task(
                shown(self.name),
                total=state.total_runs,
                completed=state.done_runs,
                rate=rate,
                eta=eta,
            )
        self.progress.update(self.task, completed=state.done_runs, rate=rate, eta=eta)

    def stop(self) -> None:
        if self.task is not None:
            self.progress.stop()


def _outcomes(table: Any) -> str:
    feasible = table.column("feasible").to_pylist()
    kinds = Counter(
        f for f, ok in zip(table.column("failure").to_pylist(), feasible, strict=True) if not ok
    )
    parts = [f"{sum(feasible)} feasible"] + [f"{k} {n}" for k, n in kinds.most_common()]
    return ", ".join(parts)


def _summary(outcome: SweepOutcome, out: Path) -> None:
    p = outcome.progress
    table = outcome.table
    say(f"{p.done_runs} of {p.total_runs} runs done: {_outcomes(table)}")
    if p.session_runs:
        say(
            f"planned {p.session_runs} runs in {p.elapsed_s:.1f} s on {outcome.engine}: "
            f"{p.plans_per_s:.1f} plans/s"
        )
    say(f"wrote {out / 'results.parquet'} and {out / 'results.csv'}")
    if not outcome.complete:
        say(
            f"{p.total_runs - p.done_runs} runs to go: run the same command with --resume to "
            "continue"
        )


def _not_a_column(option: str, name: str, choices: list[str], what: str) -> SweepError:
    close = difflib.get_close_matches(name, choices, n=1, cutoff=0.5)
    return SweepError(
        f"{name!r} is not {what}",
        location=option,
        remedy=f"did you mean {close[0]}?" if close else f"choose one of {', '.join(choices)}",
    )


def report_section(sweep_dir: Path, *, dpi: float) -> str:
    """The HTML section of a sweep for ``footplan report --sweep DIR``."""
    from footplan.batch.store import load_results
    from footplan.viz.sweep_maps import sweep_section

    results = load_results(sweep_dir)
    return "<h2>Sweep</h2>\n" + sweep_section(
        results.columns(),
        name=results.name,
        parameters=results.parameters,
        run_count=results.run_count,
        dpi=dpi,
    )


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` and ``sweep-plot`` commands."""

    @app.command("sweep")
    def sweep_command(
        sweep_file: Annotated[
            Path,
            typer.Argument(
                parser=nonempty_path,
                help=escape("The sweep file (SWEEP.toml): a [base] scenario, [[vary]] parameters."),
                metavar="SWEEP.toml",
                show_default=False,
            ),
        ],
        out: Annotated[
            Path,
            typer.Option(
                "--out", parser=nonempty_path, help="Results directory.", show_default=False
            ),
        ],
        workers: Annotated[
            int | None,
            typer.Option("--workers", help="Local worker processes (default: every processor)."),
        ] = None,
        scheduler: Annotated[
            str | None,
            typer.Option(
                "--scheduler",
                help="Run on the Dask cluster of this scheduler (tcp://HOST:PORT) instead.",
            ),
        ] = None,
        limit: Annotated[
            int | None, typer.Option("--limit", help="Plan at most N runs now (resume later).")
        ] = None,
        resume: Annotated[
            bool, typer.Option("--resume", help="Continue the sweep already in DIR.")
        ] = False,
        chunk_size: Annotated[
            int | None,
            typer.Option("--chunk-size", help="Runs per task (default: by the sweep's size)."),
        ] = None,
    ) -> None:
        """Plan every run of a sweep into DIR/results.parquet and DIR/results.csv."""
        from footplan.batch.spec import load_sweep
        from footplan.batch.sweep import run_sweep

        if workers is not None and scheduler is not None:
            raise fail(
                SweepError(
                    "--workers is for local processes; a cluster has its own",
                    location="--workers",
                    remedy="drop --workers, or drop --scheduler to plan on this machine",
                )
            )
        if workers is not None and not 1 <= workers <= 1024:
            raise fail(SweepError(f"must be within [1, 1024], not {workers}", location="--workers"))
        executor: Any = scheduler if scheduler is not None else workers
        bar: _Bar | None = None
        try:
            spec = load_sweep(sweep_file)
            bar = _Bar(f"sweep {spec.name}")
            outcome = run_sweep(
                spec,
                executor,
                out=out,
                resume=resume,
                limit=limit,
                chunk_size=chunk_size,
                progress=bar,
            )
        except FootplanError as err:
            if bar is not None:
                bar.stop()
            raise fail(err) from None
        except KeyboardInterrupt:
            if bar is not None:
                bar.stop()
            say(
                Label("interrupted:", "bold red"),
                f" the finished runs are in {out}; run the same command with --resume to continue",
                console=err_console,
            )
            raise typer.Exit(130) from None
        bar.stop()
        _summary(outcome, out)

    @app.command("sweep-plot")
    def sweep_plot_command(
        results: Annotated[
            Path,
            typer.Argument(
                parser=nonempty_path,
                help="A sweep's results directory (or its results.parquet).",
                metavar="DIR",
                show_default=False,
            ),
        ],
        x: Annotated[str, typer.Option("--x", help="Parameter along x.", show_default=False)],
        out: Annotated[
            Path,
            typer.Option(
                "--out", parser=nonempty_path, help="Image file (.png or .svg).", show_default=False
            ),
        ],
        y: Annotated[str | None, typer.Option("--y", help="Parameter along y.")] = None,
        metric: Annotated[
            str,
            typer.Option(
                "--metric",
                help="failure (outcome per cell), feasible (share), or a numeric column "
                "(min_friction_margin, peak_velocity, duration_s ...).",
            ),
        ] = "failure",
        agg: Annotated[
            str, typer.Option("--agg", help="mean, min, max or median of a numeric metric.")
        ] = "mean",
        dpi: Annotated[int, typer.Option("--dpi", help="Resolution, dots/inch.")] = 120,
    ) -> None:
        """Draw a feasibility or margin map of a sweep over one or two parameters."""
        from footplan.batch.store import load_results
        from footplan.viz import save_figure
        from footplan.viz.sweep_maps import AGGREGATES, metric_names, sweep_map

        try:
            if out.suffix.lower() not in (".png", ".svg"):
                raise SweepError("must end in .png or .svg", location=f"--out {out}")
            if not 20 <= dpi <= 600:
                raise SweepError("must be within [20, 600]", location="--dpi")
            loaded = load_results(results)
            columns = loaded.columns()
            for option, name in (("--x", x), ("--y", y)):
                if name is not None and name not in columns:
                    raise _not_a_column(
                        option, name, list(loaded.parameters), "a parameter of this sweep"
                    )
            if metric not in metric_names(columns):
                raise _not_a_column("--metric", metric, metric_names(columns), "a metric")
            if agg not in AGGREGATES:
                raise _not_a_column("--agg", agg, list(AGGREGATES), "an aggregate")
            if not len(columns["run"]):
                raise SweepError("holds no finished run yet", location=str(results))
            fig = sweep_map(columns, x=x, y=y, metric=metric, agg=agg, title=loaded.name)
            save_figure(fig, out, dpi)
        except FootplanError as err:
            raise fail(err) from None
        say(
            f"wrote {out} ({metric} over {x}"
            + (f" × {y}" if y else "")
            + f", {len(columns['run'])} runs)"
        )
