"""Read a scenario file (TOML, YAML or JSON) and validate it once (SPEC §2)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import yaml

from footplan.errors import ScenarioError
from footplan.scenario import Scenario
from footplan.schema import scenario_from_dict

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
    """Load and validate a scenario file."""
    p = Path(path)
    return scenario_from_dict(read_mapping(p), source=str(p))
