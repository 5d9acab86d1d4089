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
    return pin.buildReducedModel(unambiguous(model, lock), ids, q_ref)


def urdf_geometry(robot: UnderactuatedRobot, kind: str) -> tuple[pin.Model, pin.GeometryModel]:
    """The robot's URDF geometry (``kind``: ``"visual"`` or ``"collision"``) and the Pinocchio
    model it is placed on, both reduced like the robot's model (its locked joints)."""
    import pinocchio as pin

    if robot.urdf_path is None:
        raise InputError(f"robot '{robot.name}' has no URDF to read its {kind} geometry from")
    gtype = pin.GeometryType.VISUAL if kind == "visual" else pin.GeometryType.COLLISION
    full = pin.buildModelFromUrdf(str(robot.urdf_path))
    geom = pin.buildGeomFromUrdf(full, str(robot.urdf_path), gtype,
                                 package_dirs=list(robot.package_dirs))
    if not robot.locked:
        return full, geom
    ids, q_ref = lock_reference(full, robot.locked)
    return pin.buildReducedModel(unambiguous(full, robot.locked), geom, ids, q_ref)


def unambiguous(model: pin.Model, lock: Mapping[str, float]) -> pin.Model:
    """A copy of ``model`` whose frames named like a locked joint but of another type (a
    link, so100's "gripper") are renamed: ``buildReducedModel`` looks a locked joint's frame
    up by name alone, and refuses a name two frames share."""
    import pinocchio as pin

    model = pin.Model(model)
    for frame in model.frames:
        if frame.name in lock and frame.type != pin.FrameType.JOINT:
            frame.name = f"{frame.name}_{str(frame.type).rsplit('.', 1)[-1].lower()}"
    return model


def _build(
    info: UrdfInfo, passive: str | None, gravity: bool, name: str,
    package_dirs: tuple[str, ...], lock: Mapping[str, float] | None = None,
    srdf: SrdfInfo | None = None, armature: Armature = None,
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
    if srdf is not None:
        _apply_srdf(model, srdf)
    if armature is not None:
        _set_armature(model, armature)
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
        package_dirs=package_dirs, locked=lock, srdf_path=srdf.path if srdf else None,
    )


#: Rotor inertia as armature (kg m², reflected: rotor inertia × gear ratio²): one value for
#: every joint, or joint name -> value.
Armature = float | Mapping[str, float] | None


def _set_armature(model: pin.Model, armature: float | Mapping[str, float]) -> None:
    """Set ``model.armature`` (it enters M(θ) on the diagonal: CRBA, RNEA and ABA alike)."""
    names = [model.names[i] for i in range(1, model.njoints)]
    arm = np.array(model.armature, dtype=float)
    items = (armature.items() if isinstance(armature, Mapping)
             else [(n, armature) for n in names])
    for name, value in items:
        if name not in names:
            raise InputError(f"armature: the model has no joint '{name}'; its joints are: "
                             + ", ".join(names))
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise InputError(f"armature of '{name}' must be a number (kg m²), got "
                             f"{value!r}") from None
        if not (np.isfinite(value) and value >= 0):
            raise InputError(f"armature of '{name}' must be finite and >= 0 kg m², got {value}")
        joint = model.joints[model.getJointId(name)]
        arm[joint.idx_v:joint.idx_v + joint.nv] = value
    model.armature = arm


def load_urdf(
    path: str | Path, passive: str | None = None, *, gravity: bool = True,
    lock: Mapping[str, float] | None = None, armature: Armature = None,
) -> UnderactuatedRobot:
    """Load a URDF file with ``passive`` as its passive joint (default: the one with effort 0).

    ``armature`` (kg m²): the rotors' reflected inertia, one value for every joint or joint
    name -> value (a URDF carries none; Pinocchio adds it to M(θ)'s diagonal).
    """
    info = read_urdf(path)
    return _build(info, passive, gravity, Path(path).stem, (str(Path(path).parent),), lock,
                  armature=armature)


@dataclass(frozen=True)
class SrdfInfo:
    """An example-robot-data robot's SRDF and whether its loader reads rotor parameters."""

    path: Path
    rotor_parameters: bool


def _apply_srdf(model: pin.Model, srdf: SrdfInfo) -> None:
    """What example-robot-data's loader does with the SRDF to the dynamics: rotor inertias
    and gear ratios (where it reads them), and armature = rotor inertia × gear ratio²."""
    import pinocchio as pin

    if srdf.rotor_parameters:
        pin.loadRotorParameters(model, str(srdf.path), False)
    model.armature = np.multiply(np.asarray(model.rotorInertia).flat,
                                 np.square(np.asarray(model.rotorGearRatio).flat))


@dataclass(frozen=True)
class ErdRobot:
    """Where an example-robot-data robot's files are, and what its loader adds."""

    name: str
    urdf: Path
    package_dirs: tuple[str, ...]
    srdf: SrdfInfo | None
    free_flyer: bool


def example_robot_data_robot(name: str) -> ErdRobot:
    """The files of an example-robot-data robot and what its loader adds, without loading it."""
    from example_robot_data import robots_loader

    loader = robots_loader.ROBOTS[name]
    if not loader.urdf_filename:
        raise UnsupportedRobotError(f"example-robot-data robot '{name}' has no URDF (SDF only)")
    sub = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
    model_path = loader.model_path or robots_loader.getModelPath(sub)
    srdf = None
    if loader.srdf_filename:
        srdf = SrdfInfo(Path(model_path) / loader.path / loader.srdf_subpath / loader.srdf_filename,
                        bool(loader.has_rotor_parameters))
    return ErdRobot(name, Path(model_path) / sub, (str(Path(model_path).parent.parent),), srdf,
                    bool(loader.free_flyer))


def example_robot_data_urdf(name: str) -> tuple[Path, tuple[str, ...]]:
    """The URDF path and package folders of an example-robot-data robot, without loading it."""
    erd = example_robot_data_robot(name)
    return erd.urdf, erd.package_dirs


def load(
    robot: str | Path | None = None,
    *,
    urdf: str | Path | None = None,
    passive: str | None = None,
    gravity: bool = True,
    lock: Mapping[str, float] | None = None,
    armature: Armature = None,
) -> UnderactuatedRobot:
    """Load a robot by name (ours first, then example-robot-data) or from a URDF file.

    An example-robot-data robot is planned on the model its loader builds: the URDF with the
    SRDF's rotor inertias and gear ratios as armature. Its loader may add a free flyer; the
    arm is then taken fixed at its base when its URDF is a serial chain (after ``lock``).

    Args:
        robot: ``planar_2r`` (shipped), an example-robot-data name such as ``ur5``, or the
            path of a URDF file (a name ending in ``.urdf``, or an existing file).
        urdf: Path of a URDF file, instead of ``robot``.
        passive: Name of the passive joint; by default the joint whose URDF
            ``<limit effort="0">`` marks it unactuated.
        gravity: Keep the model's gravity (default) or switch it off.
        lock: Joints to fix, name -> angle (rad, or m), with ``pinocchio.buildReducedModel``;
            e.g. a gripper's fingers.
        armature: Rotor inertia reflected on the joints (kg m²): one value, or joint name ->
            value; it replaces the loader's where given.

    Example:
        >>> import nonholo
        >>> arm = nonholo.load("planar_2r", passive="joint2")
    """
    if (robot is None) == (urdf is None):
        raise RobotLoadError("give exactly one of a robot name or a URDF path")
    if robot is not None and (isinstance(robot, Path) or str(robot).lower().endswith(".urdf")
                              or os.sep in str(robot)
                              or (not (_bundled_dir() / f"{robot}.urdf").is_file()
                                  and str(robot) not in _example_robot_data_names()
                                  and Path(str(robot)).is_file())):
        robot, urdf = None, robot  # a path, not a name (a robot's name wins over a file)
    if urdf is not None:
        return load_urdf(urdf, passive, gravity=gravity, lock=lock, armature=armature)
    assert robot is not None
    robot = str(robot)
    ours = _bundled_dir() / f"{robot}.urdf"
    if ours.is_file():
        info = read_urdf(ours)
        return _build(info, passive, gravity, robot, (str(ours.parent),), lock,
                      armature=armature)
    names = _example_robot_data_names()
    if robot not in names:
        raise RobotLoadError(
            f"unknown robot '{robot}': ours are {', '.join(bundled_robots())}; 'nonholo "
            "robots' lists the example-robot-data arms that can be planned (e.g. ur5, panda)"
        )
    erd = example_robot_data_robot(robot)
    info = read_urdf(erd.urdf)
    # Name the URDF actually loaded where the loader's name is another robot's (ur3: ur5).
    label = robot if _same_robot(robot, erd.urdf) else f"{robot} ({erd.urdf.name})"
    arm = _build(info, passive, gravity, label, erd.package_dirs, lock, srdf=erd.srdf,
                 armature=armature)
    if erd.free_flyer and not _serial(arm.model):
        raise UnsupportedRobotError(
            f"example-robot-data robot '{robot}' has a floating base and its joints are not "
            "one serial chain (a legged robot or a humanoid); the method needs a fixed-base arm")
    return arm


def _same_robot(name: str, urdf: Path) -> bool:
    """Does the URDF's file name name the robot (``ur5`` in ur5_robot.urdf)?"""
    def key(text: str) -> str:
        return "".join(ch for ch in text.lower() if ch.isalnum())
    return key(name.split("_")[0]) in key(urdf.stem)


def _serial(model: pin.Model) -> bool:
    """Every joint's parent is the joint before it: one chain from the base."""
    return all(int(model.parents[i]) == i - 1 for i in range(1, model.njoints))


@dataclass(frozen=True)
class ArmInfo:
    """An arm that can be planned: its joints (after ``lock``), a passive joint the method
    accepts (gravity off), and the locks it needs (grippers, mimic joints)."""

    name: str
    joints: tuple[str, ...]
    passive: str
    lock: tuple[str, ...]
    note: str = ""


def _usual_locks(info: UrdfInfo, root: ET.Element) -> tuple[tuple[str, ...], bool]:
    """The joints to lock for a serial chain (mimic joints, then gripper fingers: movable leaf
    joints beside another one), and whether the movable joints then form one chain."""
    movable = {n for n, t in info.joint_types.items() if t != "fixed"}
    parent_of = {j.get("name"): j.find("parent").get("link")  # type: ignore[union-attr]
                 for j in root.findall("joint")}
    child_of = {j.get("name"): j.find("child").get("link")  # type: ignore[union-attr]
                for j in root.findall("joint")}
    by_parent: dict[str, list[str]] = {}
    for name, link in parent_of.items():
        by_parent.setdefault(link, []).append(name)

    def direct(link: str, live: set[str]) -> set[str]:
        """The live joints next below a link (through fixed or locked joints)."""
        out: set[str] = set()
        for k in by_parent.get(link, []):
            out |= {k} if k in live else direct(child_of[k], live)
        return out

    locks = sorted(j for j in movable if j in info.mimic)
    live = movable - set(locks)
    leaves = {j for j in live if not direct(child_of[j], live)}
    for link in sorted({parent_of[j] for j in leaves}):
        fingers = sorted(j for j in leaves if parent_of[j] == link)
        if len(fingers) > 1 or (fingers and len(direct(link, live)) > 1):
            locks += fingers
    locks += [j for j in leaves if info.joint_types[j] == "prismatic"
              or any(w in j.lower() for w in ("finger", "gripper"))]
    live = movable - set(locks)
    roots = live - set().union(*[direct(child_of[j], live) for j in live] or [set()])
    serial = len(roots) == 1 and all(len(direct(child_of[j], live)) <= 1 for j in live)
    return tuple(sorted(set(locks))), serial


def plannable_arms() -> list[ArmInfo]:
    """The example-robot-data robots that can be planned: a fixed-base serial chain of 1-DoF
    joints (after the usual locks), with a passive joint the method accepts (gravity off:
    the middle-most revolute joint that passes the checks of Sec. 2)."""
    out = []
    for name in _example_robot_data_names():
        try:
            erd = example_robot_data_robot(name)
            info = read_urdf(erd.urdf)
            root = ET.parse(erd.urdf).getroot()
        except Exception:  # SDF only, a floating joint in the URDF, a missing file
            continue
        locks, serial = _usual_locks(info, root)
        if not serial:
            continue
        chain = [n for n, t in info.joint_types.items() if t != "fixed" and n not in locks]
        revolute = [n for n in chain[1:] if info.joint_types[n] in ("revolute", "continuous")]
        mid = (len(chain) - 1) / 2.0
        for passive in sorted(revolute, key=lambda n: abs(chain.index(n) - mid)):
            try:
                arm = load(name, passive=passive, gravity=False, lock={k: 0.0 for k in locks})
            except Exception:  # integrable, no inertia beyond it, a lock out of its limits
                continue
            note = "the loader's free flyer dropped: fixed at its base" if erd.free_flyer else ""
            out.append(ArmInfo(name, tuple(arm.joint_names), passive, locks, note))
            break
    return out
