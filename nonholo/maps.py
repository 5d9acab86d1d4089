"""Feasibility maps (the paper's Fig. 4): plan to every goal of a grid, in parallel.

The goals vary one active joint and the passive joint over a grid (the other joints fixed);
each is planned independently, so a sweep runs on any ``concurrent.futures.Executor``: a local
process pool by default, or a ``dask.distributed`` client's executor (``client.get_executor()``)
for a sweep too large for one machine, with no code change. Tasks carry a :class:`RobotSpec`
(how to load the robot), not the Pinocchio model, so they pickle; each worker loads the robot
once.
"""

from __future__ import annotations

import ast
import csv
import functools
import io
import os
from collections.abc import Iterable, Mapping
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError, NonholoError
from .output import atomic_write_bytes
from .planner import plan
from .robots import load


@dataclass(frozen=True)
class RobotSpec:
    """How to load a robot: what :func:`nonholo.load` takes (picklable)."""

    robot: str | None = None
    urdf: str | None = None
    passive: str | None = None
    gravity: bool = True
    lock: tuple[tuple[str, float], ...] = ()

    def load(self) -> Any:
        return _load_cached(self)


@functools.lru_cache(maxsize=8)
def _load_cached(spec: RobotSpec) -> Any:
    return load(spec.robot, urdf=spec.urdf, passive=spec.passive, gravity=spec.gravity,
                lock=dict(spec.lock))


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

    def csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow([f"goal_{j}" for j in self.joint_names] + ["found", "total"]
                   + [f"intermediate_{j}" for j in self.active_names]
                   + ["swing_a", "free", "swing_b", "reason"])
        for pt in self.points:
            mid = list(pt.intermediate) or [float("nan")] * len(self.active_names)
            w.writerow([f"{v:.10g}" for v in pt.goal] + [int(pt.found), f"{pt.total:.10g}"]
                       + [f"{v:.10g}" for v in mid]
                       + [f"{pt.swing_a:.10g}", f"{pt.free:.10g}", f"{pt.swing_b:.10g}",
                          pt.reason])
        return buf.getvalue()

    def write_csv(self, path: str | Path) -> Path:
        path = Path(path)
        atomic_write_bytes(path, self.csv().encode())
        return path


def _number(text: str) -> float:
    """A number written with +, -, *, / and pi (e.g. 'pi/12', '-pi', '0.5*pi')."""
    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return float(np.pi)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            return ev(node.operand) if isinstance(node.op, ast.UAdd) else -ev(node.operand)
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)

    return ev(ast.parse(text.strip(), mode="eval"))


_OPS: dict[type, Any] = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
                         ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b}


def parse_axis(text: str) -> tuple[str, np.ndarray]:
    """'JOINT=LO:HI:STEP' (rad; 'pi' allowed, e.g. -pi:pi:pi/12) -> name, values (HI included)."""
    name, sep, rng = text.partition("=")
    parts = rng.split(":")
    if not sep or not name or len(parts) != 3:
        raise InputError(f"--grid takes JOINT=LO:HI:STEP, got '{text}'")
    try:
        lo, hi, step = (_number(p) for p in parts)
    except (ValueError, SyntaxError):
        raise InputError(f"--grid {text}: LO, HI and STEP must be numbers (pi allowed, e.g. "
                         "-pi:pi:pi/12)") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and step > 0 and hi >= lo):
        raise InputError(f"--grid {text}: need LO <= HI and STEP > 0")
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    return name, lo + step * np.arange(n)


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
    return np.array(goals)


def _plan_one(spec: RobotSpec, start: tuple[float, ...], goal: tuple[float, ...],
              kwargs: dict[str, Any]) -> MapPoint:
    """One goal (runs in a worker)."""
    robot = spec.load()
    try:
        p = plan(robot, np.array(start), np.array(goal), verify=False, **kwargs)
    except NonholoError as exc:
        return MapPoint(goal=goal, found=False, reason=str(exc).split(":")[0][:80])
    d = p.durations
    return MapPoint(goal=goal, found=True, total=d.total,
                    intermediate=tuple(float(v) for v in p.intermediate),
                    swing_a=d.swing_a, free=d.free, swing_b=d.swing_b)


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
        plan_kwargs: Passed to :func:`nonholo.plan` (max_acc, refine, step, ...).
    """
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


def figure_map(fmap: FeasibilityMap, bound: float = 10.0) -> Any:
    """The paper's Fig. 4: the interval (s) at each goal, '+' above ``bound``, '-' for none."""
    from .plots import _pyplot

    plt = _pyplot()
    totals = fmap.totals()
    v0, v1 = fmap.values
    present = np.zeros_like(totals, dtype=bool)  # the start is no goal: its cell stays blank
    i0, i1 = (fmap.joint_names.index(a) for a in fmap.axes)
    for g in fmap.goals:
        present[int(np.argmin(np.abs(v0 - g[i0]))), int(np.argmin(np.abs(v1 - g[i1])))] = True
    fig, ax = plt.subplots(figsize=(1.0 + 0.42 * len(v0), 1.0 + 0.3 * len(v1)))
    shown = np.where(totals <= bound, totals, np.nan)
    mesh = ax.imshow(shown.T, origin="lower", aspect="auto", cmap="viridis_r",
                     extent=(v0[0] - 0.5 * _step(v0), v0[-1] + 0.5 * _step(v0),
                             v1[0] - 0.5 * _step(v1), v1[-1] + 0.5 * _step(v1)))
    for i, a in enumerate(v0):
        for j, b in enumerate(v1):
            t = totals[i, j]
            if not present[i, j]:
                txt = "start"
            else:
                txt = "-" if np.isnan(t) else ("+" if t > bound else f"{t:.1f}")
            ax.text(a, b, txt, ha="center", va="center", fontsize=6)
    fig.colorbar(mesh, ax=ax, label="positioning interval (s)")
    ax.set(xlabel=f"θ {fmap.axes[0]} (rad)", ylabel=f"θ {fmap.axes[1]} (rad)",
           title=f"Fig. 4: positioning intervals ('+' > {bound:g} s, '-' no plan)")
    fig.tight_layout()
    return fig


def _step(v: np.ndarray) -> float:
    return float(v[1] - v[0]) if len(v) > 1 else 1.0
