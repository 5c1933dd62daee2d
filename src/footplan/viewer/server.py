"""The browser viewer: a viser server drawing a plan's :class:`~footplan.viz.scene3d.Scene3D`
with an animated biped, and its controls.

viser is the ``viz`` extra and is imported only here. The scene: the terrain, the footholds
with their friction cones (coloured by the largest friction use of their foot), the CoM path
coloured by phase, the swing-foot paths, and the biped (trunk; per leg a thigh and a shank
with the knee solved by two-link IK, :mod:`footplan.viz.biped`; feet) with the ground force
on each foot in contact as an arrow (:data:`~footplan.viz.scene3d.ARROW_PER_BODY_WEIGHT_M` per
body weight, coloured by friction use). The panel: play/pause, a time slider, the playback
speed, what the frame shows (time, phase, step, forces, friction use and margins), a camera
that follows the CoM, and one toggle per layer — plus the simulated walk when a
``simulation.csv`` (:mod:`footplan.io.simulation_file`) is given.

The server never opens viser's public share tunnel (its button is hidden and its request
refused): a viewer on the loopback interface stays on this machine.
"""

from __future__ import annotations

import contextlib
import io
import threading
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np

from footplan.errors import AddressError
from footplan.extras import require
from footplan.io.simulation_file import SimulatedMotion
from footplan.scenario.model import LegSettings
from footplan.viewer.address import Address
from footplan.viz.biped import BipedPoses, biped_poses
from footplan.viz.palette import (
    COM_COLOUR,
    SIMULATION_COLOUR,
    TRUNK_COLOUR,
    phase_colour,
    rgb,
    side_colour,
    use_colour,
)
from footplan.viz.scene3d import Scene3D, force_tips, readout

if TYPE_CHECKING:
    import viser

FEATURE = "footplan view"
TICK_S = 1.0 / 30.0
"""Wall-clock period of the playback loop, s."""
TIME_STEP_S = 0.01
"""Resolution of the time slider, s."""
FOOT_SIZE_M = (0.20, 0.08, 0.02)
TERRAIN_COLOUR = "#a89f92"  # GROUND_COLOUR a shade darker: the viewer's lights are bright
LINK_RADIUS_M = 0.025
JOINT_RADIUS_M = 0.035


def _quaternion_z_to(direction: np.ndarray) -> tuple[float, float, float, float]:
    """The rotation (w, x, y, z) taking +z to ``direction``: q ∝ (1 + ẑ·d, ẑ × d)."""
    d = direction / max(float(np.linalg.norm(direction)), 1e-12)
    w, x, y = 1.0 + d[2], -d[1], d[0]
    if w < 1e-9:  # d = −z: half a turn about x
        return (0.0, 1.0, 0.0, 0.0)
    n = float(np.sqrt(w * w + x * x + y * y))
    return (w / n, x / n, y / n, 0.0)


class _Biped:
    """The scene nodes of one drawn biped (planned or simulated) and how to pose them."""

    def __init__(
        self, server: viser.ViserServer, root: str, poses: BipedPoses, *, ghost: bool
    ) -> None:
        scene = server.scene
        self.poses = poses
        opacity = 0.55 if ghost else None
        trunk = SIMULATION_COLOUR if ghost else TRUNK_COLOUR
        self.links: dict[str, Any] = {}
        self.joints: dict[str, Any] = {}
        self.feet: dict[str, Any] = {}
        self.links["trunk"] = scene.add_cylinder(
            f"{root}/trunk", radius=0.07, height=1.0, color=rgb(trunk), opacity=opacity
        )
        self.joints["head"] = scene.add_icosphere(
            f"{root}/head", radius=0.09, color=rgb(trunk), opacity=opacity
        )
        self.joints["com"] = scene.add_icosphere(
            f"{root}/com", radius=0.05, color=rgb(SIMULATION_COLOUR if ghost else COM_COLOUR)
        )
        for side in ("left", "right"):
            colour = rgb(SIMULATION_COLOUR if ghost else side_colour(side))
            for link in ("pelvis", "thigh", "shank"):
                self.links[f"{side}_{link}"] = scene.add_cylinder(
                    f"{root}/{side}_{link}",
                    radius=LINK_RADIUS_M,
                    height=1.0,
                    color=colour,
                    opacity=opacity,
                )
            for joint in ("hip", "knee"):
                self.joints[f"{side}_{joint}"] = scene.add_icosphere(
                    f"{root}/{side}_{joint}", radius=JOINT_RADIUS_M, color=colour, opacity=opacity
                )
            self.feet[side] = scene.add_box(
                f"{root}/{side}_foot", dimensions=FOOT_SIZE_M, color=colour, opacity=opacity
            )

    def _link(self, key: str, a: np.ndarray, b: np.ndarray) -> None:
        node = self.links[key]
        length = float(np.linalg.norm(b - a))
        node.visible = length > 1e-6
        if length > 1e-6:
            node.position = tuple(0.5 * (a + b))
            node.wxyz = _quaternion_z_to(b - a)
            node.height = length

    def show(self, i: int) -> None:
        p = self.poses
        self._link("trunk", p.pelvis[i], p.shoulders[i])
        axis = p.shoulders[i] - p.pelvis[i]
        axis = axis / max(float(np.linalg.norm(axis)), 1e-12)
        self.joints["head"].position = tuple(p.shoulders[i] + 0.12 * axis)
        self.joints["com"].position = tuple(p.com[i])
        for side, chain in (("left", p.left), ("right", p.right)):
            self._link(f"{side}_pelvis", p.pelvis[i], chain.hip[i])
            self._link(f"{side}_thigh", chain.hip[i], chain.knee[i])
            self._link(f"{side}_shank", chain.knee[i], chain.foot[i])
            self.joints[f"{side}_hip"].position = tuple(chain.hip[i])
            self.joints[f"{side}_knee"].position = tuple(chain.knee[i])
            foot = chain.foot[i] + np.array([0.0, 0.0, 0.5 * FOOT_SIZE_M[2]])
            self.feet[side].position = tuple(foot)


def _segments(points: np.ndarray) -> np.ndarray:
    """A polyline (n × 3) as n − 1 segments (n − 1 × 2 × 3)."""
    return np.stack((points[:-1], points[1:]), axis=1)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """viser prints a banner and status lines with rich: the CLI prints its own."""
    with contextlib.redirect_stdout(io.StringIO()):
        yield


class Viewer:
    """A running viewer: :meth:`start` serves ``scene`` at ``address``; :meth:`run` plays it
    until :meth:`stop` (or Ctrl-C in the caller)."""

    def __init__(
        self,
        scene: Scene3D,
        address: Address,
        *,
        legs: LegSettings,
        simulation: SimulatedMotion | None = None,
    ) -> None:
        self.scene = scene
        self.address = address
        self.legs = legs
        self.simulation = simulation
        self._time_s = 0.0
        self._playing = False
        self._follow_com: np.ndarray | None = None
        self._stop = threading.Event()
        self._lock = threading.RLock()
        self.server: viser.ViserServer | None = None

    @property
    def url(self) -> str:
        return self.address.url

    # -- setting up ------------------------------------------------------------------------

    def start(self) -> None:
        """Start the server and build the scene and panel; :class:`AddressError` if the port
        was taken meanwhile."""
        viser_mod = require("viser", extra="viz", feature=FEATURE)
        with _quiet():
            server = viser_mod.ViserServer(
                host=self.address.host, port=self.address.port, label="footplan", verbose=False
            )
        if server.get_port() != self.address.port:  # viser moves on to a free port silently
            with _quiet():
                server.stop()
            raise AddressError(
                f"port {self.address.port} on {self.address.host} was taken while the plan "
                "was made",
                host=self.address.host,
                port=self.address.port,
                remedy=f"--port {server.get_port()} was free",
            )
        setattr(server, "request_share_url", _no_share_url)  # noqa: B010 - never a public tunnel
        self.server = server
        server.gui.configure_theme(show_share_button=False, show_logo=False)
        server.scene.set_up_direction("+z")
        # shadows would double the cost of every frame (and the scene needs none to be read)
        # and an environment map costs seconds to prepare in a software renderer: plain lights
        server.scene.configure_default_lights(cast_shadow=False)
        server.scene.configure_environment_map(hdri=None)
        server.scene.add_light_hemisphere(
            "/lights/sky", sky_color=(255, 255, 255), ground_color=(90, 80, 70), intensity=2.0
        )
        self._build_scene(server)
        self._build_panel(server)
        self._set_initial_camera(server)
        self._show(0)

    def _set_initial_camera(self, server: viser.ViserServer) -> None:
        """The whole walk in view, from its right side and a little behind and above."""
        lo, hi = np.asarray(self.scene.bounds_low), np.asarray(self.scene.bounds_high)
        centre = 0.5 * (lo + hi)
        size = float(max(hi[0] - lo[0], hi[2] - lo[2], 2.0))
        server.initial_camera.look_at = tuple(centre)
        server.initial_camera.position = tuple(centre + size * np.array([-0.25, -0.95, 0.35]))

    def _build_scene(self, server: viser.ViserServer) -> None:
        s = self.scene
        add = server.scene
        self.layers: dict[str, Any] = {}
        for name in ("terrain", "footholds", "com_path", "swing_paths", "biped", "forces"):
            self.layers[name] = add.add_frame(f"/{name}", show_axes=False)
        add.add_mesh_simple(
            "/terrain/ground",
            vertices=s.ground.vertices,
            faces=s.ground.faces,
            color=rgb(TERRAIN_COLOUR),
            flat_shading=True,
            side="double",
        )
        for f in s.footholds:
            x, y, z = f.position
            add.add_box(
                f"/footholds/plate_{f.index}",
                dimensions=(FOOT_SIZE_M[0], FOOT_SIZE_M[1], 0.004),
                color=rgb(side_colour(f.side)),
                position=(x, y, z + 0.002),
            )
            add.add_mesh_simple(
                f"/footholds/cone_{f.index}",
                vertices=f.cone.vertices,
                faces=f.cone.faces,
                color=rgb(use_colour(f.peak_friction_use)),
                opacity=0.4,
                side="double",
            )
            add.add_label(
                f"/footholds/label_{f.index}", text=str(f.index), position=(x, y, z + 0.16)
            )
        for k, piece in enumerate(s.com_path):
            add.add_line_segments(
                f"/com_path/piece_{k}",
                points=_segments(piece.points),
                colors=rgb(phase_colour(piece.kind, piece.side)),
                thickness=0.012,
            )
        for side, path in s.swing_paths.items():
            add.add_line_segments(
                f"/swing_paths/{side}",
                points=_segments(path),
                colors=rgb(side_colour(side)),
                thickness=0.005,
            )
        self.biped = _Biped(server, "/biped", s.frames.poses, ghost=False)
        self.arrows = {
            side: add.add_arrows(
                f"/forces/{side}",
                points=np.zeros((1, 2, 3)) + np.array([[[0, 0, 0], [0, 0, 0.1]]]),
                colors=np.array([rgb(use_colour(0.0))]),
                shaft_radius=0.012,
                head_radius=0.03,
                head_length=0.06,
            )
            for side in ("left", "right")
        }
        self.ghost: _Biped | None = None
        self.sim_frames: SimulatedMotion | None = None
        if self.simulation is not None:
            self.layers["simulation"] = add.add_frame("/simulation", show_axes=False, visible=False)
            sim = self.simulation.at(s.frames.time_s)
            self.sim_frames = sim
            add.add_line_segments(
                "/simulation/com_path",
                points=_segments(self.simulation.com_position),
                colors=rgb(SIMULATION_COLOUR),
                thickness=0.01,
            )
            if sim.has_feet:
                assert sim.left_foot_position is not None and sim.right_foot_position is not None
                poses = biped_poses(
                    self.legs,
                    time_s=sim.time_s,
                    com=sim.com_position,
                    left_foot=sim.left_foot_position,
                    right_foot=sim.right_foot_position,
                    geometry=s.geometry,
                    trunk_axis=sim.trunk_axis(),
                )
                self.ghost = _Biped(server, "/simulation/biped", poses, ghost=True)
            else:
                self.sim_com = add.add_icosphere(
                    "/simulation/com", radius=0.06, color=rgb(SIMULATION_COLOUR)
                )

    def _build_panel(self, server: viser.ViserServer) -> None:
        s = self.scene
        gui = server.gui
        gui.add_markdown(f"**{_md(s.title)}**")
        with gui.add_folder("Playback"):
            self.play_button = gui.add_button("Play", hint="Play or pause the walk")
            self.time_slider = gui.add_slider(
                "time (s)",
                min=0.0,
                max=round(s.duration_s, 2),
                step=TIME_STEP_S,
                initial_value=0.0,
            )
            self.speed = gui.add_slider("speed (×)", min=0.1, max=2.0, step=0.05, initial_value=1.0)
            self.follow = gui.add_checkbox("camera follows the CoM", initial_value=False)
            self.readout = gui.add_markdown("")
        with gui.add_folder("Layers"):
            labels = {
                "terrain": "terrain" if s.ground_kind == "terrain" else "footholds' stands",
                "footholds": "footholds and friction cones",
                "com_path": "CoM path (by phase)",
                "swing_paths": "swing-foot paths",
                "biped": "biped",
                "forces": "ground forces",
            }
            self.toggles = {}
            for name, label in labels.items():
                self.toggles[name] = gui.add_checkbox(label, initial_value=True)
            if self.simulation is not None:
                self.toggles["simulation"] = gui.add_checkbox(
                    "simulated motion", initial_value=False
                )
                self.sim_offset = gui.add_slider(
                    "simulation offset y (m)", min=-1.0, max=1.0, step=0.05, initial_value=0.0
                )

                @self.sim_offset.on_update
                def _(_: Any) -> None:
                    self.layers["simulation"].position = (0.0, self.sim_offset.value, 0.0)

        for name, box in self.toggles.items():
            box.on_update(self._toggle(name))
        gui.add_markdown(_legend(s, self.simulation))

        @self.play_button.on_click
        def _(_: Any) -> None:
            with self._lock:
                self._playing = not self._playing
                if self._playing and self._time_s >= s.duration_s - 1e-9:
                    self._time_s = 0.0
                self.play_button.label = "Pause" if self._playing else "Play"

        @self.time_slider.on_update
        def _(event: Any) -> None:
            with self._lock:
                if event.client is not None:  # the user moved it
                    self._time_s = float(self.time_slider.value)
                self._show(s.frames.index_at(float(self.time_slider.value)))

        @self.follow.on_update
        def _(_: Any) -> None:
            self._follow_com = None

    def _toggle(self, name: str) -> Any:
        def update(_: Any) -> None:
            self.layers[name].visible = bool(self.toggles[name].value)

        return update

    # -- showing a frame -------------------------------------------------------------------

    def _show(self, i: int) -> None:
        server = self.server
        assert server is not None
        s = self.scene
        with server.atomic():
            self.biped.show(i)
            tips = force_tips(s, i)
            uses = {"left": s.frames.friction_use_left[i], "right": s.frames.friction_use_right[i]}
            for side, arrow in self.arrows.items():
                tip = tips[side]
                arrow.visible = tip is not None
                if tip is not None:
                    arrow.points = np.array([[tip[0], tip[1]]])
                    arrow.colors = np.array([rgb(use_colour(float(uses[side])))])
            lines = readout(s, i)
            if self.ghost is not None:
                self.ghost.show(i)
            elif self.sim_frames is not None:
                self.sim_com.position = tuple(self.sim_frames.com_position[i])
            if self.sim_frames is not None:
                gap = float(np.linalg.norm(self.sim_frames.com_position[i] - s.frames.poses.com[i]))
                lines.append(f"simulated CoM − planned CoM: {100 * gap:.1f} cm")
            overstretched = [
                side
                for side, chain in (("left", s.frames.poses.left), ("right", s.frames.poses.right))
                if chain.overstretched[i]
            ]
            if overstretched:
                lines.append(f"out of reach of legs.max_length: {', '.join(overstretched)} foot")
            self.readout.content = "\n\n".join(_md(line) for line in lines)
            self._follow(server, s.frames.poses.com[i])

    def _follow(self, server: viser.ViserServer, com: np.ndarray) -> None:
        if not self.follow.value:
            return
        if self._follow_com is None:
            self._follow_com = com.copy()
            return
        delta = com - self._follow_com
        self._follow_com = com.copy()
        if float(np.linalg.norm(delta)) < 1e-9:
            return
        for client in server.get_clients().values():
            with client.atomic():
                client.camera.look_at = tuple(np.asarray(client.camera.look_at) + delta)
                client.camera.position = tuple(np.asarray(client.camera.position) + delta)

    # -- playing ---------------------------------------------------------------------------

    def tick(self, wall_dt_s: float) -> None:
        """Advance the playback by ``wall_dt_s`` of wall-clock time (when playing)."""
        with self._lock:
            if not self._playing:
                return
            t = self._time_s + wall_dt_s * float(self.speed.value)
            if t >= self.scene.duration_s:
                t = self.scene.duration_s
                self._playing = False
                self.play_button.label = "Play"
            self._time_s = t
            slider_value = round(round(t / TIME_STEP_S) * TIME_STEP_S, 2)
            self.time_slider.value = slider_value  # type: ignore[misc]  # viser's setter

    def run(self) -> None:
        """Play until :meth:`stop` (a KeyboardInterrupt in the caller's thread ends it too)."""
        last = time.monotonic()
        while not self._stop.wait(TICK_S):
            now = time.monotonic()
            self.tick(now - last)
            last = now

    def stop(self) -> None:
        """Stop playing and shut the server down."""
        self._stop.set()
        if self.server is not None:
            with _quiet():
                self.server.stop()
            self.server = None


def _no_share_url(*_: Any, **__: Any) -> None:
    """viser's share tunnel would publish the viewer on the internet: refused."""
    return None


def _md(text: str) -> str:
    """Plain text for a markdown cell (markdown's special characters escaped)."""
    out = text
    for ch in "\\`*_{}[]<>()#+!|":
        out = out.replace(ch, "\\" + ch)
    return out


def _legend(scene: Scene3D, simulation: SimulatedMotion | None) -> str:
    g = scene.geometry
    lines = [
        "**Colours.** CoM path: single support on the left foot blue, on the right red, dual "
        "support purple. Force arrows and cones: friction use ‖f_t‖ / (μ f_n), green 0 %, "
        "yellow 50 %, red 100 % (the cone's edge); grey: unloaded.",
        f"**Arrows.** Ground force on each foot in contact, "
        f"{scene.arrow_m_per_n * scene.body_weight_n:g} m per body weight "
        f"(M g = {scene.body_weight_n:.0f} N).",
        f"**Legs.** Thigh {g.thigh_length_m:.3f} m, shank {g.shank_length_m:.3f} m "
        f"({_md(g.source)}); hips as the planner's, knees by two-link IK, bent forward.",
    ]
    if simulation is not None:
        what = "biped" if simulation.has_feet else "CoM"
        lines.append(
            f"**Simulation.** {_md(simulation.source.name)}: the simulated {what} (green)."
        )
    return "\n\n".join(lines)
