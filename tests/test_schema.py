"""The scenario validator (``footplan.scenario.schema``) and the file loader
(``footplan.io.scenario_file``).

Every invalid input must raise one :class:`footplan.ScenarioError` (exit code 2) whose message
names the file and the offending field; no other exception type may escape.
"""

from __future__ import annotations

import copy
import itertools
import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import footplan
from footplan import Scenario, ScenarioError, StepSpec, load_scenario, scenario_from_dict
from footplan.errors import FootplanError
from footplan.io.toml_writer import to_toml
from footplan.scenario.model import (
    AutoSurface,
    ComSurfaceSettings,
    DualSupportSettings,
    LateralSettings,
)
from footplan.scenario.schema import DEFAULT_SCENARIO, default_scenario

# A valid scenario that uses every section of the schema.
BASE: dict[str, Any] = {
    "name": "three-blocks",
    "gravity": 9.8,
    "mass": 45.0,
    "steps": [
        {"x": 0.0, "y": -0.1, "z": 0.0, "apex_velocity": 0.5},
        {"x": 0.5, "z": 0.1, "apex_velocity": 0.6},
        {"x": 1.0, "y": -0.05, "z": 0.2, "apex_velocity": 0.4},
    ],
    "com_surface": {"auto": {"height": 1.05, "dip": 0.02}},
    "lateral": {
        "com_y": 0.01,
        "com_vy": 0.02,
        "min_step_width": 0.05,
        "max_step_width": 0.5,
        "max_com_speed_y": 0.9,
        "first_side": "right",
    },
    "dual_support": {"enabled": False, "fraction": 0.3, "duration_s": 0.1},
}

# The same content written by hand in TOML (not generated, so the test checks the parser path).
BASE_TOML = """\
name = "three-blocks"
gravity = 9.8
mass = 45.0

[[steps]]
x = 0.0
y = -0.1
z = 0.0
apex_velocity = 0.5

[[steps]]
x = 0.5
z = 0.1
apex_velocity = 0.6

[[steps]]
x = 1.0
y = -0.05
z = 0.2
apex_velocity = 0.4

[com_surface.auto]
height = 1.05
dip = 0.02

[lateral]
com_y = 0.01
com_vy = 0.02
min_step_width = 0.05
max_step_width = 0.5
max_com_speed_y = 0.9
first_side = "right"

[dual_support]
enabled = false
fraction = 0.3
duration_s = 0.1
"""

EXPECTED = Scenario(
    steps=(
        StepSpec(x=0.0, z=0.0, apex_velocity=0.5, y=-0.1),
        StepSpec(x=0.5, z=0.1, apex_velocity=0.6, y=None),
        StepSpec(x=1.0, z=0.2, apex_velocity=0.4, y=-0.05),
    ),
    name="three-blocks",
    gravity=9.8,
    mass=45.0,
    com_surface=ComSurfaceSettings(auto=AutoSurface(height=1.05, dip=0.02)),
    lateral=LateralSettings(
        com_y=0.01,
        com_vy=0.02,
        min_step_width=0.05,
        max_step_width=0.5,
        max_com_speed_y=0.9,
        first_side="right",
    ),
    dual_support=DualSupportSettings(enabled=False, fraction=0.3, duration_s=0.1),
)


def base() -> dict[str, Any]:
    return copy.deepcopy(BASE)


def write(tmp_path: Path, data: Any, fmt: str, name: str = "scenario") -> Path:
    path = tmp_path / f"{name}.{fmt}"
    if fmt == "toml":
        path.write_text(to_toml(data), encoding="utf-8")
    elif fmt in ("yaml", "yml"):
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    else:
        path.write_text(json.dumps(data), encoding="utf-8")
    return path


def load_error(path: Path) -> ScenarioError:
    """Load ``path``, which must fail; check the error names the file and has exit code 2."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    err = info.value
    assert err.exit_code == 2
    assert err.location == str(path)
    assert err.message.startswith(f"{path}: ")
    assert str(path) in str(err)
    return err


# --------------------------------------------------------------------------- valid files


def test_dict_gives_expected_scenario() -> None:
    assert scenario_from_dict(base()) == EXPECTED


def test_toml_yaml_json_load_to_equal_scenarios(tmp_path: Path) -> None:
    toml_path = tmp_path / "s.toml"
    toml_path.write_text(BASE_TOML, encoding="utf-8")
    yaml_path = write(tmp_path, base(), "yaml", "s")
    json_path = write(tmp_path, base(), "json", "s")
    loaded = [load_scenario(p) for p in (toml_path, yaml_path, json_path)]
    assert loaded[0] == loaded[1] == loaded[2] == EXPECTED
    assert all(isinstance(s, Scenario) for s in loaded)


@pytest.mark.parametrize("suffix", [".yml", ".YAML", ".Json", ".TOML"])
def test_suffix_is_case_insensitive_and_yml_works(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"s{suffix}"
    if suffix.lower() == ".toml":
        path.write_text(BASE_TOML, encoding="utf-8")
    elif suffix.lower() == ".json":
        path.write_text(json.dumps(BASE), encoding="utf-8")
    else:
        path.write_text(yaml.safe_dump(BASE), encoding="utf-8")
    assert load_scenario(path) == EXPECTED
    assert load_scenario(str(path)) == EXPECTED  # a str path is accepted too


def test_generated_toml_matches_handwritten(tmp_path: Path) -> None:
    # guards the helper writer used by the other tests
    assert load_scenario(write(tmp_path, base(), "toml")) == EXPECTED


def test_points_surface_and_defaults(tmp_path: Path) -> None:
    data = {
        "steps": [
            {"x": 0, "y": 0.1, "z": 0, "apex_velocity": 1},
            {"x": 1, "z": 0, "apex_velocity": 1},
        ],
        "com_surface": {"points": [[-1, 1], [0.5, 1.05], [2, 1]]},
    }
    for fmt in ("toml", "yaml", "json"):
        sc = load_scenario(write(tmp_path, data, fmt))
        assert sc.com_surface.points == ((-1.0, 1.0), (0.5, 1.05), (2.0, 1.0))
        assert all(isinstance(c, float) for p in sc.com_surface.points for c in p)
        assert sc.steps == (
            StepSpec(x=0.0, z=0.0, apex_velocity=1.0, y=0.1),
            StepSpec(x=1.0, z=0.0, apex_velocity=1.0, y=None),
        )
        assert sc.name == "scenario"
        assert sc.gravity == 9.81
        assert sc.mass == 60.0
        assert sc.lateral == LateralSettings()
        assert sc.dual_support == DualSupportSettings()


def test_no_com_surface_means_auto_defaults() -> None:
    data = base()
    del data["com_surface"]
    assert scenario_from_dict(data).com_surface.auto == AutoSurface(height=1.1, dip=0.03)


def test_empty_com_surface_means_auto_defaults() -> None:
    # neither 'points' nor 'auto': the automatic surface with its defaults
    data = base()
    data["com_surface"] = {}
    assert scenario_from_dict(data).com_surface.auto == AutoSurface(height=1.1, dip=0.03)


def test_default_scenario() -> None:
    sc = default_scenario()
    assert isinstance(sc, Scenario)
    assert sc.name == DEFAULT_SCENARIO["name"]
    assert len(sc.steps) == len(DEFAULT_SCENARIO["steps"]) == 8
    assert [s.x for s in sc.steps] == [s["x"] for s in DEFAULT_SCENARIO["steps"]]
    assert sc.steps[0].y == DEFAULT_SCENARIO["steps"][0]["y"]
    assert [s.apex_velocity for s in sc.steps] == [
        s["apex_velocity"] for s in DEFAULT_SCENARIO["steps"]
    ]


@pytest.mark.parametrize(
    ("mutate", "check"),
    [
        # boundaries that are allowed
        (
            lambda d: d["steps"][1].update(apex_velocity=20.0),
            lambda s: s.steps[1].apex_velocity == 20.0,
        ),
        (lambda d: d.update(gravity=100.0), lambda s: s.gravity == 100.0),
        (
            lambda d: d["lateral"].update(min_step_width=0.3, max_step_width=0.3),
            lambda s: s.lateral.min_step_width == s.lateral.max_step_width == 0.3,
        ),
        (
            lambda d: d.update(com_surface={"points": [[-1, 1], [2, 1]]}),
            lambda s: s.com_surface.points == ((-1.0, 1.0), (2.0, 1.0)),
        ),
        (
            lambda d: d["lateral"].update(first_side="left"),
            lambda s: s.lateral.first_side == "left",
        ),
        (lambda d: d["lateral"].pop("first_side"), lambda s: s.lateral.first_side is None),
        (
            lambda d: d["dual_support"].update(fraction=0.999),
            lambda s: s.dual_support.fraction == 0.999,
        ),
        (lambda d: d["steps"][0].update(z=-3.0), lambda s: s.steps[0].z == -3.0),
    ],
)
def test_valid_edge_values(mutate: Any, check: Any) -> None:
    data = base()
    mutate(data)
    assert check(scenario_from_dict(data))


def test_scenario_is_frozen() -> None:
    sc = scenario_from_dict(base())
    with pytest.raises(AttributeError):
        sc.gravity = 1.0  # type: ignore[misc]


# --------------------------------------------------------------------------- file-level errors


def test_missing_file(tmp_path: Path) -> None:
    err = load_error(tmp_path / "nope.toml")
    assert "not found" in err.message


def test_directory_instead_of_file(tmp_path: Path) -> None:
    d = tmp_path / "dir.toml"
    d.mkdir()
    err = load_error(d)
    assert "directory" in err.message


@pytest.mark.parametrize("name", ["scenario.txt", "scenario.ini", "scenario"])
def test_unknown_suffix(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_text(BASE_TOML, encoding="utf-8")
    err = load_error(path)
    assert "unknown scenario format" in err.message
    assert (path.suffix or "(no suffix)") in err.message
    assert err.remedy is not None
    assert ".toml" in err.remedy


@pytest.mark.parametrize(
    ("suffix", "text", "kind"),
    [
        (".toml", "name = \n[[steps]]\nx = 0\n", "invalid TOML"),
        (".toml", "[[steps]\nx = 1\n", "invalid TOML"),
        (".toml", 'name = "a"\nname = "b"\n', "invalid TOML"),
        (".yaml", "steps: [\n  {x: 0\n", "invalid YAML"),
        (".yaml", "a: b: c\n", "invalid YAML"),
        (".yml", "steps:\n- x: 0\n  - y: 1\n", "invalid YAML"),
        (".json", '{"steps": [}', "invalid JSON"),
        (".json", "", "invalid JSON"),
        (".json", "{'steps': 1}", "invalid JSON"),
    ],
)
def test_broken_syntax(tmp_path: Path, suffix: str, text: str, kind: str) -> None:
    path = tmp_path / f"broken{suffix}"
    path.write_text(text, encoding="utf-8")
    err = load_error(path)
    assert kind in err.message
    assert "line" in err.message  # the parser's position is kept
    assert "\n" not in err.message  # one line


def test_yaml_error_is_flattened_to_one_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("a:\n  - [1, 2\n  - 3\n", encoding="utf-8")
    err = load_error(path)
    assert "invalid YAML" in err.message
    assert "\n" not in err.message


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    err = load_error(path)
    assert "cannot read" in err.message


@pytest.mark.parametrize(
    ("suffix", "text", "type_name"),
    [
        (".yaml", "- x: 0\n- x: 1\n", "list"),
        (".yaml", "just a string\n", "str"),
        (".yaml", "42\n", "int"),
        (".yaml", "", "NoneType"),
        (".json", "[1, 2, 3]", "list"),
        (".json", "null", "NoneType"),
        (".json", '"steps"', "str"),
    ],
)
def test_top_level_not_a_mapping(tmp_path: Path, suffix: str, text: str, type_name: str) -> None:
    path = tmp_path / f"top{suffix}"
    path.write_text(text, encoding="utf-8")
    err = load_error(path)
    assert "top level" in err.message
    assert f"not {type_name}" in err.message


@pytest.mark.parametrize("data", [[1, 2], None, "steps", 3.5, ("a",)])
def test_scenario_from_dict_rejects_non_mappings(data: Any) -> None:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, source="my-source")
    assert info.value.message.startswith("my-source: ")
    assert "top level" in info.value.message
    assert type(data).__name__ in info.value.message


def test_empty_toml_names_missing_steps(tmp_path: Path) -> None:
    path = tmp_path / "empty.toml"
    path.write_text("", encoding="utf-8")
    err = load_error(path)
    assert "steps: Field required" in err.message


# --------------------------------------------------------------------------- field errors


def _set(path: tuple[Any, ...], value: Any) -> Any:
    def mutate(d: dict[str, Any]) -> None:
        node: Any = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


def _drop(path: tuple[Any, ...]) -> Any:
    def mutate(d: dict[str, Any]) -> None:
        node: Any = d
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return mutate


# (id, mutation of BASE, fragments the message must contain: the field, then what is wrong)
FIELD_ERRORS: list[tuple[str, Any, tuple[str, ...]]] = [
    ("one-step", _set(("steps",), [BASE["steps"][0]]), ("steps:", "at least 2")),
    ("no-steps", _drop(("steps",)), ("steps:", "Field required")),
    ("empty-steps", _set(("steps",), []), ("steps:", "at least 2")),
    ("missing-y0", _drop(("steps", 0, "y")), ("steps[0].y", "required")),
    ("missing-x", _drop(("steps", 1, "x")), ("steps[1].x", "Field required")),
    # without a [terrain] to read it from, z is required ("steps[2]: z is missing ...")
    ("missing-z", _drop(("steps", 2, "z")), ("steps[2]", "z")),
    ("x-too-far", _set(("steps", 1, "x"), 1e5), ("steps[1].x", "less than or equal to")),
    ("z-too-low", _set(("steps", 1, "z"), -1e22), ("steps[1].z", "greater than or equal to")),
    (
        "missing-apex-velocity",
        _drop(("steps", 1, "apex_velocity")),
        ("steps[1].apex_velocity", "Field required"),
    ),
    ("x-equal", _set(("steps", 2, "x"), 0.5), ("steps[2].x = 0.5", "steps[1].x = 0.5")),
    ("x-decreasing", _set(("steps", 1, "x"), -0.2), ("steps[1].x = -0.2", "steps[0].x = 0.0")),
    ("apex-zero", _set(("steps", 1, "apex_velocity"), 0.0), ("steps[1].apex_velocity", "greater")),
    (
        "apex-negative",
        _set(("steps", 2, "apex_velocity"), -0.4),
        ("steps[2].apex_velocity", "greater than"),
    ),
    (
        "apex-too-big",
        _set(("steps", 0, "apex_velocity"), 20.5),
        ("steps[0].apex_velocity", "less than or equal to 20"),
    ),
    ("x-nan", _set(("steps", 1, "x"), math.nan), ("steps[1].x", "finite")),
    ("z-inf", _set(("steps", 2, "z"), math.inf), ("steps[2].z", "finite")),
    ("y-neginf", _set(("steps", 0, "y"), -math.inf), ("steps[0].y", "finite")),
    ("apex-nan", _set(("steps", 0, "apex_velocity"), math.nan), ("steps[0].apex_velocity",)),
    ("gravity-nan", _set(("gravity",), math.nan), ("gravity", "finite")),
    ("com-y-inf", _set(("lateral", "com_y"), math.inf), ("lateral.com_y", "finite")),
    (
        "typo-apex-velocity",
        _set(("steps", 1, "apex_velocty"), 0.6),
        ("steps[1].apex_velocty", "Extra inputs are not permitted"),
    ),
    ("typo-top", _set(("gravty",), 9.81), ("gravty", "not permitted")),
    ("typo-lateral", _set(("lateral", "max_width"), 1.0), ("lateral.max_width", "not permitted")),
    (
        "surface-both",
        _set(("com_surface",), {"points": [[-1, 1], [2, 1]], "auto": {"height": 1.0}}),
        ("com_surface", "one of 'points' or 'auto'"),
    ),
    # "neither" with a typo in the form's name
    (
        "surface-typo",
        _set(("com_surface",), {"point": [[-1, 1], [2, 1]]}),
        ("com_surface.point", "not permitted"),
    ),
    (
        "points-not-increasing",
        _set(("com_surface",), {"points": [[-1, 1], [1, 1], [0.5, 1], [2, 1]]}),
        ("com_surface.points", "increase strictly", "point 2"),
    ),
    (
        "points-equal-x",
        _set(("com_surface",), {"points": [[-1, 1], [-1, 1.2]]}),
        ("com_surface.points", "increase strictly", "point 1"),
    ),
    (
        "points-one",
        _set(("com_surface",), {"points": [[-1, 1]]}),
        ("com_surface.points", "at least two"),
    ),
    ("points-none", _set(("com_surface",), {"points": []}), ("com_surface.points", "two")),
    (
        "points-triple",
        _set(("com_surface",), {"points": [[-1, 1, 0], [2, 1]]}),
        ("com_surface.points[0]",),
    ),
    (
        "points-nan",
        _set(("com_surface",), {"points": [[-1, 1], [2, math.nan]]}),
        ("com_surface.points[1][1]", "finite"),
    ),
    (
        "auto-height-zero",
        _set(("com_surface", "auto", "height"), 0.0),
        ("com_surface.auto.height", "greater than"),
    ),
    (
        "auto-typo",
        _set(("com_surface", "auto", "hieght"), 1.0),
        ("com_surface.auto.hieght", "not permitted"),
    ),
    (
        "widths-crossed",
        _set(("lateral", "min_step_width"), 0.6),
        ("lateral", "min_step_width (0.6)", "max_step_width (0.5)"),
    ),
    (
        "max-width-zero",
        _set(("lateral", "max_step_width"), 0.0),
        ("lateral.max_step_width", "greater than"),
    ),
    (
        "first-side-bad",
        _set(("lateral", "first_side"), "up"),
        ("lateral.first_side", "'left' or 'right'"),
    ),
    ("first-side-case", _set(("lateral", "first_side"), "Left"), ("lateral.first_side",)),
    ("gravity-zero", _set(("gravity",), 0.0), ("gravity", "greater than")),
    ("gravity-negative", _set(("gravity",), -9.81), ("gravity", "greater than")),
    ("gravity-huge", _set(("gravity",), 1000.0), ("gravity", "less than or equal to 100")),
    ("mass-zero", _set(("mass",), 0), ("mass", "greater than")),
    ("fraction-zero", _set(("dual_support", "fraction"), 0.0), ("dual_support.fraction",)),
    ("fraction-one", _set(("dual_support", "fraction"), 1.0), ("dual_support.fraction", "less")),
    ("fraction-above", _set(("dual_support", "fraction"), 1.5), ("dual_support.fraction",)),
    (
        "fraction-negative",
        _set(("dual_support", "fraction"), -0.1),
        ("dual_support.fraction", "greater than"),
    ),
    (
        "duration-negative",
        _set(("dual_support", "duration_s"), -0.1),
        ("dual_support.duration_s", "greater than"),
    ),
    ("x-string", _set(("steps", 1, "x"), "half a metre"), ("steps[1].x", "valid number")),
    ("step-not-table", _set(("steps", 1), 0.5), ("steps[1]", "dictionary")),
    ("steps-not-list", _set(("steps",), {"x": 0}), ("steps:", "valid list")),
    ("name-not-string", _set(("name",), 12), ("name:", "valid string")),
    ("lateral-not-table", _set(("lateral",), 3), ("lateral:", "dictionary")),
]


@pytest.mark.parametrize("fmt", ["toml", "yaml", "json"])
@pytest.mark.parametrize(
    ("mutate", "fragments"),
    [pytest.param(m, f, id=i) for i, m, f in FIELD_ERRORS],
)
def test_field_error_names_file_and_field(
    tmp_path: Path, fmt: str, mutate: Any, fragments: tuple[str, ...]
) -> None:
    data = base()
    mutate(data)
    path = write(tmp_path, data, fmt, "bad")
    err = load_error(path)
    for fragment in fragments:
        assert fragment in err.message, (fragment, err.message)
    assert "1 invalid field:" in err.message
    assert err.remedy is not None


def test_typo_is_reported_with_the_step_index(tmp_path: Path) -> None:
    path = tmp_path / "typo.toml"
    path.write_text(BASE_TOML.replace("apex_velocity = 0.6", "apex_velocty = 0.6"), "utf-8")
    err = load_error(path)
    assert "steps[1].apex_velocty: Extra inputs are not permitted" in err.message
    # the (now missing) real field is reported as well
    assert "steps[1].apex_velocity: Field required" in err.message
    assert "2 invalid fields:" in err.message


@pytest.mark.parametrize(
    ("replace", "fragment"),
    [
        ("x = 0.5", "x = nan"),
        ("x = 0.5", "x = inf"),
        ("apex_velocity = 0.6", "apex_velocity = -inf"),
        ("apex_velocity = 0.6", "apex_velocity = nan"),
    ],
)
def test_toml_nan_inf_literals_rejected(tmp_path: Path, replace: str, fragment: str) -> None:
    path = tmp_path / "naninf.toml"
    path.write_text(BASE_TOML.replace(replace, fragment), encoding="utf-8")
    err = load_error(path)
    field = fragment.split(" = ")[0]
    assert f"steps[1].{field}" in err.message
    assert "finite" in err.message or "greater than" in err.message


@pytest.mark.parametrize("literal", [".nan", ".inf", "-.inf", ".NaN"])
def test_yaml_nan_inf_literals_rejected(tmp_path: Path, literal: str) -> None:
    path = tmp_path / "naninf.yaml"
    text = yaml.safe_dump(BASE, sort_keys=False).replace("gravity: 9.8", f"gravity: {literal}")
    assert literal in text
    path.write_text(text, encoding="utf-8")
    err = load_error(path)
    assert "gravity" in err.message


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_json_nan_inf_literals_rejected(tmp_path: Path, literal: str) -> None:
    path = tmp_path / "naninf.json"
    path.write_text(json.dumps(BASE).replace('"mass": 45.0', f'"mass": {literal}'), "utf-8")
    err = load_error(path)
    assert "mass" in err.message


def test_all_errors_are_listed_at_once(tmp_path: Path) -> None:
    data = base()
    data["gravity"] = -1.0
    data["steps"][1]["apex_velocity"] = 0.0
    data["dual_support"]["fraction"] = 2.0
    data["colour"] = "red"
    err = load_error(write(tmp_path, data, "json"))
    assert "4 invalid fields:" in err.message
    for field in ("gravity", "steps[1].apex_velocity", "dual_support.fraction", "colour"):
        assert f"\n  {field}: " in err.message, field


def test_scenario_error_exit_code_and_hierarchy() -> None:
    assert ScenarioError.exit_code == 2
    err = ScenarioError("bad", location="f.toml", remedy="do this")
    assert err.exit_code == 2
    assert isinstance(err, FootplanError)
    assert err.message == "f.toml: bad"
    assert str(err) == "f.toml: bad\n  fix: do this"
    assert footplan.ScenarioError is ScenarioError
    assert footplan.InfeasiblePlanError.exit_code == 1


def test_validation_error_is_not_chained() -> None:
    # the pydantic ValidationError must not leak (``raise ... from None``)
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"steps": []})
    assert info.value.__cause__ is None
    assert info.value.__suppress_context__


# --------------------------------------------------------------------------- property tests

# Values that are wrong for most fields: wrong types, strings, negatives, NaN/inf, huge.
BAD_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([-1.0, -0.0, 0.0, -1e-300, 1e300, math.nan, math.inf, -math.inf, 21.0]),
    st.text(max_size=8),
    st.sampled_from(["1.5", "nan", "left", "right", "", "inf", "-2"]),
    st.lists(st.floats(allow_nan=True), max_size=3),
    st.lists(st.lists(st.integers(-3, 3), max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)
EXTRA_KEYS = st.one_of(
    st.sampled_from(["apex_velocty", "gravty", "steps ", "X", "points", "auto", "y", "enabled"]),
    st.text(max_size=8),
)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every position inside ``node`` (dict keys and list indices), depth first."""
    out: list[tuple[Any, ...]] = []
    items: Any
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return out
    for key, child in items:
        out.append((*prefix, key))
        out.extend(_paths(child, (*prefix, key)))
    return out


def _containers(node: dict[str, Any]) -> list[tuple[Any, ...]]:
    """The positions of every dict inside ``node`` (``()`` is the top level)."""
    return [(), *(p for p in _paths(node) if isinstance(_get(node, p), dict))]


def _get(node: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        node = node[key]
    return node


@st.composite
def mutated_scenarios(draw: st.DrawFn, start: dict[str, Any] | None = None) -> dict[str, Any]:
    data = copy.deepcopy(BASE if start is None else start)
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        kind = draw(st.sampled_from(["drop", "replace", "add"]))
        if kind == "add":
            where = draw(st.sampled_from(_containers(data)))
            _get(data, where)[draw(EXTRA_KEYS)] = draw(BAD_VALUES)
            continue
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _get(data, path[:-1])
        if kind == "drop":
            del parent[path[-1]]
        else:
            parent[path[-1]] = draw(BAD_VALUES)
    return data


def _check_valid(sc: Scenario) -> None:
    """What a Scenario accepted by the validator must satisfy (the solvers trust it)."""
    assert isinstance(sc, Scenario)
    assert len(sc.steps) >= 2
    assert sc.steps[0].y is not None
    for a, b in zip(sc.steps, sc.steps[1:], strict=False):
        assert b.x > a.x
    for s in sc.steps:
        for v in (s.x, s.z, s.apex_velocity, 0.0 if s.y is None else s.y):
            assert isinstance(v, float)
            assert math.isfinite(v)
        assert 0.0 < s.apex_velocity <= 20.0
    assert isinstance(sc.gravity, float)
    assert 0.0 < sc.gravity <= 100.0
    assert sc.mass > 0.0
    assert isinstance(sc.name, str)
    lat = sc.lateral
    assert lat.min_step_width <= lat.max_step_width
    assert lat.first_side in (None, "left", "right")
    assert 0.0 < sc.dual_support.fraction < 1.0
    if sc.com_surface.points is not None:
        xs = [p[0] for p in sc.com_surface.points]
        assert len(xs) >= 2
        assert all(b > a for a, b in itertools.pairwise(xs))
        assert sc.com_surface.auto is None
    else:
        assert isinstance(sc.com_surface.auto, AutoSurface)
        assert sc.com_surface.auto.height > 0.0


@settings(max_examples=200, deadline=None)
@given(mutated_scenarios())
def test_mutated_dict_gives_scenario_or_scenario_error(data: dict[str, Any]) -> None:
    try:
        sc = scenario_from_dict(data, source="fuzz.toml")
    except ScenarioError as err:
        assert err.exit_code == 2
        assert err.message.startswith("fuzz.toml: ")
        return
    _check_valid(sc)


@settings(max_examples=100, deadline=None)
@given(mutated_scenarios(start={**BASE, "com_surface": {"points": [[-1.0, 1.0], [2.0, 1.1]]}}))
def test_mutated_points_scenario_gives_scenario_or_scenario_error(data: dict[str, Any]) -> None:
    try:
        sc = scenario_from_dict(data, source="fuzz.yaml")
    except ScenarioError as err:
        assert err.message.startswith("fuzz.yaml: ")
        return
    _check_valid(sc)


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    data=mutated_scenarios(),
    fmt=st.sampled_from(["yaml", "json"]),
)
def test_mutated_file_gives_scenario_or_scenario_error(
    tmp_path: Path, data: dict[str, Any], fmt: str
) -> None:
    # the same file path is rewritten for every example
    try:
        path = write(tmp_path, data, fmt, "fuzz")
    except (TypeError, ValueError):  # the writer itself cannot express the value
        return
    try:
        sc = load_scenario(path)
    except ScenarioError as err:
        assert err.location == str(path)
        return
    _check_valid(sc)


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    content=st.one_of(
        st.binary(max_size=200),
        st.text(max_size=200).map(lambda s: s.encode("utf-8")),
        st.sampled_from(
            [b"[[steps]]\n" * 3, b"{" * 5000, b"[" * 5000, b"- " * 3000, b"\xff\xfe", b"a = 1"]
        ),
    ),
    suffix=st.sampled_from([".toml", ".yaml", ".yml", ".json"]),
)
def test_garbage_file_gives_scenario_error(tmp_path: Path, content: bytes, suffix: str) -> None:
    path = tmp_path / f"garbage{suffix}"
    path.write_bytes(content)
    try:
        sc = load_scenario(path)
    except ScenarioError as err:
        assert err.location == str(path)
        assert err.exit_code == 2
        return
    _check_valid(sc)


def test_renamed_duration_key_still_works_for_one_release(tmp_path: Path) -> None:
    """``duration`` (the name before duration_s) is accepted with a deprecation warning, at the
    top level and per step; both names at once are an error; the CLI shows one warning line."""
    from typer.testing import CliRunner

    from footplan.cli import app

    data = base()
    data["dual_support"] = {"duration": 0.1}
    data["steps"][1]["dual_support"] = {"duration": 0.05}
    with pytest.warns(footplan.FootplanDeprecationWarning, match="duration_s"):
        sc = scenario_from_dict(data)
    assert sc.dual_support.duration_s == 0.1
    assert sc.steps[1].dual_support is not None and sc.steps[1].dual_support.duration_s == 0.05
    data["dual_support"] = {"duration": 0.1, "duration_s": 0.1}
    with (
        pytest.raises(ScenarioError, match="give 'duration_s' only"),
        pytest.warns(footplan.FootplanDeprecationWarning),
    ):
        scenario_from_dict(data)
    data["dual_support"] = {"duration": 0.1}
    path = write(tmp_path, data, "toml")
    result = CliRunner().invoke(app, ["check", str(path)])
    assert result.exit_code == 0, result.output
    assert result.output.count("warning: ") == 2  # the top-level key and the step's
    assert "dual_support.duration is deprecated" in result.output
