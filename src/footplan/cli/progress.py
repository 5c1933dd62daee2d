"""A progress bar on stderr for long commands (rich.progress): shown only for work past
:data:`SHOW_AFTER_S` seconds, and only when stderr is a terminal — never in pipes or tests —
unless forced: ``--progress`` / ``--no-progress``, or the environment variable
``FOOTPLAN_PROGRESS=1`` (or ``0``).

:class:`ProgressBar` is handed to the core as plain callbacks (a stage name for planning;
rows written and rows in all for the trajectory), so the core never imports rich.
"""

from __future__ import annotations

import os
import sys
import time
from types import TracebackType
from typing import TextIO

from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

SHOW_AFTER_S = 2.0
PROGRESS_ENV = "FOOTPLAN_PROGRESS"


def progress_wanted(flag: bool | None, stream: TextIO | None = None) -> bool:
    """Whether to show progress: ``flag`` if given, else ``FOOTPLAN_PROGRESS`` (1/0) if set,
    else whether ``stream`` (stderr) is a terminal."""
    if flag is not None:
        return flag
    env = os.environ.get(PROGRESS_ENV, "").strip().lower()
    if env in {"1", "true", "yes", "on"}:
        return True
    if env in {"0", "false", "no", "off"}:
        return False
    stream = sys.stderr if stream is None else stream
    return bool(getattr(stream, "isatty", lambda: False)())


class ProgressBar:
    """One bar per phase of a command ("planning", "writing …"), drawn on stderr once the
    command has run ``show_after_s`` seconds (:data:`SHOW_AFTER_S`); a no-op when disabled.
    Use as a context manager; :meth:`stage` and :meth:`rows` are the callbacks."""

    def __init__(
        self,
        *,
        enabled: bool,
        show_after_s: float | None = None,
        console: Console | None = None,
    ) -> None:
        self.enabled = enabled
        self.show_after_s = SHOW_AFTER_S if show_after_s is None else show_after_s
        self.console = console or Console(stderr=True)
        self.start = time.monotonic()
        self._progress: Progress | None = None
        self._tasks: dict[str, TaskID] = {}

    def __enter__(self) -> ProgressBar:
        self.start = time.monotonic()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None

    @property
    def shown(self) -> bool:
        return self._progress is not None

    def _bar(self) -> Progress | None:
        if not self.enabled:
            return None
        if self._progress is None and time.monotonic() - self.start >= self.show_after_s:
            self._progress = Progress(
                TextColumn("{task.description}", markup=False),
                BarColumn(),
                TextColumn("{task.completed:,.0f}/{task.total:,.0f}", markup=False),
                TimeElapsedColumn(),
                console=self.console,
                transient=False,
            )
            self._progress.start()
        return self._progress

    def _update(self, name: str, done: float, total: float) -> None:
        bar = self._bar()
        if bar is None:
            return
        if name not in self._tasks:
            self._tasks[name] = bar.add_task(name, total=total)
        bar.update(self._tasks[name], completed=done, total=total)

    def stage(self, name: str, done: int, total: int) -> None:
        """Planning: stage ``name`` finished, ``done`` of ``total`` stages."""
        self._update("planning", done, total)

    def rows(self, done: int, total: int) -> None:
        """Writing the trajectory: ``done`` of ``total`` rows written."""
        self._update("writing the trajectory (rows)", done, total)
