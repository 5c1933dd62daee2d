"""The manifest of a plan set: which files one ``footplan plan`` run wrote, and their digests
(``docs/outputs.md``, "Plan directories").

``plan.json`` (format 3) carries it as ``files``: for each role (``trajectory``,
``scenario`` and, when the scenario has a terrain grid file, ``grid``) the file's name
relative to the directory, its SHA-256, its size in bytes, the number of trajectory rows,
and whether the run wrote the file (``written: false``: the scenario was planned where it
lies, ``footplan plan DIR/scenario.toml --out DIR``, and stays the user's). Readers check
every file against it; writers remove only files the previous set lists as ``written`` and
still unchanged.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CHUNK_BYTES = 1 << 20
ROLES = ("trajectory", "scenario", "grid")


@dataclass(frozen=True)
class FileDigest:
    """SHA-256 (hex), size in bytes and number of lines of a file (a last line without its
    newline counted too)."""

    sha256: str
    size_bytes: int
    lines: int


@dataclass(frozen=True)
class FileRecord:
    """One file of a plan set: ``name`` relative to the plan directory; ``rows`` the number
    of trajectory samples (``None`` for other files); ``written`` whether the run wrote it."""

    name: str
    sha256: str
    size_bytes: int
    rows: int | None = None
    written: bool = True

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "sha256": self.sha256,
            "size_bytes": self.size_bytes,
            "rows": self.rows,
            "written": self.written,
        }


def digest(path: Path) -> FileDigest:
    """Stream ``path`` once (1 MiB chunks: memory independent of its size)."""
    h = hashlib.sha256()
    size = newlines = 0
    last = b"\n"
    with path.open("rb") as fh:
        while chunk := fh.read(CHUNK_BYTES):
            h.update(chunk)
            size += len(chunk)
            newlines += chunk.count(b"\n")
            last = chunk[-1:]
    lines = newlines + (last != b"\n")
    return FileDigest(sha256=h.hexdigest(), size_bytes=size, lines=lines)


def record(path: Path, name: str, *, rows: int | None = None, written: bool = True) -> FileRecord:
    """The :class:`FileRecord` of the file at ``path``, recorded under ``name``."""
    d = digest(path)
    return FileRecord(
        name=name, sha256=d.sha256, size_bytes=d.size_bytes, rows=rows, written=written
    )


def manifest_dict(files: dict[str, FileRecord]) -> dict[str, Any]:
    """The ``files`` entry of plan.json."""
    return {role: files[role].as_dict() for role in ROLES if role in files}


class ManifestFormatError(ValueError):
    """A ``files`` entry that is not a manifest (the caller names the file)."""


def manifest_from_dict(data: Any) -> dict[str, FileRecord]:
    """The records of a ``files`` entry (:class:`ManifestFormatError` when malformed)."""
    if not isinstance(data, dict):
        raise ManifestFormatError("'files' is not an object")
    out: dict[str, FileRecord] = {}
    for role, entry in data.items():
        if role not in ROLES:
            raise ManifestFormatError(f"'files' has an unknown entry {role!r}")
        if not isinstance(entry, dict):
            raise ManifestFormatError(f"files.{role} is not an object")
        name, sha, size = entry.get("name"), entry.get("sha256"), entry.get("size_bytes")
        rows, written = entry.get("rows"), entry.get("written", True)
        if not (
            isinstance(name, str)
            and name
            and not Path(name).is_absolute()
            and ".." not in Path(name).parts
            and isinstance(sha, str)
            and isinstance(size, int)
            and _is_count(size)
            and (rows is None or _is_count(rows))
            and isinstance(written, bool)
        ):
            raise ManifestFormatError(
                f"files.{role} must have a relative 'name', 'sha256', 'size_bytes', 'rows' and "
                "'written'"
            )
        out[role] = FileRecord(name=name, sha256=sha, size_bytes=size, rows=rows, written=written)
    return out


def _is_count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0
