"""Small loaders: a URDF file, a robot we ship (``urdf/``), or an example-robot-data robot by name.

Every loader returns an :class:`~nonholo.model.UnderactuatedRobot`. The URDF is read first with
``yourdfpy`` (joint types, mimic tags), so that a malformed or unsupported file becomes a clear
:class:`~nonholo.errors.RobotLoadError` or :class:`~nonholo.errors.UnsupportedRobotError` before
Pinocchio sees it.
"""

from __future__ import annotations

import importlib.resources
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from .errors import InputError, RobotLoadError, UnsupportedRobotError
from .model import UnderactuatedRobot

#: The robot loaded by ``nonholo demo`` and the default of the CLI.
DEFAULT_ROBOT = "planar_2r"

_SUPPORTED_URDF_JOINTS = {"revolute", "continuous", "prismatic", "fixed"}


def _bundled_dir() -> Path:
    return Path(str(importlib.resources.files("nonholo.urdf")))


def bundled_robots() -> list[str]:
    """Names of the robots shipped in ``urdf/`` (installed as package data)."""
    return sorted(p.stem for p in _bundled_dir().glob("*.urdf"))


def _example_robot_data_names() -> list[str]:
    from example_robot_data import robots_loader

    return sorted(robots_loader.ROBOTS)


@dataclass(frozen=True)
class UrdfInfo:
    """What the URDF says that Pinocchio does not keep (read with yourdfpy)."""

    path: Path
    joint_types: dict[str, str]
    mimic: dict[str, str]  # joint -> the joint it mimics
    efforts: dict[str, float | None]


def read_urdf(path: str | Path) -> UrdfInfo:
    """Check a URDF file and read its joints.

    Raises:
        RobotLoadError: missing file, not XML, not a URDF robot.
        UnsupportedRobotError: a floating or planar joint.
    """
    path = Path(path)
    if not path.is_file():
        raise RobotLoadError(f"URDF file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotLoadError(f"{path} is not valid XML ({exc}); give a URDF file") from exc
    if root.tag != "robot":
        raise RobotLoadError(f"{path} is not a URDF: its root element is <{root.tag}>, not <robot>")
    import yourdfpy  # slow to import (trimesh): only when a URDF is read

    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            load_meshes=False,
            build_scene_graph=False,
            load_collision_meshes=False,
            build_collision_scene_graph=False,
        )
    except Exception as exc:  # yourdfpy raises many kinds on bad files
        raise RobotLoadError(f"{path} is not a valid URDF: {exc}") from exc
    joints = urdf.robot.joints
    types = {j.name: j.type for j in joints}
    for name, kind in types.items():
        if kind not in _SUPPORTED_URDF_JOINTS:
            what = "a floating base" if kind == "floating" else f"a {kind} joint"
            raise UnsupportedRobotError(
                f"{path.name}: joint '{name}' is {what}; the method needs a fixed-base chain of "
                "revolute, continuous or prismatic joints"
            )
    mimic = {j.name: j.mimic.joint for j in joints if j.mimic is not None}
    efforts = {j.name: (j.limit.effort if j.limit is not None else None) for j in joints}
    return UrdfInfo(path=path, joint_types=types, mimic=mimic, efforts=efforts)


def declared_passive(info: UrdfInfo) -> str:
    """The joint the URDF marks as unactuated (``<limit effort="0">``), if exactly one does."""
    zero = [j for j, e in info.efforts.items()
            if e == 0.0 and info.joint_types[j] in ("revolute", "continuous", "prismatic")]
    if len(zero) != 1:
        found = f"{len(zero)} do ({', '.join(zero)})" if zero else "none does"
        raise InputError(
            f"{info.path.name}: name the passive joint (--passive JOINT, passive=...): the URDF "
            f"marks a passive joint by <limit effort=\"0\">, and {found}"
        )
    return zero[0]


def _build(
    info: UrdfInfo, passive: str | None, gravity: bool, name: str,
    package_dirs: tuple[str, ...],
) -> UnderactuatedRobot:
    if passive is None:
        passive = declared_passive(info)
    try:
        model = pin.buildModelFromUrdf(str(info.path))
    except Exception as exc:
        raise RobotLoadError(f"Pinocchio cannot read {info.path}: {exc}") from exc
    live = {model.names[i] for i in range(1, model.njoints)}
    for joint, leader in info.mimic.items():
        if joint in live:
            raise UnsupportedRobotError(
                f"joint '{joint}' mimics '{leader}'; mimic joints are not supported: "
                "lock it at a fixed value"
            )
    return UnderactuatedRobot(
        model, passive, gravity=gravity, name=name, urdf_path=info.path,
        package_dirs=package_dirs,
    )


def load_urdf(
    path: str | Path, passive: str | None = None, *, gravity: bool = True
) -> UnderactuatedRobot:
    """Load a URDF file with ``passive`` as its passive joint (default: the one with effort 0)."""
    info = read_urdf(path)
    return _build(info, passive, gravity, Path(path).stem, (str(Path(path).parent),))


def example_robot_data_urdf(name: str) -> tuple[Path, tuple[str, ...]]:
    """The URDF path and package folders of an example-robot-data robot, without loading it."""
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS[name]
    if not loader.urdf_filename:
        raise UnsupportedRobotError(f"example-robot-data robot '{name}' has no URDF (SDF only)")
    if loader.free_flyer:
        raise UnsupportedRobotError(
            f"example-robot-data robot '{name}' has a floating base; the method needs a "
            "fixed-base arm (e.g. ur5, panda, double_pendulum)"
        )
    sub = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
    model_path = loader.model_path or robots_loader.getModelPath(sub)
    return Path(model_path) / sub, (str(Path(model_path).parent.parent),)


def load(
    robot: str | None = None,
    *,
    urdf: str | Path | None = None,
    passive: str | None = None,
    gravity: bool = True,
) -> UnderactuatedRobot:
    """Load a robot by name (ours first, then example-robot-data) or from a URDF file.

    Args:
        robot: ``planar_2r`` (shipped) or an example-robot-data name such as ``ur5``.
        urdf: Path of a URDF file, instead of ``robot``.
        passive: Name of the passive joint; by default the joint whose URDF
            ``<limit effort="0">`` marks it unactuated.
        gravity: Keep the model's gravity (default) or switch it off.

    Example:
        >>> import nonholo
        >>> arm = nonholo.load("planar_2r", passive="joint2")
    """
    if (robot is None) == (urdf is None):
        raise RobotLoadError("give exactly one of a robot name or a URDF path")
    if urdf is not None:
        return load_urdf(urdf, passive, gravity=gravity)
    assert robot is not None
    ours = _bundled_dir() / f"{robot}.urdf"
    if ours.is_file():
        info = read_urdf(ours)
        return _build(info, passive, gravity, robot, (str(ours.parent),))
    names = _example_robot_data_names()
    if robot not in names:
        raise RobotLoadError(
            f"unknown robot '{robot}': ours are {', '.join(bundled_robots())}; "
            f"example-robot-data has e.g. ur5, panda, double_pendulum (all: {', '.join(names)})"
        )
    path, package_dirs = example_robot_data_urdf(robot)
    return _build(read_urdf(path), passive, gravity, robot, package_dirs)
