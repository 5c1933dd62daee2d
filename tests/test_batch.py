"""Sweeps (``footplan.batch``, ``footplan sweep``, ``footplan sweep-plot``).

The references share no code with the code under test: each expected row is a single
``footplan.plan`` of a scenario mapping edited by hand, and run orders come from
``itertools.product``. Tests that start a Dask cluster or kill a sweep are marked slow.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import footplan
from footplan.batch import InProcess, ProcessPool, load_sweep, run_sweep, spec_from_dict
from footplan.batch.expand import run_mapping, run_values
from footplan.batch.runs import RunRecord, SweepJob
from footplan.batch.store import RESULT_COLUMNS, ResultStore, load_results
from footplan.errors import MissingDependencyError, SweepError
from footplan.io.scenario_file import read_mapping
from footplan.scenario.generators import rough_blocks
from tests import batch_planners

from .cli_runner import invoke

ROOT = Path(__file__).parent.parent
FLAT = ROOT / "examples" / "flat_1p2.toml"
APEX = [0.5, 0.7, 0.9]
FRACTION = [0.1, 0.2]

GRID_TOML = """\
name = "grid"
[base]
file = "base.toml"
[[vary]]
path = "steps[*].apex_velocity"
values = [0.5, 0.7, 0.9]
[[vary]]
path = "dual_support.fraction"
values = [0.1, 0.2]
"""

# one feasible, one SwingError at step 4, one TransitionError at transition 2 → 3
FAILING_TOML = """\
[base]
file = "base.toml"
[[vary]]
path = "steps[3].apex_velocity"
values = [1.0444, 2.0, 3.0]
"""


@pytest.fixture(autouse=True)
def _wide_console(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "10000")  # no wrapping of long tmp paths in messages


def sweep_dir(tmp_path: Path, text: str = GRID_TOML, name: str = "sweep.toml") -> Path:
    """A sweep file in ``tmp_path`` beside a copy of examples/flat_1p2.toml (base.toml)."""
    shutil.copy(FLAT, tmp_path / "base.toml")
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def flat_plan(apex: float, fraction: float) -> footplan.Plan:
    """The reference: examples/flat_1p2.toml with every apex velocity and the dual-support
    fraction set by hand, planned once."""
    data = read_mapping(FLAT)
    for step in data["steps"]:
        step["apex_velocity"] = apex
    data.setdefault("dual_support", {})["fraction"] = fraction
    return footplan.plan(footplan.scenario_from_dict(data))


def expected_row(plan: footplan.Plan) -> dict[str, Any]:
    return {
        "feasible": True,
        "failure": "",
        "failure_step": None,
        "min_friction_margin": plan.diagnostics.min_friction_margin,
        "min_load": plan.diagnostics.min_load,
        "peak_velocity": max(t.peak_velocity for t in plan.transitions),
        "peak_com_speed_y": max(s.peak_com_speed_y for s in plan.steps),
        "duration_s": plan.duration_s,
        "message": "",
        "remedy": "",
    }


def rows(table: Any) -> list[dict[str, Any]]:
    return table.to_pylist()  # type: ignore[no-any-return]


def without_time(table: Any) -> Any:
    return table.drop_columns(["compute_time_s"])


def check_grid(table: Any) -> None:
    """The 3 × 2 grid's table against six single plans, exactly."""
    got = rows(table)
    assert [r["run"] for r in got] == list(range(6))
    for row, (apex, fraction) in zip(got, itertools.product(APEX, FRACTION), strict=True):
        assert row["steps[*].apex_velocity"] == apex
        assert row["dual_support.fraction"] == fraction
        for key, value in expected_row(flat_plan(apex, fraction)).items():
            assert row[key] == value, (row["run"], key)
        assert 0.0 < row["compute_time_s"] < 5.0
        assert 0.2 <= row["min_load"] < 1.0  # the vertical-load check's default bound


# ------------------------------------------------------------------------------ the grid


def test_a_grid_reproduces_single_plans_exactly(tmp_path: Path) -> None:
    table = footplan.sweep(sweep_dir(tmp_path), executor=2)
    assert table.column_names == [
        "run",
        "steps[*].apex_velocity",
        "dual_support.fraction",
        *(name for name, _ in RESULT_COLUMNS),
    ]
    check_grid(table)
    frame = table.to_pandas()
    assert list(frame["dual_support.fraction"]) == FRACTION * 3


def test_the_cli_writes_parquet_and_csv_with_the_same_rows(tmp_path: Path) -> None:
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    result = invoke("sweep", sweep_dir(tmp_path), "--out", tmp_path / "out", "--workers", "2")
    assert result.exit_code == 0, result.output
    assert "6 of 6 runs done: 6 feasible" in result.stdout
    assert "plans/s" in result.stdout and "plans/s" in result.stderr  # summary and progress bar
    table = pq.read_table(tmp_path / "out" / "results.parquet")
    check_grid(table)
    csv = pcsv.read_csv(tmp_path / "out" / "results.csv")
    assert csv.column_names == table.column_names
    for name in table.column_names:
        want, got = table.column(name).to_pylist(), csv.column(name).to_pylist()
        if name in ("failure", "message", "remedy"):
            got = [g or "" for g in got]  # empty text reads back as null
        assert got == want, name
    manifest = json.loads((tmp_path / "out" / "sweep.json").read_text(encoding="utf-8"))
    assert manifest["run_count"] == 6 and manifest["footplan_version"] == footplan.__version__


def test_run_numbers_follow_the_product_and_zip_pairs(tmp_path: Path) -> None:
    spec = load_sweep(sweep_dir(tmp_path))
    assert spec.run_count == 6
    assert [run_values(spec, r) for r in range(6)] == list(itertools.product(APEX, FRACTION))
    zipped = load_sweep(
        sweep_dir(tmp_path, 'mode = "zip"\n' + GRID_TOML.replace("[0.1, 0.2]", "[0.1, 0.2, 0.3]"))
    )
    assert [run_values(zipped, r) for r in range(3)] == list(
        zip(APEX, [0.1, 0.2, 0.3], strict=True)
    )
    mapping = run_mapping(spec, 3)  # (0.7, 0.2)
    assert {s["apex_velocity"] for s in mapping["steps"]} == {0.7}
    assert mapping["dual_support"]["fraction"] == 0.2


def test_groups_zip_within_and_cross_between(tmp_path: Path) -> None:
    text = """\
[base]
file = "base.toml"
[[vary]]
path = "steps[*].apex_velocity"
values = [0.5, 0.7]
[[vary]]
path = "dual_support.fraction"
values = [0.1, 0.2, 0.3]
group = "g"
[[vary]]
path = "com_surface.auto.height"
values = [0.9, 0.95, 1.0]
group = "g"
"""
    spec = load_sweep(sweep_dir(tmp_path, text))
    expected = [
        (a, f, h)
        for a in (0.5, 0.7)
        for f, h in zip((0.1, 0.2, 0.3), (0.9, 0.95, 1.0), strict=True)
    ]
    assert [run_values(spec, r) for r in range(spec.run_count)] == expected


def test_range_and_random_values(tmp_path: Path) -> None:
    text = """\
[base]
generator = "rough"
steps = 6
[[vary]]
path = "generator.cruise"
range = [0.4, 0.8, 5]
[[vary]]
path = "generator.seed"
random = {low = 1, high = 4, count = 6, seed = 7}
[[vary]]
path = "com_surface.auto.dip"
random = {low = 0.0, high = 0.05, count = 3, seed = 7}
"""
    spec = load_sweep(sweep_dir(tmp_path, text))
    cruise, seed, dip = (p.values for p in spec.parameters)
    assert cruise == tuple(np.linspace(0.4, 0.8, 5))
    rng = np.random.default_rng(7)
    assert seed == tuple(int(v) for v in rng.integers(1, 4, size=6, endpoint=True))
    assert all(isinstance(v, int) and 1 <= v <= 4 for v in seed)
    assert dip == tuple(np.random.default_rng(7).uniform(0.0, 0.05, size=3))
    assert spec.run_count == 5 * 6 * 3


def test_generator_arguments_and_scale_make_the_scenarios_by_hand(tmp_path: Path) -> None:
    text = """\
[base]
generator = "rough"
steps = 6
[[vary]]
path = "generator.seed"
values = [3, 4]
[[vary]]
path = "terrain.blocks[*].top"
apply = "scale"
values = [0.5, 2.0]
"""
    spec = load_sweep(sweep_dir(tmp_path, text))
    assert spec.columns == ("generator.seed", "terrain.blocks[*].top:scale")
    for run, (seed, scale) in enumerate(itertools.product((3, 4), (0.5, 2.0))):
        by_hand = rough_blocks(6, seed)
        for block in by_hand["terrain"]["blocks"]:
            block["top"] *= scale
        assert run_mapping(spec, run) == by_hand


def test_a_failing_run_is_recorded_with_its_reason(tmp_path: Path) -> None:
    table = footplan.sweep(sweep_dir(tmp_path, FAILING_TOML), executor=InProcess())
    got = rows(table)
    for row, speed in zip(got, (1.0444, 2.0, 3.0), strict=True):
        data = read_mapping(FLAT)
        data["steps"][3]["apex_velocity"] = speed
        scenario = footplan.scenario_from_dict(data)
        if speed == 1.0444:
            for key, value in expected_row(footplan.plan(scenario)).items():
                assert row[key] == value
            continue
        with pytest.raises(footplan.InfeasiblePlanError) as caught:
            footplan.plan(scenario)
        err = caught.value
        assert row["feasible"] is False
        assert row["failure"] == type(err).__name__
        assert row["failure_step"] == err.step
        assert row["message"] == err.message and row["remedy"] == err.remedy
        for key in ("min_friction_margin", "min_load", "peak_velocity", "peak_com_speed_y"):
            assert row[key] is None
    assert [r["failure"] for r in got] == ["", "SwingError", "TransitionError"]
    assert [r["failure_step"] for r in got] == [None, 4, 2]


def test_a_field_of_several_forms_takes_numbers_or_text(tmp_path: Path) -> None:
    """com_surface.blend is "auto" or a width in m (or a list): one entry gives one form."""
    widths = sweep_dir(tmp_path, BASE + vary("com_surface.blend", "values = [0.05, 0.2]"))
    table = footplan.sweep(widths, executor=InProcess())
    assert str(table.schema.field("com_surface.blend").type) == "double"
    for row, width in zip(rows(table), (0.05, 0.2), strict=True):
        data = read_mapping(FLAT)
        data.setdefault("com_surface", {})["blend"] = width
        plan = footplan.plan(footplan.scenario_from_dict(data))
        assert row["duration_s"] == plan.duration_s and row["min_load"] == plan.diagnostics.min_load
    auto = load_sweep(sweep_dir(tmp_path, BASE + vary("com_surface.blend", 'values = ["auto"]')))
    assert auto.parameters[0].kind == "str"


def test_values_that_make_no_valid_scenario_together_are_recorded(tmp_path: Path) -> None:
    text = """\
[base]
file = "base.toml"
[[vary]]
path = "lateral.min_step_width"
values = [0.0, 0.5]
[[vary]]
path = "lateral.max_step_width"
values = [0.3, 0.6]
"""
    got = rows(footplan.sweep(sweep_dir(tmp_path, text), executor=InProcess()))
    bad = [r for r in got if r["failure"] == "ScenarioError"]
    assert [(r["lateral.min_step_width"], r["lateral.max_step_width"]) for r in bad] == [(0.5, 0.3)]
    assert "min_step_width (0.5) must not exceed max_step_width (0.3)" in bad[0]["message"]


def test_the_python_api_is_footplan_sweep_and_returns_arrow(tmp_path: Path) -> None:
    import pyarrow as pa

    from footplan import batch

    assert footplan.sweep is batch.sweep and "sweep" in footplan.__all__
    data = {
        "base": {"file": str(tmp_path / "base.toml")},
        "vary": [{"path": "dual_support.fraction", "values": [0.1, 0.2]}],
    }
    sweep_dir(tmp_path)
    table = footplan.sweep(data, executor=InProcess())
    assert isinstance(table, pa.Table) and table.num_rows == 2
    assert list(table.to_pandas()["feasible"]) == [True, True]


def test_import_footplan_loads_no_batch_dependency() -> None:
    code = (
        "import sys, footplan, footplan.batch, footplan.cli.batch\n"
        "print(sorted(m for m in ('dask', 'distributed', 'pyarrow', 'pandas') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------------- resume and interrupt


def test_limit_then_resume_gives_the_uninterrupted_table(tmp_path: Path) -> None:
    path = sweep_dir(tmp_path)
    whole = footplan.sweep(path, executor=InProcess())
    out = tmp_path / "out"
    first = invoke("sweep", path, "--out", out, "--workers", "1", "--limit", "2")
    assert first.exit_code == 0, first.output
    assert "2 of 6 runs done" in first.stdout and "--resume" in first.stdout
    assert load_results(out).table.num_rows == 2
    again = invoke("sweep", path, "--out", out, "--workers", "2", "--resume", "--limit", "3")
    assert "5 of 6 runs done" in again.stdout
    last = invoke("sweep", path, "--out", out, "--resume")
    assert last.exit_code == 0 and "6 of 6 runs done" in last.stdout
    import pyarrow.parquet as pq

    resumed = pq.read_table(out / "results.parquet")
    assert without_time(resumed).equals(without_time(whole))
    parts = [pq.read_table(p).column("run").to_pylist() for p in (out / "parts").glob("*.parquet")]
    assert sorted(itertools.chain(*parts)) == list(range(6))  # no run twice, none lost
    done = invoke("sweep", path, "--out", out, "--resume")
    assert done.exit_code == 0 and "6 of 6 runs done" in done.stdout
    assert "planned" not in done.stdout  # nothing left to plan


@pytest.mark.slow
def test_a_killed_sweep_resumed_gives_the_uninterrupted_table(tmp_path: Path) -> None:
    """SIGKILL in the middle (no chance to clean up): the parts written survive, and resuming
    plans exactly the runs they lack."""
    text = GRID_TOML.replace("values = [0.1, 0.2]", "range = [0.1, 0.3, 40]")  # 120 runs
    path = sweep_dir(tmp_path, text)
    out = tmp_path / "out"
    code = (
        "from footplan.batch import ProcessPool, run_sweep\n"
        "from tests import batch_planners\n"
        "if __name__ == '__main__':\n"
        f"    run_sweep({str(path)!r}, ProcessPool(workers=2), out={str(out)!r}, chunk_size=2,\n"
        "              planner=batch_planners.slow_plan)\n"
    )
    script = tmp_path / "killed.py"
    script.write_text(code, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, script], cwd=ROOT, env=env)
    try:
        deadline = time.monotonic() + 60
        while not list((out / "parts").glob("part-*.parquet")) and time.monotonic() < deadline:
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    partial = load_results(out).table.num_rows
    assert 0 < partial < 120
    resumed = run_sweep(
        path, ProcessPool(workers=2), out=out, resume=True, planner=batch_planners.slow_plan
    )
    assert resumed.complete and resumed.progress.session_runs == 120 - partial
    import pyarrow.parquet as pq

    whole = footplan.sweep(path, executor=InProcess())
    assert without_time(pq.read_table(out / "results.parquet")).equals(without_time(whole))


def test_ctrl_c_keeps_the_finished_runs(tmp_path: Path) -> None:
    path = sweep_dir(tmp_path)
    calls = []

    def stop_after_three(state: Any) -> None:
        calls.append(state.session_runs)
        if state.session_runs >= 3:
            raise KeyboardInterrupt

    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(path, InProcess(), out=out, chunk_size=1, progress=stop_after_three)
    assert calls == [0, 1, 2, 3]
    assert load_results(out).table.column("run").to_pylist() == [0, 1, 2]
    import pyarrow.parquet as pq

    assert pq.read_table(out / "results.parquet").num_rows == 3
    outcome = run_sweep(path, InProcess(), out=out, resume=True)
    assert outcome.complete and outcome.progress.session_runs == 3


# -------------------------------------------------------------------------- crashed workers


@pytest.mark.parametrize(("workers", "chunk"), [(2, 3), (1, 2)])
def test_a_run_that_kills_its_worker_is_retried_once_then_recorded(
    tmp_path: Path, workers: int, chunk: int
) -> None:
    """(1, 2): the worker holds the task it runs, (2, 3), and the next, (4, 5), when run 3 kills
    it; (4, 5) goes back as it was."""
    outcome = run_sweep(
        sweep_dir(tmp_path),
        ProcessPool(workers=workers),
        out=tmp_path / "out",
        planner=batch_planners.crashing_plan,
        chunk_size=chunk,
    )
    got = rows(outcome.table)
    assert [r["run"] for r in got] == list(range(6))
    crash = got[3]
    assert (crash["steps[*].apex_velocity"], crash["dual_support.fraction"]) == (0.7, 0.2)
    assert crash["failure"] == "WorkerCrash" and not crash["feasible"]
    assert "exited with code 3" in crash["message"] and "retry" in crash["message"]
    for row, (apex, fraction) in zip(got, itertools.product(APEX, FRACTION), strict=True):
        if row["run"] != 3:
            assert row["peak_velocity"] == expected_row(flat_plan(apex, fraction))["peak_velocity"]


def test_a_worker_that_dies_once_loses_no_run(tmp_path: Path, monkeypatch: Any) -> None:
    monkeypatch.setenv("FOOTPLAN_TEST_CRASH_MARKER", str(tmp_path / "crashed"))
    table = footplan.sweep(
        sweep_dir(tmp_path), ProcessPool(workers=2), planner=batch_planners.crashing_once_plan
    )
    assert (tmp_path / "crashed").exists()
    check_grid(table)


def test_workers_start_with_single_threaded_libraries(monkeypatch: pytest.MonkeyPatch) -> None:
    """n workers × n BLAS threads on n cores would contend; a user's own setting is kept."""
    from footplan.batch import local_pool

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    with local_pool.single_threaded_libraries():
        assert os.environ["OPENBLAS_NUM_THREADS"] == "1"
        assert os.environ["OMP_NUM_THREADS"] == "3"
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["OMP_NUM_THREADS"] == "3"


def test_workers_that_cannot_start_are_one_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A planner this process can pickle but worker processes cannot import: they die while
    starting, and the sweep stops with one error instead of recording every run as a crash."""
    import types

    module = types.ModuleType("footplan_test_in_memory_only")

    def plan(scenario: Any) -> Any:
        return footplan.plan(scenario)

    plan.__module__, plan.__qualname__ = module.__name__, "plan"
    module.plan = plan  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, module.__name__, module)
    with pytest.raises(SweepError, match="3 worker processes in a row died while starting"):
        footplan.sweep(sweep_dir(tmp_path), ProcessPool(workers=1), planner=plan)


# ------------------------------------------------------------------------------------ Dask


@pytest.fixture(scope="module")
def cluster() -> Any:
    """Two single-thread worker processes on 127.0.0.1; a worker death fails its tasks at
    once (allowed-failures 0), so that the retry rule is ours to test."""
    import dask
    from distributed import LocalCluster

    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 0}),
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as local,
    ):
        yield local


@pytest.mark.slow
def test_dask_gives_the_process_pool_table(tmp_path: Path, cluster: Any) -> None:
    path = sweep_dir(tmp_path, FAILING_TOML.replace("[1.0444, 2.0, 3.0]", "[1.0, 1.5, 2.0, 3.0]"))
    pool = footplan.sweep(path, ProcessPool(workers=2))
    dask_table = footplan.sweep(path, cluster.scheduler_address, chunk_size=1)
    assert without_time(dask_table).equals(without_time(pool))
    assert rows(dask_table)[3]["failure"] == "TransitionError"
    result = invoke(
        "sweep", sweep_dir(tmp_path), "--out", tmp_path / "o", "--scheduler",
        cluster.scheduler_address,
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert f"the Dask cluster at {cluster.scheduler_address}" in result.stdout
    import pyarrow.parquet as pq

    check_grid(pq.read_table(tmp_path / "o" / "results.parquet"))


@pytest.mark.slow
def test_dask_through_a_client_retries_a_killed_worker(tmp_path: Path, cluster: Any) -> None:
    from distributed import Client

    with Client(cluster.scheduler_address, set_as_default=False) as client:
        got = rows(
            footplan.sweep(
                sweep_dir(tmp_path), client, planner=batch_planners.crashing_plan, chunk_size=3
            )
        )
        assert client.status == "running"  # the engine leaves a given client open
    assert [r["run"] for r in got] == list(range(6))
    assert [r["failure"] for r in got] == ["", "", "", "WorkerCrash", "", ""]
    assert "KilledWorker" in got[3]["message"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_an_unreachable_scheduler_is_reported_within_10_s(tmp_path: Path) -> None:
    path = sweep_dir(tmp_path)
    address = f"tcp://127.0.0.1:{_free_port()}"
    start = time.monotonic()
    footplan_cli = Path(sys.executable).parent / "footplan"
    proc = subprocess.run(
        [footplan_cli, "sweep", path, "--out", tmp_path / "o", "--scheduler", address],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert time.monotonic() - start < 10.0
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"error: --scheduler {address}: cannot reach a Dask scheduler" in proc.stderr
    assert "fix:" in proc.stderr


def test_a_server_that_is_not_a_scheduler_is_reported(tmp_path: Path) -> None:
    import threading

    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def answer_nonsense() -> None:
        with contextlib.suppress(OSError):
            while True:
                conn, _ = server.accept()
                with conn:
                    conn.sendall(b"HTTP/1.1 200 OK\r\n\r\nhello" * 10)

    threading.Thread(target=answer_nonsense, daemon=True).start()
    try:
        start = time.monotonic()
        result = invoke(
            "sweep", sweep_dir(tmp_path), "--out", tmp_path / "o", "--scheduler",
            f"tcp://127.0.0.1:{port}",
        )  # fmt: skip
        assert time.monotonic() - start < 10.0
    finally:
        server.close()
    assert result.exit_code == 2
    assert "something answers there, but not a Dask scheduler" in result.stderr
    assert not (tmp_path / "o").exists()


def test_a_bad_scheduler_address_is_exit_2(tmp_path: Path) -> None:
    result = invoke("sweep", sweep_dir(tmp_path), "--out", tmp_path / "o", "--scheduler", "x://y")
    assert result.exit_code == 2
    assert "not a Dask scheduler address" in result.stderr and "fix:" in result.stderr


# ------------------------------------------------------------------------------- bad input


def check_bad(tmp_path: Path, text: str, message: str, fix: str | None = None) -> None:
    """The sweep file is refused with one message (and a fix), exit code 2."""
    path = sweep_dir(tmp_path, text)
    with pytest.raises(SweepError) as caught:
        load_sweep(path)
    assert message in caught.value.message, caught.value.message
    if fix is not None:
        assert caught.value.remedy is not None and fix in caught.value.remedy, caught.value.remedy
    result = invoke("sweep", path, "--out", tmp_path / "o")
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert lines[0].startswith(f"error: {path}: ") and message in lines[0]
    assert len(lines) <= 2 and (len(lines) == 1 or lines[1].startswith("fix: "))
    assert not (tmp_path / "o").exists()


BASE = '[base]\nfile = "base.toml"\n'


def vary(path: str, values: str = "values = [0.5]", extra: str = "") -> str:
    return f'[[vary]]\npath = "{path}"\n{values}\n{extra}'


BAD_INPUT = {
    "typo in a path": (
        BASE + vary("steps[*].apex_velcity"),
        "vary[0].path: unknown path steps[*].apex_velcity",
        "did you mean steps[*].apex_velocity?",
    ),
    "typo in a path with a position": (
        BASE + vary("steps[3].apex_velcity"),
        "unknown path steps[3].apex_velcity",
        "did you mean steps[3].apex_velocity?",
    ),
    "a table, not a value": (
        BASE + vary("com_surface.auto"),
        "com_surface.auto is a table or a list, not a single value",
        None,
    ),
    "a position past the end": (
        BASE + vary("steps[12].apex_velocity"),
        "steps has 10 elements in the base scenario: there is no steps[12]",
        "use a position from 0 to 9",
    ),
    "not a list": (BASE + vary("dual_support[0].fraction"), "dual_support is not a list", None),
    "a bad path": (BASE + vary("steps..x"), "'steps..x' is not a parameter path", None),
    "empty range": (
        BASE + vary("dual_support.fraction", "range = [0.1, 0.3, 0]"),
        "vary[0].range[2]: the count is 0: the range is empty",
        "give a count of at least 1",
    ),
    "reversed range": (
        BASE + vary("dual_support.fraction", "range = [0.3, 0.1, 3]"),
        "high 0.1 is below low 0.3: the range is empty",
        "range = [0.1, 0.3, 3]",
    ),
    "one value spanning a range": (
        BASE + vary("dual_support.fraction", "range = [0.1, 0.3, 1]"),
        "one value cannot span [0.1, 0.3]",
        "values = [0.1]",
    ),
    "no values": (
        BASE + vary("dual_support.fraction", "values = []"),
        "must be a non-empty list",
        None,
    ),
    "two value forms": (
        BASE + vary("dual_support.fraction", "values = [0.1]\nrange = [0.1, 0.2, 2]"),
        "give exactly one of 'values', 'range' or 'random' (not values and range)",
        None,
    ),
    "random without a seed": (
        BASE + vary("dual_support.fraction", "random = {low = 0.1, high = 0.3, count = 4}"),
        "needs seed (a seed makes the draws reproducible)",
        None,
    ),
    "typo in a vary key": (
        BASE + vary("dual_support.fraction", "valeus = [0.1]"),
        "vary[0].valeus: unknown key 'valeus'",
        "did you mean vary[0].values?",
    ),
    "typo in a top key": (
        'mdoe = "zip"\n' + BASE + vary("dual_support.fraction"),
        "mdoe: unknown key 'mdoe'",
        "did you mean mode?",
    ),
    "a value out of the schema's bounds": (
        BASE + vary("dual_support.fraction", "values = [0.2, 1.5]"),
        "vary[0]: with dual_support.fraction = 1.5: dual_support.fraction: Input should be less "
        "than 1",
        None,
    ),
    "text for a number": (
        BASE + vary("dual_support.fraction", 'values = ["0.2"]'),
        "vary[0].values[0]: '0.2' is not a number",
        None,
    ),
    "a whole range on an integer field": (
        '[base]\ngenerator = "rough"\n' + vary("generator.seed", "range = [1, 10, 3]"),
        "this field takes whole numbers, and [1, 10] in 3 values gives 5.5",
        "range = [1, 10, 10] (step 1)",
    ),
    "generator path on a file base": (
        BASE + vary("generator.seed", "values = [1]"),
        "generator.seed varies the generator of the base scenario, but [base] names a file",
        None,
    ),
    "typo in a generator argument": (
        '[base]\ngenerator = "rough"\n' + vary("generator.sed", "values = [1]"),
        "unknown path generator.sed",
        "did you mean generator.seed?",
    ),
    "unknown generator": (
        '[base]\ngenerator = "rocks"\n' + vary("generator.seed", "values = [1]"),
        "unknown generator 'rocks'",
        "use one of rough, stairs, slope",
    ),
    "scale of a whole number": (
        '[base]\ngenerator = "rough"\n' + vary("generator.seed", "values = [2]", 'apply = "scale"'),
        "generator.seed is a int field: only a real-valued field can be scaled",
        None,
    ),
    "zip of unequal counts": (
        'mode = "zip"\n'
        + BASE
        + vary("dual_support.fraction", "values = [0.1, 0.2]")
        + vary("steps[*].apex_velocity", "values = [0.5, 0.6, 0.7]"),
        'mode = "zip" pairs values one to one, but the counts differ: vary[0] has 2, vary[1] has 3',
        None,
    ),
    "two entries on one field": (
        BASE + vary("steps[*].apex_velocity") + vary("steps[2].apex_velocity"),
        "vary[1].path: steps[2].apex_velocity writes the same field as vary[0]",
        None,
    ),
    "no base": (vary("dual_support.fraction"), "missing [base]", None),
    "a missing base file": (
        '[base]\nfile = "nowhere.toml"\n' + vary("dual_support.fraction"),
        "base.file: ",
        None,
    ),
    "no vary": (BASE, "no [[vary]] entry", None),
    "several forms in one entry": (
        BASE + vary("com_surface.blend", 'values = ["auto", 0.1]'),
        "com_surface.blend takes several forms, but one entry's values must share one (here "
        "float and str)",
        None,
    ),
    "a bad mode": (
        'mode = "cross"\n' + BASE + vary("dual_support.fraction"),
        "mode: must be",
        None,
    ),
}


@pytest.mark.parametrize("case", BAD_INPUT, ids=list(BAD_INPUT))
def test_bad_sweep_files_are_one_message_and_exit_2(tmp_path: Path, case: str) -> None:
    text, message, fix = BAD_INPUT[case]
    check_bad(tmp_path, text, message, fix)


def test_an_invalid_base_is_named(tmp_path: Path) -> None:
    (tmp_path / "bad.toml").write_text('name = "x"\n', encoding="utf-8")
    check_bad(tmp_path, '[base]\nfile = "bad.toml"\n' + vary("dual_support.fraction"), "base: ")


def test_an_unknown_sweep_format_is_exit_2(tmp_path: Path) -> None:
    result = invoke("sweep", sweep_dir(tmp_path, GRID_TOML, "sweep.txt"), "--out", tmp_path / "o")
    assert result.exit_code == 2 and "unknown sweep file format '.txt'" in result.stderr


def test_the_help_names_the_sweep_file_tables() -> None:
    result = invoke("sweep", "--help")
    assert "[base] scenario, [[vary]] parameters" in " ".join(result.stdout.split())


def test_options_that_do_not_go_together_are_exit_2(tmp_path: Path) -> None:
    path = sweep_dir(tmp_path)
    both = invoke("sweep", path, "--out", tmp_path / "o", "--workers", "2", "--scheduler", "x")
    assert both.exit_code == 2 and "--workers is for local processes" in both.stderr
    zero = invoke("sweep", path, "--out", tmp_path / "o", "--workers", "0")
    assert zero.exit_code == 2 and "--workers: must be within [1, 1024]" in zero.stderr
    limit = invoke("sweep", path, "--out", tmp_path / "o", "--limit", "0")
    assert limit.exit_code == 2 and "--limit: must be at least 1" in limit.stderr


def test_a_directory_holds_one_sweep(tmp_path: Path) -> None:
    path = sweep_dir(tmp_path)
    out = tmp_path / "out"
    assert invoke("sweep", path, "--out", out, "--workers", "1", "--limit", "1").exit_code == 0
    again = invoke("sweep", path, "--out", out)
    assert again.exit_code == 2
    assert "already holds this sweep (1 of 6 runs done)" in again.stderr
    assert "fix: add --resume to continue it" in again.stderr
    other = sweep_dir(tmp_path, GRID_TOML.replace("[0.1, 0.2]", "[0.1, 0.3]"), "other.toml")
    refused = invoke("sweep", other, "--out", out, "--resume")
    assert refused.exit_code == 2
    assert "holds another sweep ('grid', 1 of 6 runs done)" in refused.stderr
    assert "vary[1] (dual_support.fraction) has other values" in refused.stderr
    renamed = sweep_dir(
        tmp_path, GRID_TOML.replace("dual_support.fraction", "lateral.com_y"), "r.toml"
    )
    assert (
        "it varies steps[*].apex_velocity, dual_support.fraction; this sweep"
        in invoke("sweep", renamed, "--out", out, "--resume").stderr
    )
    (tmp_path / "base.toml").write_text(
        FLAT.read_text(encoding="utf-8").replace("name = ", 'name = "changed" #', 1),
        encoding="utf-8",
    )
    changed = invoke("sweep", path, "--out", out, "--resume")
    assert changed.exit_code == 2 and "the base scenario differs" in changed.stderr
    assert load_results(out).table.num_rows == 1  # nothing was touched


def test_results_without_a_manifest_are_not_overwritten(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.parquet").write_bytes(b"not ours")
    result = invoke("sweep", sweep_dir(tmp_path), "--out", out)
    assert result.exit_code == 2 and "holds sweep results" in result.stderr
    assert (out / "results.parquet").read_bytes() == b"not ours"
    file_out = tmp_path / "file"
    file_out.write_text("x", encoding="utf-8")
    assert invoke("sweep", sweep_dir(tmp_path), "--out", file_out).exit_code == 2


def test_two_sweeps_cannot_write_one_directory_at_once(tmp_path: Path) -> None:
    job = SweepJob(spec=load_sweep(sweep_dir(tmp_path)), planner=footplan.plan)
    with (
        ResultStore(tmp_path / "out", job, resume=False),
        pytest.raises(SweepError, match="another footplan sweep is writing"),
    ):
        ResultStore(tmp_path / "out", job, resume=True).__enter__()


def test_without_the_batch_extra_the_command_says_how_to_get_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow raises ImportError
    with pytest.raises(MissingDependencyError):
        footplan.sweep(sweep_dir(tmp_path), InProcess())
    result = invoke("sweep", sweep_dir(tmp_path), "--out", tmp_path / "o")
    assert result.exit_code == 2
    assert "fix: pip install 'footplan[batch]'" in result.stderr


def test_an_unpicklable_planner_is_refused(tmp_path: Path) -> None:
    with pytest.raises(SweepError, match="cannot be sent to worker processes"):
        footplan.sweep(sweep_dir(tmp_path), InProcess(), planner=lambda s: footplan.plan(s))


def test_record_fields_are_the_result_columns() -> None:
    import dataclasses

    fields = [f.name for f in dataclasses.fields(RunRecord)]
    assert fields == ["run", *(name for name, _ in RESULT_COLUMNS)]


# ------------------------------------------------------------------------------ maps, report


def test_map_cells_aggregate_like_a_pivot_table(tmp_path: Path) -> None:
    from footplan.viz.sweep_maps import map_cells

    text = FAILING_TOML.replace("[1.0444, 2.0, 3.0]", "[1.0, 2.0, 3.0]") + (
        '[[vary]]\npath = "dual_support.fraction"\nvalues = [0.1, 0.2]\n'
        '[[vary]]\npath = "com_surface.auto.height"\nvalues = [0.9, 0.95]\n'
    )
    out = tmp_path / "out"
    footplan.sweep(sweep_dir(tmp_path, text), InProcess(), out=out)
    results = load_results(out)
    frame = results.table.to_pandas()
    columns = results.columns()
    x, y = "steps[3].apex_velocity", "dual_support.fraction"
    cells = map_cells(columns, x=x, y=y, metric="peak_velocity", agg="max")
    pivot = frame.pivot_table(index=y, columns=x, values="peak_velocity", aggfunc="max")
    want = pivot.reindex(columns=[1.0, 2.0, 3.0]).to_numpy()
    np.testing.assert_array_equal(cells.value, want)  # NaN where no run is feasible
    share = map_cells(columns, x=x, y=y, metric="feasible")
    np.testing.assert_array_equal(
        share.value, frame.pivot_table(index=y, columns=x, values="feasible").to_numpy()
    )
    assert cells.count.tolist() == [[2, 2, 2], [2, 2, 2]]
    outcome = map_cells(columns, x=x, y=y)
    names = [[outcome.categories[int(v)] for v in row] for row in outcome.value]
    assert names[0] == ["feasible", "SwingError", "TransitionError"]


def test_many_random_values_are_binned() -> None:
    from footplan.viz.sweep_maps import BINS, map_cells

    rng = np.random.default_rng(1)
    n = 500
    columns = {
        "a": rng.uniform(0.0, 1.0, n),
        "feasible": rng.random(n) < 0.5,
        "failure": np.array(["", "X"] * (n // 2), dtype=object),
    }
    cells = map_cells(columns, x="a", metric="feasible")
    assert cells.x.binned and cells.value.shape == (1, BINS)
    assert int(cells.count.sum()) == n


def test_sweep_plot_writes_a_map_and_refuses_unknown_names(tmp_path: Path) -> None:
    out = tmp_path / "out"
    footplan.sweep(sweep_dir(tmp_path), InProcess(), out=out)
    png = tmp_path / "map.png"
    x, y = "steps[*].apex_velocity", "dual_support.fraction"
    result = invoke("sweep-plot", out, "--x", x, "--y", y, "--out", png)
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    margin = invoke(
        "sweep-plot", out, "--x", x, "--metric", "duration_s", "--agg", "min", "--out", png
    )
    assert margin.exit_code == 0, margin.output
    typo = invoke("sweep-plot", out, "--x", "steps[*].apex_velocty", "--out", png)
    assert typo.exit_code == 2
    assert "--x: 'steps[*].apex_velocty' is not a parameter of this sweep" in typo.stderr
    assert "fix: did you mean steps[*].apex_velocity?" in typo.stderr
    metric = invoke("sweep-plot", out, "--x", x, "--metric", "duration", "--out", png)
    assert metric.exit_code == 2 and "did you mean duration_s?" in metric.stderr
    suffix = invoke("sweep-plot", out, "--x", x, "--out", tmp_path / "map.jpg")
    assert suffix.exit_code == 2 and "must end in .png or .svg" in suffix.stderr
    missing = invoke("sweep-plot", tmp_path / "nowhere", "--x", x, "--out", png)
    assert missing.exit_code == 2 and "not found" in missing.stderr
    not_sweep = invoke("sweep-plot", tmp_path, "--x", x, "--out", png)
    assert not_sweep.exit_code == 2 and "not a sweep results directory" in not_sweep.stderr


def test_report_includes_a_sweep(tmp_path: Path) -> None:
    out = tmp_path / "out"
    footplan.sweep(sweep_dir(tmp_path, FAILING_TOML), InProcess(), out=out)
    result = invoke("report", FLAT, "--out", tmp_path / "report", "--sweep", out, "--dpi", "40")
    assert result.exit_code == 0, result.output
    page = (tmp_path / "report" / "report.html").read_text(encoding="utf-8")
    section = page[page.index("<h2>Sweep</h2>") :]
    assert "runs in the table</td><td>3 of 3" in section
    assert "SwingError</td><td>1" in section and "TransitionError</td><td>1" in section
    assert section.count("data:image/png;base64,") == 2
    bad = invoke("report", FLAT, "--out", tmp_path / "r2", "--sweep", tmp_path / "nowhere")
    assert bad.exit_code == 2 and "not found" in bad.stderr


def test_the_example_sweeps_are_valid() -> None:
    for path in sorted((ROOT / "examples" / "sweeps").glob("*.toml")):
        spec = load_sweep(path)
        assert spec.run_count >= 6, path
    rough = load_sweep(ROOT / "examples" / "sweeps" / "rough_speed_height.toml")
    assert rough.columns[:2] == ("generator.cruise", "step_height_scale")


def test_a_sweep_mapping_reads_its_base_relative_to_the_current_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sweep_dir(tmp_path)
    monkeypatch.chdir(tmp_path)
    spec = spec_from_dict(
        {
            "base": {"file": "base.toml"},
            "vary": [{"path": "dual_support.fraction", "values": [0.1]}],
        },
        base_dir=Path.cwd(),
    )
    assert spec.run_count == 1
