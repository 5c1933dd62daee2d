"""Checks of command-line option values that must see the text as typed (shared by every
command of :mod:`footplan.cli`).

typer turns ``--out ""`` into ``Path("")``, which is ``Path(".")``: a run would write into the
current directory. :func:`nonempty_path` is the ``parser`` of every ``--out`` option and of
every path argument (scenario, plan directory, sweep file) and refuses the empty (or blank)
text itself, a usage error with exit code 2.
"""

from __future__ import annotations

from pathlib import Path

import typer

SEED_MAX = 2**63 - 1  # a seed must stay a TOML integer (signed 64 bits) in generated files


def nonempty_path(value: str | Path) -> Path:
    """The path typed, or a usage error (exit 2) when it is empty or only blanks."""
    if isinstance(value, Path):
        return value  # a default value
    if not value.strip():
        raise typer.BadParameter(
            "must name a path, not an empty string ('.' is the current directory)"
        )
    return Path(value)
