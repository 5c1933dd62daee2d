"""The in-process CLI runner the CLI tests share: ``invoke`` runs ``footplan`` with typer's
``CliRunner`` and fails the test if anything but a clean exit reached the user (an uncaught
exception, a traceback)."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner, Result

from footplan.cli.app import app

runner = CliRunner()


def invoke(*args: str | Path) -> Result:
    result = runner.invoke(app, [str(a) for a in args])
    # an exception other than SystemExit means a traceback would reach the user
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"uncaught {type(result.exception).__name__}: {result.exception}\n{result.output}"
    )
    assert "Traceback" not in result.output
    return result
