"""The ``footplan`` command line (an edge: it talks to the user, the core only computes)."""

from footplan.cli.app import app, main

__all__ = ["app", "main"]
