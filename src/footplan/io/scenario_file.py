"""Read a scenario file (TOML, YAML or JSON) and validate it once (``docs/method.md`` §2)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from footplan.errors import ScenarioError
from footplan.scenario.model import Scenario
from footplan.scenario.schema import scenario_from_dict

SUFFIXES = {".toml": "toml", ".yaml": "yaml", ".yml": "yaml", ".json": "json"}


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
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError("file not found", location=str(path)) from None
    except IsADirectoryError:
        raise ScenarioError("is a directory, not a scenario file", location=str(path)) from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"cannot read the file: {err}", location=str(path)) from None
    try:
        if kind == "toml":
            return tomllib.loads(text)
        if kind == "yaml":
            return yaml.safe_load(text)
        return json.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"invalid TOML: {err}", location=str(path)) from None
    except yaml.YAMLError as err:
        raise ScenarioError(f"invalid YAML: {err}".replace("\n", " "), location=str(path)) from None
    except json.JSONDecodeError as err:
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
    file = (scenario_path.parent / name).resolve()
    try:
        if file.suffix.lower() == ".npy":
            heights = np.load(file, allow_pickle=False)
        elif file.suffix.lower() in (".csv", ".txt"):
            heights = np.loadtxt(file, delimiter=",", comments="#", ndmin=2)
        else:
            raise ScenarioError(
                f"unknown grid format '{file.suffix}'",
                location=where,
                remedy="use a .csv (comma-separated, rows along x) or .npy file",
            )
    except FileNotFoundError:
        raise ScenarioError(f"grid file {file} not found", location=where) from None
    except (OSError, ValueError) as err:
        raise ScenarioError(f"cannot read grid file {file}: {err}", location=where) from None
    if heights.ndim != 2 or not np.all(np.isfinite(heights)):
        raise ScenarioError(
            f"grid file {file} must hold a 2-D array of finite heights", location=where
        )
    grid = dict(grid)
    del grid["file"]
    grid["heights"] = heights.astype(float).tolist()
    data["terrain"]["grid"] = grid
