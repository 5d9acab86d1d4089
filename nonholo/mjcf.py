"""MuJoCo: the arm as an MJCF, a second engine to replay plans in, and an export for its viewer.

MuJoCo (the optional extra ``pip install 'nonholo[mujoco]'``) reads the robot's URDF itself, so
the replay is an independent check of Pinocchio's dynamics as well as of the plan:

- geometry is dropped for the replay (the dynamics need none; contacts and joint limits are
  off), kept for the export where MuJoCo can read the mesh (STL, OBJ; a Collada ``.dae`` is
  not, and is dropped), as display-only geoms;
- locked joints become fixed joints at their angle; the armature of the Pinocchio model (an
  SRDF's rotor inertia, or the user's) is set on the joints; gravity is off where the robot's
  is;
- the URDF's joint damping and friction are kept, and reported: the method assumes none on
  the passive joint.

A replay applies a plan file's torques (linear between samples) as generalized forces on the
active joints, none on the passive joint, with RK4 at 0.1 ms, open loop, or closed loop with a
servo of our own on the active joints (the file's torques plus PD on its angles and rates).
``engine="pinocchio"`` runs the same replay on Pinocchio's ABA.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .model import UnderactuatedRobot
from .output import atomic_write_bytes, check_output_path
from .planfile import Motion, PlanFile

#: Mesh formats MuJoCo reads.
READABLE_MESHES = (".stl", ".obj", ".msh")
#: The replay's step (s) and the closed loop's servo gains (1/s², 1/s).
STEP = 1e-4
SERVO_KP, SERVO_KV = 900.0, 60.0


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise InputError("MuJoCo is an optional extra: pip install 'nonholo[mujoco]'") from exc
    return mujoco


def _resolve(filename: str, robot: UnderactuatedRobot) -> Path | None:
    """A mesh's file: ``package://`` resolved in the robot's package folders."""
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        for base in robot.package_dirs:
            for candidate in (Path(base) / rest, Path(base) / rest.split("/", 1)[-1]):
                if candidate.is_file():
                    return candidate
        return None
    path = Path(filename.removeprefix("file://"))
    if not path.is_absolute() and robot.urdf_path is not None:
        path = robot.urdf_path.parent / path
    return path if path.is_file() else None


def _fix_locked(root: ET.Element, robot: UnderactuatedRobot) -> None:
    """Locked joints as fixed joints at their angle (their motion folded into the origin)."""
    import pinocchio as pin

    for joint in root.findall("joint"):
        name = joint.get("name")
        if name not in robot.locked:
            continue
        value = float(robot.locked[name])
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        rpy = np.array([float(v) for v in origin.get("rpy", "0 0 0").split()])
        axis_el = joint.find("axis")
        axis = np.array([float(v) for v in (axis_el.get("xyz", "1 0 0") if axis_el is not None
                                            else "1 0 0").split()])
        axis = axis / np.linalg.norm(axis)
        R = pin.rpy.rpyToMatrix(*rpy)
        if joint.get("type") == "prismatic":
            xyz = xyz + R @ axis * value
        else:
            R = R @ pin.AngleAxis(value, axis).matrix()
        origin.set("xyz", " ".join(repr(float(v)) for v in xyz))
        origin.set("rpy", " ".join(repr(float(v)) for v in pin.rpy.matrixToRpy(R)))
        joint.set("type", "fixed")
        for tag in ("axis", "limit", "mimic", "dynamics", "calibration", "safety_controller"):
            for el in joint.findall(tag):
                joint.remove(el)


def urdf_for_mujoco(robot: UnderactuatedRobot, *, geometry: bool = False) -> tuple[str, list[str]]:
    """The robot's URDF as MuJoCo should read it, and what was dropped (mesh files it cannot
    read). ``geometry``: keep the collision geometry whose meshes MuJoCo reads, for display."""
    if robot.urdf_path is None:
        raise InputError(f"robot '{robot.name}' has no URDF for MuJoCo to read")
    root = ET.parse(robot.urdf_path).getroot()
    dropped: list[str] = []
    for link in root.findall("link"):
        for el in link.findall("visual"):
            link.remove(el)
        for el in link.findall("collision"):
            mesh = el.find("geometry/mesh")
            keep = geometry
            if keep and mesh is not None:
                path = _resolve(mesh.get("filename", ""), robot)
                if path is None or path.suffix.lower() not in READABLE_MESHES:
                    dropped.append(mesh.get("filename", ""))
                    keep = False
                else:
                    mesh.set("filename", str(path))
            if not keep:
                link.remove(el)
    _fix_locked(root, robot)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", {"discardvisual": "true", "fusestatic": "false",
                                    "strippath": "false", "angle": "radian",
                                    "inertiafromgeom": "false"})  # the URDF's inertias only
    return ET.tostring(root, encoding="unicode"), dropped


@dataclass(frozen=True)
class Engine:
    """A MuJoCo model of the robot ready to replay in, with the joints' addresses."""

    model: Any
    qpos: np.ndarray  # qpos address of each of the robot's joints (model order)
    dof: np.ndarray  # dof address of each
    damping: dict[str, float]  # joint -> damping (N m s/rad) from the URDF, where non-zero
    friction: dict[str, float]  # joint -> friction loss (N m), where non-zero
    dropped: tuple[str, ...]


def mujoco_model(robot: UnderactuatedRobot, *, geometry: bool = False) -> Engine:
    """MuJoCo's model of the robot (its URDF read by MuJoCo; see the module)."""
    mujoco = _mujoco()
    text, dropped = urdf_for_mujoco(robot, geometry=geometry)
    try:
        model = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        raise InputError(f"MuJoCo cannot read the URDF of '{robot.name}': "
                         + " ".join(str(exc).split())) from None
    names = [model.joint(i).name for i in range(model.njnt)]
    missing = [j for j in robot.joint_names if j not in names]
    if missing:
        raise InputError(f"MuJoCo's model of '{robot.name}' lacks joints {missing}")
    ids = [names.index(j) for j in robot.joint_names]
    qpos = np.array([model.jnt_qposadr[i] for i in ids])
    dof = np.array([model.jnt_dofadr[i] for i in ids])
    model.dof_armature[dof] = np.asarray(robot.model.armature, dtype=float)
    if not robot.gravity:
        model.opt.gravity[:] = 0.0
    model.opt.timestep = STEP
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    damping = {j: float(model.dof_damping[d]) for j, d in zip(robot.joint_names, dof)
               if model.dof_damping[d] != 0}
    friction = {j: float(model.dof_frictionloss[d]) for j, d in zip(robot.joint_names, dof)
                if model.dof_frictionloss[d] != 0}
    return Engine(model, qpos, dof, damping, friction, tuple(dropped))


@dataclass(frozen=True)
class Replay:
    """Where a replay of a plan file ends (rad, rad/s), in which engine, and what the engine's
    model has that the method assumes away."""

    engine: str
    closed_loop: bool
    final_error: float  # max over joints of |θ(T) − θ_file(T)|
    final_passive_error: float
    final_rate: float  # max |θ̇(T)|
    passive_damping: float
    passive_friction: float
    damping: dict[str, float]
    friction: dict[str, float]
    dropped: tuple[str, ...]

    def summary(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def check_joints(robot: UnderactuatedRobot, file: PlanFile | Motion) -> None:
    """Refuse a file of another robot: other joints, or another passive joint."""
    if list(file.joints) != list(robot.joint_names):
        raise InputError(f"the plan file's joints {list(file.joints)} are not the robot's "
                         f"{robot.joint_names}: give the robot (and --lock) it was planned for")
    passive = getattr(file, "passive", None)
    if passive is not None and int(passive) != robot.p:
        raise InputError(f"the plan file's passive joint is '{file.joints[int(passive)]}', the "
                         f"robot's '{robot.passive_name}': give --passive "
                         f"{file.joints[int(passive)]}")


def replay(robot: UnderactuatedRobot, file: PlanFile | Motion, *, engine: str = "mujoco",
           closed_loop: bool = False) -> Replay:
    """Replay a plan file's torques (linear between its samples) from its first state, with
    RK4 at :data:`STEP` s, in MuJoCo or in Pinocchio; ``closed_loop`` adds a servo on the
    active joints (PD on the file's angles and rates)."""
    if engine not in ("mujoco", "pinocchio"):
        raise InputError(f"unknown engine {engine!r}: use mujoco or pinocchio")
    check_joints(robot, file)
    smp = file.samples
    r = robot
    a = r.a
    T = float(smp.t[-1])
    steps = int(np.ceil(T / STEP - 1e-9))
    times = np.minimum(np.arange(steps + 1) * STEP, T)

    def lin(x: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(times, smp.t, x[:, j]) for j in range(x.shape[1])], axis=1)

    tau, q_ref, dq_ref = lin(smp.tau), lin(smp.q), lin(smp.dq)
    tau[:, r.p] = 0.0
    q, dq = smp.q[0].astype(float).copy(), smp.dq[0].astype(float).copy()
    damping: dict[str, float] = {}
    friction: dict[str, float] = {}
    dropped: tuple[str, ...] = ()

    def command(k: int, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        u = tau[k].copy()
        if closed_loop:
            u[a] += SERVO_KP * (q_ref[k, a] - q[a]) + SERVO_KV * (dq_ref[k, a] - dq[a])
        return u

    if engine == "mujoco":
        mujoco = _mujoco()
        eng = mujoco_model(robot)
        damping, friction, dropped = eng.damping, eng.friction, eng.dropped
        data = mujoco.MjData(eng.model)
        data.qpos[eng.qpos] = q
        data.qvel[eng.dof] = dq
        for k in range(steps):
            data.qfrc_applied[eng.dof] = command(k, data.qpos[eng.qpos], data.qvel[eng.dof])
            mujoco.mj_step(eng.model, data)
        q, dq = data.qpos[eng.qpos].copy(), data.qvel[eng.dof].copy()
    else:
        for k in range(steps):  # RK4 with the torque held over the step, as MuJoCo does
            u = command(k, q, dq)
            h = times[k + 1] - times[k]
            k1v, k1a = dq, r.forward_dynamics(q, dq, u)
            k2v = dq + 0.5 * h * k1a
            k2a = r.forward_dynamics(q + 0.5 * h * k1v, k2v, u)
            k3v = dq + 0.5 * h * k2a
            k3a = r.forward_dynamics(q + 0.5 * h * k2v, k3v, u)
            k4v = dq + h * k3a
            k4a = r.forward_dynamics(q + h * k3v, k4v, u)
            q = q + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
            dq = dq + h / 6.0 * (k1a + 2 * k2a + 2 * k3a + k4a)
    err = q - smp.q[-1]
    p_name = r.passive_name
    return Replay(engine=engine, closed_loop=closed_loop,
                  final_error=float(np.abs(err).max()), final_passive_error=float(err[r.p]),
                  final_rate=float(np.abs(dq).max()),
                  passive_damping=damping.get(p_name, 0.0),
                  passive_friction=friction.get(p_name, 0.0),
                  damping=damping, friction=friction, dropped=dropped)


def export_mjcf(robot: UnderactuatedRobot, path: str | Path, file: PlanFile | Motion | None = None,
                key_rate: float = 30.0) -> tuple[Path, list[str]]:
    """Write the arm as an MJCF: motors on the active joints only (gear 1, their effort as
    range), the passive joint free, display-only geometry where MuJoCo reads the mesh, and the
    plan (when given) as keyframes at ``key_rate`` Hz (qpos, qvel and the motors' ctrl).
    Returns the path and the mesh files dropped."""
    mujoco = _mujoco()
    path = check_output_path(path, (".xml",), "MJCF file")
    eng = mujoco_model(robot, geometry=True)
    tmp = path.with_name(f".{path.name}.mj.tmp")
    try:
        mujoco.mj_saveLastXML(str(tmp), eng.model)
        root = ET.parse(tmp).getroot()
    finally:
        tmp.unlink(missing_ok=True)
    option = root.find("option")
    if option is None:
        option = ET.Element("option")
        root.insert(1, option)
    option.set("timestep", repr(STEP))
    option.set("integrator", "RK4")
    option.set("gravity", " ".join(repr(float(v)) for v in eng.model.opt.gravity))
    flag = option.find("flag")
    if flag is None:
        flag = ET.SubElement(option, "flag")
    flag.set("contact", "disable")  # the geometry is for display
    default = root.find("default")
    if default is None:
        default = ET.Element("default")
        root.insert(2, default)
    ET.SubElement(default, "geom", {"contype": "0", "conaffinity": "0"})
    for joint in root.iter("joint"):
        name = joint.get("name")
        if name in robot.joint_names:
            arm = float(np.asarray(robot.model.armature)[robot.joint_names.index(name)])
            if arm:
                joint.set("armature", repr(arm))
    actuator = ET.SubElement(root, "actuator")
    effort = robot.effort_limit
    for i in robot.a:
        name = robot.joint_names[i]
        attrs = {"name": f"motor_{name}", "joint": name, "gear": "1"}
        if np.isfinite(effort[i]):
            attrs.update(ctrllimited="true", ctrlrange=f"{-float(effort[i])!r} {float(effort[i])!r}")
        ET.SubElement(actuator, "motor", attrs)
    if file is not None:
        check_joints(robot, file)
        smp = file.samples
        keys = ET.SubElement(root, "keyframe")
        T = float(smp.t[-1])
        t = np.append(np.arange(0.0, T, 1.0 / key_rate), T)
        nq = eng.model.nq
        for k, tk in enumerate(t):
            qpos = np.zeros(nq)
            qvel = np.zeros(eng.model.nv)
            qpos[eng.qpos] = [np.interp(tk, smp.t, smp.q[:, j]) for j in range(robot.n)]
            qvel[eng.dof] = [np.interp(tk, smp.t, smp.dq[:, j]) for j in range(robot.n)]
            ctrl = [np.interp(tk, smp.t, smp.tau[:, i]) for i in robot.a]
            ET.SubElement(keys, "key", {
                "name": f"t{k}", "time": repr(float(tk)),
                "qpos": " ".join(repr(float(v)) for v in qpos),
                "qvel": " ".join(repr(float(v)) for v in qvel),
                "ctrl": " ".join(repr(float(v)) for v in ctrl)})
    ET.indent(root)
    atomic_write_bytes(path, ET.tostring(root, encoding="unicode").encode())
    return path, list(eng.dropped)


def write_controls(robot: UnderactuatedRobot, file: PlanFile | Motion, path: str | Path) -> Path:
    """The motors' torques of a plan file as a CSV control file: ``t`` (s) and one column per
    motor of :func:`export_mjcf` (``motor_<joint>``, N m), at the file's samples."""
    path = check_output_path(path, (".csv",), "control file")
    check_joints(robot, file)
    smp = file.samples
    header = ",".join(["t"] + [f"motor_{robot.joint_names[i]}" for i in robot.a])
    table = np.column_stack([smp.t, smp.tau[:, robot.a]])
    lines = [header] + [",".join(f"{v:.10g}" for v in row) for row in table]
    atomic_write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path


def simulate_mjcf(path: str | Path, controls: np.ndarray, times: np.ndarray,
                  joints: list[str], start_q: np.ndarray, start_dq: np.ndarray) -> np.ndarray:
    """Load an exported MJCF in MuJoCo and run its motors on ``controls`` (m, motors) at
    ``times`` (linear between them) from the given state: the joints' angles at the end."""
    mujoco = _mujoco()
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    ids = [model.joint(j).id for j in joints]
    qadr = np.array([model.jnt_qposadr[i] for i in ids])
    vadr = np.array([model.jnt_dofadr[i] for i in ids])
    data.qpos[qadr], data.qvel[vadr] = start_q, start_dq
    T = float(times[-1])
    steps = int(np.ceil(T / model.opt.timestep - 1e-9))
    for k in range(steps):
        t = min(k * model.opt.timestep, T)
        data.ctrl[:] = [np.interp(t, times, controls[:, i]) for i in range(controls.shape[1])]
        mujoco.mj_step(model, data)
    return data.qpos[qadr].copy()

