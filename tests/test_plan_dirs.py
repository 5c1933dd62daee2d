"""Plan directories (issue 16 items 4–5, ``docs/outputs.md``): a run writes its whole set or
nothing, never a mix with another run's, never touches files it did not write, and a
directory whose files do not belong together is refused; every JSON output is strict.

The checks of a directory's content here are independent of the reader under test: they hash
the files with :mod:`hashlib`, parse the CSV and compare with plan.json directly.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import multiprocessing
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

import footplan
from footplan.cli.app import app
from footplan.errors import OutputError, PlanDirectoryError
from footplan.io import export
from footplan.io.plan_dir import load_plan

ROOT = Path(__file__).parent.parent
EXAMPLES = ROOT / "examples"
runner = CliRunner()


def walk_toml(name: str, steps: int = 5, length: float = 0.6, apex: float = 0.7) -> str:
    rows = [f'name = "{name}"', "gravity = 9.81", "mass = 60.0", ""]
    for k in range(steps):
        rows += ["[[steps]]", f"x = {length * k:.3f}", f"apex_velocity = {apex}"]
        rows += ["y = -0.05", ""] if k == 0 else [""]
    rows += ["[terrain]", "", "[com_surface.auto]", "height = 1.0", "dip = 0.0", ""]
    return "\n".join(rows)


def walk_yaml(name: str, steps: int = 4, length: float = 0.5, apex: float = 0.6) -> str:
    lines = [f"name: {name}", "steps:"]
    for k in range(steps):
        lines.append(
            f"  - {{x: {length * k:.3f}, apex_velocity: {apex}" + (", y: -0.05}" if k == 0 else "}")
        )
    lines += ["terrain: {}", "com_surface:", "  auto: {height: 1.0, dip: 0.0}", ""]
    return "\n".join(lines)


def plan_cli(*args: object) -> Any:
    return runner.invoke(app, ["plan", "-q", "--rate", "50", *map(str, args)])


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def snapshot(directory: Path) -> dict[str, bytes]:
    """Every file under ``directory`` (relative name → content)."""
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def assert_one_set(out: Path) -> dict[str, Any]:
    """``out`` holds one whole plan set, checked without footplan's reader: the files plan.json
    lists have its SHA-256 and rows, the trajectory ends at the recorded end of the plan, the
    scenario copy names the recorded scenario, and there is a single scenario copy."""
    data = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    files = data["files"]
    for entry in files.values():
        assert sha256(out / entry["name"]) == entry["sha256"], entry["name"]
    rows = (out / files["trajectory"]["name"]).read_text().splitlines()
    assert rows[0].startswith("t,")
    assert len(rows) - 1 == files["trajectory"]["rows"]
    assert float(rows[1].split(",")[0]) == pytest.approx(data["start_time_s"], abs=1e-5)
    assert float(rows[-1].split(",")[0]) == pytest.approx(data["duration_s"], abs=1e-5)
    copy = footplan.load_scenario(out / files["scenario"]["name"])
    assert copy.name == data["scenario_name"]
    assert [p.name for p in out.glob("scenario.*")] == [files["scenario"]["name"]]
    return data


def assert_clean_error(result: Any, *fragments: str, code: int = 2) -> str:
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    for fragment in fragments:
        assert fragment in result.output, (fragment, result.output)
    return str(result.output)


def no_temporaries(directory: Path) -> None:
    assert not [p for p in directory.rglob(".*.tmp")], "temporary file left"


# --------------------------------------------------------------------------- concurrency


def _writer(scenario: str, out: str, trials: int, barrier: Any, codes: Any) -> None:
    """A process running ``footplan plan SCENARIO --out OUT`` (the real command) ``trials``
    times, each start synchronised with the other writer and the checker."""
    for _ in range(trials):
        barrier.wait()
        result = runner.invoke(app, ["plan", "-q", "--rate", "200", scenario, "--out", out])
        codes.put(result.exit_code if result.exit_code == 0 else result.output)
        barrier.wait()


def test_two_concurrent_writers_never_leave_a_mixed_set(tmp_path):
    """20 trials of two simultaneous ``footplan plan`` runs of different scenarios (a TOML and a
    YAML one, so a stale copy would show) into one --out: after each, the directory holds one
    whole set that footplan's reader accepts; during each, a reader never sees a mix."""
    a, b = tmp_path / "a.toml", tmp_path / "b.yaml"
    a.write_text(walk_toml("walk-a"))
    b.write_text(walk_yaml("walk-b"))
    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "mine.png").write_bytes(b"not the run's")
    trials = 20
    ctx = multiprocessing.get_context("fork")
    barrier, codes = ctx.Barrier(3), ctx.Queue()
    procs = [
        ctx.Process(target=_writer, args=(str(s), str(out), trials, barrier, codes)) for s in (a, b)
    ]
    for p in procs:
        p.start()
    seen = set()
    try:
        for trial in range(trials):
            barrier.wait(timeout=120)
            if trial:  # while both write: the previous set or one of theirs, never a mix
                load_plan(out)
            barrier.wait(timeout=120)
            assert [codes.get(timeout=10), codes.get(timeout=10)] == [0, 0]
            data = assert_one_set(out)
            seen.add(data["scenario_name"])
            assert load_plan(out).scenario.name == data["scenario_name"]
            no_temporaries(out)
    finally:
        for p in procs:
            p.join(timeout=30)
            if p.is_alive():
                p.kill()
    assert (out / "figures" / "mine.png").read_bytes() == b"not the run's"
    assert seen <= {"walk-a", "walk-b"}
    gait = runner.invoke(app, ["gait-metrics", str(out), "--json"])  # the commands accept it
    assert gait.exit_code == 0, gait.output
    plot = runner.invoke(app, ["plot", str(out), "--out", str(out / "figures"), "--dpi", "20"])
    assert plot.exit_code == 0, plot.output
    assert (out / "figures" / "mine.png").read_bytes() == b"not the run's"


# --------------------------------------------------------------------------- full disk


@pytest.mark.parametrize("failing", ["trajectory.csv", "scenario.toml", "plan.json"])
def test_a_full_disk_leaves_the_previous_set_intact(tmp_path, monkeypatch, failing):
    """OSError(ENOSPC) while any file of the set is written: exit 2 with the reason, the
    previous set byte for byte, no temporary file."""
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(walk_toml("walk-a"))
    b.write_text(walk_toml("walk-b", steps=6, length=0.5))
    out = tmp_path / "out"
    assert plan_cli(a, "--out", out).exit_code == 0
    before = snapshot(out)

    real_stage, real_trajectory = export._Staging.stage, export.write_trajectory

    def stage(self: Any, name: str, data: bytes) -> Path:
        if name == failing:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_stage(self, name, data)

    def write_trajectory(plan: Any, path: Path, **options: Any) -> Any:
        real_trajectory(plan, path, **options)
        with path.open("r+b") as fh:  # half of it written, then the disk is full
            fh.truncate(path.stat().st_size // 2)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    if failing == "trajectory.csv":
        monkeypatch.setattr(export, "write_trajectory", write_trajectory)
    else:
        monkeypatch.setattr(export._Staging, "stage", stage)
    result = plan_cli(b, "--out", out)
    assert_clean_error(result, "No space left on device", "fix:", str(out))
    assert snapshot(out) == before
    no_temporaries(out)
    assert load_plan(out).scenario.name == "walk-a"


def test_a_real_full_disk_leaves_the_previous_set_intact(tmp_path):
    """The same on a 1 MB tmpfs (needs root; skipped elsewhere): the second run's trajectory at
    5 kHz (about 5 MB) does not fit."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(disk)], capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (not root?)")
    try:
        a = tmp_path / "a.toml"
        a.write_text(walk_toml("walk-a"))
        out = disk / "out"
        assert plan_cli(a, "--out", out).exit_code == 0
        before = snapshot(out)
        result = runner.invoke(app, ["plan", "-q", "--rate", "5000", str(a), "--out", str(out)])
        assert_clean_error(result, "No space left on device")
        assert snapshot(out) == before
        no_temporaries(out)
    finally:
        subprocess.run(["umount", str(disk)], check=False)


# --------------------------------------------------------------------------- foreign files


def test_planning_in_its_own_folder_keeps_the_users_files(tmp_path):
    """``plan d/scenario.yaml --out d`` deleted the user's d/scenario.toml (main): now nothing
    the run did not write is removed or rewritten, then or by later runs."""
    d = tmp_path / "d"
    d.mkdir()
    (d / "scenario.yaml").write_text(walk_yaml("mine-yaml"))
    (d / "scenario.toml").write_text(walk_toml("mine-toml"))
    (d / "report.html").write_text("<p>my notes</p>")
    users = snapshot(d)
    assert plan_cli(d / "scenario.yaml", "--out", d).exit_code == 0
    assert plan_cli(d / "scenario.toml", "--out", d).exit_code == 0
    for name, content in users.items():
        assert (d / name).read_bytes() == content, name
    data = json.loads((d / "plan.json").read_text())
    assert data["files"]["scenario"] == data["files"]["scenario"] | {
        "name": "scenario.toml",
        "written": False,
    }
    assert load_plan(d).scenario.name == "mine-toml"  # two scenario files: plan.json tells


def test_a_later_run_replaces_only_the_files_of_the_previous_set(tmp_path):
    """A run from a YAML scenario after one from a TOML scenario removes the TOML copy the first
    run wrote — unless the user edited it since; never other files."""
    a, b = tmp_path / "a.toml", tmp_path / "b.yaml"
    a.write_text(walk_toml("walk-a"))
    b.write_text(walk_yaml("walk-b"))
    out = tmp_path / "out"
    assert plan_cli(a, "--out", out).exit_code == 0
    (out / "notes.txt").write_text("mine")
    assert plan_cli(b, "--out", out).exit_code == 0
    assert not (out / "scenario.toml").exists()
    assert (out / "notes.txt").read_text() == "mine"
    assert_one_set(out)
    assert plan_cli(a, "--out", out).exit_code == 0
    (out / "scenario.toml").write_text(walk_toml("walk-a") + "# edited\n")
    assert plan_cli(b, "--out", out).exit_code == 0
    assert (out / "scenario.toml").read_text().endswith("# edited\n")  # the user's now


def test_a_foreign_file_at_the_copy_name_is_not_overwritten(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "scenario.toml").write_text("# my own scenario, no plan set wrote it\n")
    a = tmp_path / "a.toml"
    a.write_text(walk_toml("walk-a"))
    result = plan_cli(a, "--out", out)
    assert_clean_error(result, "scenario.toml", "not written by footplan", "fix:")
    assert (out / "scenario.toml").read_text() == "# my own scenario, no plan set wrote it\n"
    assert not (out / "plan.json").exists()
    no_temporaries(out)


@pytest.mark.parametrize("name", ["scenario.yaml", "plan.json", "trajectory.csv"])
def test_a_directory_at_a_name_of_the_set_is_a_clean_error(tmp_path, name):
    """A directory named scenario.yaml in --out raised IsADirectoryError (main)."""
    out = tmp_path / "out"
    (out / name).mkdir(parents=True)
    (out / name / "keep.txt").write_text("keep")
    src = tmp_path / "walk.yaml"
    src.write_text(walk_yaml("walk"))
    err = assert_clean_error(plan_cli(src, "--out", out), name, "is a directory", "fix:")
    assert len(err.strip().splitlines()) <= 3
    assert snapshot(out) == {f"{name}/keep.txt": b"keep"}


# --------------------------------------------------------------------------- self-contained


@pytest.mark.parametrize("how", ["relative", "absolute"])
def test_the_scenario_copy_is_self_contained(tmp_path, how):
    """A grid given as ``file = "../data/g.csv"`` (or an absolute path) is copied beside the
    scenario copy, which names it: plot/report inputs still load after the originals are gone."""
    data, scen = tmp_path / "data", tmp_path / "scenarios"
    data.mkdir()
    scen.mkdir()
    shutil.copy(EXAMPLES / "grid_measured_heights.csv", data / "g.csv")
    ref = "../data/g.csv" if how == "relative" else str(data / "g.csv")
    text = (EXAMPLES / "grid_measured.toml").read_text()
    src = scen / "grid.toml"
    src.write_text(text.replace('file = "grid_measured_heights.csv"', f"file = {json.dumps(ref)}"))
    original = footplan.plan(footplan.load_scenario(src))
    out = tmp_path / "out"
    assert plan_cli(src, "--out", out).exit_code == 0
    shutil.rmtree(data)
    shutil.rmtree(scen)
    assert (out / "scenario_grid.csv").is_file()
    again = load_plan(out)
    assert again.duration_s == original.duration_s
    assert again.steps[-1].foot_position_world == original.steps[-1].foot_position_world
    gait = runner.invoke(app, ["gait-metrics", str(out), "--json"])
    assert gait.exit_code == 0, gait.output
    manifest = json.loads((out / "plan.json").read_text())["files"]
    assert manifest["grid"]["name"] == "scenario_grid.csv"
    assert manifest["grid"]["sha256"] == sha256(out / "scenario_grid.csv")


# --------------------------------------------------------------------------- readers refuse


@pytest.fixture
def plan_dir(tmp_path) -> Path:
    src = tmp_path / "walk.toml"
    src.write_text(walk_toml("walk"))
    out = tmp_path / "run"
    assert plan_cli(src, "--out", out).exit_code == 0
    return out


@pytest.mark.parametrize("command", ["gait-metrics", "plot"])
def test_a_truncated_trajectory_is_refused(plan_dir, tmp_path, command):
    path = plan_dir / "trajectory.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[: len(lines) // 2]))
    args = [command, str(plan_dir)] + (
        ["--out", str(tmp_path / "fig")] if command == "plot" else []
    )
    err = assert_clean_error(
        runner.invoke(app, args), "trajectory.csv", "rows", "truncated", "re-run 'footplan plan"
    )
    assert f"{len(lines) // 2 - 1} rows, plan.json records {len(lines) - 1}" in err
    assert not (tmp_path / "fig").exists()


def test_an_edited_trajectory_is_refused(plan_dir):
    """Same size, same rows, one digit changed: the SHA-256 tells."""
    path = plan_dir / "trajectory.csv"
    text = path.read_text()
    i = text.index("\n", text.index("\n") + 1) + 3  # a digit of the second row
    edited = text[:i] + ("1" if text[i] != "1" else "2") + text[i + 1 :]
    path.write_text(edited)
    assert_clean_error(
        runner.invoke(app, ["gait-metrics", str(plan_dir)]), "trajectory.csv", "SHA-256", "edited"
    )


def test_a_missing_trajectory_is_refused(plan_dir):
    (plan_dir / "trajectory.csv").unlink()
    assert_clean_error(runner.invoke(app, ["gait-metrics", str(plan_dir)]), "is missing")


def test_an_edited_scenario_copy_is_refused(plan_dir):
    path = plan_dir / "scenario.toml"
    path.write_text(path.read_text().replace("apex_velocity = 0.7", "apex_velocity = 0.75", 1))
    assert_clean_error(
        runner.invoke(app, ["gait-metrics", str(plan_dir)]), "scenario.toml", "bytes"
    )


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda d: d | {"duration_s": d["duration_s"] + 0.01}, "duration_s is"),
        (lambda d: d | {"steps": d["steps"][:-1]}, "steps (length)"),
        (
            lambda d: d | {"steps": [d["steps"][0] | {"apex_time_s": 9.0}, *d["steps"][1:]]},
            "steps[0].apex_time_s",
        ),
        (lambda d: d | {"scenario_name": "other"}, "scenario_name"),
    ],
)
def test_an_edited_plan_json_is_refused(plan_dir, edit, fragment):
    path = plan_dir / "plan.json"
    path.write_text(json.dumps(edit(json.loads(path.read_text()))))
    err = assert_clean_error(
        runner.invoke(app, ["gait-metrics", str(plan_dir)]), "plan.json", fragment, "edited"
    )
    assert "fix: re-run 'footplan plan" in err


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda d: d | {"format_version": 99}, "newer footplan"),
        (lambda d: {k: v for k, v in d.items() if k != "format_version"}, "format_version"),
        (lambda d: d | {"files": {"trajectory": d["files"]["trajectory"]}}, "no scenario file"),
        (lambda d: d | {"files": {"x": {}}}, "unknown entry"),
    ],
)
def test_a_plan_json_of_another_format_is_refused(plan_dir, edit, fragment):
    path = plan_dir / "plan.json"
    path.write_text(json.dumps(edit(json.loads(path.read_text()))))
    assert_clean_error(runner.invoke(app, ["gait-metrics", str(plan_dir)]), fragment)


def test_a_directory_without_plan_json_is_refused(plan_dir):
    (plan_dir / "plan.json").unlink()
    err = assert_clean_error(runner.invoke(app, ["gait-metrics", str(plan_dir)]), "no plan.json")
    assert f"pass the scenario file itself ({plan_dir / 'scenario.toml'})" in err


def test_another_method_than_the_recorded_one_is_refused(plan_dir):
    result = runner.invoke(app, ["gait-metrics", str(plan_dir), "--method", "paper"])
    assert_clean_error(result, "exact method", "--method paper", "scenario.toml")
    same = runner.invoke(app, ["gait-metrics", str(plan_dir), "--method", "exact"])
    assert same.exit_code == 0, same.output


def test_a_plan_json_of_format_2_is_still_read(plan_dir):
    """footplan 0.2's layout (no manifest): re-planned and checked, its trajectory must reach
    the end of the plan."""
    path = plan_dir / "plan.json"
    data = json.loads(path.read_text())
    del data["files"]
    path.write_text(json.dumps(data | {"format_version": 2}))
    assert load_plan(plan_dir).duration_s == pytest.approx(data["duration_s"])
    traj = plan_dir / "trajectory.csv"
    traj.write_text("".join(traj.read_text().splitlines(keepends=True)[:-3]))
    with pytest.raises(PlanDirectoryError, match="does not reach the end"):
        load_plan(plan_dir)


def test_a_replanned_directory_is_read_back(tmp_path, plan_dir):
    """``footplan replan`` writes a set like ``plan``; reading it replays the request."""
    nominal = load_plan(plan_dir)
    t = nominal.steps[2].apex_time_s
    state = nominal.sample(1000.0)
    i = round(t * 1000.0)
    com = f"{state.com_position[i, 0]},{state.com_velocity[i, 0]},{state.com_position[i, 1]}," + (
        f"{state.com_velocity[i, 1] + 0.01}"
    )
    out = tmp_path / "re"
    made = runner.invoke(
        app, ["replan", str(plan_dir), "--at", str(t), "--com", com, "--out", str(out), "-q"]
    )
    assert made.exit_code == 0, made.output
    assert_one_set(out)
    again = load_plan(out)
    assert again.replanned_from is not None and again.replanned_from.time_s == t


# --------------------------------------------------------------------------- strict JSON


def _strict(text: str) -> Any:
    def refuse(token: str) -> Any:
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_gait_metrics_json_is_strict(tmp_path):
    """No steady step: every metric and the window are missing — null, not NaN (main printed
    ``NaN`` in ``window_s``)."""
    src = tmp_path / "walk.toml"
    src.write_text(walk_toml("walk"))
    result = runner.invoke(app, ["gait-metrics", str(src), "--json", "--skip-first", "20"])
    assert result.exit_code == 0, result.output
    data = _strict(result.output)
    assert data["window_s"] == [None, None]
    assert data["step_length_m"] is None


def test_strict_dumps_maps_non_finite_numbers_to_null():
    from footplan.io.json_text import strict_dumps

    text = strict_dumps({"a": math.nan, "b": [math.inf, (1.0, -math.inf)], "c": {"d": 2}})
    assert _strict(text) == {"a": None, "b": [None, [1.0, None]], "c": {"d": 2}}


def test_write_plan_records_what_is_on_disk(tmp_path):
    """The manifest's digest is of the file as written (streamed back), not of a string."""
    result = footplan.plan(footplan.default_scenario())
    paths = export.write_plan(result, tmp_path / "o", rate_hz=30.0)
    files = json.loads(paths["plan"].read_text())["files"]
    assert files["trajectory"]["sha256"] == sha256(paths["trajectory"])
    assert files["trajectory"]["size_bytes"] == paths["trajectory"].stat().st_size
    assert files["scenario"]["sha256"] == sha256(paths["scenario"])
    for name in ("plan.json", "scenario.json"):  # strict JSON, both
        _strict((tmp_path / "o" / name).read_text())
    with pytest.raises(OutputError, match="not a directory"):
        export.write_plan(result, paths["plan"], rate_hz=30.0)


def test_write_plan_without_a_scenario_file_needs_the_built_in_plan(tmp_path):
    """Without ``scenario_source`` the copy is the built-in scenario: a plan of another one
    is refused (main wrote the built-in scenario beside it, a directory of two walks)."""
    result = footplan.plan(footplan.load_scenario(EXAMPLES / "flat_walk.toml"))
    with pytest.raises(OutputError, match="not of the built-in scenario") as err:
        export.write_plan(result, tmp_path / "o", rate_hz=30.0)
    assert err.value.remedy is not None and "scenario_source" in err.value.remedy
    assert not (tmp_path / "o").exists()
    paths = export.write_plan(
        result, tmp_path / "o", rate_hz=30.0, scenario_source=EXAMPLES / "flat_walk.toml"
    )
    assert load_plan(paths["plan"].parent).scenario.name == "flat-walk"


def test_the_lock_falls_back_inside_when_the_parent_is_not_writable(tmp_path, monkeypatch):
    """``--out /tmp`` as a user: no lock file can be made beside it; the set is still written,
    locked by ``DIR/.footplan.lock``, and read back under that lock."""
    from footplan.io import dir_lock

    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setattr(dir_lock, "lock_path", lambda directory: blocker / "x.lock")
    out = tmp_path / "out"
    src = tmp_path / "walk.toml"
    src.write_text(walk_toml("walk"))
    assert plan_cli(src, "--out", out).exit_code == 0
    assert (out / ".footplan.lock").is_file()
    assert load_plan(out).scenario.name == "walk"
