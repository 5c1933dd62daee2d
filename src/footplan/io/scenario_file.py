"""Read a scenario file (TOML, YAML or JSON) and validate it once (``docs/method.md`` §2).

Files are read defensively (issue 16): a scenario or grid file must be a regular file (not a
directory, a FIFO or a device such as ``/dev/zero``), no larger than the input cap
(:func:`footplan.scenario.limits.max_input_bytes`, 64 MB unless ``FOOTPLAN_MAX_INPUT_MB``
says otherwise), and is read with that bound — at most cap + 1 bytes, whatever the file does
while it is read. A key given twice in one table is an error in every format (TOML refuses it
itself; YAML and JSON would keep the last value silently).
"""

from __future__ import annotations

import io
import json
import os
import stat
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from footplan.errors import InputFileError, ScenarioError
from footplan.scenario.limits import INPUT_FILE_MB, check_grid_cells, max_input_bytes
from footplan.scenario.model import Scenario
from footplan.scenario.schema import scenario_from_dict

SUFFIXES = {".toml": "toml", ".yaml": "yaml", ".yml": "yaml", ".json": "json"}

_KINDS = {
    stat.S_IFDIR: "a directory",
    stat.S_IFIFO: "a FIFO (named pipe)",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}


def read_bounded(path: Path, *, what: str = "scenario file", location: str | None = None) -> bytes:
    """The bytes of the regular file ``path``, at most the input cap.

    The file is opened without blocking (a FIFO would otherwise wait for a writer) and checked
    on the open descriptor (no race with a rename), then read up to cap + 1 bytes: more means
    the file is past the cap, even when it grew after the check. Raises
    :class:`InputFileError` (missing, unreadable, not a regular file) or
    :class:`~footplan.errors.InputLimitError` (too large), naming ``location`` (default: the
    path).
    """
    where = str(path) if location is None else location
    cap = max_input_bytes()
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputFileError("file not found", location=where) from None
    except OSError as err:
        raise InputFileError(f"cannot read the {what}: {err.strerror}", location=where) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = _KINDS.get(stat.S_IFMT(info.st_mode), "not a regular file")
            raise InputFileError(
                f"is {kind}, not a {what}",
                location=where,
                remedy=f"give the path of a regular {what}",
            )
        if info.st_size > cap:
            raise INPUT_FILE_MB.exceeded(
                info.st_size / 1e6, what=f"the {what} holds", location=where
            )
        data = _read_at_most(fd, cap + 1)
    except OSError as err:
        raise InputFileError(f"cannot read the {what}: {err.strerror}", location=where) from None
    finally:
        os.close(fd)
    if len(data) > cap:
        raise INPUT_FILE_MB.exceeded(len(data) / 1e6, what=f"the {what} holds", location=where)
    return data


def _read_at_most(fd: int, limit: int) -> bytes:
    """At most ``limit`` bytes from the descriptor ``fd``, in reads of up to 1 MiB."""
    chunks = []
    left = limit
    while left > 0:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            break
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


class _DuplicateKeyError(ValueError):
    """A key given twice in one JSON object."""


def _json_object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKeyError(f"duplicate key {key!r} in one object")
        out[key] = value
    return out


class _UniqueKeyLoader(yaml.SafeLoader):
    """The safe YAML loader, refusing a key given twice in one mapping (merged ``<<`` keys
    may still be overridden, as YAML defines)."""

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            first: dict[Any, int] = {}  # key → the line it was first given on
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                try:
                    seen = key in first
                except TypeError:
                    continue  # an unhashable key: the base loader reports it
                if seen:
                    raise yaml.constructor.ConstructorError(
                        None,
                        None,
                        f"duplicate key {key!r} on line {line} (first given on line {first[key]})",
                        None,
                    )
                first[key] = line
        return super().construct_mapping(node, deep=deep)  # type: ignore[arg-type]


def read_mapping(path: Path) -> Any:
    """Parse the file by its suffix; every failure is a :class:`ScenarioError` naming the file."""
    kind = SUFFIXES.get(path.suffix.lower())
    if kind is None:
        raise ScenarioError(
            f"unknown scenario format '{path.suffix or '(no suffix)'}'",
            location=str(path),
            remedy="use a .toml, .yaml/.yml or .json file",
        )
    try:
        text = read_bounded(path).decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(f"cannot read the file: {err}", location=str(path)) from None
    try:
        if kind == "toml":
            return tomllib.loads(text)
        if kind == "yaml":
            return yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader: no tags run code
        return json.loads(text, object_pairs_hook=_json_object)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"invalid TOML: {err}", location=str(path)) from None
    except yaml.YAMLError as err:
        raise ScenarioError(f"invalid YAML: {err}".replace("\n", " "), location=str(path)) from None
    except json.JSONDecodeError as err:
        raise ScenarioError(f"invalid JSON: {err}", location=str(path)) from None
    except _DuplicateKeyError as err:
        raise ScenarioError(f"invalid JSON: {err}", location=str(path)) from None
    except (ValueError, RecursionError) as err:
        raise ScenarioError(f"cannot parse the file: {err}", location=str(path)) from None


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file (a terrain grid file is read relative to it)."""
    p = Path(path)
    return scenario_from_dict(read_scenario_mapping(p), source=str(p))


def read_scenario_mapping(path: Path) -> Any:
    """The parsed scenario file, a terrain grid file read into it (not yet validated)."""
    data = read_mapping(path)
    _read_grid_file(data, path)
    return data


def _read_grid_file(data: Any, scenario_path: Path) -> None:
    """Replace ``terrain.grid.file`` (CSV or NPY, rows along x) by its ``heights``."""
    try:
        grid = data["terrain"]["grid"]
        name = grid["file"]
    except (KeyError, TypeError):
        return
    where = f"{scenario_path}: terrain.grid.file"
    if not isinstance(name, str) or not isinstance(grid, dict):
        raise ScenarioError("must be a file name", location=where)
    if "heights" in grid:
        raise ScenarioError("give 'file' or 'heights', not both", location=where)
    if not name.isprintable() or not name.strip():
        raise ScenarioError(f"must be a file name, not {name!r}", location=where)
    file = (scenario_path.parent / name).resolve()
    suffix = Path(name).suffix.lower()  # as named (a symlink's target may have none)
    if suffix not in (".npy", ".csv", ".txt"):
        raise ScenarioError(
            f"unknown grid format '{Path(name).suffix}'",
            location=where,
            remedy="use a .csv (comma-separated, rows along x) or .npy file",
        )
    raw = read_bounded(file, what="grid file", location=f"{where} ({file})")
    try:
        if suffix == ".npy":
            heights = np.load(io.BytesIO(raw), allow_pickle=False)
        else:
            heights = np.loadtxt(
                io.StringIO(raw.decode("utf-8")), delimiter=",", comments="#", ndmin=2
            )
    except (OSError, ValueError) as err:
        raise ScenarioError(f"cannot read grid file {file}: {err}", location=where) from None
    if heights.ndim != 2 or not np.all(np.isfinite(heights)):
        raise ScenarioError(
            f"grid file {file} must hold a 2-D array of finite heights", location=where
        )
    check_grid_cells(*heights.shape, location=where)
    grid = dict(grid)
    del grid["file"]
    grid["heights"] = heights.astype(float).tolist()
    data["terrain"]["grid"] = grid
