"""Figures, the HTML report and the figure/metrics CLI commands.

Every figure is rendered for every example at a low resolution (80 dpi) to keep the suite fast;
the checks are that each file is a real, non-blank image, that the report is self-contained, and
that the commands exit with the project's codes and never print a traceback.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import footplan
from footplan.cli.figures import register
from footplan.viz import FIGURES, save_all
from footplan.viz.plot_data import foot_steps, schedule, swing_paths, terrain_of
from footplan.viz.report import REPORT_NAME, write_report

ROOT = Path(__file__).parent.parent
EXAMPLES = sorted(
    p for p in (ROOT / "examples").glob("*.*") if p.suffix in (".toml", ".yaml", ".yml", ".json")
)
DPI = 80
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# scenario files of our own, so that the CLI tests do not depend on which examples ship
FLAT = {
    "name": "flat-test",
    "steps": [{"x": 0.6 * k, "z": 0.0, "apex_velocity": 0.8} for k in range(7)],
    "com_surface": {"points": [[-1.0, 1.0], [10.0, 1.0]]},
    "dual_support": {"enabled": True, "fraction": 0.2},
}
FLAT["steps"][0]["y"] = -0.05


@pytest.fixture
def flat_file(tmp_path) -> Path:
    path = tmp_path / "flat.json"
    path.write_text(json.dumps(FLAT))
    return path


@pytest.fixture
def rough_file(tmp_path) -> Path:
    from footplan.scenario.schema import DEFAULT_SCENARIO

    path = tmp_path / "rough.json"
    path.write_text(json.dumps(DEFAULT_SCENARIO))
    return path


def _plan_or_skip(path: Path) -> footplan.Plan:
    try:
        return footplan.plan(footplan.load_scenario(path))
    except footplan.InfeasiblePlanError as err:
        pytest.skip(f"{path.name} is infeasible: {err.message}")


def _check_png(path: Path) -> None:
    import matplotlib.image as mpimg

    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, path
    assert len(data) > 10_000, f"{path} is only {len(data)} bytes"
    pixels = mpimg.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 200 and pixels.shape[1] > 300
    assert float(np.std(pixels)) > 0.0, f"{path} is blank"


def external_references(page: str) -> list[str]:
    """What the page would load from outside itself: a script with a ``src``, a ``<link>``,
    an ``@import``, or a ``src``/``href``/``url()`` to another host in the HTML around the
    inline scripts (plotly.js, inlined, names URLs in its code; those are not loaded)."""
    refs = re.findall(r"<script\b[^>]*\bsrc\s*=[^>]*>", page, re.I)
    outside = re.sub(r"(<script\b[^>]*>).*?(</script>)", r"\1\2", page, flags=re.I | re.S)
    refs += re.findall(r"<link\b[^>]*>|@import\b[^;]*", outside, re.I)
    refs += re.findall(
        r"""(?:(?:src|href)\s*=\s*["']|url\(\s*["']?)(?:[a-z]+:)?//[^"')]*""", outside, re.I
    )
    return refs


def _no_temporaries(directory: Path) -> None:
    assert not [p for p in directory.iterdir() if p.name.startswith(".")], "temporary file left"


# ---------------------------------------------------------------------------------------------
# figures


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_figure_of_every_example(path, tmp_path):
    result = _plan_or_skip(path)
    paths = save_all(result, tmp_path, dpi=DPI)
    assert [p.stem for p in paths] == list(FIGURES)
    for p in paths:
        _check_png(p)
    _no_temporaries(tmp_path)


def test_svg_on_request(tmp_path, flat_file):
    result = footplan.plan(footplan.load_scenario(flat_file))
    paths = save_all(result, tmp_path, formats=("png", "svg"), dpi=DPI, names=["phase_sagittal"])
    assert sorted(p.name for p in paths) == ["phase_sagittal.png", "phase_sagittal.svg"]
    text = (tmp_path / "phase_sagittal.svg").read_text(encoding="utf-8")
    assert "<svg" in text and "</svg>" in text
    with pytest.raises(ValueError):
        save_all(result, tmp_path, formats=("jpg",))
    with pytest.raises(ValueError):
        save_all(result, tmp_path, names=["nope"])


def test_figures_are_labelled():
    result = footplan.plan(footplan.default_scenario())
    traj = result.sample(200.0)
    for name, make in FIGURES.items():
        fig = make(result, traj)
        axes = [ax for ax in fig.axes if ax.get_visible()]
        assert axes, name
        for ax in axes:
            if ax.get_xlabel():  # every labelled axis names its unit
                assert "(" in ax.get_xlabel() and ")" in ax.get_xlabel(), (name, ax.get_xlabel())
        assert any(ax.get_legend() is not None for ax in axes) or fig.legends, name
        assert any(ax.get_title() for ax in axes) or fig.get_suptitle(), name


def test_figures_draw_a_terrain_and_swing_paths(tmp_path):
    d = {
        "name": "terrain",
        "friction": 0.8,
        "steps": [{"x": 0.6 * k, "apex_velocity": 0.6} for k in range(6)],
        "terrain": {"blocks": [{"x": [0.45, 0.75], "top": 0.12}, {"x": [1.05, 1.35], "top": 0.2}]},
        "com_surface": {"auto": {"height": 1.0, "dip": 0.03}},
    }
    d["steps"][0]["y"] = -0.05
    try:
        result = footplan.plan(footplan.scenario_from_dict(d))
    except footplan.FootplanError as err:  # terrain support is newer than this test
        pytest.skip(f"no terrain support: {err.message}")
    assert terrain_of(result) is not None
    paths = save_all(result, tmp_path, dpi=DPI, names=["com_paths", "view_3d"])
    for p in paths:
        _check_png(p)


def test_helpers_tolerate_missing_forthcoming_fields():
    bare = SimpleNamespace(time_s=np.zeros(3))
    assert swing_paths(bare) == {}  # type: ignore[arg-type]
    assert terrain_of(SimpleNamespace()) is None  # type: ignore[arg-type]
    assert terrain_of(SimpleNamespace(terrain=None)) is None  # type: ignore[arg-type]


def test_schedule_and_feet_in_contact():
    result = footplan.plan(footplan.default_scenario())
    spans = schedule(result)
    assert spans[0].start_s == 0.0 and spans[-1].end_s == pytest.approx(result.duration_s)
    assert {s.kind for s in spans} == {"single", "dual"}
    traj = result.sample(200.0)
    left, right = foot_steps(result, traj)
    two = traj.phase != "single"
    assert np.all((left >= 0) | (right >= 0))
    assert np.all((left[two] >= 0) & (right[two] >= 0))  # both feet down in dual support


def test_matplotlib_is_not_imported_by_footplan():
    code = (
        "import sys, footplan, footplan.analysis.gait_metrics, footplan.analysis.human_gait, "
        "footplan.viz, "
        "footplan.cli.figures; assert 'matplotlib' not in sys.modules, 'imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------------------------------------
# report


def test_report_is_self_contained(tmp_path):
    """Without the interactive view the page has no script at all (with it, one inline script:
    tests/test_viewer.py)."""
    result = footplan.plan(footplan.default_scenario())
    path = write_report(result, tmp_path, dpi=60, interactive=False)
    assert path == tmp_path / REPORT_NAME
    page = path.read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>")
    for forbidden in ("http://", "https://", 'src="//', "<script", "<link"):
        assert forbidden not in page, forbidden
    images = re.findall(r'<img [^>]*src="([^"]+)"', page)
    assert len(images) >= 5
    assert all(src.startswith("data:image/png;base64,") for src in images)
    for needle in (
        "Transitions",
        "Gait metrics",
        "Feasibility margins",
        "compute time",
        "dual start (s)",
        "friction margin",
        "cadence",
    ):
        assert needle in page, needle
    assert page.count("<tr>") > len(result.steps) + len(result.transitions)
    _no_temporaries(tmp_path)


# ---------------------------------------------------------------------------------------------
# CLI

runner = CliRunner()


@pytest.fixture(scope="module")
def app() -> typer.Typer:
    application = typer.Typer(pretty_exceptions_enable=False)

    @application.callback()
    def _root() -> None:
        """footplan (test app)."""

    register(application)
    return application


def _all_output(result) -> str:
    """stdout and stderr: CliRunner's ``output`` holds both (click ≥ 8.2, or mix_stderr)."""
    return str(result.output)


def _assert_clean_error(result, code: int, needle: str) -> None:
    text = _all_output(result)
    assert result.exit_code == code, text
    assert needle in text, text
    assert "Traceback" not in text
    assert not isinstance(result.exception, Exception) or isinstance(
        result.exception, SystemExit
    ), repr(result.exception)


def test_cli_plot_scenario_file(app, tmp_path, flat_file):
    out = tmp_path / "figs"
    result = runner.invoke(
        app, ["plot", str(flat_file), "--out", str(out), "--svg", "--dpi", str(DPI)]
    )
    assert result.exit_code == 0, _all_output(result)
    assert sorted(p.name for p in out.glob("*.png")) == sorted(f"{n}.png" for n in FIGURES)
    assert len(list(out.glob("*.svg"))) == len(FIGURES)
    _check_png(out / "phase_sagittal.png")


def test_cli_plan_directory_is_replanned(app, tmp_path, flat_file):
    """A plan directory is re-planned with the method and time step its plan.json records (a
    hand-made plan.json is no longer accepted: tests/test_plan_dirs.py)."""
    from footplan.cli.app import app as main_app

    plan_dir = tmp_path / "run"
    made = runner.invoke(
        main_app,
        [
            *("plan", str(flat_file), "--out", str(plan_dir)),
            *("--method", "paper", "--time-step", "1e-3", "--rate", "50", "-q"),
        ],
    )
    assert made.exit_code == 0, _all_output(made)
    assert json.loads((plan_dir / "plan.json").read_text())["time_step_s"] == 1e-3
    result = runner.invoke(app, ["gait-metrics", str(plan_dir), "--json"])
    assert result.exit_code == 0, _all_output(result)
    metrics = json.loads(result.output)
    assert metrics["step_length_m"] == pytest.approx(0.6)
    assert metrics["double_support_fraction"] == pytest.approx(0.2, abs=0.02)


def test_cli_plan_directory_written_by_plan_command(app, tmp_path, rough_file):
    from footplan.cli.app import app as main_app

    plan_dir = tmp_path / "run"
    made = runner.invoke(
        main_app, ["plan", str(rough_file), "--out", str(plan_dir), "--rate", "50", "-q"]
    )
    assert made.exit_code == 0, _all_output(made)
    if not list(plan_dir.glob("scenario.*")):
        pytest.skip("this footplan's plan command does not copy the scenario yet")
    result = runner.invoke(app, ["report", str(plan_dir), "--out", str(plan_dir), "--dpi", "40"])
    assert result.exit_code == 0, _all_output(result)
    page = (plan_dir / REPORT_NAME).read_text(encoding="utf-8")
    assert footplan.default_scenario().name in page
    assert not external_references(page)


def test_cli_gait_metrics_table(app, rough_file):
    result = runner.invoke(app, ["gait-metrics", str(rough_file)])
    assert result.exit_code == 0, _all_output(result)
    for needle in ("cadence", "steps/min", "double support", "lateral excursion"):
        assert needle in result.output


def test_cli_compare_human(app, tmp_path):
    result = runner.invoke(
        app, ["compare-human", "--out", str(tmp_path), "--speeds", "0.9,1.3", "--dpi", str(DPI)]
    )
    assert result.exit_code == 0, _all_output(result)
    assert "Orendurff" in result.output
    _check_png(tmp_path / "human_comparison.png")
    lines = (tmp_path / "human_comparison.csv").read_text().splitlines()
    assert lines[0].startswith("speed_m_s,metric,footplan,human,difference")
    assert len(lines) == 1 + 2 * 7


def test_cli_errors_are_clean(app, tmp_path, flat_file):
    missing = tmp_path / "nope.toml"
    _assert_clean_error(
        runner.invoke(app, ["plot", str(missing), "--out", str(tmp_path)]), 2, "no such file"
    )
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "plan.json").write_text("{}")
    for command in (
        ["plot", str(empty), "--out", str(tmp_path / "o")],
        ["report", str(empty), "--out", str(tmp_path / "o")],
        ["gait-metrics", str(empty)],
    ):
        _assert_clean_error(runner.invoke(app, command), 2, "without a scenario file")
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    _assert_clean_error(
        runner.invoke(app, ["plot", str(flat_file), "--out", str(a_file)]), 2, "not a directory"
    )
    _assert_clean_error(runner.invoke(app, ["compare-human", "--speeds", "fast"]), 2, "--speeds")
    _assert_clean_error(
        runner.invoke(app, ["gait-metrics", str(flat_file), "--method", "magic"]),
        2,
        "unknown method",
    )


def test_cli_infeasible_exits_1(app, tmp_path):
    bad = tmp_path / "too_fast.toml"
    bad.write_text(
        'name = "too-slow"\n[[steps]]\nx = 0.0\ny = -0.1\nz = 0.0\napex_velocity = 0.5\n'
        "[[steps]]\nx = 0.5\nz = 0.0\napex_velocity = 3.0\n"
    )
    _assert_clean_error(runner.invoke(app, ["gait-metrics", str(bad)]), 1, "infeasible plan")
