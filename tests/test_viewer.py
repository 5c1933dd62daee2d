"""The 3D views: the biped's knee IK, the scene data, the browser viewer (``footplan view``),
the report's interactive view, ``footplan animate``, and every bad-input path of them.

The browser tests (``slow``) drive Debian's Chromium (/usr/bin/chromium) with playwright —
never a downloaded browser; .ci/run installs it. Without it they skip on a developer's machine
and fail in CI.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import footplan
from footplan.cli.app import app
from footplan.errors import AddressError, ScenarioError
from footplan.io.simulation_file import read_simulation_csv
from footplan.results.sampling import sample_times
from footplan.viewer.address import check_address, free_port, is_loopback, port_is_free
from footplan.viz.biped import REACH_MARGIN, biped_geometry, two_link_knee
from footplan.viz.friction_cones import friction_cone, friction_use
from footplan.viz.palette import use_colour
from footplan.viz.scene3d import force_tips, readout, scene_3d
from footplan.viz.terrain_mesh import EDGE_GAP, box_mesh, terrain_mesh

ROOT = Path(__file__).parent.parent
FOOTPLAN = Path(sys.executable).parent / "footplan"
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
runner = CliRunner()

LEGS_SCENARIO = {
    "name": "legs-bounded",
    "steps": [{"x": 0.6 * k, "z": 0.0, "apex_velocity": 0.7} for k in range(6)],
    "com_surface": {"points": [[-1.0, 0.95], [10.0, 0.95]]},
    "legs": {"max_length": 1.08, "hip_width": 0.16, "hip_offset": [0.0, 0.0, -0.05]},
}
LEGS_SCENARIO["steps"][0]["y"] = -0.08


@pytest.fixture(scope="module")
def default_plan() -> footplan.Plan:
    return footplan.plan(footplan.default_scenario())


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A directory written by ``footplan plan`` (the built-in rough-blocks walk)."""
    out = tmp_path_factory.mktemp("plan")
    made = runner.invoke(app, ["plan", "--out", str(out), "--rate", "100", "-q"])
    assert made.exit_code == 0, made.output
    return out


def _clean_error(result: object, code: int, *needles: str) -> str:
    text = str(getattr(result, "output", ""))
    assert getattr(result, "exit_code", None) == code, text
    for needle in needles:
        assert needle in text, text
    assert "Traceback" not in text
    return text


# ---------------------------------------------------------------------------------------------
# the biped: two-link IK from the planner's hips to the planned feet


def _check_legs(result: footplan.Plan, rate_hz: float) -> None:
    scene = scene_3d(result, frame_rate_hz=rate_hz)
    poses = scene.frames.poses
    g = scene.geometry
    traj = result.sample(rate_hz)
    for side, chain in (("left", poses.left), ("right", poses.right)):
        for arr in (chain.hip, chain.knee, chain.foot):
            assert np.all(np.isfinite(arr)), f"{side}: NaN in the biped"
        reach = chain.reach_m
        ok = ~chain.overstretched
        # the drawn chain reaches the planned foot exactly: thigh and shank keep their lengths
        thigh = np.linalg.norm(chain.knee - chain.hip, axis=1)
        shank = np.linalg.norm(chain.foot - chain.knee, axis=1)
        assert np.allclose(thigh, g.thigh_length_m, atol=1e-9)
        assert np.allclose(shank[ok], g.shank_length_m, atol=1e-9)
        # the hips are the planner's: hip-to-foot is the leg length the plan checks
        planned = traj.leg_length_left if side == "left" else traj.leg_length_right
        contact = np.isfinite(planned)
        assert contact.sum() > 0.3 * contact.size
        assert np.allclose(reach[contact], planned[contact], atol=1e-12)
        assert np.allclose(chain.foot, getattr(traj, f"{side}_foot_position"))
        # knees bend forward: the knee lies ahead (+x) of the hip-foot line
        u = (chain.foot - chain.hip) / reach[:, None]
        off = chain.knee - chain.hip
        off -= np.einsum("ij,ij->i", off, u)[:, None] * u
        assert np.all(off[ok, 0] > 1e-6), f"{side}: a knee bends backwards"


@pytest.mark.parametrize(
    "name",
    [None, "stairs_up_0p18.toml", "slope_lateral_0p15.toml", "grid_measured.toml"],
    ids=lambda n: n or "default",
)
def test_knee_ik_reaches_the_foot_at_every_frame(name):
    sc = (
        footplan.default_scenario()
        if name is None
        else footplan.load_scenario(ROOT / "examples" / name)
    )
    result = footplan.plan(sc)
    _check_legs(result, 100.0)
    scene = scene_3d(result, frame_rate_hz=100.0)
    # default links: REACH_MARGIN × the longest leg, so no frame is ever overstretched
    longest = max(
        float(c.reach_m.max()) for c in (scene.frames.poses.left, scene.frames.poses.right)
    )
    # (the geometry is measured on the 200 Hz path, these frames are 100 Hz)
    assert REACH_MARGIN * longest <= scene.geometry.reach_m <= REACH_MARGIN * longest * 1.001
    assert not scene.frames.poses.left.overstretched.any()
    assert not scene.frames.poses.right.overstretched.any()


def test_knee_ik_with_bounded_legs():
    result = footplan.plan(footplan.scenario_from_dict(LEGS_SCENARIO))
    scene = scene_3d(result, frame_rate_hz=100.0)
    g = scene.geometry
    assert g.source == "legs.max_length"
    assert g.thigh_length_m == g.shank_length_m == pytest.approx(0.54)
    _check_legs(result, 100.0)
    hips = scene.frames.poses.left.hip - scene.frames.poses.right.hip
    assert np.allclose(hips, [0.0, 0.16, 0.0])  # hip_width apart, as the planner's hips
    assert np.allclose(
        scene.frames.poses.pelvis, scene.frames.poses.com + np.array([0.0, 0.0, -0.05])
    )


def test_two_link_knee_closed_form():
    rng = np.random.default_rng(13)
    hip = rng.normal(size=(200, 3))
    direction = rng.normal(size=(200, 3))
    direction[:, 2] = -np.abs(direction[:, 2]) - 0.2
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    dist = rng.uniform(0.15, 1.3, size=200)  # |L1 - L2| = 0.1 < d: a knee exists or d > L1 + L2
    foot = hip + dist[:, None] * direction
    knee, over = two_link_knee(hip, foot, thigh_m=0.5, shank_m=0.6)
    assert np.array_equal(over, dist > 1.1)
    ok = ~over
    assert np.allclose(np.linalg.norm(knee - hip, axis=1), 0.5)
    assert np.allclose(np.linalg.norm(foot - knee, axis=1)[ok], 0.6)
    # out of reach: straight, at the thigh's length along the hip-foot line
    cross = np.cross(knee[over] - hip[over], foot[over] - hip[over])
    assert np.allclose(cross, 0.0, atol=1e-12)
    with pytest.raises(ValueError):
        biped_geometry(footplan.default_scenario().legs, longest_leg_m=float("nan"))


# ---------------------------------------------------------------------------------------------
# scene data: meshes, cones, forces


def test_box_mesh_is_closed_and_faces_outward():
    box = box_mesh((0.0, 0.0, 0.0), (2.0, 3.0, 4.0))
    v = box.vertices[box.faces]
    volume = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0
    assert volume == pytest.approx(24.0)  # positive: every normal points out


def test_terrain_mesh_has_walls_at_every_block_edge(default_plan):
    terrain = default_plan.terrain
    assert terrain is not None
    mesh = terrain_mesh(terrain, x_range=(-0.6, 4.6), y_range=(-0.4, 0.5))
    top = mesh.vertices[mesh.vertices[:, 2] > mesh.vertices[:, 2].min() + 1e-9]
    heights = terrain.height(top[:, 0], top[:, 1])
    assert np.allclose(top[:, 2], heights)  # every surface vertex is on h_T
    xs = set(np.round(mesh.vertices[:, 0], 9))
    for edge in terrain.x_edges:
        if -0.6 < edge < 4.6:
            assert round(edge, 9) in xs and round(edge - EDGE_GAP, 9) in xs, edge
    assert mesh.vertices[:, 2].max() == pytest.approx(max(b.top for b in terrain.features))


def test_friction_cone_and_use():
    normal = np.array([0.2, 0.0, 1.0])
    mu = 0.6
    cone = friction_cone(np.zeros(3), normal, mu)
    n = normal / np.linalg.norm(normal)
    rim = cone.vertices[1:]
    angles = np.arccos(rim @ n / np.linalg.norm(rim, axis=1))
    assert np.allclose(angles, math.atan(mu))
    uses = friction_use(rim, np.tile(n, (len(rim), 1)), np.full(len(rim), mu))
    assert np.allclose(uses, 1.0)  # a force along the cone's surface uses all of it
    assert np.isnan(friction_use(-rim[:1], n[None, :], np.array([mu])))[0]
    assert use_colour(0.0) == "#1a9850" and use_colour(1.0) == "#d73027"
    assert use_colour(float("nan")) != use_colour(0.0)
    with pytest.raises(ValueError):
        friction_cone(np.zeros(3), normal, 0.0)


def test_scene_forces_phases_and_readout(default_plan):
    scene = scene_3d(default_plan, frame_rate_hz=50.0)
    f = scene.frames
    assert {p.kind for p in scene.com_path} == {"single", "dual"}
    assert {p.side for p in scene.com_path if p.kind == "single"} == {"left", "right"}
    assert np.nanmax(f.friction_use_left) <= 1.0 and np.nanmax(f.friction_use_right) <= 1.0
    assert all(0.0 < h.peak_friction_use <= 1.0 for h in scene.footholds)
    dual = np.flatnonzero(f.phase == "dual")[3]
    tips = force_tips(scene, int(dual))
    for side, force in (("left", f.force_left), ("right", f.force_right)):
        foot, tip = tips[side]
        assert np.allclose(tip - foot, scene.arrow_m_per_n * force[dual])
    single = int(np.flatnonzero(f.phase == "single")[5])
    air = "left" if np.linalg.norm(f.force_left[single]) == 0 else "right"
    assert force_tips(scene, single)[air] is None
    words = readout(scene, single)
    assert words[0].startswith("t = ") and "single support on step" in words[1]
    assert any(f"{air} foot: in the air" == w for w in words)
    assert "dual support, step" in readout(scene, int(dual))[1]
    assert f.index_at(-1.0) == 0 and f.index_at(1e9) == len(f) - 1
    assert f.index_at(float(f.time_s[7]) + 1e-4) == 7


# ---------------------------------------------------------------------------------------------
# the simulated walk


def _write_simulation(plan: footplan.Plan, path: Path, *, feet: bool = True) -> None:
    traj = plan.sample(50.0)
    cols = ["t", "com_x", "com_y", "com_z"]
    data = [traj.time_s, *(traj.com_position[:, i] + 0.02 for i in range(3))]
    if feet:
        for side in ("left", "right"):
            pos = getattr(traj, f"{side}_foot_position")
            cols += [f"{side}_foot_{a}" for a in "xyz"]
            data += [pos[:, i] for i in range(3)]
        cols += ["trunk_qw", "trunk_qx", "trunk_qy", "trunk_qz", "note"]
        angle = 0.1
        n = traj.time_s.size
        data += [
            np.full(n, math.cos(angle / 2)),
            np.zeros(n),
            np.full(n, math.sin(angle / 2)),
            np.zeros(n),
        ]
    rows = [",".join(cols)]
    for r in range(traj.time_s.size):
        values = [f"{d[r]:.6f}" for d in data]
        rows.append(",".join(values + (["text"] if feet else [])))
    path.write_text("\n".join(rows) + "\n")


def test_simulation_csv(tmp_path, default_plan):
    path = tmp_path / "simulation.csv"
    _write_simulation(default_plan, path)
    sim = read_simulation_csv(path)
    assert sim.has_feet and sim.trunk_orientation_wxyz is not None
    axis = sim.trunk_axis()
    assert axis is not None and np.allclose(axis[0], [math.sin(0.1), 0.0, math.cos(0.1)])
    mid = sim.at(np.array([0.5 * default_plan.duration_s]))
    assert mid.com_position.shape == (1, 3)
    _write_simulation(default_plan, path, feet=False)
    assert not read_simulation_csv(path).has_feet

    bad = tmp_path / "bad.csv"
    for text, needle in (
        ("t,com_x,com_y\n0,0,0\n", "no column com_z"),
        ("t,com_x,com_y,com_z\n0,0,0,0\n0.1,a,0,0\n", "row 3, column com_x: not a number"),
        ("t,com_x,com_y,com_z\n0,0,0,0\n0,0,0,0\n", "row 3: time t does not increase"),
        ("t,com_x,com_y,com_z\n0,0,0,0\n", "at least two rows"),
        ("", "is empty"),
    ):
        bad.write_text(text)
        with pytest.raises(ScenarioError, match=re.escape(needle)):
            read_simulation_csv(bad)


# ---------------------------------------------------------------------------------------------
# the viewer's address


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def busy_port() -> Iterator[int]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield int(s.getsockname()[1])


def test_address_checks(busy_port):
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert is_loopback("127.3.4.5") and not is_loopback("0.0.0.0") and not is_loopback("10.1.2.3")
    assert check_address("127.0.0.1", _free_port(), allow_remote=False).loopback
    with pytest.raises(AddressError, match="--allow-remote"):
        check_address("0.0.0.0", 8080, allow_remote=False)
    assert not check_address("0.0.0.0", _free_port(), allow_remote=True).loopback
    for port in (0, 70000):
        with pytest.raises(AddressError, match="not a TCP port"):
            check_address("127.0.0.1", port, allow_remote=False)
    assert not port_is_free("127.0.0.1", busy_port)
    with pytest.raises(AddressError) as info:
        check_address("127.0.0.1", busy_port, allow_remote=False)
    suggested = int(re.search(r"--port (\d+) is free", info.value.remedy or "").group(1))
    assert suggested != busy_port and port_is_free("127.0.0.1", suggested)
    assert free_port("127.0.0.1", busy_port) > busy_port
    assert info.value.exit_code == 2


# ---------------------------------------------------------------------------------------------
# bad input of the commands (in process)


def test_view_bad_input(tmp_path, busy_port, monkeypatch):
    scenario = tmp_path / "flat.json"
    scenario.write_text(json.dumps(LEGS_SCENARIO))
    _clean_error(
        runner.invoke(app, ["view", str(scenario), "--host", "0.0.0.0"]), 2, "--allow-remote"
    )
    text = _clean_error(
        runner.invoke(app, ["view", str(scenario), "--port", str(busy_port)]), 2, "is in use"
    )
    assert re.search(r"fix: --port \d+ is free", text)
    _clean_error(runner.invoke(app, ["view", str(scenario), "--port", "0"]), 2, "not a TCP port")
    _clean_error(
        runner.invoke(app, ["view", str(scenario), "--frame-rate", "0"]), 2, "--frame-rate"
    )
    not_a_plan = tmp_path / "empty"
    not_a_plan.mkdir()
    (not_a_plan / "plan.json").write_text("{}")
    _clean_error(
        runner.invoke(app, ["view", str(not_a_plan), "--port", str(_free_port())]),
        2,
        "without a scenario file",
    )
    _clean_error(
        runner.invoke(app, ["view", str(tmp_path / "nope"), "--port", str(_free_port())]),
        2,
        "no such file",
    )
    infeasible = tmp_path / "too_fast.toml"
    infeasible.write_text(
        'name = "too-slow"\n[[steps]]\nx = 0.0\ny = -0.1\nz = 0.0\napex_velocity = 0.5\n'
        "[[steps]]\nx = 0.5\nz = 0.0\napex_velocity = 3.0\n"
    )
    _clean_error(
        runner.invoke(app, ["view", str(infeasible), "--port", str(_free_port())]),
        1,
        "infeasible plan",
    )
    monkeypatch.setitem(sys.modules, "viser", None)  # the viz extra not installed
    _clean_error(
        runner.invoke(app, ["view", str(scenario)]), 2, "footplan view needs", "footplan[viz]"
    )


def test_animate_bad_input(tmp_path, plan_dir, monkeypatch):
    for args, needle in (
        (["--out", str(tmp_path / "walk.avi")], "neither a .gif nor an .mp4"),
        (["--out", str(tmp_path / "w.gif"), "--fps", "0"], "--fps"),
        (["--out", str(tmp_path / "w.gif"), "--width", "333"], "--width"),
        (["--out", str(tmp_path / "w.gif"), "--camera", "drone"], "--camera"),
        (["--out", str(tmp_path / "w.gif"), "--speed", "100"], "--speed"),
        (["--out", str(tmp_path)], "neither a .gif"),
    ):
        _clean_error(runner.invoke(app, ["animate", str(plan_dir), *args]), 2, needle)
    directory = tmp_path / "d.gif"
    directory.mkdir()
    _clean_error(
        runner.invoke(app, ["animate", str(plan_dir), "--out", str(directory)]),
        2,
        "is a directory",
    )
    empty = tmp_path / "empty"
    empty.mkdir()
    _clean_error(
        runner.invoke(app, ["animate", str(empty), "--out", str(tmp_path / "w.gif")]),
        2,
        "without a scenario file",
    )
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    _clean_error(
        runner.invoke(app, ["animate", str(plan_dir), "--out", str(tmp_path / "w.mp4")]),
        2,
        "imageio_ffmpeg",
        "footplan[viz]",
    )
    assert not list(tmp_path.glob("w.*")) and not list(tmp_path.glob(".w*"))


def test_report_without_plotly(tmp_path, plan_dir, monkeypatch):
    monkeypatch.setitem(sys.modules, "plotly", None)
    monkeypatch.setitem(sys.modules, "plotly.graph_objects", None)
    _clean_error(
        runner.invoke(
            app, ["report", str(plan_dir), "--out", str(tmp_path), "--dpi", "30", "--interactive"]
        ),
        2,
        "footplan[viz]",
    )
    made = runner.invoke(app, ["report", str(plan_dir), "--out", str(tmp_path), "--dpi", "30"])
    assert made.exit_code == 0, made.output
    page = (tmp_path / "report.html").read_text()
    assert "Not included: it needs plotly" in page and "<script" not in page


def test_unusable_simulation_is_a_warning(tmp_path, capsys):
    from footplan.cli.view import _simulation

    (tmp_path / "simulation.csv").write_text("time,x\n0,1\n")
    assert _simulation(tmp_path) is None
    assert "the simulated walk is not shown" in capsys.readouterr().err
    assert _simulation(tmp_path / "simulation.csv") is None  # a file: no directory to look in


# ---------------------------------------------------------------------------------------------
# the viewer in process: scene, panel and playback (no browser)


def test_viewer_panel_with_and_without_simulation(tmp_path, default_plan):
    pytest.importorskip("viser")
    from footplan.viewer.server import Viewer

    scene = scene_3d(default_plan, frame_rate_hz=50.0)
    legs = default_plan.scenario.legs
    for feet in (None, True, False):
        sim = None
        if feet is not None:
            path = tmp_path / f"sim_{feet}.csv"
            _write_simulation(default_plan, path, feet=feet)
            sim = read_simulation_csv(path)
        address = check_address("127.0.0.1", _free_port(), allow_remote=False)
        viewer = Viewer(scene, address, legs=legs, simulation=sim)
        viewer.start()
        try:
            assert ("simulation" in viewer.toggles) == (sim is not None)
            assert (viewer.ghost is not None) == bool(feet)
            assert viewer.readout.content.startswith("t = 0.000 s")
            viewer._playing = True
            viewer.tick(1.25)
            assert viewer.time_slider.value == pytest.approx(1.25)
            assert (
                "t = 1.240 s" in viewer.readout.content or "t = 1.260 s" in viewer.readout.content
            )
            viewer.tick(1e3)  # past the end: stops there
            assert not viewer._playing and viewer.time_slider.value == pytest.approx(
                round(scene.duration_s, 2)
            )
            if sim is not None:
                assert "simulated CoM − planned CoM" in viewer.readout.content
        finally:
            viewer.stop()
        assert port_is_free("127.0.0.1", address.port)


# ---------------------------------------------------------------------------------------------
# footplan animate


def test_animate_gif(tmp_path, plan_dir, default_plan):
    from PIL import Image

    out = tmp_path / "walk.gif"
    made = runner.invoke(
        app,
        [
            "animate",
            str(plan_dir),
            "--out",
            str(out),
            "--fps",
            "4",
            "--speed",
            "2",
            "--width",
            "320",
            "--height",
            "180",
        ],
    )
    assert made.exit_code == 0, made.output
    assert out.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    duration = default_plan.duration_s
    with Image.open(out) as im:
        assert im.size == (320, 180)
        assert im.n_frames == len(sample_times(duration, 2.0))  # a frame per 0.5 s, and the end
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=float)
        im.seek(im.n_frames // 2)
        middle = np.asarray(im.convert("RGB"), dtype=float)
    assert first.std() > 10.0  # not blank
    assert np.mean(np.any(first != middle, axis=2)) > 0.01  # the biped moved
    assert f"wrote {out}" in made.output


@pytest.mark.slow
def test_animate_mp4(tmp_path, plan_dir):
    ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "walk.mp4"
    made = runner.invoke(
        app,
        [
            "animate",
            str(plan_dir),
            "--out",
            str(out),
            "--fps",
            "10",
            "--speed",
            "4",
            "--width",
            "320",
            "--height",
            "180",
            "--camera",
            "whole",
        ],
    )
    assert made.exit_code == 0, made.output
    data = out.read_bytes()
    assert data[4:8] == b"ftyp" and len(data) > 5_000
    frames, _ = ffmpeg.count_frames_and_secs(str(out))
    reported = re.search(r"(\d+) frames", made.output)
    assert reported is not None and frames == int(reported.group(1)) > 10
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


# ---------------------------------------------------------------------------------------------
# in the browser (headless Chromium, driven by playwright)


def _browser_or_skip() -> None:
    missing = []
    if not CHROMIUM.is_file():
        missing.append(f"{CHROMIUM} (apt-get install chromium)")
    try:
        import playwright  # noqa: F401
    except ImportError:
        missing.append("playwright (pip install -e '.[dev]')")
    if missing:
        if os.environ.get("CI"):
            pytest.fail("the browser tests need " + ", ".join(missing))
        pytest.skip("needs " + ", ".join(missing))


def _launch(p):  # type: ignore[no-untyped-def]
    return p.chromium.launch_persistent_context(
        tempfile.mkdtemp(prefix="footplan-chromium-"),
        executable_path=str(CHROMIUM),
        args=CHROMIUM_ARGS,
        headless=True,
        viewport={"width": 1280, "height": 800},
    )


def _pixels(png: bytes) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)


def _drawn_fraction(pixels: np.ndarray) -> float:
    """Share of pixels that differ from the background (the most common colour)."""
    flat = pixels.reshape(-1, 3)
    colours, counts = np.unique(flat, axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    return float(np.mean(np.abs(flat - background).sum(axis=1) > 30))


def _listening(port: int) -> list[str]:
    """Local addresses listening on ``port`` (from /proc/net/tcp and tcp6)."""
    out = []
    for name in ("tcp", "tcp6"):
        path = Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            local, state = fields[1], fields[3]
            addr, hex_port = local.split(":")
            if state != "0A" or int(hex_port, 16) != port:
                continue
            if name == "tcp":
                out.append(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
            else:
                out.append("ipv6:" + addr)
    return out


def _readout_time(page) -> float:  # type: ignore[no-untyped-def]
    text = page.get_by_text(re.compile(r"^t = [0-9.]+ s of")).first.inner_text()
    return float(re.search(r"t = ([0-9.]+) s", text).group(1))


@pytest.mark.slow
def test_view_in_the_browser(tmp_path, plan_dir, default_plan):
    """footplan view on a free port: listens on 127.0.0.1 only; Chromium draws the scene; the
    time slider moves the biped; the simulated walk has its toggle; Ctrl-C stops it (exit 0)."""
    _browser_or_skip()
    from playwright.sync_api import sync_playwright

    run_dir = tmp_path / "run"
    shutil.copytree(plan_dir, run_dir)
    _write_simulation(default_plan, run_dir / "simulation.csv")
    port = _free_port()
    started = time.perf_counter()
    proc = subprocess.Popen(
        [str(FOOTPLAN), "view", str(run_dir), "--port", str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = ""
        while "open http://" not in line:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            assert line or proc.poll() is None, proc.stderr.read()  # type: ignore[union-attr]
        ready_s = time.perf_counter() - started
        url = re.search(r"open (http://\S+) in a browser", line).group(1)
        assert url == f"http://127.0.0.1:{port}"
        if Path("/proc/net/tcp").exists():
            assert _listening(port) == ["127.0.0.1"], _listening(port)
        with sync_playwright() as p:
            ctx = _launch(p)
            page = ctx.new_page()
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            page.get_by_text(re.compile(r"^t = 0\.000 s of")).wait_for(timeout=60_000)
            canvas = page.locator("canvas").first
            for _ in range(60):  # the scene arrives over the websocket, then draws
                before = _pixels(canvas.screenshot())
                if _drawn_fraction(before[:, :900]) > 0.05:
                    break
                time.sleep(0.5)
            drawn_s = time.perf_counter() - started
            assert _drawn_fraction(before[:, :900]) > 0.05, "the scene is not drawn"
            (tmp_path / "view_t0.png").write_bytes(canvas.screenshot())
            # play: time runs on; pause: it stops
            page.get_by_role("button", name="Play", exact=True).click()
            pause = page.get_by_role("button", name="Pause", exact=True)
            pause.wait_for(timeout=10_000)
            page.get_by_text(re.compile(r"^t = (0\.[3-9]|[1-9])[0-9.]* s of")).wait_for(
                timeout=30_000
            )
            pause.click()
            page.get_by_role("button", name="Play", exact=True).wait_for(timeout=10_000)
            paused_at = _readout_time(page)
            time.sleep(1.0)
            assert _readout_time(page) == paused_at
            # move the time slider: click its track at 60 %
            track = page.locator(".mantine-Slider-root").first.bounding_box()
            assert track is not None
            page.mouse.click(track["x"] + 0.6 * track["width"], track["y"] + track["height"] / 2)
            deadline = time.monotonic() + 30.0  # until the readout leaves the paused time
            while _readout_time(page) == paused_at and time.monotonic() < deadline:
                time.sleep(0.1)
            moved_to = _readout_time(page)
            assert 0.4 * default_plan.duration_s < moved_to < 0.8 * default_plan.duration_s
            time.sleep(1.5)
            after = _pixels(canvas.screenshot())
            (tmp_path / "view_moved.png").write_bytes(canvas.screenshot())
            changed = float(np.mean(np.abs(after - before).sum(axis=2)[:, :900] > 30))
            assert changed > 0.002, f"the picture did not change ({changed:.4f})"
            # the simulated walk: its toggle shows it
            toggle = page.get_by_text("simulated motion")
            assert toggle.count() == 1
            page.get_by_text("simulated CoM − planned CoM").first.wait_for(timeout=10_000)
            ctx.close()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert "footplan view: stopped" in out and "Traceback" not in err
    assert not _listening(port)
    print(f"\nviewer: URL after {ready_s:.2f} s, scene drawn after {drawn_s:.2f} s")


@pytest.mark.slow
def test_report_3d_view_offline_in_the_browser(tmp_path, default_plan):
    """report.html opened from disk with the network cut: the plotly 3D view renders (WebGL),
    animates to another time, and nothing is fetched from outside the file."""
    _browser_or_skip()
    pytest.importorskip("plotly")
    from playwright.sync_api import sync_playwright

    from footplan.viz.report import write_report

    path = write_report(default_plan, tmp_path, dpi=40)
    requests: list[str] = []
    with sync_playwright() as p:
        ctx = _launch(p)
        ctx.set_offline(True)
        ctx.route(
            re.compile(r"^(?!file:|data:|blob:).*"),
            lambda route: (requests.append(route.request.url), route.abort()),
        )
        page = ctx.new_page()
        page.goto(path.as_uri())
        plot = page.locator("#footplan-view-3d")
        page.wait_for_selector("#footplan-view-3d .gl-container canvas", timeout=90_000)
        plot.scroll_into_view_if_needed()
        time.sleep(1.0)
        info = page.evaluate(
            "() => { const gd = document.getElementById('footplan-view-3d');"
            " return [gd._fullData.length, gd._transitionData._frames.length,"
            " gd._fullData.filter(t => t.type === 'mesh3d').length]; }"
        )
        traces, frames, meshes = info
        assert meshes == 2 and traces >= 12 and frames > 50
        before = _pixels(plot.screenshot())
        assert _drawn_fraction(before) > 0.05
        (tmp_path / "report_3d.png").write_bytes(plot.screenshot())
        page.evaluate(
            "() => { const gd = document.getElementById('footplan-view-3d');"
            " const f = gd._transitionData._frames; return Plotly.animate(gd,"
            " [f[Math.floor(f.length * 0.6)].name], {frame: {duration: 0, redraw: true},"
            " mode: 'immediate', transition: {duration: 0}}); }"
        )
        time.sleep(1.0)
        after = _pixels(plot.screenshot())
        assert float(np.mean(np.abs(after - before).sum(axis=2) > 30)) > 0.002
        ctx.close()
    assert requests == [], requests


def test_heavy_packages_load_lazily():
    """footplan, its viz and viewer packages and the CLI load none of the 3D packages."""
    code = (
        "import sys, footplan, footplan.viz, footplan.viewer, footplan.cli.app\n"
        "heavy = ('matplotlib', 'plotly', 'viser', 'imageio_ffmpeg', 'playwright')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_an_mp4_ffmpeg_cannot_write_is_one_output_error_and_leaves_no_file(tmp_path, default_plan):
    """ffmpeg's failures (imageio-ffmpeg raises RuntimeError) end as one OutputError naming the
    file; neither the target nor the temporary file beside it is left."""
    from footplan.errors import OutputError
    from footplan.viz.animation import AnimationSettings, _write_mp4

    seen: list[str] = []

    class BrokenFfmpeg:
        @staticmethod
        def write_frames(name, *args, **kwargs):
            seen.append(name)
            raise RuntimeError("ffmpeg: no encoder")

    out = tmp_path / "walk.mp4"
    with pytest.raises(OutputError, match=r"cannot write .*walk\.mp4: ffmpeg: no encoder"):
        _write_mp4(BrokenFfmpeg, default_plan, out, AnimationSettings())
    assert seen and seen[0].endswith(".mp4")  # (ffmpeg picks the format by the extension)
    assert list(tmp_path.iterdir()) == []
