"""The ``footplan`` command line: outputs, exit codes (0 ok, 1 infeasible, 2 invalid input), and
that no Python traceback ever reaches the user.

Most tests use typer's in-process ``CliRunner`` (fast); a few run the installed console script
in a real subprocess to see exactly what reaches stderr.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner, Result

import footplan
from footplan.cli.app import app
from footplan.io.plan_json import plan_to_dict
from footplan.io.toml_writer import to_toml
from footplan.scenario.schema import default_scenario

from .cli_runner import invoke
from .scenarios import two_blocks_toml

DEFAULT = default_scenario()  # what `footplan plan` uses without a file

FOOTPLAN = Path(sys.executable).parent / "footplan"
# The documented columns of trajectory.csv, in this order. (The working tree is extending the
# file with contact-force columns *after* these, so only this prefix is pinned down here.)
CSV_HEADER = "t,com_x,com_y,com_z,com_vx,com_vy,com_vz,com_ax,com_ay,com_az,stance"
CORE_COLUMNS = CSV_HEADER.split(",")

runner = CliRunner()

VALID_TOML = two_blocks_toml()

# Flat ground: leaving apex 0 at 0.5 m/s the CoM cannot reach apex 1 at 3 m/s (docs/method.md §5:
# too slow).
INFEASIBLE_TOML = """\
name = "too-slow"

[[steps]]
x = 0.0
y = -0.1
z = 0.0
apex_velocity = 0.5

[[steps]]
x = 0.5
z = 0.0
apex_velocity = 3.0

[com_surface]
points = [[-1.0, 1.0], [10.0, 1.0]]
"""


@pytest.fixture(autouse=True)
def _wide_console(monkeypatch: pytest.MonkeyPatch) -> None:
    # rich wraps at 80 columns when not on a terminal; long tmp paths would be split
    monkeypatch.setenv("COLUMNS", "10000")


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def run_subprocess(*args: str | Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COLUMNS": "10000"}
    return subprocess.run(
        [str(FOOTPLAN), *(str(a) for a in args)],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def read_csv(path: Path) -> tuple[list[str], list[list[float]]]:
    """The header and, for every row, the values of :data:`CORE_COLUMNS` as floats."""
    with path.open(newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        raw = list(reader)
    assert all(len(r) == len(header) for r in raw)
    return header, [[float(v) for v in r[: len(CORE_COLUMNS)]] for r in raw]


def check_header(header: list[str]) -> None:
    assert header[: len(CORE_COLUMNS)] == CORE_COLUMNS, header
    assert len(set(header)) == len(header)


def assert_outputs(out: Path) -> None:
    """Both outputs are regular files and no temporary file of the atomic write is left."""
    names = {p.name for p in out.iterdir()}
    assert {"plan.json", "trajectory.csv"} <= names, names
    assert (out / "plan.json").is_file()
    assert (out / "trajectory.csv").is_file()
    assert not [n for n in names if n.startswith(".") or n.endswith(".tmp")], names


def lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


# --------------------------------------------------------------------------- plan: outputs


@pytest.fixture(scope="module")
def default_plan(tmp_path_factory: pytest.TempPathFactory) -> tuple[Result, Path]:
    out = tmp_path_factory.mktemp("default") / "out"
    mp = pytest.MonkeyPatch()
    mp.setenv("COLUMNS", "10000")
    try:
        result = invoke("plan", "--out", out, "--rate", "200")
    finally:
        mp.undo()
    return result, out


def test_plan_default_exits_0_and_writes_both_files(default_plan: tuple[Result, Path]) -> None:
    result, out = default_plan
    assert result.exit_code == 0, result.output
    assert_outputs(out)
    # the summary names both files and the rate
    assert str(out / "plan.json") in result.stdout
    assert str(out / "trajectory.csv") in result.stdout
    assert "200 Hz" in result.stdout
    assert DEFAULT.name in result.stdout
    assert result.stderr == ""


def test_plan_json_content(default_plan: tuple[Result, Path]) -> None:
    _, out = default_plan
    data = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    spec = DEFAULT.steps
    n = len(spec)
    assert n >= 2
    assert data["footplan_version"] == footplan.__version__
    assert isinstance(data["compute_time_s"], float)
    assert 0.0 < data["compute_time_s"] < 60.0
    assert data["method"] == "exact"
    assert len(data["steps"]) == n
    assert len(data["transitions"]) == n - 1

    sides = []
    for k, (step, given_step) in enumerate(zip(data["steps"], spec, strict=True)):
        foot = step["foot_position_world"]
        assert len(foot) == 3
        assert all(isinstance(c, float) and math.isfinite(c) for c in foot)
        assert foot[0] == pytest.approx(given_step.x)
        if given_step.z is not None:  # else read from the terrain
            assert foot[2] == pytest.approx(given_step.z)
        assert step["side"] in ("left", "right")
        sides.append(step["side"])
        assert step["apex_velocity"] == pytest.approx(given_step.apex_velocity)
        assert step["index"] == k
    assert data["steps"][0]["foot_position_world"][1] == pytest.approx(spec[0].y)
    assert all(a != b for a, b in itertools.pairwise(sides)), sides

    apex = [s["apex_time_s"] for s in data["steps"]]
    assert apex[0] == 0.0
    assert all(b > a for a, b in itertools.pairwise(apex))
    assert data["duration_s"] == pytest.approx(apex[-1])

    for k, tr in enumerate(data["transitions"]):
        assert tr["from_step"] == k
        assert tr["to_step"] == k + 1
        # the switch lies between the two footholds and the two apex times
        assert spec[k].x < tr["switch_x"] < spec[k + 1].x
        assert apex[k] < tr["switch_time_s"] < apex[k + 1]
        assert tr["switch_velocity"] > 0.0
        assert tr["duration_s"] == pytest.approx(apex[k + 1] - apex[k])

    # the CLI writes what the library computes for the same scenario
    ref = plan_to_dict(footplan.plan(DEFAULT))
    assert apex == pytest.approx([s["apex_time_s"] for s in ref["steps"]], abs=1e-9)
    assert [s["foot_position_world"] for s in data["steps"]] == [
        pytest.approx(s["foot_position_world"], abs=1e-9) for s in ref["steps"]
    ]
    assert [t["switch_x"] for t in data["transitions"]] == pytest.approx(
        [t["switch_x"] for t in ref["transitions"]], abs=1e-9
    )


def test_trajectory_csv_at_200_hz(default_plan: tuple[Result, Path]) -> None:
    _, out = default_plan
    data = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    duration = data["duration_s"]
    header, rows = read_csv(out / "trajectory.csv")
    check_header(header)
    assert (out / "trajectory.csv").read_text(encoding="utf-8").startswith(CSV_HEADER)
    t = [r[0] for r in rows]
    assert t[0] == 0.0
    assert t[-1] == pytest.approx(duration, abs=1e-6)
    assert all(b > a for a, b in itertools.pairwise(t))
    gaps = [b - a for a, b in itertools.pairwise(t)]
    assert all(g == pytest.approx(0.005, abs=2e-6) for g in gaps[:-1])
    assert 0.0 < gaps[-1] <= 0.005 + 2e-6
    assert len(rows) in (math.floor(duration * 200 + 1e-9) + 1, math.floor(duration * 200) + 2)

    # apex 0: the CoM is over foot 0 at its apex velocity; the end is apex n-1
    spec = DEFAULT.steps
    assert rows[0][1] == pytest.approx(spec[0].x)
    assert rows[0][4] == pytest.approx(spec[0].apex_velocity)
    assert rows[-1][1] == pytest.approx(spec[-1].x, abs=1e-6)
    assert rows[-1][4] == pytest.approx(spec[-1].apex_velocity, abs=1e-6)
    # the stance column counts up through every foot, one at a time
    stance = [int(r[10]) for r in rows]
    assert all(float(s) == r[10] for s, r in zip(stance, rows, strict=True))
    assert stance[0] == 0
    assert stance[-1] == len(spec) - 1
    assert all(b - a in (0, 1) for a, b in itertools.pairwise(stance))
    assert sorted(set(stance)) == list(range(len(spec)))
    # the CoM moves forward
    assert all(r[4] > 0.0 for r in rows)


def test_default_rate_is_1000_hz(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert invoke("plan", "-q", "--out", out).exit_code == 0
    _, rows = read_csv(out / "trajectory.csv")
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(rows)]
    assert all(g == pytest.approx(1e-3, abs=2e-6) for g in gaps[:-1])


def test_quiet_prints_nothing(tmp_path: Path) -> None:
    result = invoke("plan", "--quiet", "--out", tmp_path / "o")
    assert result.exit_code == 0
    assert result.output == ""
    assert (tmp_path / "o" / "plan.json").is_file()


def test_plan_from_file(tmp_path: Path) -> None:
    scenario = write(tmp_path / "s.toml", VALID_TOML)
    out = tmp_path / "nested" / "out"  # parents are created
    result = invoke("plan", scenario, "--out", out, "-q")
    assert result.exit_code == 0, result.output
    data = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    assert data["scenario_name"] == "two-blocks"
    assert [s["foot_position_world"][0] for s in data["steps"]] == pytest.approx([0.0, 0.5, 1.0])
    assert [s["foot_position_world"][2] for s in data["steps"]] == pytest.approx([0.0, 0.1, 0.0])


def test_plan_overwrites_previous_output(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert invoke("plan", "-q", "--out", out, "--rate", "10").exit_code == 0
    first = (out / "trajectory.csv").read_text(encoding="utf-8")
    assert invoke("plan", "-q", "--out", out, "--rate", "50").exit_code == 0
    second = (out / "trajectory.csv").read_text(encoding="utf-8")
    assert len(second.splitlines()) > 4 * (len(first.splitlines()) - 1)
    # no temporary files are left behind
    assert_outputs(out)


def test_paper_method_close_to_exact(tmp_path: Path) -> None:
    exact, paper = tmp_path / "exact", tmp_path / "paper"
    assert invoke("plan", "-q", "--out", exact).exit_code == 0
    r = invoke("plan", "-q", "--out", paper, "--method", "paper", "--time-step", "1e-3")
    assert r.exit_code == 0, r.output
    e = json.loads((exact / "plan.json").read_text(encoding="utf-8"))
    p = json.loads((paper / "plan.json").read_text(encoding="utf-8"))
    assert p["method"] == "paper"
    assert p["time_step_s"] == pytest.approx(1e-3)
    assert e["time_step_s"] is None
    te = [s["apex_time_s"] for s in e["steps"]]
    tp = [s["apex_time_s"] for s in p["steps"]]
    assert len(te) == len(tp) == len(DEFAULT.steps)
    assert tp == pytest.approx(te, abs=1e-2)
    for a, b in zip(e["transitions"], p["transitions"], strict=True):
        assert b["switch_x"] == pytest.approx(a["switch_x"], abs=1e-2)
    # the two methods do not give bit-identical results (the option is really used)
    assert tp != te


def test_version() -> None:
    result = invoke("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"footplan {footplan.__version__}"


# --------------------------------------------------------------------------- check


def _snapshot(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("s.toml", VALID_TOML),
        (
            "s.json",
            json.dumps(
                {
                    "steps": [
                        {"x": 0, "y": -0.1, "z": 0, "apex_velocity": 0.5},
                        {"x": 0.5, "z": 0.1, "apex_velocity": 0.5},
                    ]
                }
            ),
        ),
        (
            "s.yaml",
            "steps:\n- {x: 0, y: -0.1, z: 0, apex_velocity: 0.5}\n"
            "- {x: 0.5, z: 0.1, apex_velocity: 0.5}\n",
        ),
    ],
)
def test_check_valid_file_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str, text: str
) -> None:
    scenario = write(tmp_path / name, text)
    monkeypatch.chdir(tmp_path)
    before = _snapshot(tmp_path)
    result = invoke("check", name)
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith(f"ok: {name} is valid and feasible")
    assert re.search(r"\b[23] steps\b", result.stdout)
    assert result.stderr == ""
    assert _snapshot(tmp_path) == before
    assert not (tmp_path / "out").exists()
    assert scenario.read_text(encoding="utf-8") == text


def test_check_paper_method(tmp_path: Path) -> None:
    scenario = write(tmp_path / "s.toml", VALID_TOML)
    result = invoke("check", scenario, "--method", "paper", "--time-step", "1e-3")
    assert result.exit_code == 0, result.output
    assert "valid and feasible" in result.stdout


def test_check_requires_a_file() -> None:
    result = runner.invoke(app, ["check"])
    assert result.exit_code == 2
    assert "Traceback" not in result.output


# --------------------------------------------------------------------------- exit code 2


def _assert_clear_error(result: Result, *fragments: str, max_lines: int = 4) -> None:
    assert result.exit_code == 2, result.output
    assert result.stdout == ""
    err = result.stderr
    assert err.startswith("error: "), err
    assert 1 <= len(lines(err)) <= max_lines, err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def test_invalid_file_exits_2(tmp_path: Path) -> None:
    path = write(
        tmp_path / "bad.toml", VALID_TOML.replace("apex_velocity = 0.4", "apex_velocity = -1")
    )
    result = invoke("check", path)
    _assert_clear_error(result, str(path), "steps[2].apex_velocity", "greater than", "fix:")
    result = invoke("plan", path, "--out", tmp_path / "o")
    _assert_clear_error(result, str(path), "steps[2].apex_velocity")
    assert not (tmp_path / "o").exists()


def test_unknown_field_exits_2(tmp_path: Path) -> None:
    path = write(tmp_path / "typo.toml", VALID_TOML.replace('name = "two-blocks"', "gravty = 9"))
    _assert_clear_error(invoke("check", path), str(path), "gravty", "not permitted")


def test_broken_syntax_exits_2(tmp_path: Path) -> None:
    path = write(tmp_path / "broken.yaml", "steps: [\n  {x: 0\n")
    _assert_clear_error(invoke("check", path), str(path), "invalid YAML")
    path = write(tmp_path / "broken.json", '{"steps": [1, 2,]}')
    _assert_clear_error(invoke("check", path), str(path), "invalid JSON")
    path = write(tmp_path / "broken.toml", "[[steps]\n")
    _assert_clear_error(invoke("check", path), str(path), "invalid TOML")


def test_missing_file_exits_2(tmp_path: Path) -> None:
    path = tmp_path / "nope.toml"
    _assert_clear_error(invoke("check", path), str(path), "file not found", max_lines=1)
    _assert_clear_error(invoke("plan", path, "--out", tmp_path / "o"), "file not found")
    assert not (tmp_path / "o").exists()


def test_directory_and_unknown_suffix_exit_2(tmp_path: Path) -> None:
    d = tmp_path / "dir.toml"
    d.mkdir()
    _assert_clear_error(invoke("check", d), str(d), "directory")
    txt = write(tmp_path / "s.txt", VALID_TOML)
    _assert_clear_error(invoke("check", txt), str(txt), "unknown scenario format '.txt'")


@pytest.mark.parametrize("command", ["plan", "check"])
def test_bad_method_exits_2(tmp_path: Path, command: str) -> None:
    scenario = write(tmp_path / "s.toml", VALID_TOML)
    args: list[str | Path] = [command, scenario, "--method", "rk4"]
    if command == "plan":
        args += ["--out", tmp_path / "o"]
    _assert_clear_error(invoke(*args), "--method", "exact", "paper", max_lines=1)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("rate", ["0", "0.5", "-100", "200000", "nan", "inf"])
def test_bad_rate_exits_2(tmp_path: Path, rate: str) -> None:
    out = tmp_path / "o"
    _assert_clear_error(invoke("plan", "--out", out, "--rate", rate), "--rate", max_lines=1)
    assert not out.exists()


def test_non_numeric_rate_exits_2(tmp_path: Path) -> None:
    result = invoke("plan", "--out", tmp_path / "o", "--rate", "fast")
    assert result.exit_code == 2
    assert "--rate" in result.output
    assert "Invalid value" in result.output
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("time_step", ["0", "1", "-1e-3", "nan"])
def test_bad_time_step_for_paper_exits_2(tmp_path: Path, time_step: str) -> None:
    result = invoke("plan", "--out", tmp_path / "o", "--method", "paper", "--time-step", time_step)
    _assert_clear_error(result, "time_step", "fix:")
    assert not (tmp_path / "o").exists()


def test_out_is_an_existing_file_exits_2(tmp_path: Path) -> None:
    target = write(tmp_path / "taken", "precious\n")
    result = invoke("plan", "--out", target)
    _assert_clear_error(result, str(target), "not a directory", max_lines=1)
    assert target.read_text(encoding="utf-8") == "precious\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_out_below_a_regular_file_exits_2(tmp_path: Path) -> None:
    target = write(tmp_path / "taken", "precious\n")
    result = invoke("plan", "-q", "--out", target / "sub")
    _assert_clear_error(result, "cannot write", max_lines=1)
    assert target.read_text(encoding="utf-8") == "precious\n"


# --------------------------------------------------------------------------- exit code 1


def test_infeasible_transition_exits_1(tmp_path: Path) -> None:
    path = write(tmp_path / "slow.toml", INFEASIBLE_TOML)
    result = invoke("check", path)
    assert result.exit_code == 1, result.output
    assert result.stdout == ""
    err = result.stderr
    assert err.startswith("infeasible plan: ")
    assert "transition 0 → 1" in err
    assert "fix:" in err
    assert "steps[1].apex_velocity" in err
    assert len(lines(err)) <= 4


def test_infeasible_plan_writes_nothing(tmp_path: Path) -> None:
    path = write(tmp_path / "slow.toml", INFEASIBLE_TOML)
    out = tmp_path / "o"
    result = invoke("plan", path, "--out", out)
    assert result.exit_code == 1
    assert "transition 0 → 1" in result.stderr
    assert not out.exists()


def test_infeasible_remedy_fixes_the_transition(tmp_path: Path) -> None:
    """The suggested apex velocity ("e.g. v") really makes transition 0 → 1 exist."""
    path = write(tmp_path / "slow.toml", INFEASIBLE_TOML)
    err = invoke("check", path).stderr
    m = re.search(r"steps\[1\]\.apex_velocity in \(([\d.]+), ([\d.]+)\) m/s, e\.g\. ([\d.]+)", err)
    assert m, err
    low, high, example = (float(g) for g in m.groups())
    assert low < example < high < 3.0
    # wide lateral bounds, so that the lateral solve does not fail instead
    wide = "\n[lateral]\nmin_step_width = -1.0\nmax_step_width = 5.0\n"
    fixed = write(tmp_path / "fixed.toml", INFEASIBLE_TOML.replace("3.0", repr(example)) + wide)
    result = invoke("check", fixed)
    # other checks (friction, ...) may still refuse the plan, but not this transition
    assert result.exit_code in (0, 1), result.output
    assert "transition 0 → 1: the phase curves do not cross" not in result.output
    too_fast = INFEASIBLE_TOML.replace("3.0", repr(high + 0.05)) + wide
    result = invoke("check", write(tmp_path / "fast.toml", too_fast))
    assert result.exit_code == 1
    assert "transition 0 → 1" in result.stderr


def test_surface_not_covering_exits_1(tmp_path: Path) -> None:
    path = write(
        tmp_path / "short.toml",
        INFEASIBLE_TOML.replace("[[-1.0, 1.0], [10.0, 1.0]]", "[[0.2, 1.0], [10.0, 1.0]]").replace(
            "3.0", "0.5"
        ),
    )
    result = invoke("check", path)
    assert result.exit_code == 1
    assert "fix:" in result.stderr
    assert "com_surface" in result.stderr


# --------------------------------------------------------------------------- real subprocesses


def test_subprocess_plan_default(tmp_path: Path) -> None:
    proc = run_subprocess("plan", "--out", "o", "--rate", "100", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr == ""
    header, rows = read_csv(tmp_path / "o" / "trajectory.csv")
    check_header(header)
    assert rows[0][0] == 0.0
    assert json.loads((tmp_path / "o" / "plan.json").read_text(encoding="utf-8"))["steps"]


def test_subprocess_invalid_and_missing(tmp_path: Path) -> None:
    write(tmp_path / "bad.yaml", "- 1\n- 2\n")
    proc = run_subprocess("check", "bad.yaml", cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("error: bad.yaml: ")
    assert "top level" in proc.stderr
    assert proc.stdout == ""
    proc = run_subprocess("plan", "missing.json", cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == "error: missing.json: file not found"
    assert not (tmp_path / "out").exists()


def test_subprocess_infeasible(tmp_path: Path) -> None:
    write(tmp_path / "slow.toml", INFEASIBLE_TOML)
    proc = run_subprocess("check", "slow.toml", cwd=tmp_path)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert "transition 0 → 1" in proc.stderr
    assert "fix:" in proc.stderr


# ------------------------------------------------- huge coordinates (once crashed the planner)

HUGE_X_TOML = (
    INFEASIBLE_TOML.replace("x = 0.5", "x = {x}")
    .replace("points = [[-1.0, 1.0], [10.0, 1.0]]", "auto = {{}}")
    .replace("apex_velocity = 3.0", "apex_velocity = 0.5")
)


@pytest.mark.parametrize("x", ["1e22", "1e300", "-1e300"])
def test_huge_step_length_does_not_crash(tmp_path: Path, x: str) -> None:
    # step 1 at x = 1e22 used to raise ZeroDivisionError in lateral.solve_lateral, and at
    # x = 1e300 ValueError('math domain error') in exact_curve.hyperbolic_time
    path = write(tmp_path / "huge.toml", HUGE_X_TOML.format(x=x))
    result = invoke("check", path)
    assert result.exit_code in (1, 2)
    assert result.stderr.startswith(("error: ", "infeasible plan: "))
    if result.exit_code == 2:
        assert "steps[1].x" in result.stderr


def test_subprocess_huge_step_length_no_traceback(tmp_path: Path) -> None:
    write(tmp_path / "huge.toml", HUGE_X_TOML.format(x="1e300"))
    proc = run_subprocess("check", "huge.toml", cwd=tmp_path)
    assert "Traceback" not in proc.stderr
    assert proc.returncode in (1, 2)


# --------------------------------------------------------------------------- property tests

BASE: dict[str, Any] = {
    "name": "fuzz",
    "steps": [
        {"x": 0.0, "y": -0.1, "z": 0.0, "apex_velocity": 0.5},
        {"x": 0.5, "z": 0.1, "apex_velocity": 0.5},
        {"x": 1.0, "z": 0.0, "apex_velocity": 0.4},
    ],
    "com_surface": {"auto": {"height": 1.1, "dip": 0.03}},
    "lateral": {"max_step_width": 0.6, "first_side": "right"},
    "dual_support": {"enabled": False, "fraction": 0.2},
}


def test_toml_writer_round_trips() -> None:
    import tomllib

    assert tomllib.loads(to_toml(BASE)) == BASE


# Moderate magnitudes only (|v| <= 1e6): the huge-value crash is covered by the xfail above.
BAD_VALUES = st.one_of(
    st.booleans(),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.floats(min_value=-1e6, max_value=1e6),
    st.sampled_from([-1.0, 0.0, 1e-9, 0.05, 25.0, math.nan, math.inf, -math.inf]),
    st.text(max_size=6),
    st.sampled_from(["left", "right", "0.5", ""]),
    st.lists(st.floats(-5, 5), max_size=3),
    st.dictionaries(st.sampled_from(["x", "z", "auto", "height"]), st.floats(-2, 2), max_size=2),
)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    items: Any
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return []
    out: list[tuple[Any, ...]] = []
    for key, child in items:
        out.append((*prefix, key))
        out.extend(_paths(child, (*prefix, key)))
    return out


def _get(node: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        node = node[key]
    return node


@st.composite
def mutated_toml(draw: st.DrawFn) -> str:
    data = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(min_value=0, max_value=3))):
        kind = draw(st.sampled_from(["drop", "replace", "add"]))
        paths = _paths(data)
        if kind == "add":
            dicts = [(), *(p for p in paths if isinstance(_get(data, p), dict))]
            where = draw(st.sampled_from(dicts))
            key = draw(st.sampled_from(["apex_velocty", "gravty", "y", "points", "enabled", "q"]))
            _get(data, where)[key] = draw(BAD_VALUES)
        elif paths:
            path = draw(st.sampled_from(paths))
            parent = _get(data, path[:-1])
            if kind == "drop":
                del parent[path[-1]]
            else:
                parent[path[-1]] = draw(BAD_VALUES)
    return to_toml(data)


def _check_cli_outcome(result: Result) -> None:
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"uncaught {type(result.exception).__name__}: {result.exception}"
    )
    assert result.exit_code in (0, 1, 2), result.output
    assert "Traceback" not in result.output
    if result.exit_code == 0:
        assert "valid and feasible" in result.stdout
    else:
        assert result.stderr.startswith(("error: ", "infeasible plan: ")), result.output


@settings(max_examples=50, deadline=None)
@given(text=mutated_toml())
def test_check_on_mutated_toml_never_crashes(text: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = write(Path(d) / "fuzz.toml", text)
        _check_cli_outcome(runner.invoke(app, ["check", str(path)]))


@settings(max_examples=30, deadline=None)
@given(
    content=st.one_of(
        st.binary(max_size=120),
        st.text(max_size=120).map(str.encode),
        st.sampled_from([b"", b"[[steps]]\n", b"steps = 3", b"{" * 3000, b"- - - -", b"\x00"]),
    ),
    suffix=st.sampled_from([".toml", ".yaml", ".json", ".txt"]),
)
def test_check_on_garbage_never_crashes(content: bytes, suffix: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"garbage{suffix}"
        path.write_bytes(content)
        result = runner.invoke(app, ["check", str(path)])
        _check_cli_outcome(result)
        assert result.exit_code == 2  # garbage is never a valid scenario
