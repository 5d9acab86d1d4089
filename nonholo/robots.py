"""Small loaders: a URDF file, a robot we ship (``urdf/``), or an example-robot-data robot by name.

Every loader returns an :class:`~nonholo.model.UnderactuatedRobot`. The URDF's XML is read
first (joint types, links, mimic tags, efforts), so that a malformed or unsupported file becomes
a clear :class:`~nonholo.errors.RobotLoadError` or :class:`~nonholo.errors.UnsupportedRobotError`
before Pinocchio sees it; a file Pinocchio still cannot read is shown to ``yourdfpy`` for a
diagnosis (it is slow to import, so only then).
"""

from __future__ import annotations

import contextlib
import importlib.resources
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np

from .errors import InputError, RobotLoadError, UnsupportedRobotError

if TYPE_CHECKING:
    import pinocchio as pin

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
    """What the URDF says that Pinocchio does not keep."""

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
    def attr(elem: ET.Element, key: str, what: str) -> str:
        value = elem.get(key)
        if value is None:
            raise RobotLoadError(f"{path} is not a valid URDF: {what} has no '{key}' attribute")
        return value

    links = [attr(link, "name", "a <link>") for link in root.findall("link")]
    joints = root.findall("joint")
    names = [attr(j, "name", "a <joint>") for j in joints]
    for kind, items in (("link", links), ("joint", names)):
        dup = sorted({x for x in items if items.count(x) > 1})
        if dup:
            raise RobotLoadError(f"{path} is not a valid URDF: duplicate {kind} name '{dup[0]}'")
    types: dict[str, str] = {}
    mimic: dict[str, str] = {}
    efforts: dict[str, float | None] = {}
    for j, name in zip(joints, names):
        types[name] = attr(j, "type", f"joint '{name}'")
        for role in ("parent", "child"):
            elem = j.find(role)
            if elem is None:
                raise RobotLoadError(f"{path} is not a valid URDF: joint '{name}' has no <{role}>")
            link = attr(elem, "link", f"the <{role}> of joint '{name}'")
            if link not in links:
                raise RobotLoadError(
                    f"{path} is not a valid URDF: joint '{name}' names {role} link "
                    f"'{link}', which the file does not define"
                )
        m = j.find("mimic")
        if m is not None:
            mimic[name] = attr(m, "joint", f"the <mimic> of joint '{name}'")
        lim = j.find("limit")
        effort = None if lim is None else lim.get("effort")
        try:
            efforts[name] = None if effort is None else float(effort)
        except ValueError:
            raise RobotLoadError(f"{path} is not a valid URDF: joint '{name}' has effort "
                                 f"'{effort}', not a number") from None
    for name, kind in types.items():
        if kind not in _SUPPORTED_URDF_JOINTS:
            what = "a floating base" if kind == "floating" else f"a {kind} joint"
            raise UnsupportedRobotError(
                f"{path.name}: joint '{name}' is {what}; the method needs a fixed-base chain of "
                "revolute, continuous or prismatic joints"
            )
    return UrdfInfo(path=path, joint_types=types, mimic=mimic, efforts=efforts)


def _diagnose(path: Path) -> str:
    """What yourdfpy finds wrong with a URDF that Pinocchio could not read ('' if nothing):
    it is slow to import (trimesh), so only a file that fails is shown to it."""
    try:
        import yourdfpy

        yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False,
                           load_collision_meshes=False, build_collision_scene_graph=False)
    except Exception as exc:  # yourdfpy raises many kinds on bad files
        return f"yourdfpy: {exc}"
    return ""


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


@contextlib.contextmanager
def _captured_stderr() -> Iterator[Callable[[], str]]:
    """Collect what C++ code (urdfdom) writes to file descriptor 2, so that a refusal stays
    one line; the text is available from the yielded function."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lambda: (tmp.seek(0), tmp.read().decode(errors="replace"))[1]
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def lock_reference(model: pin.Model, lock: Mapping[str, float]) -> tuple[list[int], np.ndarray]:
    """Joint ids to lock and the reference configuration holding them at the given angles
    (rad, or m), for ``pinocchio.buildReducedModel``. Checks names, values and limits."""
    import pinocchio as pin

    names = [model.names[i] for i in range(1, model.njoints)]
    q_ref = pin.neutral(model)
    ids = []
    for name, value in lock.items():
        if name not in names:
            raise InputError(
                f"cannot lock '{name}': the model has no such joint; its joints are: "
                + ", ".join(names)
            )
        try:
            value = float(value)
        except (TypeError, ValueError) as exc:
            raise InputError(f"lock value of '{name}' must be a number, got {value!r}") from exc
        if not np.isfinite(value):
            raise InputError(f"lock value of '{name}' must be finite, got {value}")
        jid = model.getJointId(name)
        joint = model.joints[jid]
        if joint.nv != 1:
            raise InputError(f"cannot lock '{name}' at one value: it has {joint.nv} DoF")
        iq = joint.idx_q
        if joint.nq == 2:
            q_ref[iq], q_ref[iq + 1] = np.cos(value), np.sin(value)
        else:
            lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            if lo < hi and not (lo <= value <= hi):
                raise InputError(
                    f"cannot lock '{name}' at {value}: outside its limits [{lo:g}, {hi:g}]"
                )
            q_ref[iq] = value
        ids.append(jid)
    return ids, q_ref


def lock_joints(model: pin.Model, lock: Mapping[str, float]) -> pin.Model:
    """Fix joints at given angles (rad, or m) with ``pinocchio.buildReducedModel``."""
    import pinocchio as pin

    ids, q_ref = lock_reference(model, lock)
    return pin.buildReducedModel(model, ids, q_ref)


def _build(
    info: UrdfInfo, passive: str | None, gravity: bool, name: str,
    package_dirs: tuple[str, ...], lock: Mapping[str, float] | None = None,
) -> UnderactuatedRobot:
    import pinocchio as pin

    from .model import UnderactuatedRobot

    lock = dict(lock or {})
    if passive is None:
        passive = declared_passive(info)
    if passive in lock:
        raise InputError(f"joint '{passive}' cannot be both passive and locked")
    with _captured_stderr() as said:
        try:
            model = pin.buildModelFromUrdf(str(info.path))
        except Exception as exc:
            raise RobotLoadError(
                f"Pinocchio cannot read {info.path}: "
                + " ".join((said() + " " + str(exc) + " " + _diagnose(info.path)).split())
            ) from exc
    if lock:
        model = lock_joints(model, lock)
    live = {model.names[i] for i in range(1, model.njoints)}
    for joint, leader in info.mimic.items():
        if joint in live:
            raise UnsupportedRobotError(
                f"joint '{joint}' mimics '{leader}'; mimic joints are not supported: "
                f"lock it (--lock {joint}=VALUE, lock={{'{joint}': VALUE}})"
            )
    return UnderactuatedRobot(
        model, passive, gravity=gravity, name=name, urdf_path=info.path,
        package_dirs=package_dirs, locked=lock,
    )


def load_urdf(
    path: str | Path, passive: str | None = None, *, gravity: bool = True,
    lock: Mapping[str, float] | None = None,
) -> UnderactuatedRobot:
    """Load a URDF file with ``passive`` as its passive joint (default: the one with effort 0)."""
    info = read_urdf(path)
    return _build(info, passive, gravity, Path(path).stem, (str(Path(path).parent),), lock)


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
    lock: Mapping[str, float] | None = None,
) -> UnderactuatedRobot:
    """Load a robot by name (ours first, then example-robot-data) or from a URDF file.

    Args:
        robot: ``planar_2r`` (shipped) or an example-robot-data name such as ``ur5``.
        urdf: Path of a URDF file, instead of ``robot``.
        passive: Name of the passive joint; by default the joint whose URDF
            ``<limit effort="0">`` marks it unactuated.
        gravity: Keep the model's gravity (default) or switch it off.
        lock: Joints to fix, name -> angle (rad, or m), with ``pinocchio.buildReducedModel``;
            e.g. a gripper's fingers.

    Example:
        >>> import nonholo
        >>> arm = nonholo.load("planar_2r", passive="joint2")
    """
    if (robot is None) == (urdf is None):
        raise RobotLoadError("give exactly one of a robot name or a URDF path")
    if urdf is not None:
        return load_urdf(urdf, passive, gravity=gravity, lock=lock)
    assert robot is not None
    ours = _bundled_dir() / f"{robot}.urdf"
    if ours.is_file():
        info = read_urdf(ours)
        return _build(info, passive, gravity, robot, (str(ours.parent),), lock)
    names = _example_robot_data_names()
    if robot not in names:
        raise RobotLoadError(
            f"unknown robot '{robot}': ours are {', '.join(bundled_robots())}; "
            f"example-robot-data has e.g. ur5, panda, double_pendulum (all: {', '.join(names)})"
        )
    path, package_dirs = example_robot_data_urdf(robot)
    return _build(read_urdf(path), passive, gravity, robot, package_dirs, lock)
