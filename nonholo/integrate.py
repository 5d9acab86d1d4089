"""Eq. 8: the passive joint along a swing, integrated in the scaled time s (Sec. 3.1).

    d²θ_p/ds² = −m_pp(θ)⁻¹ { m_pa(θ) d²θ_a/ds² + b_p(θ, dθ/ds) }

Eq. 8 contains neither t nor κ, so one integration over s ∈ [0, 1] serves every time-scaling
factor: θ_p at the end of a swing does not depend on κ and θ̇_p = κ dθ_p/ds (Eq. 9–10).
Swing A is integrated forward from rest at s = 0; Swing B backward from rest at s = 1.

Two integrators: the paper's fixed-step :class:`RK4` (256 steps by default) and an adaptive
high-order :class:`Adaptive` (scipy's DOP853 with a tolerance). Both integrate a whole batch of
swings at once: each stage is one batched Pinocchio call (:meth:`UnderactuatedRobot.passive_acceleration`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .errors import InputError
from .model import UnderactuatedRobot
from .swing import Swing


@dataclass(frozen=True)
class RK4:
    """Classical fourth-order Runge–Kutta with ``steps`` equal steps in s (the paper's: 256)."""

    steps: int = 256

    def __post_init__(self) -> None:
        if int(self.steps) < 1:
            raise InputError(f"RK4 needs at least one step, got {self.steps}")


@dataclass(frozen=True)
class Adaptive:
    """scipy ``solve_ivp`` (DOP853 by default) with relative and absolute tolerances.

    ``table_points`` equally spaced s-nodes of the solution are stored for sampling.
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    method: str = "DOP853"
    table_points: int = 257

    def __post_init__(self) -> None:
        if not (self.rtol > 0 and self.atol > 0):
            raise InputError(f"adaptive tolerances must be positive, got {self.rtol}, {self.atol}")


Integrator = RK4 | Adaptive


@dataclass(frozen=True)
class PassivePath:
    """The s-table of θ_p along a batch of B swings, s ascending (Sec. 4.2 stores the same).

    Attributes:
        s: (m,) nodes in [0, 1].
        theta: (B, m) θ_p(s), rad.
        dtheta: (B, m) dθ_p/ds, rad.
        ddtheta: (B, m) d²θ_p/ds² by Eq. 8 at the nodes, rad.
        evaluations: Eq. 8 evaluations spent (batched stages × B).
    """

    s: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray
    evaluations: int


def eq8(robot: UnderactuatedRobot, swing: Swing, s: float, theta_p: np.ndarray,
        dtheta_p: np.ndarray) -> np.ndarray:
    """d²θ_p/ds² by Eq. 8 for a batch of swings at one s: (B,) in, (B,) out."""
    th_a, dth_a, ddth_a = swing.active(s)
    B = theta_p.shape[0]
    th_a = np.broadcast_to(th_a, (B, th_a.shape[-1]))
    dth_a = np.broadcast_to(dth_a, (B, dth_a.shape[-1]))
    ddth_a = np.broadcast_to(ddth_a, (B, ddth_a.shape[-1]))
    return robot.passive_acceleration(
        robot.join(th_a, theta_p), robot.join(dth_a, dtheta_p), ddth_a
    )


def integrate_swing(
    robot: UnderactuatedRobot,
    swing: Swing,
    theta_rest: np.ndarray | float,
    *,
    backward: bool = False,
    integrator: Integrator = RK4(),
    table: bool = True,
) -> PassivePath:
    """Integrate Eq. 8 along a (batched) swing from the passive joint at rest.

    Args:
        robot: The manipulator.
        swing: B swings (``start``/``end`` of shape (B, n-1), or (n-1,) for B = 1).
        theta_rest: (B,) or scalar passive angle where it is at rest: at s = 0 (forward,
            Swing A) or at s = 1 (``backward=True``, Swing B).
        integrator: :class:`RK4` or :class:`Adaptive`.
        table: Keep the nodes (for sampling); otherwise only the two ends are kept
            (RK4 keeps its nodes in any case).
    """
    batch = np.ndim(swing.start) == 2
    B = swing.start.shape[0] if batch else 1
    if not batch:
        swing = Swing(swing.start[None], swing.end[None], swing.profile)
    th0 = np.broadcast_to(np.asarray(theta_rest, dtype=float), (B,)).copy()
    dth0 = np.zeros(B)
    s0, s1 = (1.0, 0.0) if backward else (0.0, 1.0)

    if isinstance(integrator, RK4):
        N = int(integrator.steps)
        h = (s1 - s0) / N
        nodes = s0 + h * np.arange(N + 1)
        th = np.empty((B, N + 1))
        dth = np.empty((B, N + 1))
        ddth = np.empty((B, N + 1))
        th[:, 0], dth[:, 0] = th0, dth0
        y, v = th0, dth0
        for k in range(N):
            s = nodes[k]
            a1 = eq8(robot, swing, s, y, v)
            ddth[:, k] = a1
            y2, v2 = y + 0.5 * h * v, v + 0.5 * h * a1
            a2 = eq8(robot, swing, s + 0.5 * h, y2, v2)
            y3, v3 = y + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = eq8(robot, swing, s + 0.5 * h, y3, v3)
            y4, v4 = y + h * v3, v + h * a3
            a4 = eq8(robot, swing, s + h, y4, v4)
            y = y + h / 6.0 * (v + 2 * v2 + 2 * v3 + v4)
            v = v + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
            th[:, k + 1], dth[:, k + 1] = y, v
        ddth[:, N] = eq8(robot, swing, nodes[N], y, v)
        evaluations = (4 * N + 1) * B
    elif isinstance(integrator, Adaptive):
        calls = 0

        def fun(s: float, yv: np.ndarray) -> np.ndarray:
            nonlocal calls
            calls += 1
            y, v = yv[:B], yv[B:]
            return np.concatenate([v, eq8(robot, swing, s, y, v)])

        m = int(integrator.table_points) if table else 2
        nodes = np.linspace(s0, s1, max(m, 2))
        sol = solve_ivp(
            fun, (s0, s1), np.concatenate([th0, dth0]), method=integrator.method,
            t_eval=nodes, rtol=integrator.rtol, atol=integrator.atol,
        )
        if not sol.success:  # pragma: no cover - DOP853 on a smooth ODE
            raise RuntimeError(f"Eq. 8 integration failed: {sol.message}")
        th, dth = sol.y[:B], sol.y[B:]
        ddth = np.column_stack([eq8(robot, swing, s, th[:, k], dth[:, k])
                                for k, s in enumerate(nodes)])
        evaluations = (calls + len(nodes)) * B
    else:
        raise TypeError(f"unknown integrator {integrator!r}")

    if backward:
        nodes, th, dth, ddth = nodes[::-1], th[:, ::-1], dth[:, ::-1], ddth[:, ::-1]
    return PassivePath(
        s=np.asarray(nodes, dtype=float), theta=np.ascontiguousarray(th),
        dtheta=np.ascontiguousarray(dth), ddtheta=np.ascontiguousarray(ddth),
        evaluations=int(evaluations),
    )
