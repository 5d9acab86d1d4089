"""Joint limits as bounds on the time-scaling factor κ of a swing (Sec. 3.1, Sec. 5).

Along a swing scaled by κ (s = κ t), every joint's velocity is κ times its s-derivative and its
acceleration κ² times the second s-derivative (Eq. 7). Hence each limit is a closed-form upper
bound on κ, computed from the swing's s-table (the nodes of the Eq. 8 integration):

- acceleration of the active joints: κ² |Δθ_a,i| max|f''| <= a_i;
- velocity: κ max_s |dθ_i/ds| <= v_i, for the active joints (κ |Δθ_a,i| max|f'|) and the
  passive joint (from its table);
- torque: by Eq. 1 with Eq. 7, τ_a(s) = κ² T(s) + G(s), where T is the gravity-free inverse
  dynamics on the s-derivatives (M θ'' + b(θ, θ')) and G the gravity torque. Then
  |κ² T_i + G_i| <= τ_i at a node means κ² <= (τ_i − G_i)/T_i where T_i > 0, and
  κ² <= (τ_i + G_i)/(−T_i) where T_i < 0; no κ works where |G_i| > τ_i.

Position limits do not depend on κ: the active joints move along straight lines, so they stay
inside the box of their end points; the passive joint is checked on its table, and a passive
joint with limits may not wrap through them during the free rotation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .integrate import _SIDE, PassivePath, densify
from .model import UnderactuatedRobot
from .profiles import Profile
from .swing import Swing

#: Bounds taken from tables of nodes are tightened by this relative margin, so that the
#: limit also holds between nodes.
TABLE_MARGIN = 1e-4
#: Points of the free rotation at which torques are checked.
FREE_POINTS = 32


@dataclass(frozen=True)
class Limits:
    """Limits a plan must respect (model order, SI units; inf means none).

    Attributes:
        acceleration: (n-1,) peak |θ̈| of the active joints, rad/s² (or m/s²).
        velocity: (n,) peak |θ̇| of every joint, rad/s (or m/s).
        torque: (n-1,) peak |τ| of the active joints, N m (or N); all inf to skip the check.
        lower, upper: (n,) position limits, rad (or m).
        jerk: (n-1,) peak jerk of the active joints, rad/s³ (or m/s³); None or inf for none.
    """

    acceleration: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    jerk: np.ndarray | None = None

    @property
    def passive_bounded(self) -> bool:  # pragma: no cover - trivial
        return bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())


def _vector(value: object, size: int, what: str, names: list[str], finite: bool = False,
            per: str = "active joint") -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{what} must be numbers, got {value!r}") from exc
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.size != size:
        raise InputError(
            f"give one {what} or one per {per} ({size}: {', '.join(names)}), got {arr.size}"
        )
    if np.any(np.isnan(arr)) or np.any(arr <= 0) or (finite and not np.all(np.isfinite(arr))):
        raise InputError(
            f"{what}s must be positive{' and finite' if finite else ''}, got {arr.tolist()}"
        )
    return arr


def make_limits(
    robot: UnderactuatedRobot,
    max_acc: object,
    *,
    torque_limits: object | None = "urdf",
    velocity_limits: object | None = "urdf",
    jerk_limits: object | None = None,
) -> Limits:
    """Collect the limits of a plan.

    Args:
        max_acc: Active acceleration limit(s), rad/s²: a scalar or one per active joint.
        torque_limits: ``"urdf"`` (the URDF efforts; joints without one are not limited),
            None (no torque limit), or a scalar / one value per active joint (N m).
        velocity_limits: ``"urdf"`` (the URDF velocities), None, or one value per joint.
        jerk_limits: None (none; URDFs carry none), or a scalar / one per active joint
            (rad/s³).
    """
    na, names = robot.a.size, robot.active_names
    acc = _vector(max_acc, na, "acceleration limit", names, finite=True)
    if isinstance(torque_limits, str) and torque_limits == "urdf":
        torque = robot.effort_limit[robot.a].copy()
    elif torque_limits is None:
        torque = np.full(na, np.inf)
    else:
        torque = _vector(torque_limits, na, "torque limit", names)
    if isinstance(velocity_limits, str) and velocity_limits == "urdf":
        velocity = robot.velocity_limit.copy()
    elif velocity_limits is None:
        velocity = np.full(robot.n, np.inf)
    else:
        velocity = _vector(velocity_limits, robot.n, "velocity limit", robot.joint_names,
                           per="joint, the passive one included")
    jerk = (np.full(na, np.inf) if jerk_limits is None
            else _vector(jerk_limits, na, "jerk limit", names))
    return Limits(acceleration=acc, velocity=velocity, torque=torque,
                  lower=robot.lower.copy(), upper=robot.upper.copy(), jerk=jerk)


def closed_kappa_max(robot: UnderactuatedRobot, limits: Limits, delta: np.ndarray,
                     profile: Profile) -> np.ndarray:
    """Largest κ of swings of extent ``delta`` (B, n-1) allowed in closed form (Sec. 5) by the
    active acceleration (κ² |Δ| peak_ddf), velocity (κ |Δ| peak_df) and jerk
    (κ³ |Δ| peak_dddf) limits. (B,); inf for a swing that does not move; 0 for a profile of
    unbounded jerk (bang-bang) under a jerk limit."""
    d = np.abs(np.atleast_2d(delta))
    jerk = limits.jerk if limits.jerk is not None else np.full(d.shape[1], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.sqrt(limits.acceleration / (d * profile.peak_ddf))
        k = np.minimum(k, limits.velocity[robot.a] / (d * profile.peak_df))
        if np.isfinite(jerk).any():
            kj = np.cbrt(jerk / (d * profile.peak_dddf))
            k = np.minimum(k, np.where(d > 0, np.nan_to_num(kj, nan=0.0), np.inf))
    return np.min(k, axis=-1)


def check_within(robot: UnderactuatedRobot, limits: Limits, theta: np.ndarray, what: str
                 ) -> None:
    """Refuse a start or goal outside the position limits."""
    bad = (theta < limits.lower) | (theta > limits.upper)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{what}: joint '{robot.joint_names[i]}' at {theta[i]:g} is outside its limits "
            f"[{limits.lower[i]:g}, {limits.upper[i]:g}]"
        )


def _torque_bound(tau_max: np.ndarray, T: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Largest κ² with |κ² T + G| <= tau_max elementwise (closed form), min over the last two
    axes (nodes, joints). T, G: (B, m, na); returns (B,)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(T > 0, (tau_max - G) / T, np.inf)
        down = np.where(T < 0, (tau_max + G) / (-T), np.inf)
    k2 = np.minimum(up, down)
    k2 = np.where(np.abs(G) > tau_max, -1.0, k2)  # gravity alone exceeds the limit
    return k2.reshape(k2.shape[0], -1).min(axis=1)


def swing_kappa_max(robot: UnderactuatedRobot, limits: Limits, swing: Swing,
                    path: PassivePath) -> np.ndarray:
    """Largest κ of each swing of a batch allowed by acceleration, velocity and torque limits.

    inf for a swing that does not move; 0 where no κ satisfies the torque limit.
    """
    k = closed_kappa_max(robot, limits, swing.delta, swing.profile)
    vp = limits.velocity[robot.p]
    if np.all(np.isinf(limits.torque)) and not np.isfinite(vp):
        return k
    # A large batch (> 64) is a search: every 4th node ranks it. Smaller batches (finalists,
    # the plan) are bounded on their nodes and the midpoints between them.
    if path.theta.shape[0] > 64 and path.s.size > 64:
        nodes = np.unique(np.append(np.arange(path.s.size)[::4], path.s.size - 1))
        left = None if path.ddtheta_left is None else path.ddtheta_left[:, nodes]
        path = PassivePath(s=path.s[nodes], theta=path.theta[:, nodes],
                           dtheta=path.dtheta[:, nodes], ddtheta=path.ddtheta[:, nodes],
                           evaluations=0, ddtheta_left=left)
    elif path.theta.shape[0] <= 64:
        path = densify(path)
    if np.isfinite(vp):
        with np.errstate(divide="ignore"):
            k = np.minimum(k, (1 - TABLE_MARGIN) * vp / np.abs(path.dtheta).max(axis=1))
    if np.all(np.isinf(limits.torque)):
        return k
    s_n, th_p, dth_p, ddth_p = path.s, path.theta, path.dtheta, path.ddtheta
    prof = swing.profile
    f, df, ddf = prof.f(s_n), prof.df(s_n), prof.ddf(s_n)
    if path.ddtheta_left is not None:  # kinks: the torque on either side of each node
        s_l = np.maximum(s_n - _SIDE, 0.0)
        s_n = np.concatenate([s_n, s_l])
        th_p, dth_p = np.concatenate([th_p, th_p], 1), np.concatenate([dth_p, dth_p], 1)
        ddth_p = np.concatenate([ddth_p, path.ddtheta_left], 1)
        f, df, ddf = (np.concatenate([f, prof.f(s_l)]), np.concatenate([df, prof.df(s_l)]),
                      np.concatenate([ddf, prof.ddf(s_l)]))
    B, m = th_p.shape
    th_a = swing.start[:, None, :] + swing.delta[:, None, :] * f[None, :, None]
    th = robot.join(th_a, th_p).reshape(B * m, -1)
    dth = robot.join(swing.delta[:, None, :] * df[None, :, None], dth_p).reshape(B * m, -1)
    ddth = robot.join(swing.delta[:, None, :] * ddf[None, :, None], ddth_p).reshape(B * m, -1)
    T = robot.rnea(th, dth, ddth, gravity=False)[:, robot.a].reshape(B, m, -1)
    G = _gravity(robot, th).reshape(B, m, -1)
    k2 = _torque_bound(limits.torque, T, G) * (1 - TABLE_MARGIN)
    return np.minimum(k, np.sqrt(np.maximum(k2, 0.0)))


def _gravity(robot: UnderactuatedRobot, th: np.ndarray) -> np.ndarray:
    """Gravity torques on the active joints at a batch of angles, (N, n-1)."""
    if not robot.gravity:
        return np.zeros((th.shape[0], robot.a.size))
    z = np.zeros_like(th)
    return robot.rnea(th, z, z)[:, robot.a]


def free_kappa_max(robot: UnderactuatedRobot, limits: Limits, mid: np.ndarray,
                   theta_pA: np.ndarray, rate_pA: np.ndarray, theta_pB: np.ndarray,
                   wrap: bool) -> np.ndarray:
    """Largest κ_A allowed during the free rotation by the passive velocity limit and the
    active torques holding θ_am while the passive joint turns at κ_A dθ_pA/ds from θ_pA to
    θ_pB (centripetal reaction). (B,)."""
    B = mid.shape[0]
    k = np.full(B, np.inf)
    vp = limits.velocity[robot.p]
    with np.errstate(divide="ignore"):
        if np.isfinite(vp):
            k = np.minimum(k, vp / np.abs(rate_pA))
    if np.all(np.isinf(limits.torque)):
        return k
    sign = np.sign(rate_pA)
    gap = sign * (theta_pB - theta_pA)
    if wrap:
        gap = np.mod(gap, 2 * np.pi)
    gap = np.maximum(gap, 0.0)
    K = FREE_POINTS if B <= 64 else FREE_POINTS // 4  # a large batch is a search: ranked
    u = np.linspace(0.0, 1.0, K)
    phi = theta_pA[:, None] + sign[:, None] * gap[:, None] * u[None, :]  # (B, K)
    th = robot.join(np.broadcast_to(mid[:, None, :], (B, K, mid.shape[1])), phi)
    dth = robot.join(np.zeros((B, K, mid.shape[1])), np.broadcast_to(rate_pA[:, None], (B, K)))
    th, dth = th.reshape(B * K, -1), dth.reshape(B * K, -1)
    T = robot.rnea(th, dth, np.zeros_like(th), gravity=False)[:, robot.a]
    G = _gravity(robot, th)
    k2 = _torque_bound(limits.torque, T.reshape(B, K, -1), G.reshape(B, K, -1)) * (
        1 - TABLE_MARGIN)
    return np.minimum(k, np.sqrt(np.maximum(k2, 0.0)))


def positions_ok(robot: UnderactuatedRobot, limits: Limits, mid: np.ndarray,
                 *paths: PassivePath) -> np.ndarray:
    """Position limits along swings to or from ``mid``: θ_am in the active box (straight
    lines then stay inside), the passive joint's tables inside its limits. (B,) bool."""
    ok = np.all((mid >= limits.lower[robot.a]) & (mid <= limits.upper[robot.a]), axis=1)
    lo, hi = limits.lower[robot.p], limits.upper[robot.p]
    if np.isfinite(lo) or np.isfinite(hi):
        for path in paths:
            ok &= (path.theta.min(axis=1) >= lo) & (path.theta.max(axis=1) <= hi)
    return ok
