"""The command line's two consoles and how it reports a footplan error (shared by
:mod:`footplan.cli.app` and :mod:`footplan.cli.figures`)."""

from __future__ import annotations

import typer
from rich.console import Console
from rich.markup import escape

from footplan.errors import FootplanError

out_console = Console()
err_console = Console(stderr=True, soft_wrap=True)


def fail(err: FootplanError) -> typer.Exit:
    """Print a footplan error (and its remedy) without a traceback; exit with its code
    (1 infeasible plan, 2 invalid input)."""
    kind = "infeasible plan" if err.exit_code == 1 else "error"
    err_console.print(f"[bold red]{kind}:[/] {escape(err.message)}", highlight=False)
    if err.remedy:
        err_console.print(f"[bold]fix:[/] {escape(err.remedy)}", highlight=False)
    return typer.Exit(err.exit_code)
