"""Long plans (issue 16 item 7): sampling linear in samples, phases and swings (counted
element operations, not timings), chunked sampling equal to ``Plan.sample``, trajectory writers
in bounded memory (csv byte-identical to the old writer, npz/parquet round trips), the sample
cap with the rate that fits, and the progress bar (only when asked for or on a terminal)."""

from __future__ import annotations

import hashlib
import io
import itertools
import re
import sys
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rich.console import Console
from typer.testing import CliRunner

import footplan
from footplan.cli import progress as progress_module
from footplan.cli.app import app
from footplan.cli.progress import ProgressBar, progress_wanted
from footplan.errors import MissingDependencyError, OutputError, SampleLimitError
from footplan.io.trajectory_file import read_trajectory, write_trajectory
from footplan.motion import kinematics as kinematics_module
from footplan.motion.footholds import feet_at
from footplan.motion.kinematics import kinematics_at
from footplan.results import sampling
from footplan.results.records import Plan
from footplan.results.sampling import chunk_bounds, sample_count, sample_times
from footplan.results.trajectory import CSV_COLUMNS, Trajectory


def trajectory_csv(trajectory: Trajectory) -> str:
    """The whole-array CSV writer footplan had before the chunked one (kept here as the
    reference the chunked writer must reproduce byte for byte)."""
    cols = trajectory.columns()
    text_cols = []
    for name in CSV_COLUMNS:
        col = cols[name]
        if name == "t":
            text_cols.append(np.char.mod("%.6f", col))
        elif name == "stance":
            text_cols.append(np.char.mod("%d", col))
        elif name == "phase":
            text_cols.append(np.asarray(col, dtype=str))
        else:
            text_cols.append(np.char.mod("%.9g", col))
    rows = [",".join(row) for row in zip(*text_cols, strict=True)]
    return ",".join(CSV_COLUMNS) + "\n" + "\n".join(rows) + "\n"


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
runner = CliRunner()


def flat_walk(steps: int) -> dict[str, Any]:
    """A straight walk on flat ground with dual support (as benchmarks/bench_long.py)."""
    rows: list[dict[str, Any]] = [
        {"x": round(0.6 * k, 4), "z": 0.0, "apex_velocity": 0.8} for k in range(steps)
    ]
    rows[0] |= {"y": -0.05, "apex_velocity": 0.5}
    rows[-2]["apex_velocity"] = 0.6
    rows[-1]["apex_velocity"] = 0.3
    return {
        "name": f"flat-{steps}",
        "steps": rows,
        "com_surface": {"points": [[-0.5, 1.0], [0.6 * (steps - 1) + 0.5, 1.0]]},
        "lateral": {"min_step_width": 0.05, "max_step_width": 0.4, "max_com_speed_y": 0.5},
    }


_PLANS: dict[int, Plan] = {}


def walk(steps: int) -> Plan:
    if steps not in _PLANS:
        _PLANS[steps] = footplan.plan(footplan.scenario_from_dict(flat_walk(steps)))
    return _PLANS[steps]


@pytest.fixture(scope="module")
def rough() -> Plan:
    return footplan.plan(footplan.load_scenario(EXAMPLES / "rough_blocks_random.toml"))


class Counted(np.ndarray):
    """An array that adds the size of every ufunc operand of its kind to ``Counted.elements``
    (elementwise work on it: comparisons, arithmetic, masks)."""

    elements = 0

    def __array_ufunc__(self, ufunc: Any, method: str, *inputs: Any, **kwargs: Any) -> Any:
        Counted.elements += sum(x.size for x in inputs if isinstance(x, Counted))
        plain = [x.view(np.ndarray) if isinstance(x, Counted) else x for x in inputs]
        if "out" in kwargs:
            kwargs["out"] = tuple(
                x.view(np.ndarray) if isinstance(x, Counted) else x for x in kwargs["out"]
            )
        return getattr(ufunc, method)(*plain, **kwargs)


def _feet_work(steps: int) -> int:
    plan = walk(steps)
    times = sample_times(plan.duration_s, 100.0).view(Counted)
    Counted.elements = 0
    feet_at(plan.motion.footholds, plan.motion.swings, times)
    return Counted.elements


def _kinematics_work(steps: int, monkeypatch: pytest.MonkeyPatch) -> int:
    plan = walk(steps)
    real = kinematics_module.phase_index
    monkeypatch.setattr(
        kinematics_module, "phase_index", lambda ph, t: np.asarray(real(ph, t)).view(Counted)
    )
    Counted.elements = 0
    kinematics_at(plan.surface, plan.phases, sample_times(plan.duration_s, 100.0))
    monkeypatch.setattr(kinematics_module, "phase_index", real)
    return Counted.elements


def test_feet_cost_is_linear_in_steps() -> None:
    """Elementwise work on the sample times in feet_at: ×3 steps (×3 samples, ×3 swings) must
    cost about ×3, not ×9 (a mask per swing over all samples)."""
    small, large = _feet_work(40), _feet_work(120)
    assert large / small < 4.0, (small, large)


def test_kinematics_cost_is_linear_in_steps(monkeypatch: pytest.MonkeyPatch) -> None:
    """Elementwise work on the phase index of each sample: about ×3 for ×3 steps, not ×9 (a
    mask per phase over all samples)."""
    small, large = _kinematics_work(40, monkeypatch), _kinematics_work(120, monkeypatch)
    assert large / small < 4.0, (small, large)


def test_chunks_evaluate_only_their_phases_and_swings(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each chunk of sample_chunks is handed only the phases and swings it overlaps: the total
    handed out grows like the plan, not like chunks × plan."""
    seen: list[tuple[int, int]] = []
    real = sampling._sample

    def spy(motion: Any, times: Any, rate_hz: float, *, phases: Any, swings: Any) -> Any:
        seen.append((len(phases), len(swings)))
        return real(motion, times, rate_hz, phases=phases, swings=swings)

    monkeypatch.setattr(sampling, "_sample", spy)
    plan = walk(120)
    chunks = list(plan.sample_chunks(200.0, chunk_samples=400))
    assert len(chunks) > 20
    assert sum(p for p, _ in seen) <= len(plan.phases) + 2 * len(chunks)
    assert sum(s for _, s in seen) <= len(plan.swings) + 2 * len(chunks)


@pytest.mark.parametrize(("rate_hz", "short"), [(1000.0, 400), (250.0, 60), (7.0, 3)])
def test_chunks_concatenate_to_sample(rough: Plan, rate_hz: float, short: int) -> None:
    """Chunks cut at phase starts give bit for bit the numbers of Plan.sample; chunks shorter
    than a phase agree to rounding. No chunk exceeds its size."""
    full = rough.sample(rate_hz).columns()
    longest = max(p.end_time_s - p.start_time_s for p in rough.phases) * rate_hz
    for size in (short, int(longest) + 2, 3000):
        chunks = list(rough.sample_chunks(rate_hz, chunk_samples=size))
        assert max(len(c) for c in chunks) <= size
        exact = size > longest + 1
        for name, column in full.items():
            joined = np.concatenate([c.columns()[name] for c in chunks])
            if exact or column.dtype.kind != "f":
                assert np.array_equal(joined, column, equal_nan=column.dtype.kind == "f"), name
            else:
                assert np.allclose(joined, column, rtol=1e-12, atol=1e-9, equal_nan=True), name


@pytest.mark.parametrize(
    ("duration_s", "rate_hz", "start_s"), [(6.844, 1000.0, 0.0), (1.0, 3.0, 0.25), (2.0, 4.0, 0)]
)
def test_chunk_bounds_cover_the_samples(duration_s: float, rate_hz: float, start_s: float) -> None:
    count = sample_count(duration_s, rate_hz, start_s=start_s)
    assert count == sample_times(duration_s, rate_hz, start_s=start_s).size
    ends = np.array([0.3, 0.3000001, 1.0, duration_s - 1e-3])
    cuts = chunk_bounds(duration_s, rate_hz, start_s=start_s, phase_ends_s=ends, chunk_samples=5)
    assert cuts[0] == 0 and cuts[-1] == count
    assert all(0 < b - a <= 5 for a, b in itertools.pairwise(cuts))


def test_csv_is_byte_identical_to_the_old_writer(tmp_path: Path) -> None:
    """The chunked CSV writer gives exactly the text of trajectory_csv(plan.sample(rate)) —
    the writer of footplan plan before issue 16 — over many chunks."""
    plan = footplan.plan(footplan.load_scenario(EXAMPLES / "flat_walk.toml"))
    out = write_trajectory(plan, tmp_path / "t.csv", rate_hz=200.0, chunk_samples=300)
    old = trajectory_csv(plan.sample(200.0))
    assert (tmp_path / "t.csv").read_text(encoding="utf-8") == old
    assert out.rows == len(plan.sample(200.0)) and out.format == "csv"
    assert out.sha256 == hashlib.sha256(old.encode()).hexdigest()
    assert out.duration_s == pytest.approx(plan.duration_s)


@pytest.mark.parametrize("fmt", ["npz", "parquet"])
def test_binary_formats_round_trip(rough: Plan, tmp_path: Path, fmt: str) -> None:
    """npz and parquet hold exactly the sampled columns; the CSV the same to its printed
    precision (t to 1e-6 s, the rest to 9 significant digits)."""
    if fmt == "parquet":
        pytest.importorskip("pyarrow")
    write_trajectory(rough, tmp_path / f"t.{fmt}", rate_hz=250.0, fmt=fmt, chunk_samples=400)
    write_trajectory(rough, tmp_path / "t.csv", rate_hz=250.0, chunk_samples=400)
    binary, text = read_trajectory(tmp_path / f"t.{fmt}"), read_trajectory(tmp_path / "t.csv")
    reference = rough.sample(250.0).columns()
    assert list(binary) == list(CSV_COLUMNS) and set(reference) == set(CSV_COLUMNS)
    for name, column in reference.items():
        floats = column.dtype.kind == "f"
        same = np.array_equal(binary[name], column, equal_nan=floats)
        assert same, name  # chunks cut at phase starts: the same numbers
        if floats:
            tol = 6e-7 if name == "t" else 0.0
            assert np.allclose(text[name], binary[name], rtol=1e-8, atol=tol, equal_nan=True)
        else:
            assert np.array_equal(text[name], binary[name]), name


def test_writer_memory_does_not_grow_with_the_plan(tmp_path: Path) -> None:
    """Through the writer, the trajectory never exists whole: Plan.sample is not called, every
    chunk has the size asked for, and the traced peak is a fraction of the full columns."""
    plan = walk(30)
    list(itertools.islice(plan.sample_chunks(1000.0, chunk_samples=10), 1))  # caches made
    sizes: list[int] = []
    real = Plan.sample_chunks

    def spy(self: Plan, rate_hz: float = 1000.0, *, chunk_samples: int = 50_000) -> Any:
        for chunk in real(self, rate_hz, chunk_samples=chunk_samples):
            sizes.append(len(chunk))
            yield chunk

    def no_whole_sample(self: Plan, rate_hz: float = 1000.0) -> Any:
        raise AssertionError("the writer sampled the whole plan at once")

    rows = sample_count(plan.duration_s, 1000.0)
    full_bytes = rows * 41 * 8
    for fmt in ("csv", "npz"):
        sizes.clear()
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(Plan, "sample_chunks", spy)
            mp.setattr(Plan, "sample", no_whole_sample)
            tracemalloc.start()
            out = write_trajectory(
                plan, tmp_path / f"t.{fmt}", rate_hz=1000.0, fmt=fmt, chunk_samples=1000
            )
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
        assert out.rows == rows == sum(sizes)
        assert len(sizes) >= rows // 1000 and max(sizes) <= 1000
        assert peak < 0.35 * full_bytes, (fmt, peak, full_bytes)


def test_progress_is_reported_per_chunk(tmp_path: Path) -> None:
    plan = walk(20)
    calls: list[tuple[int, int]] = []
    out = write_trajectory(
        plan,
        tmp_path / "t.npz",
        rate_hz=100.0,
        fmt="npz",
        chunk_samples=200,
        progress=lambda done, total: calls.append((done, total)),
    )
    assert len(calls) >= 2 and calls[-1] == (out.rows, out.rows)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)


def test_planning_reports_each_stage() -> None:
    stages: list[tuple[str, int, int]] = []
    footplan.plan(footplan.scenario_from_dict(flat_walk(6)), progress=lambda *a: stages.append(a))
    assert stages[-1] == ("assemble", 10, 10)
    assert [d for _, d, _ in stages] == list(range(1, 11))


def test_sample_cap_names_a_rate_that_works(monkeypatch: pytest.MonkeyPatch) -> None:
    """Past FOOTPLAN_MAX_SAMPLES: one SampleLimitError; the rate it prints fits exactly as
    printed."""
    plan = footplan.plan(footplan.load_scenario(EXAMPLES / "flat_walk.toml"))
    monkeypatch.setenv("FOOTPLAN_MAX_SAMPLES", "1000")
    with pytest.raises(SampleLimitError) as info:
        plan.sample(1000.0)
    err = info.value
    assert err.exit_code == 2 and err.cap == 1000 and err.samples == 5020
    printed = re.search(r"--rate ([0-9.e+]+) Hz", str(err.remedy))
    assert printed is not None
    rate = float(printed.group(1))
    assert rate == err.rate_hz_that_fits
    assert len(plan.sample(rate)) <= 1000
    assert sample_count(plan.duration_s, rate * 1.02) > 1000  # (and not needlessly low)
    with pytest.raises(SampleLimitError):
        next(plan.sample_chunks(1000.0))


@pytest.mark.parametrize("value", ["many", "1", "-5"])
def test_sample_cap_setting_must_be_a_count(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    monkeypatch.setenv("FOOTPLAN_MAX_SAMPLES", value)
    with pytest.raises(SampleLimitError, match="FOOTPLAN_MAX_SAMPLES"):
        sampling.max_samples()


def test_cli_sample_cap_one_message_nothing_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("FOOTPLAN_MAX_SAMPLES", "1000")
    out = tmp_path / "o"
    result = runner.invoke(app, ["plan", str(EXAMPLES / "flat_walk.toml"), "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert "past the cap of 1,000" in result.output and "--rate 198 Hz or less" in result.output
    assert not out.exists() or not any(out.iterdir())
    applied = runner.invoke(
        app, ["plan", str(EXAMPLES / "flat_walk.toml"), "--out", str(out), "--rate", "198"]
    )
    assert applied.exit_code == 0, applied.output


@pytest.mark.parametrize("fmt", ["npz", "parquet"])
def test_cli_format(tmp_path: Path, fmt: str) -> None:
    if fmt == "parquet":
        pytest.importorskip("pyarrow")
    out = tmp_path / "o"
    args = ["plan", str(EXAMPLES / "flat_walk.toml"), "--out", str(out), "-q", "--rate", "50"]
    result = runner.invoke(app, [*args, "--format", fmt])
    assert result.exit_code == 0, result.output
    cols = read_trajectory(out / f"trajectory.{fmt}")
    assert cols["t"].size == sample_count(cols["t"][-1], 50.0)


def test_cli_unknown_format(tmp_path: Path) -> None:
    result = runner.invoke(app, ["plan", "--out", str(tmp_path / "o"), "--format", "xlsx"])
    assert result.exit_code == 2
    assert "--format must be one of csv, npz, parquet" in result.output


def test_parquet_without_pyarrow(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """One message with the install command; no file left behind."""
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    plan = walk(6)
    with pytest.raises(MissingDependencyError) as info:
        write_trajectory(plan, tmp_path / "t.parquet", rate_hz=100.0, fmt="parquet")
    assert info.value.remedy == "pip install 'footplan[batch]'"
    assert list(tmp_path.iterdir()) == []
    result = runner.invoke(app, ["plan", "--out", str(tmp_path / "o"), "--format", "parquet", "-q"])
    assert result.exit_code == 2 and "pip install 'footplan[batch]'" in result.output
    assert "Traceback" not in result.output


def test_read_trajectory_refuses_foreign_files(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="unknown trajectory format"):
        read_trajectory(tmp_path / "t.xlsx")
    (tmp_path / "t.csv").write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(OutputError, match="no column 't'"):
        read_trajectory(tmp_path / "t.csv")
    with pytest.raises(OutputError, match="cannot read"):
        read_trajectory(tmp_path / "missing.npz")


def test_progress_wanted(monkeypatch: pytest.MonkeyPatch) -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.delenv("FOOTPLAN_PROGRESS", raising=False)
    assert progress_wanted(None, io.StringIO()) is False  # a pipe
    assert progress_wanted(None, Tty()) is True
    assert progress_wanted(False, Tty()) is False and progress_wanted(True, io.StringIO())
    monkeypatch.setenv("FOOTPLAN_PROGRESS", "1")
    assert progress_wanted(None, io.StringIO()) is True
    monkeypatch.setenv("FOOTPLAN_PROGRESS", "0")
    assert progress_wanted(None, Tty()) is False


def test_progress_bar_waits_then_draws() -> None:
    sink = io.StringIO()
    console = Console(file=sink, force_terminal=True, width=100)
    with ProgressBar(enabled=True, show_after_s=3600.0, console=console) as bar:
        bar.rows(10, 100)
        assert not bar.shown  # short work: nothing drawn
    with ProgressBar(enabled=True, show_after_s=0.0, console=console) as bar:
        bar.stage("swings", 8, 10)
        bar.rows(50, 100)
        assert bar.shown
    assert "planning" in sink.getvalue() and "writing the trajectory" in sink.getvalue()
    with ProgressBar(enabled=False, show_after_s=0.0, console=console) as bar:
        bar.rows(1, 2)
        assert not bar.shown


def test_cli_progress_on_stderr_only_when_asked(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(progress_module, "SHOW_AFTER_S", 0.0)
    monkeypatch.delenv("FOOTPLAN_PROGRESS", raising=False)
    base = ["plan", "--out", str(tmp_path / "o"), "-q", "--rate", "50"]
    silent = runner.invoke(app, base)  # not a terminal
    assert silent.exit_code == 0 and "writing the trajectory" not in silent.output
    shown = runner.invoke(app, [*base, "--progress"])
    assert shown.exit_code == 0 and "writing the trajectory" in shown.output
