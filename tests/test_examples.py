"""Every shipped example plans (both methods) and its outputs are consistent."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import footplan
from footplan.io.export import write_plan

from .reference import SmoothSurface

EXAMPLES = sorted(
    p
    for p in (Path(__file__).parent.parent / "examples").iterdir()
    if p.suffix in (".toml", ".yaml", ".yml", ".json")
)


def test_examples_exist():
    names = {p.stem for p in EXAMPLES}
    assert any(n.startswith("flat") for n in names)
    assert any(n.startswith("rough") for n in names)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_plans(path, tmp_path):
    sc = footplan.load_scenario(path)
    result = footplan.plan(sc)
    assert len(result.steps) == len(sc.steps)
    assert all(abs(s.apex_com_velocity_y) < 1e-12 for s in result.steps if s.y_solved)
    paper = footplan.plan(sc, method="paper", time_step=1e-3)
    assert abs(paper.duration_s - result.duration_s) < 0.02 * result.duration_s
    paths = write_plan(result, tmp_path, rate_hz=200.0, scenario_source=path)
    table = np.loadtxt(paths["trajectory"], delimiter=",", skiprows=1, usecols=range(11))
    assert table[0, 0] == 0.0 and table[-1, 0] == pytest.approx(result.duration_s, abs=1e-6)
    # the CoM stays on its surface: z = h(x) at every sample, h the designer's polyline with
    # the reported blend widths, rebuilt here independently of footplan
    widths = result.diagnostics.blend_widths
    assert len(widths) == len(result.surface.points) - 2 and all(w >= 0 for w in widths)
    assert result.surface.is_smooth != sc.com_surface.allow_impulses
    smooth = SmoothSurface(result.surface.points, widths)
    z = [smooth.h(x, smooth.index(x))[0] for x in table[:, 1]]
    np.testing.assert_allclose(table[:, 3], z, atol=1e-8)


def test_default_scenario_is_the_rough_example():
    default = footplan.default_scenario()
    rough = footplan.load_scenario(
        Path(__file__).parent.parent / "examples/rough_blocks_random.toml"
    )
    assert default.steps == rough.steps and default.com_surface == rough.com_surface


def test_flat_example_is_symmetric_lipm():
    sc = footplan.load_scenario(Path(__file__).parent.parent / "examples/flat_walk.toml")
    result = footplan.plan(sc)
    steady = [t for t in result.transitions if 1 <= t.from_step <= 4]
    # equal apex speeds on flat ground: the switch is half-way and durations are equal
    for t in steady[:-1]:
        mid = 0.5 * (sc.steps[t.from_step].x + sc.steps[t.to_step].x)
        assert t.switch_x == pytest.approx(mid, abs=1e-12)
    durations = [t.duration_s for t in steady[:-1]]
    assert np.ptp(durations) < 1e-12
    widths = [s.step_width for s in result.steps[2:6]]
    assert np.ptp(widths) < 1e-9  # a periodic lateral sway


SCRIPTS = sorted(
    p
    for p in (Path(__file__).parent.parent / "examples").glob("*.py")
    if p.name != "make_examples.py"  # (regenerates the example files: not run by the suite)
)


def test_api_examples_exist():
    assert {p.name for p in SCRIPTS} >= {"plan_in_code.py", "fix_with_remedy.py"}


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_api_example_runs_from_any_directory(script, tmp_path):
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    assert out.stdout.strip()
    if script.name == "fix_with_remedy.py":
        assert out.stdout.count("infeasible:") == 2 and "planned" in out.stdout
    assert list(tmp_path.iterdir()) == []  # nothing written where it was run
