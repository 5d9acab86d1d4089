"""Meshcat playback of a plan or a simulation, and a self-contained HTML replay.

The robot is drawn from its URDF visuals (``pinocchio.visualize.MeshcatVisualizer``; meshes
with ``package://`` paths resolve in the robot's package folders, e.g. example-robot-data's
share folder, without ROS_PACKAGE_PATH). The motion is a ``meshcat.animation.Animation`` with
one keyframe per sample at ``rate`` frames per second, so the browser's own play, pause and
scrubbing controls work. The scene also has the start and goal postures as translucent ghosts,
the path of the passive link's tip as a line, and a label naming the phase (Swing A, free
rotation, Swing B) that changes with the animation. A plan made with collision checking shows
its floor and obstacles. The camera is framed on the arm's reach, looking down on a planar arm.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InputError
from .output import HTML_SUFFIXES, atomic_write_bytes, check_output_path
from .results import Phase

if TYPE_CHECKING:
    from .model import UnderactuatedRobot
    from .results import Plan
    from .simulate import Simulation

ROOT = "nonholo"
GHOST_START = (0.25, 0.55, 1.0, 0.3)
GHOST_GOAL = (0.2, 0.85, 0.35, 0.3)
PHASES = tuple(ph.label for ph in Phase)


def visual_geometry(robot: UnderactuatedRobot) -> Any:
    """The robot's URDF visual geometry for its (possibly reduced) Pinocchio model."""
    from .robots import urdf_geometry

    return urdf_geometry(robot, "visual")[1]


def _label_png(text: str) -> bytes:
    """A PNG of ``text``, black on white."""
    from PIL import Image, ImageDraw, ImageFont

    img = Image.new("RGB", (512, 96), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=56)
    except TypeError:  # pragma: no cover - Pillow < 10.1
        font = ImageFont.load_default()
    draw.text((8, 12), text, fill=(20, 20, 20), font=font)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


@dataclass
class Replay:
    """A scene with its animation. ``viewer`` is the live ``meshcat.Visualizer``."""

    viewer: Any
    animation: Any
    times: np.ndarray  # the motion's time of each keyframe, s
    q: np.ndarray  # joint angles of each keyframe
    rate: float
    speed: float

    @property
    def url(self) -> str:
        return str(self.viewer.url())

    def html(self) -> str:
        """A self-contained HTML page of the scene, animation included (works offline)."""
        return str(self.viewer.static_html())

    def close(self) -> None:
        """Stop the meshcat server this replay started (if any) and drop its socket, so that
        the process can exit at once (a pending zmq socket can block interpreter exit)."""
        window = getattr(self.viewer, "window", None)
        socket = getattr(window, "zmq_socket", None)
        if socket is not None:
            try:
                socket.setsockopt(zmq_linger_option(), 0)
                socket.close()
            except Exception:  # pragma: no cover - best effort at shutdown
                pass
        proc = getattr(window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except Exception:  # pragma: no cover
                proc.kill()

    def write_html(self, path: str | Path) -> Path:
        """Write :meth:`html` to ``path`` (whole or not at all)."""
        path = check_output_path(path, HTML_SUFFIXES, "HTML file")
        atomic_write_bytes(path, self.html().encode())
        return path


def zmq_linger_option() -> int:
    import zmq

    return int(zmq.LINGER)


def keyframe_times(duration: float, rate: float, speed: float) -> np.ndarray:
    """Motion times of the keyframes: one per frame at ``rate`` fps, the motion played
    ``speed`` times faster than real time, the last keyframe at the end of the motion."""
    if not (rate > 0 and speed > 0):
        raise InputError(f"rate and speed must be positive, got {rate} and {speed}")
    step = speed / rate
    n = int(np.floor(duration / step + 1e-9)) + 1
    t = np.arange(n) * step
    if t[-1] < duration - 1e-12:
        t = np.append(t, duration)
    return t


#: Colours of the scene: the floor and the obstacles.
FLOOR_COLOUR = 0xB0A890
OBSTACLE_COLOUR = 0xD04040


def _draw_scene(node: Any, plan: Plan, reach: float, centre: np.ndarray) -> int:
    """The plan's floor (a square of 3 × the arm's reach about its base) and obstacles, when
    it was planned with collision checking. Returns how many objects were drawn."""
    import meshcat.geometry as mg
    import meshcat.transformations as mtf

    from .collision import Clearance

    c = plan.constraints.of(Clearance)
    if c is None:
        return 0
    world = c.world  # type: ignore[attr-defined]
    drawn = 0
    if world.floor is not None:
        side = 3.0 * reach
        node["floor"].set_object(mg.Box([side, side, 0.002]),
                                 mg.MeshLambertMaterial(color=FLOOR_COLOUR, opacity=0.6,
                                                        transparent=True))
        node["floor"].set_transform(mtf.translation_matrix(
            [centre[0], centre[1], world.floor - 0.001]))
        drawn += 1
    for o in world.scene.obstacles:
        s = o.size
        shape = {"box": lambda: mg.Box(list(s)), "sphere": lambda: mg.Sphere(s[0]),
                 # meshcat's cylinder is along y, coal's along z
                 "cylinder": lambda: mg.Cylinder(s[1], s[0]),
                 "capsule": lambda: mg.Cylinder(s[1] + 2 * s[0], s[0])}.get(o.shape)
        meshes = {".obj": mg.ObjMeshGeometry, ".dae": mg.DaeMeshGeometry}
        obj = (shape() if shape is not None else meshes.get(
            Path(o.path).suffix.lower(), mg.StlMeshGeometry).from_file(o.path))
        T = o.placement.homogeneous
        if o.shape in ("cylinder", "capsule"):
            T = T @ mtf.rotation_matrix(np.pi / 2, [1, 0, 0])
        elif o.shape == "mesh":
            T = T @ np.diag([s[0], s[0], s[0], 1.0])
        node[o.name].set_object(obj, mg.MeshLambertMaterial(color=OBSTACLE_COLOUR, opacity=0.7,
                                                            transparent=True))
        node[o.name].set_transform(T)
        drawn += 1
    return drawn


def show(plan: Plan, simulation: Simulation | None = None, *, rate: float = 30.0,
         speed: float = 1.0, viewer: Any = None, open_browser: bool = False) -> Replay:
    """Replay ``plan`` (or ``simulation`` of it) in Meshcat.

    Args:
        plan: The plan: its robot, start and goal (ghosts) and, without ``simulation``, its
            motion.
        simulation: A simulation of the plan to replay instead (its true motion).
        rate: Keyframes per second of animation.
        speed: Playback speed (2: twice as fast as real time).
        viewer: A ``meshcat.Visualizer`` to draw in (default: a new local server).
        open_browser: Open the scene in a browser.
    """
    import meshcat
    import meshcat.geometry as mg
    import meshcat.transformations as mtf
    import pinocchio as pin
    from meshcat.animation import Animation
    from pinocchio.visualize import MeshcatVisualizer


    robot = plan.robot
    geom = visual_geometry(robot)
    if simulation is not None:
        t_src, q_src, ph_src = (simulation.samples.t, simulation.samples.q,
                                simulation.samples.phase)
        duration = float(t_src[-1])
    else:
        duration = plan.durations.total
    times = keyframe_times(duration, rate, speed)
    if simulation is not None:
        idx = np.clip(np.searchsorted(t_src, times - 1e-12), 0, len(t_src) - 1)
        q, phase = q_src[idx], ph_src[idx]
    else:
        smp = plan.sample(times)
        q, phase = smp.q, smp.phase

    if viewer is None:
        # meshcat prints "You can open the visualizer by visiting ..."; whoever serves the
        # replay says where (an offline HTML file needs no server at all).
        with contextlib.redirect_stdout(io.StringIO()):
            viewer = meshcat.Visualizer()
    vis = viewer
    vis[ROOT].delete()
    viz = MeshcatVisualizer(robot.model, geom, geom)
    viz.initViewer(viewer=vis[ROOT])
    viz.loadViewerModel(rootNodeName="robot")
    for name, angles, colour in (("start", plan.start, GHOST_START),
                                 ("goal", plan.goal, GHOST_GOAL)):
        ghost = MeshcatVisualizer(robot.model, geom, geom)
        ghost.initViewer(viewer=vis[ROOT])
        ghost.loadViewerModel(rootNodeName=f"ghost_{name}", visual_color=list(colour))
        ghost.display(robot.configuration(angles))

    # the passive link's tip, and the camera framed on the reach
    pts = robot.chain_points(plan.sample_rate(200.0).q if simulation is None else q)
    tip = pts[:, -1]
    vis[ROOT]["tip_path"].set_object(mg.Line(mg.PointsGeometry(tip.T.astype(np.float32)),
                                             mg.LineBasicMaterial(color=0xCC2222)))
    reach = float(np.linalg.norm(pts.reshape(-1, 3) - pts[0, 0], axis=1).max()) or 1.0
    centre = pts[0, 0]
    spread_z = float(np.ptp(pts[..., 2]))
    planar = spread_z < 0.05 * reach
    vis["/Cameras/default"].set_transform(mtf.translation_matrix(centre))
    # meshcat's camera frame is y-up: (x, y, z) there is (x, -z, y) in the world
    cam = [0.0, 2.6 * reach, 0.01 * reach] if planar else [1.1 * reach, 0.9 * reach, 1.1 * reach]
    vis["/Cameras/default/rotated/<object>"].set_property("position", cam)

    # phase labels, shown one at a time by the animation (the others wait out of view)
    label = vis[ROOT]["phase"]
    corner = (centre + np.array([-0.6 * reach, 1.1 * reach, 0.0]) if planar
              else centre + np.array([0.0, 0.0, 1.3 * reach]))
    turn = np.eye(4) if planar else mtf.rotation_matrix(np.pi / 2, [1, 0, 0])
    shown = mtf.translation_matrix(corner) @ turn
    hidden = mtf.translation_matrix(corner + np.array([0.0, 0.0, 1e3 * reach])) @ turn
    for k, name in enumerate(PHASES):
        tex = mg.ImageTexture(image=mg.PngImage(_label_png(name)))
        label[str(k)].set_object(mg.Box([0.8 * reach, 0.15 * reach, 1e-3 * reach]),
                                 mg.MeshBasicMaterial(map=tex))
        label[str(k)].set_transform(shown if k == int(phase[0]) else hidden)

    anim = Animation(default_framerate=rate)
    model, data = robot.model, robot.model.createData()
    gdata = pin.GeometryData(geom)
    names = [viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in geom.geometryObjects]
    for k in range(len(times)):
        pin.forwardKinematics(model, data, robot.configuration(q[k]))
        pin.updateGeometryPlacements(model, data, geom, gdata)
        with anim.at_frame(vis[ROOT], k) as frame:
            for g, name in zip(geom.geometryObjects, names):
                T = gdata.oMg[geom.getGeometryId(g.name)].homogeneous
                T = T @ np.diag(np.concatenate([g.meshScale, [1.0]]))
                frame[name].set_transform(T)
            for j in range(len(PHASES)):
                frame["phase"][str(j)].set_transform(shown if int(phase[k]) == j else hidden)
    _draw_scene(vis[ROOT]["scene"], plan, reach, centre)
    vis.set_animation(anim, play=True, repetitions=1)
    if open_browser:  # pragma: no cover - needs a browser
        vis.open()
    return Replay(viewer=vis, animation=anim, times=times, q=q, rate=rate, speed=speed)
