"""A plan as a ROS 2 ``trajectory_msgs/JointTrajectory``, for a ``joint_trajectory_controller``.

The message commands the active joints only (the passive joint has no actuator): for each
point, their positions (rad), velocities (rad/s), accelerations (rad/s²), the planned efforts
(N m) and ``time_from_start`` as ``{sec, nanosec}``. It is written as YAML (the layout
``ros2 topic pub`` and launch files take) or JSON, without ROS installed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .output import atomic_write_bytes, check_output_path
from .planfile import Motion, PlanFile

#: File names the trajectory is written as.
SUFFIXES = (".yaml", ".yml", ".json")


def _stamp(t: float) -> dict[str, int]:
    ns = int(round(float(t) * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def joint_trajectory(file: PlanFile | Motion, passive: str, rate: float | None = None
                     ) -> dict[str, Any]:
    """The motion as a JointTrajectory of every joint but ``passive`` (a dict of the message's
    fields): at the file's samples, or at ``rate`` Hz (linear between them)."""
    smp = file.samples
    if passive not in file.joints:
        raise InputError(f"the file has no joint '{passive}'; its joints are: "
                         + ", ".join(file.joints))
    active = [i for i, j in enumerate(file.joints) if j != passive]
    t = smp.t
    arrays = [smp.q, smp.dq, smp.ddq, smp.tau]
    if rate is not None:
        if not (np.isfinite(rate) and rate > 0):
            raise InputError(f"the trajectory's rate must be positive (Hz), got {rate}")
        T = float(t[-1])
        tt = np.arange(int(np.floor(T * rate + 1e-9)) + 1) / rate
        if tt[-1] < T:
            tt = np.append(tt, T)
        arrays = [np.stack([np.interp(tt, t, a[:, j]) for j in range(a.shape[1])], axis=1)
                  for a in arrays]
        t = tt
    q, dq, ddq, tau = (a[:, active] for a in arrays)
    points = [{"positions": q[k].tolist(), "velocities": dq[k].tolist(),
               "accelerations": ddq[k].tolist(), "effort": tau[k].tolist(),
               "time_from_start": _stamp(t[k])} for k in range(t.size)]
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": [file.joints[i] for i in active], "points": points}


def _yaml(msg: dict[str, Any]) -> str:
    def flow(values: list[float]) -> str:
        return "[" + ", ".join(repr(float(v)) for v in values) + "]"

    out = ["header:", "  stamp: {sec: 0, nanosec: 0}", "  frame_id: ''",
           "joint_names: [" + ", ".join(json.dumps(n) for n in msg["joint_names"]) + "]",
           "points:"]
    for p in msg["points"]:
        s = p["time_from_start"]
        out += [f"- positions: {flow(p['positions'])}",
                f"  velocities: {flow(p['velocities'])}",
                f"  accelerations: {flow(p['accelerations'])}",
                f"  effort: {flow(p['effort'])}",
                f"  time_from_start: {{sec: {s['sec']}, nanosec: {s['nanosec']}}}"]
    return "\n".join(out) + "\n"


def write_trajectory(msg: dict[str, Any], path: str | Path) -> Path:
    """Write a JointTrajectory as YAML (``.yaml``/``.yml``) or JSON, whole or not at all."""
    path = check_output_path(path, SUFFIXES, "trajectory file")
    text = json.dumps(msg) if path.suffix.lower() == ".json" else _yaml(msg)
    atomic_write_bytes(path, text.encode())
    return path


def read_trajectory(path: str | Path) -> dict[str, Any]:
    """Read a JointTrajectory file written by :func:`write_trajectory` (YAML needs PyYAML)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"trajectory file not found: {path}")
    text = path.read_text()
    if path.suffix.lower() == ".json":
        return json.loads(text)
    try:
        import yaml
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise InputError("reading YAML needs PyYAML: pip install pyyaml") from exc
    return yaml.safe_load(text)
