"""Collision geometry: the robot's own (from its URDF, through Pinocchio's ``GeometryModel`` and
coal), the surface it stands on and obstacles, and the :class:`Clearance` constraint.

The robot's collision meshes are replaced by their convex hulls (coal's
``buildConvexRepresentation``): a hull contains its mesh, so a distance to it is never larger
than the mesh's, and a motion clear of the hulls is clear of the meshes. Self-collision pairs
are the robot's SRDF's enabled ones where it has an SRDF (example-robot-data ships them), and
every pair of links not joined by a joint otherwise.

A path is checked between its samples, not only at them: between two configurations a point of
a link moves at most δ = Σ_j |Δθ_j| R_j, R_j being the largest distance from joint j's origin
of any geometry it moves (its *reach*). So two geometries are at least
(d_i + d_{i+1} − δ_1 − δ_2) / 2 apart everywhere between samples i and i+1, δ_1 and δ_2 being
the two geometries' motions (zero for the scene); a segment where that falls short of the
clearance is halved, there only, until it holds (:meth:`CollisionWorld.clear`). |Δθ_j| is
the most joint j moves between the samples when it moves one way; a joint that may turn back
between them (the passive joint along a swing, any joint of a polished motion) goes out and
back by at most h² κ_j / 8 beyond its samples, h being the segment's parameter step and κ_j
a bound on |d²θ_j/du²| (the largest sampled, doubled), so its |Δθ_j| is lengthened by twice
that. The swings' active joints move one way (every profile's f is monotone), and so does
the passive joint of a free rotation. Cheapest first: the joint origins' heights above the
floor rule out a candidate before any distance is computed.

Units: m, rad.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .constraints import Constraint, FreeRotation, Resolution
from .constants import TWO_PI
from .errors import CollisionError, InputError, NonholoError, NoPlanError
from .integrate import PassivePath
from .model import UnderactuatedRobot
from .swing import Swing

log = logging.getLogger(__name__)

#: A segment of a path is halved no further once it moves no point of the robot more than
#: this, m.
MIN_STEP = 0.001
#: A bound on a joint's |d²θ/du²| between samples is the largest sampled, times this.
CURVATURE_SAFETY = 2.0
#: How a refusal names the joint-origin test's pair.
FLOOR_TEST = "a joint origin – floor"
#: Default clearance, m.
CLEARANCE = 0.01
#: The floor: a box this thick under its surface, this wide, m.
_FLOOR_SIZE = (40.0, 40.0, 1.0)
#: Samples of a swing's path at the coarse resolution (the joint-origin test only).
_COARSE_SAMPLES = 24


# ------------------------------------------------------------------------------ the scene

def _pose(xyz: Sequence[float], rpy: Sequence[float]) -> pin.SE3:
    xyz = np.asarray(xyz, dtype=float).reshape(-1)
    rpy = np.asarray(rpy, dtype=float).reshape(-1)
    if xyz.size != 3 or rpy.size != 3 or not (np.all(np.isfinite(xyz))
                                              and np.all(np.isfinite(rpy))):
        raise InputError(f"a pose needs xyz and rpy of 3 finite numbers each, got {xyz.tolist()} "
                         f"and {rpy.tolist()}")
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


def _positive(what: str, *values: float) -> None:
    for v in values:
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"{what} must be positive numbers in m, got {list(values)}")


@dataclass(frozen=True)
class Obstacle:
    """An obstacle fixed in the world frame: its shape, pose (``xyz`` m, ``rpy`` rad) and name.

    Use :func:`box`, :func:`sphere`, :func:`cylinder`, :func:`capsule` or :func:`mesh`.
    """

    name: str
    shape: str  # box, sphere, cylinder, capsule, mesh
    size: tuple[float, ...]  # box: x, y, z; sphere: r; cylinder, capsule: r, length; mesh: scale
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    path: str | None = None  # mesh file

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise InputError(f"obstacle '{self.name}': unknown shape {self.shape!r}, use one of "
                             f"{', '.join(SHAPES)}")
        want = SHAPES[self.shape]
        if len(self.size) != want:
            raise InputError(f"obstacle '{self.name}': a {self.shape} takes {want} size "
                             f"value(s), got {list(self.size)}")
        _positive(f"obstacle '{self.name}': sizes", *self.size)
        _pose(self.xyz, self.rpy)
        if self.shape == "mesh" and not (self.path and Path(self.path).is_file()):
            raise InputError(f"obstacle '{self.name}': mesh file {self.path!r} not found")

    def geometry(self) -> Any:
        """The coal shape (a mesh as its convex hull)."""
        import coal

        s = self.size
        if self.shape == "box":
            return coal.Box(*s)
        if self.shape == "sphere":
            return coal.Sphere(s[0])
        if self.shape == "cylinder":
            return coal.Cylinder(s[0], s[1])
        if self.shape == "capsule":
            return coal.Capsule(s[0], s[1])
        loader = coal.MeshLoader()
        try:
            bvh = loader.load(str(self.path), np.full(3, s[0]))
        except Exception as exc:  # coal raises its own errors for unreadable meshes
            raise InputError(f"obstacle '{self.name}': coal cannot read {self.path}: {exc}") \
                from exc
        bvh.buildConvexRepresentation(False)
        return bvh.convex

    @property
    def placement(self) -> pin.SE3:
        return _pose(self.xyz, self.rpy)


#: Shapes and how many size values each takes.
SHAPES = {"box": 3, "sphere": 1, "cylinder": 2, "capsule": 2, "mesh": 1}


def box(size: Sequence[float], xyz: Sequence[float] = (0, 0, 0),
        rpy: Sequence[float] = (0, 0, 0), name: str = "box") -> Obstacle:
    """A box of side lengths ``size`` (m) centred at ``xyz``."""
    return Obstacle(name, "box", tuple(float(x) for x in size), _t3(xyz), _t3(rpy))


def sphere(radius: float, xyz: Sequence[float] = (0, 0, 0), name: str = "sphere") -> Obstacle:
    return Obstacle(name, "sphere", (float(radius),), _t3(xyz))


def cylinder(radius: float, length: float, xyz: Sequence[float] = (0, 0, 0),
             rpy: Sequence[float] = (0, 0, 0), name: str = "cylinder") -> Obstacle:
    """A cylinder along its local z axis, centred at ``xyz``."""
    return Obstacle(name, "cylinder", (float(radius), float(length)), _t3(xyz), _t3(rpy))


def capsule(radius: float, length: float, xyz: Sequence[float] = (0, 0, 0),
            rpy: Sequence[float] = (0, 0, 0), name: str = "capsule") -> Obstacle:
    return Obstacle(name, "capsule", (float(radius), float(length)), _t3(xyz), _t3(rpy))


def mesh(path: str | Path, scale: float = 1.0, xyz: Sequence[float] = (0, 0, 0),
         rpy: Sequence[float] = (0, 0, 0), name: str | None = None) -> Obstacle:
    """A mesh file coal can read (STL, OBJ, DAE, ...), checked as its convex hull."""
    return Obstacle(name or Path(path).stem, "mesh", (float(scale),), _t3(xyz), _t3(rpy),
                    str(path))


def _t3(v: Sequence[float]) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.size != 3:
        raise InputError(f"a position or orientation needs 3 numbers, got {a.tolist()}")
    return (float(a[0]), float(a[1]), float(a[2]))


#: The floor at the lowest point of the geometry fixed to the robot's base (0 without any).
AUTO = "auto"


@dataclass(frozen=True)
class Scene:
    """What the robot may not touch: the floor and obstacles, in the world (base) frame.

    Attributes:
        floor: Height of the surface the base stands on, m (the plane z = floor): ``"auto"``
            (default) puts it at the lowest point of the geometry fixed to the base (0 if
            there is none); None: no floor.
        obstacles: :class:`Obstacle` objects.
    """

    floor: float | str | None = AUTO
    obstacles: tuple[Obstacle, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if not (self.floor is None or self.floor == AUTO
                or (isinstance(self.floor, (int, float)) and math.isfinite(self.floor))):
            raise InputError(f"the floor must be a height in m, 'auto' or None, got "
                             f"{self.floor!r}")
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        names = [o.name for o in self.obstacles]
        for o in self.obstacles:
            if not isinstance(o, Obstacle):
                raise InputError(f"obstacles must be nonholo.collision.Obstacle objects, got {o!r}")
        if len(set(names)) != len(names):
            raise InputError(f"obstacle names must differ, got {names}")


def load_scene(path: str | Path, floor: float | str | None = AUTO) -> Scene:
    """A scene from a YAML file::

        floor: 0.0            # optional: a height in m, auto, or none
        obstacles:
          - {name: table_box, box: [0.3, 0.3, 0.2], xyz: [0.5, 0.0, 0.1], rpy: [0, 0, 0]}
          - {sphere: 0.05, xyz: [0.3, 0.3, 0.4]}
          - {cylinder: [0.04, 0.6], xyz: [0.4, -0.3, 0.3]}
          - {capsule: [0.03, 0.4], xyz: [0.0, 0.5, 0.4], rpy: [1.57, 0, 0]}
          - {mesh: part.stl, scale: 0.001, xyz: [0.6, 0.2, 0.0]}

    Mesh paths are relative to the file. ``floor`` is used when the file gives none."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise InputError(f"scene file {path} not found") from None
    except yaml.YAMLError as exc:
        raise InputError(f"scene file {path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"scene file {path}: expected a mapping with 'obstacles', got "
                         f"{type(data).__name__}")
    unknown = set(data) - {"floor", "obstacles"}
    if unknown:
        raise InputError(f"scene file {path}: unknown keys {sorted(unknown)} (use floor, "
                         "obstacles)")
    fl = data.get("floor", floor)
    if isinstance(fl, str) and fl.lower() == "none":
        fl = None
    obstacles = []
    for k, item in enumerate(data.get("obstacles") or []):
        if not isinstance(item, dict):
            raise InputError(f"scene file {path}: obstacle {k + 1} is not a mapping")
        kinds = [s for s in SHAPES if s in item]
        if len(kinds) != 1:
            raise InputError(f"scene file {path}: obstacle {k + 1} needs exactly one of "
                             f"{', '.join(SHAPES)}, got {sorted(item)}")
        kind = kinds[0]
        extra = set(item) - {kind, "name", "xyz", "rpy", "scale"}
        if extra:
            raise InputError(f"scene file {path}: obstacle {k + 1}: unknown keys {sorted(extra)}")
        name = str(item.get("name", f"{kind}{k + 1}"))
        xyz, rpy = item.get("xyz", (0, 0, 0)), item.get("rpy", (0, 0, 0))
        try:
            if kind == "mesh":
                obstacles.append(mesh(path.parent / str(item[kind]), float(item.get("scale", 1)),
                                      xyz, rpy, name))
            else:
                size = np.atleast_1d(np.asarray(item[kind], dtype=float)).tolist()
                obstacles.append(Obstacle(name, kind, tuple(size), _t3(xyz), _t3(rpy)))
        except (TypeError, ValueError) as exc:
            raise InputError(f"scene file {path}: obstacle '{name}': {exc}") from None
    return Scene(fl, tuple(obstacles))


# ------------------------------------------------------------------------------ the world

@dataclass(frozen=True)
class Closest:
    """The smallest distance along a motion (m; negative: penetration), the pair, and when
    (the sample index)."""

    distance: float
    pair: str
    index: int


class CollisionWorld:
    """The robot's collision geometry with the scene's, and the pairs to check.

    Args:
        robot: The arm; its URDF's ``<collision>`` elements are read (with its package
            folders), reduced like its model (locked joints).
        scene: The floor and obstacles.

    Raises:
        InputError: the robot has no collision geometry (see :func:`has_geometry`).
    """

    def __init__(self, robot: UnderactuatedRobot, scene: Scene | None = None) -> None:
        import coal

        from .robots import urdf_geometry

        scene = scene or Scene()
        model, geom = urdf_geometry(robot, "collision")
        if geom.ngeoms == 0:
            raise InputError(f"robot '{robot.name}' has no collision geometry in its URDF")
        for g in geom.geometryObjects:
            if isinstance(g.geometry, coal.BVHModelBase):
                g.geometry.buildConvexRepresentation(False)
                g.geometry = g.geometry.convex
        geom.addAllCollisionPairs()
        if robot.srdf_path is not None:
            pin.removeCollisionPairs(model, geom, str(robot.srdf_path))
        for k in reversed(range(len(geom.collisionPairs))):
            cp = geom.collisionPairs[k]
            a = geom.geometryObjects[cp.first].parentJoint
            b = geom.geometryObjects[cp.second].parentJoint
            # one body (after locking too) never moves against itself; without an SRDF, links
            # joined by a joint touch by design
            if a == b or (robot.srdf_path is None
                          and (model.parents[a] == b or model.parents[b] == a)):
                geom.removeCollisionPair(cp)
        if [model.names[i] for i in range(1, model.njoints)] != robot.joint_names:
            raise InputError(f"robot '{robot.name}': its URDF's joints are not its model's")
        self.robot = robot
        self.model = model
        self.data = data = model.createData()
        self.robot_geoms = geom.ngeoms
        q0 = robot.configuration(np.zeros(robot.n)[None])[:, 0]
        pin.framesForwardKinematics(model, data, q0)
        # The floor, at the lowest point of the base's own geometry when automatic.
        fixed = [i for i, g in enumerate(geom.geometryObjects) if g.parentJoint == 0]
        self.floor: float | None = None
        if scene.floor is not None:
            if scene.floor == AUTO:
                lows = [self._lowest(geom, i, data) for i in fixed]
                self.floor = float(min(lows)) if lows else 0.0
            else:
                self.floor = float(scene.floor)  # type: ignore[arg-type]
        moving = [i for i, g in enumerate(geom.geometryObjects) if g.parentJoint != 0]
        if self.floor is not None:
            sx, sy, sz = _FLOOR_SIZE
            f = geom.addGeometryObject(pin.GeometryObject(
                "floor", 0, 0, pin.SE3(np.eye(3), np.array([0.0, 0.0, self.floor - sz / 2])),
                coal.Box(sx, sy, sz)))
            for i in moving:  # the base stands on it
                geom.addCollisionPair(pin.CollisionPair(i, f))
        for o in scene.obstacles:
            e = geom.addGeometryObject(pin.GeometryObject(o.name, 0, 0, o.placement,
                                                          o.geometry()))
            for i in moving:  # the base's own geometry does not move: a table may hold it
                geom.addCollisionPair(pin.CollisionPair(i, e))
        self.scene = scene
        self.geom = geom
        self.gdata = pin.GeometryData(geom)
        self.pairs = [f"{geom.geometryObjects[cp.first].name} – "
                      f"{geom.geometryObjects[cp.second].name}" for cp in geom.collisionPairs]
        self._first = np.array([cp.first for cp in geom.collisionPairs], dtype=int)
        self._second = np.array([cp.second for cp in geom.collisionPairs], dtype=int)
        # each joint's axis in its own frame and whether it turns (else it slides)
        self._axes = []
        for j in range(1, model.njoints):
            S = np.asarray(data.joints[j].S).reshape(6, -1)[:, 0]  # motion subspace
            turns = bool(np.linalg.norm(S[3:]) > 0.5)
            self._axes.append((S[3:] if turns else S[:3], turns))
        self.reach = self._reach()

    @staticmethod
    def _lowest(geom: pin.GeometryModel, i: int, data: pin.Data) -> float:
        """The lowest point (world z, m) of geometry ``i`` at the configuration of ``data``:
        exact for spheres, cylinders and capsules, over the vertices otherwise."""
        import coal

        g = geom.geometryObjects[i]
        M = data.oMi[g.parentJoint] * g.placement
        shape, cz = g.geometry, float(M.translation[2])
        if isinstance(shape, coal.Sphere):
            return cz - shape.radius
        if isinstance(shape, (coal.Cylinder, coal.Capsule)):
            az = abs(float(np.asarray(M.rotation)[2, 2]))  # the axis' vertical component
            side = (shape.radius if isinstance(shape, coal.Capsule)
                    else shape.radius * math.sqrt(max(0.0, 1.0 - az * az)))
            return cz - shape.halfLength * az - side
        pts = _points(g)
        return float(_act(M, pts)[:, 2].min()) if pts.size else cz

    def _reach(self) -> np.ndarray:
        """(G, n) R_gj, in every configuration: how far geometry g's points can be from
        joint j's origin when j turns (its own radius about its parent joint, plus the
        lengths of the joint placements in between, plus the travel of prismatic joints in
        between), or 1 when j slides (every point then moves by the slide); 0 for joints
        that do not move g and for the scene. So a point of g moves at most
        Σ_j |Δθ_j| R_gj between two configurations."""
        model, geom = self.model, self.geom
        reach = np.zeros((geom.ngeoms, self.robot.n))
        travel = np.where(np.isfinite(self.robot.upper - self.robot.lower),
                          self.robot.upper - self.robot.lower, 10.0)
        for i in range(self.robot_geoms):
            g = geom.geometryObjects[i]
            own = float(np.linalg.norm(_act(g.placement, _points(g)), axis=1).max())
            length = own  # from the origin of the joint at hand to g's farthest point
            j = g.parentJoint
            while j > 0:
                _, turns = self._axes[j - 1]
                reach[i, j - 1] = length if turns else 1.0
                length += float(np.linalg.norm(model.jointPlacements[j].translation))
                if not turns:
                    length += float(travel[j - 1])
                j = model.parents[j]
        return reach

    def distances(self, theta: np.ndarray) -> np.ndarray:
        """(N, P) distance of every pair at each configuration of ``theta`` (N, n), m."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        Q = self.robot.configuration(theta).T
        out = np.empty((theta.shape[0], len(self.pairs)))
        model, data, geom, gdata = self.model, self.data, self.geom, self.gdata
        for k in range(theta.shape[0]):
            pin.computeDistances(model, data, geom, gdata, Q[k])
            out[k] = [r.min_distance for r in gdata.distanceResults]
        return out

    def below_floor(self, theta: np.ndarray, margin: float) -> np.ndarray:
        """(N,) whether some joint origin is less than ``margin`` above the floor (the
        cheapest test, before any distance)."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        if self.floor is None:
            return np.zeros(theta.shape[0], dtype=bool)
        return self.origins(theta)[:, :, 2].min(axis=1) < self.floor + margin

    def origins(self, theta: np.ndarray) -> np.ndarray:
        """(N, n, 3) world positions of the joints' origins, m: forward kinematics batched
        over the rows of ``theta`` (N, n), each joint a rotation about (or a translation
        along) its axis after its fixed placement."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        N, n = theta.shape
        R = np.broadcast_to(np.eye(3), (N, 3, 3))
        p = np.zeros((N, 3))
        frames: dict[int, tuple[np.ndarray, np.ndarray]] = {0: (R, p)}
        out = np.empty((N, n, 3))
        for j in range(1, self.model.njoints):
            Rp, pp = frames[self.model.parents[j]]
            M = self.model.jointPlacements[j]
            p_j = pp + Rp @ np.asarray(M.translation)
            R_j = Rp @ np.asarray(M.rotation)
            axis, revolute = self._axes[j - 1]
            q = theta[:, j - 1]
            if revolute:
                K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]],
                              [-axis[1], axis[0], 0]])
                rot = (np.eye(3)[None] + np.sin(q)[:, None, None] * K[None]
                       + (1 - np.cos(q))[:, None, None] * (K @ K)[None])
                R_j = R_j @ rot
            else:
                p_j = p_j + (R_j @ axis) * q[:, None]
            frames[j] = (R_j, p_j)
            out[:, j - 1] = p_j
        return out

    def motion(self, theta: np.ndarray, params: np.ndarray | None = None,
               curvature: np.ndarray | None = None) -> np.ndarray:
        """(N-1, G) δ between consecutive configurations: the most any point of each
        geometry moves, m (the module's bound); with ``curvature`` (n,) bounds on
        |d²θ_j/du²| along the path's parameters ``params`` (N,), joints may turn back
        between samples (see the module)."""
        step = np.abs(np.diff(theta, axis=0))
        if curvature is not None and params is not None:
            step = step + 0.25 * np.diff(params)[:, None] ** 2 * curvature[None, :]
        return step @ self.reach.T

    def clear(self, theta: np.ndarray, target: float | None = None, tol: float = 1e-3,
              max_points: int = 50_000, at: Any = None, params: np.ndarray | None = None,
              curvature: np.ndarray | None = None) -> Closest:
        """The smallest distance along the path through ``theta`` (N, n), between its
        samples too (the module's bound): segments whose bound falls short are halved, only
        there, until it holds or a segment moves no point more than :data:`MIN_STEP`.

        With ``target`` (a clearance, m), refining stops once the bound is at least
        ``target`` everywhere (the path keeps it) or a sample is closer (it does not): the
        result is then a proof, not the minimum. Without, the result is the minimum to
        within ``tol`` (m).

        ``at`` maps path parameters to configurations ((K,) -> (K, n)) and ``params`` (N,)
        are those of ``theta``'s rows: a halved segment then gets its point on the path
        (at the parameter's midpoint), not on the straight line between its ends.
        ``curvature`` (n,): bounds on |d²θ_j/du²| in those parameters, for joints that may
        turn back between samples (see the module); None: every joint moves one way."""
        pts = np.atleast_2d(np.asarray(theta, dtype=float))
        par = None if params is None else np.asarray(params, dtype=float)
        if curvature is not None and not np.all(np.isfinite(curvature)):
            # No bound between the samples: the path is not shown clear.
            return Closest(-np.inf, self.pairs[0] if self.pairs else "", 0)
        d = self.distances(pts)
        low = None  # the bound of each segment of the current samples
        while pts.shape[0] > 1:
            m = self.motion(pts, par, curvature)
            low = 0.5 * (d[:-1] + d[1:] - m[:, self._first] - m[:, self._second])
            floor = float(d.min()) - tol if target is None else float(target)
            if target is not None and d.min() < target:
                break
            need = (low.min(axis=1) < floor) & (m.max(axis=1) > MIN_STEP)
            if not need.any() or pts.shape[0] >= max_points:
                break
            idx = np.flatnonzero(need)
            if par is not None:
                mid_par = 0.5 * (par[idx] + par[idx + 1])
                par = np.insert(par, idx + 1, mid_par)
            if at is not None and par is not None:
                mids = np.atleast_2d(at(mid_par))
            else:
                mids = 0.5 * (pts[idx] + pts[idx + 1])
            pts = np.insert(pts, idx + 1, mids, axis=0)
            d = np.insert(d, idx + 1, self.distances(mids), axis=0)
        k, p = np.unravel_index(int(np.argmin(d)), d.shape)
        best = Closest(float(d[k, p]), self.pairs[p], int(k))
        if low is not None:  # the loop stops before inserting: ``low`` is the samples' own
            j, q = np.unravel_index(int(np.argmin(low)), low.shape)
            if low[j, q] < best.distance:
                best = Closest(float(low[j, q]), self.pairs[q], int(j))
        return best


def _act(M: pin.SE3, pts: np.ndarray) -> np.ndarray:
    """Points (N, 3) moved by the placement ``M``."""
    return pts @ np.asarray(M.rotation).T + np.asarray(M.translation)[None]


def _points(g: pin.GeometryObject) -> np.ndarray:
    """Points whose convex hull contains the geometry, in its own frame (m)."""
    import coal

    shape = g.geometry
    if isinstance(shape, coal.ConvexBase):
        return np.asarray(shape.points(), dtype=float).reshape(-1, 3)
    if isinstance(shape, coal.Box):
        h = shape.halfSide
        return np.array([[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1)
                         for sz in (-1, 1)])
    if isinstance(shape, coal.Sphere):
        r = shape.radius
        return np.vstack([np.eye(3) * r, -np.eye(3) * r]) * math.sqrt(3)
    if isinstance(shape, (coal.Cylinder, coal.Capsule)):
        r, h = shape.radius, shape.halfLength + (shape.radius if isinstance(shape, coal.Capsule)
                                                 else 0.0)
        return np.array([[sx * r, sy * r, sz * h] for sx in (-1, 1) for sy in (-1, 1)
                         for sz in (-1, 1)])
    aabb = shape.aabb_local
    lo, hi = np.asarray(aabb.min_), np.asarray(aabb.max_)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def has_geometry(robot: UnderactuatedRobot) -> bool:
    """Whether the robot's URDF has ``<collision>`` elements."""
    known = getattr(robot, "_has_collision_geometry", None)
    if known is None:
        path = robot.urdf_path
        known = bool(path is not None and path.is_file()
                     and "<collision" in path.read_text(errors="ignore"))
        robot._has_collision_geometry = known  # type: ignore[attr-defined]
    return known


# ------------------------------------------------------------------------------ the constraint

class Clearance(Constraint):
    """No swing and no free rotation comes closer than ``clearance`` (m) to the scene or between
    an enabled pair of links (:class:`CollisionWorld`).

    The swings' shapes do not depend on κ, so each candidate's path is checked once for every
    time-scaling. While the search ranks candidates (coarse), only the joint origins' heights
    above the floor are tested; the finalists and the plan (fine) get every distance along
    their paths, bounded between samples (module docstring). ``rejected`` counts the pairs
    that ruled paths out in the fine test, for refusals.
    """

    name = "collision"

    def __init__(self, world: CollisionWorld, clearance: float = CLEARANCE) -> None:
        if not (isinstance(clearance, (int, float)) and math.isfinite(clearance)
                and clearance >= 0):
            raise InputError(f"the clearance must be a distance >= 0 in m, got {clearance!r}")
        self.world = world
        self.clearance = float(clearance)
        #: How often each pair ruled a path out (for refusals).
        self.rejected: dict[str, int] = {}

    def reads_table(self, robot: UnderactuatedRobot) -> bool:
        return True

    def _note(self, c: Closest) -> None:
        self.rejected[c.pair] = self.rejected.get(c.pair, 0) + 1

    def path_ok(self, theta: np.ndarray, resolution: Resolution, at: Any = None,
                params: np.ndarray | None = None, curvature: np.ndarray | None = None
                ) -> bool:
        """Whether the path through ``theta`` (N, n) keeps the clearance (``at``,
        ``params`` and ``curvature``: see :meth:`CollisionWorld.clear`)."""
        w = self.world
        coarse = resolution is Resolution.COARSE
        if w.below_floor(theta, self.clearance if coarse else 0.0).any():
            self.rejected[FLOOR_TEST] = self.rejected.get(FLOOR_TEST, 0) + 1
            return False
        if coarse:
            return True
        c = w.clear(theta, self.clearance, at=at, params=params, curvature=curvature)
        if c.distance < self.clearance:
            self._note(c)
            return False
        return True

    def swing_clear(self, robot: UnderactuatedRobot, swing: Swing, path: PassivePath,
                    which: str, resolution: Resolution) -> np.ndarray:
        B = path.theta.shape[0]
        out = np.ones(B, dtype=bool)
        s = path.s
        if resolution is Resolution.COARSE and s.size > _COARSE_SAMPLES:
            pick = np.unique(np.linspace(0, s.size - 1, _COARSE_SAMPLES).astype(int))
            s, th_p = s[pick], path.theta[:, pick]
        else:
            th_p = path.theta
        f = swing.profile.f(s)
        theta = np.empty((B, s.size, robot.n))
        theta[:, :, robot.a] = swing.start[:, None] + f[None, :, None] * swing.delta[:, None]
        theta[:, :, robot.p] = th_p
        if resolution is Resolution.COARSE:  # one batch: the joint origins only
            low = self.world.below_floor(theta.reshape(-1, robot.n), self.clearance)
            ok = ~low.reshape(B, s.size).any(axis=1)
            if not ok.all():
                self.rejected[FLOOR_TEST] = self.rejected.get(FLOOR_TEST, 0) + int((~ok).sum())
            return ok
        for b in range(B):
            spline = path.spline(b)
            start, delta = swing.start[b], swing.delta[b]

            def at(u: np.ndarray, spline: Any = spline, start: np.ndarray = start,
                   delta: np.ndarray = delta) -> np.ndarray:
                q = np.empty((u.size, robot.n))
                q[:, robot.a] = start[None] + swing.profile.f(u)[:, None] * delta[None]
                q[:, robot.p] = spline(u)
                return q

            # The active joints move one way along a swing; the passive joint may turn back.
            curvature = np.zeros(robot.n)
            curvature[robot.p] = CURVATURE_SAFETY * float(np.abs(path.ddtheta[b]).max())
            out[b] = self.path_ok(theta[b], resolution, at, s, curvature)
        return out

    def free_kappa(self, robot: UnderactuatedRobot, rotation: FreeRotation,
                   resolution: Resolution) -> np.ndarray:
        B = rotation.mid.shape[0]
        k = np.full(B, np.inf)
        for b in range(B):
            a0, rate = float(rotation.theta_pA[b]), float(rotation.rate_pA[b])
            if not np.isfinite(a0) or not np.isfinite(rate) or rate == 0:
                continue
            ahead = np.sign(rate) * (float(rotation.theta_pB[b]) - a0)
            if rotation.wrap:
                ahead = ahead % TWO_PI
            if ahead <= 0:
                continue
            pts = 8 if resolution is Resolution.COARSE else 2

            def clear(sweep: float) -> bool:
                theta = np.empty((pts, robot.n))
                theta[:, robot.a] = rotation.mid[b][None]
                theta[:, robot.p] = a0 + np.sign(rate) * np.linspace(0.0, sweep, pts)
                return self.path_ok(theta, resolution)

            if not clear(min(ahead, TWO_PI)):
                k[b] = 0.0
            elif rotation.wrap and rotation.min_free > 0 and ahead < TWO_PI:
                # connect() adds a turn where the short way is quicker than min_free: allowed
                # only if the whole turn is clear, else κ_A is kept slow enough not to need it
                if not clear(TWO_PI):
                    k[b] = ahead / (abs(rate) * rotation.min_free)
        return k

    def check_point(self, robot: UnderactuatedRobot, theta: np.ndarray, what: str) -> None:
        w = self.world
        d = w.distances(theta[None])[0]
        i = int(np.argmin(d))
        if d[i] < self.clearance:
            where = (f"penetrates by {-d[i] * 100:.3g} cm" if d[i] < 0
                     else f"is {d[i] * 100:.3g} cm apart")
            raise CollisionError(
                f"{what}: {w.pairs[i]} {where}, within the clearance of "
                f"{self.clearance * 100:.3g} cm; move it, or change the scene (--floor "
                "HEIGHT|none, --scene) or the clearance (--clearance)", w.pairs[i])

    def refusal(self) -> str:
        """The pairs that ruled candidates out in the fine test, most often first."""
        if not self.rejected:
            return ""
        top = sorted(self.rejected.items(), key=lambda kv: -kv[1])[:3]
        return ", ".join(f"{pair} ({n})" for pair, n in top)

    def __repr__(self) -> str:
        return f"Clearance({self.world.robot.name!r}, {self.clearance})"


def world_for(robot: UnderactuatedRobot, scene: Scene | None) -> CollisionWorld | None:
    """The collision world of a plan request: None where the robot has no collision geometry
    and the scene has no obstacles (the plan is then as without collision checking)."""
    if scene is None:
        return None
    if not has_geometry(robot):
        if scene.obstacles:
            raise InputError(f"robot '{robot.name}' has no collision geometry in its URDF: "
                             "obstacles cannot be checked against it")
        return None
    try:
        return _cached_world(robot, scene)
    except NonholoError:
        raise
    except (ValueError, RuntimeError) as exc:  # Pinocchio or coal cannot build the geometry
        why = " ".join(str(exc).split())
        if scene != Scene():
            raise InputError(f"robot '{robot.name}': its collision geometry cannot be built "
                             f"({why}), so the scene cannot be checked") from None
        log.warning("robot '%s': its collision geometry cannot be built (%s); planning "
                    "without collision checking", robot.name, why)
        return None


_WORLDS: dict[tuple[int, Scene], CollisionWorld] = {}


def _cached_world(robot: UnderactuatedRobot, scene: Scene) -> CollisionWorld:
    key = (id(robot), scene)
    w = _WORLDS.get(key)
    if w is None or w.robot is not robot:
        if len(_WORLDS) > 16:
            _WORLDS.clear()
        w = _WORLDS[key] = CollisionWorld(robot, scene)
    return w


def no_clear_posture(c: Clearance, base: NoPlanError) -> NoPlanError:
    """A refusal that names the pairs that ruled the postures out (a
    :class:`~nonholo.errors.CollisionError` when some were)."""
    who = c.refusal()
    text = str(base)
    # a collision error where the collision test decided: the candidates that passed the
    # ranking failed in full, or the ranking's reasons name the joint-origin test
    if not who or not ("checked in full" in text or "swing_clear" in text):
        return NoPlanError(f"{text}; the collision check also ruled candidates out: {who}"
                           if who else text)
    top = max(c.rejected.items(), key=lambda kv: kv[1])[0]
    return CollisionError(f"{base}; the collision check ruled candidates out, closest pairs: "
                          f"{who}", top)


