"""Feasibility maps (the paper's Fig. 4): plan to every goal of a grid, in parallel.

The goals vary one active joint and the passive joint over a grid (the other joints fixed);
each is planned independently, so a sweep runs on any ``concurrent.futures.Executor``: a local
process pool by default, or a ``dask.distributed`` client's executor (``client.get_executor()``)
for a sweep too large for one machine, with no code change. Tasks carry a :class:`RobotSpec`
(how to load the robot), not the Pinocchio model, so they pickle; each worker loads the robot
once.
"""

from __future__ import annotations

import csv
import functools
import inspect
import io
import logging
import os
from collections.abc import Iterable, Mapping
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CollisionError, InputError, NonholoError
from .output import atomic_write_bytes
from .planner import plan
from .problem import SwingACache
from .robots import load

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RobotSpec:
    """How to load a robot: what :func:`nonholo.load` takes (picklable)."""

    robot: str | None = None
    urdf: str | None = None
    passive: str | None = None
    gravity: bool = True
    lock: tuple[tuple[str, float], ...] = ()
    #: kg m²: one value for every joint, or (joint, value) pairs.
    armature: float | tuple[tuple[str, float], ...] | None = None

    def load(self) -> Any:
        return _load_cached(self)


@functools.lru_cache(maxsize=8)
def _load_cached(spec: RobotSpec) -> Any:
    armature = dict(spec.armature) if isinstance(spec.armature, tuple) else spec.armature
    return load(spec.robot, urdf=spec.urdf, passive=spec.passive, gravity=spec.gravity,
                lock=dict(spec.lock), armature=armature)


@functools.lru_cache(maxsize=8)
def _cache_for(spec: RobotSpec) -> SwingACache:
    """One Swing A cache per robot and worker: every goal of a map shares Swing A."""
    return SwingACache()


@dataclass(frozen=True)
class MapPoint:
    """The outcome of planning to one goal (times in s, angles in rad)."""

    goal: tuple[float, ...]
    found: bool
    total: float = float("nan")
    intermediate: tuple[float, ...] = ()
    swing_a: float = float("nan")
    free: float = float("nan")
    swing_b: float = float("nan")
    reason: str = ""
    #: "planned", "no plan", or "collides" (no motion keeps the clearance, or the goal is
    #: within it) ...
    outcome: str = "planned"
    #: ... with the pair that collides.
    pair: str = ""


@dataclass(frozen=True)
class FeasibilityMap:
    """A map over a grid of goals: ``points`` in the order of ``goals``."""

    joint_names: list[str]
    active_names: list[str]
    axes: tuple[str, str]
    values: tuple[np.ndarray, np.ndarray]  # the grid values of each axis
    goals: np.ndarray  # (m, n)
    points: list[MapPoint] = field(default_factory=list)

    def totals(self) -> np.ndarray:
        """(len(values[0]), len(values[1])) total times; nan where no plan was found."""
        out = np.full((len(self.values[0]), len(self.values[1])), np.nan)
        i0 = self.joint_names.index(self.axes[0])
        i1 = self.joint_names.index(self.axes[1])
        for g, pt in zip(self.goals, self.points):
            a = int(np.argmin(np.abs(self.values[0] - g[i0])))
            b = int(np.argmin(np.abs(self.values[1] - g[i1])))
            out[a, b] = pt.total if pt.found else np.nan
        return out

    def outcomes(self) -> np.ndarray:
        """(len(values[0]), len(values[1])) outcome of each cell ("" for the start's)."""
        out = np.full((len(self.values[0]), len(self.values[1])), "", dtype=object)
        i0 = self.joint_names.index(self.axes[0])
        i1 = self.joint_names.index(self.axes[1])
        for g, pt in zip(self.goals, self.points):
            out[int(np.argmin(np.abs(self.values[0] - g[i0]))),
                int(np.argmin(np.abs(self.values[1] - g[i1])))] = pt.outcome
        return out

    def csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow([f"goal_{j}" for j in self.joint_names] + ["found", "total"]
                   + [f"intermediate_{j}" for j in self.active_names]
                   + ["swing_a", "free", "swing_b", "reason", "outcome", "pair"])
        for pt in self.points:
            mid = list(pt.intermediate) or [float("nan")] * len(self.active_names)
            w.writerow([f"{v:.10g}" for v in pt.goal] + [int(pt.found), f"{pt.total:.10g}"]
                       + [f"{v:.10g}" for v in mid]
                       + [f"{pt.swing_a:.10g}", f"{pt.free:.10g}", f"{pt.swing_b:.10g}",
                          pt.reason, pt.outcome, pt.pair])
        return buf.getvalue()

    def write_csv(self, path: str | Path) -> Path:
        path = Path(path)
        atomic_write_bytes(path, self.csv().encode())
        return path


def grid_goals(robot: Any, start: np.ndarray, axes: Mapping[str, np.ndarray],
               fixed: Mapping[str, float] | None = None) -> np.ndarray:
    """Goals over two axes (one active and the passive joint); other joints at ``fixed``
    (default: their start angles). The start itself is left out."""
    if len(axes) != 2:
        raise InputError("a map needs exactly two --grid axes: one active joint and the "
                         "passive joint")
    names = list(axes)
    for n in names:
        if n not in robot.joint_names:
            raise InputError(f"--grid: robot '{robot.name}' has no joint '{n}'; its joints "
                             f"are: {', '.join(robot.joint_names)}")
    if robot.passive_name not in names:
        raise InputError(f"--grid: one axis must be the passive joint '{robot.passive_name}'")
    base = np.asarray(start, dtype=float).copy()
    for n, v in (fixed or {}).items():
        if n not in robot.joint_names:
            raise InputError(f"robot '{robot.name}' has no joint '{n}' to fix")
        base[robot.joint_names.index(n)] = float(v)
    i0, i1 = (robot.joint_names.index(n) for n in names)
    goals = []
    for a in axes[names[0]]:
        for b in axes[names[1]]:
            g = base.copy()
            g[i0], g[i1] = a, b
            if not np.allclose(g, start):
                goals.append(g)
    if len(goals) < len(axes[names[0]]) * len(axes[names[1]]):
        log.info("the grid's goal equal to the start is left out of the map")
    return np.array(goals)


def _plan_one(spec: RobotSpec, start: tuple[float, ...], goal: tuple[float, ...],
              kwargs: dict[str, Any]) -> MapPoint:
    """One goal (runs in a worker)."""
    robot = spec.load()
    try:
        p = plan(robot, np.array(start), np.array(goal), verify=False, cache=_cache_for(spec),
                 **kwargs)
    except CollisionError as exc:
        return MapPoint(goal=goal, found=False, reason=" ".join(str(exc).split()),
                        outcome="collides", pair=exc.pair)
    except NonholoError as exc:
        return MapPoint(goal=goal, found=False, reason=" ".join(str(exc).split()),
                        outcome="no plan")
    d = p.durations
    return MapPoint(goal=goal, found=True, total=d.total,
                    intermediate=tuple(float(v) for v in p.intermediate),
                    swing_a=d.swing_a, free=d.free, swing_b=d.swing_b)


#: What a map sets itself for every goal: not for the caller to pass.
_OWN = ("robot", "start", "goal", "verify", "cache", "polish")  # a map's cells are exact plans


def _check_plan_kwargs(kwargs: Mapping[str, Any]) -> None:
    """Refuse keywords :func:`nonholo.plan` does not take (or that the map sets itself)."""
    known = set(inspect.signature(plan).parameters) - set(_OWN)
    bad = sorted(set(kwargs) - known)
    if bad:
        raise InputError(f"feasibility_map: {', '.join(bad)} is not an option of a map's plans; "
                         f"they take: {', '.join(sorted(known))}")


def feasibility_map(
    spec: RobotSpec,
    start: Iterable[float],
    axes: Mapping[str, np.ndarray],
    *,
    fixed: Mapping[str, float] | None = None,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: bool = False,
    **plan_kwargs: Any,
) -> FeasibilityMap:
    """Plan from ``start`` to every goal of the grid ``axes`` (Fig. 4).

    Args:
        spec: The robot.
        start: Start angles (rad).
        axes: Two joint names -> grid values (rad): an active joint and the passive joint.
        fixed: Angles of the other joints in the goals (default: as at the start).
        executor: Any ``concurrent.futures.Executor`` (e.g. a dask client's
            ``get_executor()``); default: a local process pool of ``workers`` processes
            (``workers=1``: in this process).
        progress: Show a progress bar (tqdm).
        plan_kwargs: Passed to :func:`nonholo.plan` (max_acc, search_options, profile, ...);
            checked against its signature before any work.
    """
    _check_plan_kwargs(plan_kwargs)
    robot = spec.load()
    start_arr = robot.check_angles(list(start), "start")
    goals = grid_goals(robot, start_arr, axes, fixed)
    names = tuple(axes)
    s = tuple(float(v) for v in start_arr)
    tasks = [tuple(float(v) for v in g) for g in goals]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc="map", unit="goal")
    own = None
    if executor is None and (workers or os.cpu_count() or 1) > 1:
        own = executor = ProcessPoolExecutor(max_workers=workers or os.cpu_count())
    try:
        if executor is None:
            points = []
            for g in tasks:
                points.append(_plan_one(spec, s, g, plan_kwargs))
                if bar:
                    bar.update()
        else:
            futures = [executor.submit(_plan_one, spec, s, g, plan_kwargs) for g in tasks]
            points = []
            for f in futures:
                points.append(f.result())
                if bar:
                    bar.update()
    finally:
        if own is not None:
            own.shutdown()
        if bar:
            bar.close()
    return FeasibilityMap(joint_names=list(robot.joint_names),
                          active_names=list(robot.active_names), axes=(names[0], names[1]),
                          values=(np.asarray(axes[names[0]]), np.asarray(axes[names[1]])),
                          goals=goals, points=points)
