"""``footplan replan``, ``push`` and ``push-map`` (``docs/method.md`` §11): outputs with the
same contract as ``footplan plan``, a replanned directory re-read by the other commands, exit
codes (0 ok, 1 not recoverable, 2 invalid input) and one message naming the option, never a
traceback."""

from __future__ import annotations

import json
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest
from typer.testing import CliRunner

import footplan
from footplan.cli.app import app
from footplan.io.plan_dir import load_plan
from footplan.io.plan_json import plan_to_dict

runner = CliRunner()
FOOTPLAN = Path(sys.executable).parent / "footplan"


@cache
def nominal_dir(tmp_root: str) -> Path:
    out = Path(tmp_root) / "nominal"
    result = runner.invoke(app, ["plan", "--out", str(out), "-q"])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, footplan.Plan]:
    root = tmp_path_factory.mktemp("replan")
    out = nominal_dir(str(root))
    return out, footplan.plan(footplan.default_scenario())


def _state(plan: footplan.Plan, t: float) -> str:
    tr = plan.sample_times([t])
    x, vx = float(tr.com_position[0, 0]), float(tr.com_velocity[0, 0])
    y, vy = float(tr.com_position[0, 1]), float(tr.com_velocity[0, 1])
    return f"{x!r},{vx + 0.15!r},{y!r},{vy!r}"


T_PUSH = 1.892  # 95 % of step 2's single support: a push of +0.15 m/s needs a timing change


def test_replan_writes_a_plan_directory_that_the_other_commands_read(planned, tmp_path):
    source, plan = planned
    out = tmp_path / "replanned"
    result = runner.invoke(
        app,
        [
            "replan",
            str(source),
            "--at",
            str(T_PUSH),
            "--com",
            _state(plan, T_PUSH),
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "outcome: timing" in result.output
    assert {p.name for p in out.iterdir()} == {"plan.json", "trajectory.csv", "scenario.json"}
    data = json.loads((out / "plan.json").read_text())
    assert data["replanned_from"]["time_s"] == T_PUSH
    assert data["replanned_from"]["step"] == 2
    assert data["adjustments"][0]["kind"] == "timing"
    rows = (out / "trajectory.csv").read_text().splitlines()
    assert rows[0].startswith("t,com_x")
    assert float(rows[1].split(",")[0]) == pytest.approx(T_PUSH, abs=1e-6)
    # the directory is the scenario replanned again: plot and load read the replanned plan
    again = load_plan(out)
    assert again.replanned_from is not None and again.replanned_from.time_s == T_PUSH
    assert plan_to_dict(again)["steps"] == data["steps"]
    assert runner.invoke(app, ["gait-metrics", str(out)]).exit_code in (0, 1)


def test_replan_with_a_horizon_plans_the_next_steps_only(planned, tmp_path):
    source, plan = planned
    out = tmp_path / "short"
    result = runner.invoke(
        app,
        [
            "replan",
            str(source),
            "--at",
            str(T_PUSH),
            "--com",
            _state(plan, T_PUSH),
            "--out",
            str(out),
            "--horizon",
            "2",
            "-q",
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads((out / "plan.json").read_text())
    assert [s["index"] for s in data["steps"]] == [0, 1, 2, 3, 4]
    assert data["replanned_from"]["horizon"] == 2


def test_push_writes_both_plans_and_the_figure(planned, tmp_path):
    source, _ = planned
    out = tmp_path / "push"
    result = runner.invoke(
        app, ["push", str(source), "--at", str(T_PUSH), "--dv", "0.15,0.02", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert (out / "push.png").stat().st_size > 10_000
    for name in ("nominal", "recovered"):
        assert (out / name / "plan.json").is_file() and (out / name / "trajectory.csv").is_file()
    assert json.loads((out / "nominal" / "plan.json").read_text())["replanned_from"] is None


def test_push_map_classifies_a_grid_of_pushes(planned, tmp_path):
    source, _ = planned
    out = tmp_path / "map"
    result = runner.invoke(
        app,
        [
            "push-map",
            str(source),
            "--at",
            str(T_PUSH),
            "--dv-range",
            "-0.2,0.6,-0.3,0.3",
            "--grid",
            "3,3",
            "--out",
            str(out),
            "--no-contacts",
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads((out / "recovery_map.json").read_text())
    assert data["dvx"] == [-0.2, 0.2, 0.6] and data["dvy"] == [-0.3, 0.0, 0.3]
    outcomes = {(p["dvx"], p["dvy"]): p["outcome"] for p in data["pushes"]}
    assert outcomes[(-0.2, 0.0)] == "as planned"
    assert outcomes[(0.2, 0.0)] == "timing"
    assert sum(data["counts"].values()) == 9
    assert (out / "recovery_map.png").stat().st_size > 10_000
    assert "recovery map" in result.output


def test_a_push_that_cannot_be_recovered_exits_1(planned, tmp_path):
    source, _ = planned
    result = runner.invoke(
        app,
        [
            "push",
            str(source),
            "--at",
            str(T_PUSH),
            "--dv",
            "0.0,-0.6",
            "--out",
            str(tmp_path / "p"),
        ],
    )
    assert result.exit_code == 1, result.output
    assert "infeasible plan" in result.output and "capture point" in result.output
    assert "Traceback" not in result.output


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--at", "2.0", "--com", "1.3,1.0,0.0,0.1"], "--at: t = 2.0000 s is inside the dual"),
        (["--at", "99", "--com", "1.3,1.0,0.0,0.1"], "--at: t = 99.0000 s is outside"),
        (["--at", str(T_PUSH), "--com", "1.3,1.0"], "--com: must be 4 finite numbers"),
        (["--at", str(T_PUSH), "--com", "1.3,-1.0,0,0"], "--com: ẋ = -1.0 m/s"),
        (["--at", str(T_PUSH), "--com", "1.3,nan,0,0"], "--com: must be 4 finite numbers"),
        (["--at", str(T_PUSH), "--com", "1.3,1.0,0,0", "--horizon", "0"], "--horizon"),
        (["--at", str(T_PUSH), "--com", "1.3,1.0,0,0", "--adjust", "fly"], "--adjust: unknown"),
        (["--at", str(T_PUSH), "--com", "1.3,1.0,0,0", "--rate", "0"], "--rate"),
    ],
)
def test_replan_bad_input_names_the_option_and_exits_2(planned, tmp_path, args, words):
    source, _ = planned
    result = runner.invoke(app, ["replan", str(source), *args, "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert words in " ".join(result.output.split())
    assert "Traceback" not in result.output
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--dv-range", "0.5,-0.5,0,0"], "--dv-range: each minimum"),
        (["--dv-range", "0,1"], "--dv-range: must be 4"),
        (["--dv-range", "0,1,0,1", "--grid", "0,3"], "--grid"),
        (["--dv-range", "0,1,0,1", "--grid", "2.5,3"], "--grid"),
    ],
)
def test_push_map_bad_input_exits_2(planned, tmp_path, args, words):
    source, _ = planned
    result = runner.invoke(
        app, ["push-map", str(source), "--at", str(T_PUSH), *args, "--out", str(tmp_path / "m")]
    )
    assert result.exit_code == 2, result.output
    assert words in " ".join(result.output.split())


def test_push_inside_dual_support_exits_2_before_writing(planned, tmp_path):
    source, _ = planned
    result = runner.invoke(
        app, ["push", str(source), "--at", "2.0", "--dv", "0.1,0", "--out", str(tmp_path / "p")]
    )
    assert result.exit_code == 2
    assert "single support of step 2" in " ".join(result.output.split())
    assert not (tmp_path / "p").exists()


def test_the_console_script_reports_without_a_traceback(planned, tmp_path):
    """The installed script in a real process: one error line and its fix on stderr."""
    source, _ = planned
    proc = subprocess.run(
        [
            str(FOOTPLAN),
            "replan",
            str(source),
            "--at",
            "2.0",
            "--com",
            "1,1,0,0",
            "--out",
            str(tmp_path / "x"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: --at:")
    assert "fix:" in proc.stderr and "Traceback" not in proc.stderr
