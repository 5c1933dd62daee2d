"""Hostile and careless input through the real command line (issue 16, items 1–3).

* Text safety: user text (a scenario name, an unknown key, a field value, a file name, an
  ``--out`` path) is printed as written — rich markup in it neither raises ``MarkupError``
  nor drops text — and its control characters are shown escaped (``\\x1b``), never raw.
* Strict input: numbers must be numbers (no bool or string coercion), duplicate keys are
  refused in YAML and JSON, command-line options are checked, scenario and grid files must be
  regular files under a size cap and are read with a bound.
* Caps: steps per scenario and grid cells, each with one message naming the field, the cap
  and how to raise it; below the caps everything still loads.

Every error is one message on stderr with exit code 2, never a traceback.
"""

from __future__ import annotations

import copy
import io
import json
import os
import subprocess
import sys
import unicodedata
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import footplan
from footplan import InputLimitError, ScenarioError, load_scenario, scenario_from_dict
from footplan.cli.console import shown
from footplan.scenario.generators import rough_blocks

from .cli_runner import invoke
from .scenarios import two_blocks_toml

# Rich markup (a closing tag with no opening one raises MarkupError; a known tag is silently
# swallowed; an emoji code is replaced), an ANSI escape, NUL, CR, DEL, a C1 code and a bidi
# override: what each must look like on the console.
HOSTILE = "a[/x]b [bold]B[/bold] :smile: \x1b[31mR\x00N\rC\x7fD\x9bE\u202eF"
HOSTILE_SHOWN = "a[/x]b [bold]B[/bold] :smile: \\x1b[31mR\\x00N\\x0dC\\x7fD\\x9bE\\u202eF"
RAW_CONTROLS = ("\x1b", "\x00", "\r", "\x7f", "\x9b", "\u202e")


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string (control characters as \\uXXXX escapes)."""
    body = "".join(
        f"\\u{ord(c):04x}" if ord(c) < 0x20 or 0x7F <= ord(c) <= 0x9F or c == "\u202e" else c
        for c in text.replace("\\", "\\\\").replace('"', '\\"')
    )
    return f'"{body}"'


@pytest.fixture(autouse=True)
def _wide_console(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "10000")  # rich wraps tables at 80 columns off a terminal


def assert_safe(text: str) -> None:
    for c in RAW_CONTROLS:
        assert c not in text, f"raw {c!r} reached the console: {text!r}"


def scenario_file(path: Path, name: str = "walk") -> Path:
    path.write_text(two_blocks_toml(toml_string(name)), encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------
# 1. Text safety


def test_hostile_scenario_name_is_printed_whole_and_escaped(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = invoke("plan", scenario_file(tmp_path / "s.toml", HOSTILE), "--out", out)
    assert result.exit_code == 0, result.output
    assert HOSTILE_SHOWN in result.stdout  # the summary table's title
    assert_safe(result.output)


def test_hostile_name_in_the_gait_metrics_table(tmp_path: Path) -> None:
    result = invoke(
        "gait-metrics", scenario_file(tmp_path / "s.toml", HOSTILE), "--skip-first", "0"
    )
    assert result.exit_code == 0, result.output
    # a table's title wraps at the table's width: compare the words
    assert f"gait metrics — {HOSTILE_SHOWN} (steady" in " ".join(result.stdout.split())
    assert_safe(result.output)


def test_hostile_sweep_name_in_the_progress_bar(monkeypatch: pytest.MonkeyPatch) -> None:
    from rich.console import Console

    from footplan.batch.sweep import SweepProgress
    from footplan.cli import batch

    buffer = io.StringIO()
    console = Console(file=buffer, width=200, color_system=None, force_terminal=False)
    monkeypatch.setattr(batch, "err_console", console)
    bar = batch._Bar(f"sweep {HOSTILE}")
    state = SweepProgress(
        total_runs=4, done_runs=1, session_total=4, session_runs=1, feasible_runs=1, elapsed_s=1.0
    )
    bar(state)
    bar.stop()
    assert f"sweep {HOSTILE_SHOWN}" in buffer.getvalue()
    assert_safe(buffer.getvalue())


def test_hostile_key_and_value_are_printed_whole_and_escaped(tmp_path: Path) -> None:
    """An unknown key, a wrong value and the program's own bracketed words ("[terrain]") in
    one message: none of it lost, no control character raw."""
    path = scenario_file(tmp_path / "s.toml")
    text = f"{toml_string(HOSTILE)} = 1\n" + path.read_text()
    text += f"\n[com_surface]\nblend = {toml_string('[/x][bold]w')}\n"
    path.write_text(text, encoding="utf-8")
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    # a key that is not printable is quoted (repr) in the field path
    assert f"{shown(repr(HOSTILE))}: Extra inputs are not permitted" in result.stderr
    assert "com_surface.blend: " in result.stderr
    assert "not '[/x][bold]w'" in result.stderr
    assert_safe(result.output)
    path.write_text(scenario_file(path).read_text().replace("z = 0.1\n", ""), encoding="utf-8")
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert "z is missing and there is no [terrain] to read it from" in result.stderr


def test_hostile_file_name_is_printed_whole_and_escaped(tmp_path: Path) -> None:
    (tmp_path / "s[").mkdir()  # the path holds "[/x]": a folder "s[" and a file "x]..."
    path = scenario_file(tmp_path / "s[" / "x][bold]\x1b[2J\u202e.toml")
    shown = "s[/x][bold]\\x1b[2J\\u202e.toml"
    ok = invoke("check", path)
    assert ok.exit_code == 0, ok.output
    assert f"{shown} is valid and feasible" in ok.stdout
    assert_safe(ok.output)
    path.write_text("steps = 1\n", encoding="utf-8")
    bad = invoke("check", path)
    assert bad.exit_code == 2, bad.output
    assert f"{shown}: 1 invalid field" in bad.stderr
    assert_safe(bad.output)


def test_hostile_out_path_is_printed_whole_and_escaped(tmp_path: Path) -> None:
    out = tmp_path / "o[/x][red]\x1b]0;title\x07"
    result = invoke("plan", scenario_file(tmp_path / "s.toml"), "--out", out)
    assert result.exit_code == 0, result.output
    assert "o[/x][red]\\x1b]0;title\\x07/plan.json" in result.stdout
    assert_safe(result.output)
    assert "\x07" not in result.output


def test_markup_in_the_generate_kind_is_an_error_message_not_a_crash() -> None:
    result = invoke("generate", "[/x]\x1b")
    assert result.exit_code == 2, result.output
    assert "unknown kind '[/x]\\x1b'" in result.stderr


def test_shown_escapes_every_control_character() -> None:
    controls = [chr(c) for c in (*range(0x20), *range(0x7F, 0xA0))]
    controls += ["\u061c", "\u200e", "\u200f", "\u2028", "\u2029", *map(chr, range(0x202A, 0x202F))]
    controls += [chr(c) for c in range(0x2066, 0x206A)]
    for c in controls:
        code = f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}"
        assert shown(f"a{c}b") == f"a{code}b"
    assert shown("line\n  next\ttab", layout=True) == "line\n  next\ttab"
    assert shown("plain [x] é ✓ \\") == "plain [x] é ✓ \\"


# ---------------------------------------------------------------------------------------------
# 2. Strict input: numbers must be numbers

# A scenario that sets every number and switch of the schema (docs: README "Scenario files"),
# valid as it is; each leaf is then replaced by a bool or a string.
FULL: dict[str, Any] = {
    "name": "every-field",
    "gravity": 9.81,
    "mass": 60,
    "friction": 0.6,
    "normal": [0.0, 0.0, 1.0],
    "steps": [
        {"x": 0.0, "y": -0.1, "z": 0.0, "apex_velocity": 0.5, "friction": 0.7},
        {
            "x": 0.5,
            "z": 0.0,
            "apex_velocity": 0.5,
            "normal": [0.0, 0.0, 1.0],
            "dual_support": {"enabled": True, "fraction": 0.3},
        },
        {"x": 1.0, "apex_velocity": 0.4, "dual_support": {"duration_s": 0.1}},
    ],
    "com_surface": {
        "auto": {"height": 1.1, "dip": 0.03},
        "min_clearance": 0.3,
        "min_load": 0.2,
        "max_load": 2.0,
        "allow_impulses": False,
    },
    "lateral": {
        "com_y": 0.0,
        "com_vy": 0.0,
        "min_step_width": 0.0,
        "max_step_width": 0.6,
        "max_com_speed_y": 1.0,
    },
    "dual_support": {"enabled": True, "fraction": 0.2, "duration_s": 0.1, "quintic_window": 0.4},
    "terrain": {
        "base_height": 0.0,
        "lateral_slope": 0.0,
        "friction": 0.8,
        "blocks": [{"x": [2.0, 3.0], "top": 0.1, "y": [-1.0, 1.0], "friction": 0.5}],
        "ramps": [{"x": [4.0, 5.0], "z": [0.0, 0.2], "y": [-1.0, 1.0], "friction": 0.5}],
        "grid": {
            "x0": 6.0,
            "y0": -1.0,
            "dx": 0.5,
            "dy": 0.5,
            "heights": [[0.0, 0.0], [0.0, 0.1]],
            "friction": 0.5,
        },
    },
    "swing": {"clearance": 0.1, "max_speed": 10.0, "contact_radius": 0.05},
    "legs": {"max_length": 2.0, "min_length": 0.1, "hip_offset": [0.0, 0.0, 0.0], "hip_width": 0.2},
    "replan": {"reach": [-0.2, 0.3], "min_touchdown_delay_s": 0.02},
}
POINTS = {"com_surface": {"points": [[-1.0, 1.0], [10.0, 1.0]]}}


def leaves(data: Any, path: tuple[str | int, ...] = ()) -> list[tuple[str | int, ...]]:
    """The paths of every number and bool in ``data`` (``blend`` has its own validator)."""
    if isinstance(data, dict):
        return [p for k, v in data.items() for p in leaves(v, (*path, k))]
    if isinstance(data, list):
        return [p for i, v in enumerate(data) for p in leaves(v, (*path, i))]
    return [path] if isinstance(data, bool | int | float) else []


def field_path(path: tuple[str | int, ...]) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else ("." if out else "") + part
    return out


def replaced(data: Any, path: tuple[str | int, ...], value: Any) -> Any:
    out = copy.deepcopy(data)
    node = out
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return out


def points_scenario() -> dict[str, Any]:
    data = {k: v for k, v in FULL.items() if k != "com_surface"}
    return {**copy.deepcopy(data), **POINTS}


CASES = [(FULL, p) for p in leaves(FULL)] + [(points_scenario(), p) for p in leaves(POINTS)]


def test_the_full_scenario_is_valid_and_names_every_number_of_the_schema() -> None:
    """FULL sets every number and switch of the schema (so the test below covers them all),
    and each is declared strict."""
    from pydantic import BaseModel

    from footplan.scenario import schema

    scenario_from_dict(FULL)
    scenario_from_dict(points_scenario())
    named = {q for _, path in CASES for q in path if isinstance(q, str)}
    models = [
        m
        for m in vars(schema).values()
        if isinstance(m, type) and issubclass(m, BaseModel) and m.__module__ == schema.__name__
    ]
    for model in models:
        for name, info in model.model_fields.items():
            text = str(info.annotation)
            if ("float" in text or "bool" in text) and name != "blend":
                assert name in named, f"{model.__name__}.{name} is not tested"
                assert "Strict(strict=True)" in text + str(info.metadata), (
                    f"{model.__name__}.{name} is not strict: {text}"
                )


@pytest.mark.parametrize(("data", "path"), CASES, ids=[field_path(p) for _, p in CASES])
@pytest.mark.parametrize("kind", ["bool", "string"])
def test_numbers_and_switches_are_not_coerced(
    data: dict[str, Any], path: tuple[str | int, ...], kind: str
) -> None:
    value = _value_at(data, path)
    if isinstance(value, bool):
        wrong: Any = int(value) if kind == "bool" else str(value).lower()
        expected = "Input should be a valid boolean"
    else:
        wrong = value > 0 if kind == "bool" else str(value)
        expected = "Input should be a valid number"
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(replaced(data, path, wrong), source="s.toml")
    assert f"{field_path(path)}: {expected}" in info.value.message


def _value_at(data: Any, path: tuple[str | int, ...]) -> Any:
    for part in path:
        data = data[part]
    return data


def test_a_bool_apex_velocity_is_refused_by_the_cli(tmp_path: Path) -> None:
    path = scenario_file(tmp_path / "s.toml")
    path.write_text(path.read_text().replace("apex_velocity = 0.4", "apex_velocity = true"))
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert "steps[2].apex_velocity: Input should be a valid number" in result.stderr
    path.write_text(path.read_text().replace("x = 0.5", 'x = "0.5"'))
    assert "steps[1].x: Input should be a valid number" in invoke("check", path).stderr


# ---------------------------------------------------------------------------------------------
# 2. Strict input: duplicate keys


@pytest.mark.parametrize(
    ("suffix", "text", "fragment"),
    [
        (
            ".yaml",
            "name: a\nname: b\nsteps: []\n",
            "duplicate key 'name' on line 2 (first given on line 1)",
        ),
        (
            ".yaml",
            "steps:\n  - x: 0\n    apex_velocity: 0.5\n    x: 1\n",
            "duplicate key 'x' on line 4 (first given on line 2)",
        ),
        (".yaml", "steps: [{x: 0, x: 1}]\n", "duplicate key 'x' on line 1 (first given on line 1)"),
        (".json", '{"name": "a", "steps": [], "name": "b"}', "duplicate key 'name'"),
        (".json", '{"steps": [{"x": 0, "x": 1}]}', "duplicate key 'x'"),
    ],
)
def test_duplicate_keys_are_refused(tmp_path: Path, suffix: str, text: str, fragment: str) -> None:
    path = tmp_path / f"s{suffix}"
    path.write_text(text, encoding="utf-8")
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert fragment in result.stderr
    assert result.stderr.count("\n") <= 2  # one message (and a fix at most)


def test_yaml_merge_keys_still_override(tmp_path: Path) -> None:
    """A merged (``<<``) key may be overridden, as YAML defines; a key twice is still refused."""
    step = "{x: 0.0, y: -0.1, z: 0.0, apex_velocity: 0.5}"
    text = f"base: &b {step}\nsteps:\n  - *b\n  - {{<<: *b, x: 0.5}}\n"
    path = tmp_path / "s.yaml"
    path.write_text(text.replace("base:", "generator:"), encoding="utf-8")
    assert load_scenario(path).steps[1].x == 0.5
    path.write_text(text.replace("base:", "generator:") + "name: a\nname: b\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match="duplicate key 'name'"):
        load_scenario(path)


# ---------------------------------------------------------------------------------------------
# 2. Strict input: command-line options


def test_a_negative_seed_is_an_error_message() -> None:
    result = invoke("generate", "rough", "--seed", "-1")
    assert result.exit_code == 2, result.output
    assert "--seed must be a whole number within [0, 2^63 - 1], not -1" in result.stderr
    assert invoke("generate", "rough", "--seed", str(2**63)).exit_code == 2
    assert invoke("generate", "rough", "--seed", "0", "--steps", "3").exit_code == 0


OUT_COMMANDS = [
    ["plan", "{s}"],
    ["plot", "{s}"],
    ["report", "{s}"],
    ["compare-human"],
    ["replan", "{s}", "--at", "0.5", "--com", "0.1,0.5,0,0"],
    ["push", "{s}", "--at", "0.5", "--dv", "0.1,0"],
    ["push-map", "{s}", "--at", "0.5", "--dv-range", "0,0.1,0,0.1"],
    ["simulate", "{s}"],
    ["animate", "{s}"],
    ["sweep", "{s}"],
    ["sweep-plot", "{s}", "--x", "a"],
]


@pytest.mark.parametrize("command", OUT_COMMANDS, ids=[c[0] for c in OUT_COMMANDS])
@pytest.mark.parametrize("out", ["", "  "])
def test_an_empty_out_is_refused_by_every_command(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, command: list[str], out: str
) -> None:
    source = scenario_file(tmp_path / "s.toml")
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    result = invoke(*[a.format(s=source) for a in command], "--out", out)
    assert result.exit_code == 2, result.output
    assert "Invalid value for '--out'" in result.output
    assert "must name a path, not an empty string" in result.output
    assert list(work.iterdir()) == []  # nothing written into the current directory


PATH_COMMANDS = [
    ["plan", "{p}", "--out", "o"],
    ["check", "{p}"],
    ["plot", "{p}"],
    ["gait-metrics", "{p}"],
    ["replan", "{p}", "--at", "0.5", "--com", "0.1,0.5,0,0", "--out", "o"],
    ["sweep", "{p}", "--out", "o"],
    ["sweep-plot", "{p}", "--x", "a", "--out", "o.png"],
]


@pytest.mark.parametrize("command", PATH_COMMANDS, ids=[c[0] for c in PATH_COMMANDS])
def test_an_empty_path_argument_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, command: list[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    result = invoke(*[a.format(p="") for a in command])
    assert result.exit_code == 2, result.output
    assert "must name a path, not an empty string" in result.output
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# 2. Strict input: what a scenario or grid file may be


def grid_scenario(tmp_path: Path, grid_name: str) -> Path:
    path = scenario_file(tmp_path / "g.toml")
    path.write_text(
        path.read_text()
        + f'\n[terrain.grid]\nx0 = -0.5\ny0 = -0.5\ndx = 0.5\ndy = 0.5\nfile = "{grid_name}"\n',
        encoding="utf-8",
    )
    return path


def test_a_directory_is_not_a_scenario_or_grid_file(tmp_path: Path) -> None:
    (tmp_path / "d.toml").mkdir()
    result = invoke("check", tmp_path / "d.toml")
    assert result.exit_code == 2, result.output
    assert "d.toml: is a directory, not a scenario file" in result.stderr
    (tmp_path / "heights.csv").mkdir()
    result = invoke("check", grid_scenario(tmp_path, "heights.csv"))
    assert result.exit_code == 2, result.output
    assert "terrain.grid.file" in result.stderr
    assert "heights.csv): is a directory, not a grid file" in result.stderr


def run_cli(*args: str | Path, cwd: Path, **env: str) -> subprocess.CompletedProcess[str]:
    """The console script in a subprocess: a read that never ends fails by the timeout."""
    return subprocess.run(
        [str(Path(sys.executable).parent / "footplan"), *(str(a) for a in args)],
        cwd=cwd,
        env={**os.environ, "COLUMNS": "10000", **env},
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "grid-dev-zero"])
def test_fifos_and_devices_are_refused_without_reading(tmp_path: Path, kind: str) -> None:
    if kind == "fifo":
        os.mkfifo(tmp_path / "s.toml")  # no writer: reading it would wait for ever
        target, expected = tmp_path / "s.toml", "s.toml: is a FIFO (named pipe), not a scenario"
    elif kind == "dev-zero":
        (tmp_path / "s.yaml").symlink_to("/dev/zero")  # endless: reading it would never end
        target, expected = tmp_path / "s.yaml", "s.yaml: is a character device, not a scenario"
    else:
        (tmp_path / "g.csv").symlink_to("/dev/zero")
        target, expected = grid_scenario(tmp_path, "g.csv"), "is a character device, not a grid"
    proc = run_cli("check", target, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert expected in proc.stderr
    assert "Traceback" not in proc.stderr


def test_files_past_the_size_cap_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = scenario_file(tmp_path / "s.toml")
    size = path.stat().st_size
    monkeypatch.setenv("FOOTPLAN_MAX_INPUT_MB", str((size - 1) / 1e6))
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert f"s.toml: the scenario file holds {size / 1e6:g} MB, past the cap of" in result.stderr
    assert "FOOTPLAN_MAX_INPUT_MB=1" in result.stderr
    monkeypatch.setenv("FOOTPLAN_MAX_INPUT_MB", str(size / 1e6))
    assert invoke("check", path).exit_code == 0  # at the cap: read
    # a grid file past the cap, the scenario under it
    (tmp_path / "h.csv").write_text("0,0\n0,0\n" + "#" * 2000 + "\n", encoding="utf-8")
    grid = grid_scenario(tmp_path, "h.csv")
    monkeypatch.setenv("FOOTPLAN_MAX_INPUT_MB", str((grid.stat().st_size + 10) / 1e6))
    result = invoke("check", grid)
    assert result.exit_code == 2, result.output
    assert "terrain.grid.file" in result.stderr
    assert "the grid file holds" in result.stderr


def test_the_read_is_bounded_even_when_the_size_lies(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """/proc files say they are empty; the reader takes at most cap + 1 bytes of one."""
    from footplan.io import scenario_file as module

    (tmp_path / "s.toml").symlink_to("/proc/self/maps")  # a regular file of size 0, kB long
    monkeypatch.setenv("FOOTPLAN_MAX_INPUT_MB", "0.0001")  # 100 bytes
    read: list[int] = []
    real_read = os.read

    def counting_read(fd: int, n: int) -> bytes:
        data = real_read(fd, n)
        read.append(len(data))
        return data

    monkeypatch.setattr(module.os, "read", counting_read)
    with pytest.raises(InputLimitError) as info:
        load_scenario(tmp_path / "s.toml")
    assert sum(read) == 101
    assert info.value.limit == 0.0001
    assert info.value.variable == "FOOTPLAN_MAX_INPUT_MB"


@pytest.mark.parametrize("value", ["abc", "0", "-5", "nan", "inf"])
def test_a_cap_set_to_nonsense_is_an_error_naming_the_variable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, value: str
) -> None:
    path = scenario_file(tmp_path / "s.toml")
    for variable in ("FOOTPLAN_MAX_INPUT_MB", "FOOTPLAN_MAX_STEPS"):
        monkeypatch.setenv(variable, value)
        result = invoke("check", path)
        assert result.exit_code == 2, result.output
        assert f"environment variable {variable}: must be a positive" in result.stderr
        assert repr(value) in result.stderr
        monkeypatch.delenv(variable)


# ---------------------------------------------------------------------------------------------
# 3. Caps on steps and grid cells


def test_the_step_cap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    many = {"steps": [{"x": 0.01 * k, "z": 0.0, "apex_velocity": 0.5} for k in range(100_001)]}
    many["steps"][0]["y"] = -0.05
    with pytest.raises(InputLimitError) as info:
        scenario_from_dict(many, source="big.json")  # the default cap: 100,000
    assert info.value.message == (
        "big.json: steps: the scenario lists 100,001 steps, past the cap of 100,000 steps"
    )
    assert info.value.remedy is not None
    assert "FOOTPLAN_MAX_STEPS=100001" in info.value.remedy
    assert len(scenario_from_dict(rough_blocks(10_000, 1)).steps) == 10_000  # below: loads
    path = scenario_file(tmp_path / "s.toml")
    monkeypatch.setenv("FOOTPLAN_MAX_STEPS", "2")
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert "steps: the scenario lists 3 steps, past the cap of 2 steps" in result.stderr
    assert "FOOTPLAN_MAX_STEPS=3" in result.stderr
    monkeypatch.setenv("FOOTPLAN_MAX_STEPS", "3")
    assert invoke("check", path).exit_code == 0


def test_the_grid_cap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    inline = copy.deepcopy(FULL)
    inline["terrain"]["grid"]["heights"] = [[0.0] * 3 for _ in range(4)]
    monkeypatch.setenv("FOOTPLAN_MAX_GRID_CELLS", "11")
    with pytest.raises(InputLimitError) as info:
        scenario_from_dict(inline, source="s.json")
    assert info.value.message == (
        "s.json: terrain.grid.heights: the grid (4 × 3) has 12 cells, past the cap of 11 cells"
    )
    assert info.value.remedy is not None and "FOOTPLAN_MAX_GRID_CELLS=12" in info.value.remedy
    (tmp_path / "h.csv").write_text("0,0,0\n" * 4, encoding="utf-8")
    path = grid_scenario(tmp_path, "h.csv")
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert "terrain.grid.file: the grid (4 × 3) has 12 cells, past the cap of 11" in result.stderr
    monkeypatch.setenv("FOOTPLAN_MAX_GRID_CELLS", "12")
    scenario_from_dict(inline)
    assert invoke("check", path).exit_code == 0


def test_the_caps_defaults() -> None:
    from footplan.scenario import limits

    assert (limits.INPUT_FILE_MB.default, limits.STEPS.default, limits.GRID_CELLS.default) == (
        64,
        100_000,
        4_000_000,
    )
    assert issubclass(InputLimitError, footplan.ScenarioError)
    assert issubclass(footplan.InputFileError, footplan.ScenarioError)


def test_a_key_with_a_newline_cannot_fake_a_line_of_the_message(tmp_path: Path) -> None:
    path = tmp_path / "s.json"
    path.write_text(
        '{"steps": [{"x": 0, "y": 0, "z": 0, "apex_velocity": 0.5}, '
        '{"x": 1, "z": 0, "apex_velocity": 0.5}], "a\\nok: fine\\u001b": 1}',
        encoding="utf-8",
    )
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert "  'a\\nok: fine\\x1b': Extra inputs are not permitted\n" in result.stderr
    assert not any(line.startswith("ok") for line in result.output.splitlines())


@pytest.mark.parametrize("name", ["g\u0000.csv", "g\n.csv", " "])
def test_a_grid_file_name_with_control_characters_is_an_error(tmp_path: Path, name: str) -> None:
    path = tmp_path / "g.json"
    path.write_text(
        json.dumps(
            {
                "steps": [{"x": 0, "y": 0, "apex_velocity": 0.5}, {"x": 1, "apex_velocity": 0.5}],
                "terrain": {"grid": {"x0": 0, "y0": 0, "dx": 1, "dy": 1, "file": name}},
            }
        ),
        encoding="utf-8",
    )
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert f"terrain.grid.file: must be a file name, not {shown(repr(name))}" in result.stderr


@settings(max_examples=300)
@given(st.text(alphabet=st.characters(codec=None), max_size=60))
def test_any_text_is_printed_exactly_as_shown(value: str) -> None:
    """Whatever a user string holds, the console prints :func:`shown` of it, character for
    character (no markup, emoji or highlighting applied, nothing dropped), and no control
    character reaches the terminal."""
    from rich.console import Console

    from footplan.cli.console import say

    buffer = io.StringIO()
    console = Console(file=buffer, width=40, color_system=None, force_terminal=False)
    say(value, console=console)
    assert buffer.getvalue() == shown(value) + "\n"
    assert not any(
        unicodedata.category(c) == "Cc"
        or c in "\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069"
        for c in buffer.getvalue()[:-1]
    )
