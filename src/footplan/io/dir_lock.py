"""Advisory locks on an output directory (``docs/outputs.md``, "Plan directories").

Writers of a plan set hold an exclusive :func:`fcntl.flock` on a lock file *beside* the
directory, ``PARENT/.NAME.lock`` (not inside it, so the directory holds only what the user
and the run put there); readers hold a shared lock on the same file while they read and check
the set. Two writers into one ``--out`` therefore move their files into place one after the
other, and a reader never sees half of one set and half of another.

When the parent is not writable (``--out /tmp`` as a user), the lock file is
``DIR/.footplan.lock`` instead; readers lock whichever of the two exists.

The lock file is left in place (removing it would race with a process about to lock it);
it is empty. ``flock`` locks are released by the kernel when the process ends, so a killed run
never leaves the directory locked.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from footplan.errors import OutputError

INSIDE_NAME = ".footplan.lock"


def lock_path(directory: Path) -> Path:
    """The lock file of ``directory``: ``.NAME.lock`` in its parent directory."""
    resolved = directory.resolve()
    return resolved.parent / f".{resolved.name or 'root'}.lock"


def _open_for_writing(directory: Path) -> int:
    """A descriptor of the lock file beside ``directory``, else of the one inside it."""
    beside = lock_path(directory)
    try:
        return os.open(beside, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as first:
        try:
            return os.open(directory / INSIDE_NAME, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError:
            raise OutputError(
                f"cannot create the lock file {beside}: {first.strerror or first}",
                remedy=f"make {beside.parent} or {directory} writable, or choose another --out",
            ) from None


@contextlib.contextmanager
def exclusive_lock(directory: Path) -> Iterator[None]:
    """Hold the exclusive (writer's) lock of ``directory``, waiting for other holders; the
    lock file is created when missing (:class:`OutputError` if neither place is writable)."""
    fd = _open_for_writing(directory)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


@contextlib.contextmanager
def shared_lock(directory: Path) -> Iterator[None]:
    """Hold the shared (reader's) lock of ``directory`` while it exists; a directory never
    written with a lock (no lock file, or one that cannot be opened) is read unlocked —
    readers never create files."""
    fd = None
    for path in (lock_path(directory), directory / INSIDE_NAME):
        try:
            fd = os.open(path, os.O_RDONLY)
            break
        except OSError:
            continue
    if fd is None:
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)
        yield
    finally:
        os.close(fd)
