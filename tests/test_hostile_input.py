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

from pathlib import Path

import pytest
from typer.testing import CliRunner, Result

from footplan.cli.app import app

runner = CliRunner()

# Rich markup (a closing tag with no opening one raises MarkupError; a known tag is silently
# swallowed; an emoji code is replaced), an ANSI escape, NUL, CR, DEL, a C1 code and a bidi
# override: what each must look like on the console.
HOSTILE = "a[/x]b [bold]B[/bold] :smile: \x1b[31mR\x00N\rC\x7fD\x9bE\u202eF"
HOSTILE_SHOWN = "a[/x]b [bold]B[/bold] :smile: \\x1b[31mR\\x00N\\x0dC\\x7fD\\x9bE\\u202eF"
RAW_CONTROLS = ("\x1b", "\x00", "\r", "\x7f", "\x9b", "\u202e")

SCENARIO = """\
name = {name}

[[steps]]
x = 0.0
y = -0.1
z = 0.0
apex_velocity = 0.5

[[steps]]
x = 0.5
z = 0.1
apex_velocity = 0.5

[[steps]]
x = 1.0
z = 0.0
apex_velocity = 0.4
"""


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


def invoke(*args: str | Path) -> Result:
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"uncaught {type(result.exception).__name__}: {result.exception}\n{result.output}"
    )
    assert "Traceback" not in result.output
    return result


def assert_safe(text: str) -> None:
    for c in RAW_CONTROLS:
        assert c not in text, f"raw {c!r} reached the console: {text!r}"


def scenario_file(path: Path, name: str = "walk") -> Path:
    path.write_text(SCENARIO.format(name=toml_string(name)), encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------
# 1. Text safety


def test_hostile_scenario_name_is_printed_whole_and_escaped(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = invoke("plan", scenario_file(tmp_path / "s.toml", HOSTILE), "--out", out)
    assert result.exit_code == 0, result.output
    assert HOSTILE_SHOWN in result.stdout  # the summary table's title
    assert_safe(result.output)


def test_hostile_key_and_value_are_printed_whole_and_escaped(tmp_path: Path) -> None:
    """An unknown key, a wrong value and the program's own bracketed words ("[terrain]") in
    one message: none of it lost, no control character raw."""
    path = scenario_file(tmp_path / "s.toml")
    text = f"{toml_string(HOSTILE)} = 1\n" + path.read_text()
    text += f"\n[com_surface]\nblend = {toml_string('[/x][bold]w')}\n"
    path.write_text(text, encoding="utf-8")
    result = invoke("check", path)
    assert result.exit_code == 2, result.output
    assert f"{HOSTILE_SHOWN}: Extra inputs are not permitted" in result.stderr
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
    from footplan.cli.console import shown

    controls = [chr(c) for c in (*range(0x20), *range(0x7F, 0xA0))]
    controls += ["\u061c", "\u200e", "\u200f", "\u2028", "\u2029", *map(chr, range(0x202A, 0x202F))]
    controls += [chr(c) for c in range(0x2066, 0x206A)]
    for c in controls:
        code = f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}"
        assert shown(f"a{c}b") == f"a{code}b"
    assert shown("line\n  next\ttab", layout=True) == "line\n  next\ttab"
    assert shown("plain [x] é ✓ \\") == "plain [x] é ✓ \\"
