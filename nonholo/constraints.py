"""Constraints on a plan, as objects composed into the search (Sec. 3.1, Sec. 5).

Along a swing scaled by κ (s = κ t), every joint's velocity is κ times its s-derivative and its
acceleration κ² times the second s-derivative (Eq. 7). So a limit is an upper bound on κ, and
the swing's shape (its s-table, the nodes of the Eq. 8 integration at κ = 1) does not depend
on κ. Each constraint answers, for a batch of B candidate postures:

- :meth:`Constraint.closed_kappa`: its bound in closed form from a swing's extent Δθ_a and
  profile (acceleration κ² |Δ| max|f''|, velocity κ |Δ| max|f'|, jerk κ³ |Δ| max|f'''|);
- :meth:`Constraint.swing_kappa`: its bound read off a swing's s-table (the passive joint's
  velocity; torques τ_a = κ² T(s) + G(s) by Eq. 1 with Eq. 7);
- :meth:`Constraint.free_rate_kappa` and :meth:`Constraint.free_kappa`: its bound on κ_A
  during the free rotation (the passive rate κ_A dθ_pA/ds alone, and the whole rotation);
- :meth:`Constraint.swing_ok`: whether a swing is admissible at all, whatever κ (positions);
- :meth:`Constraint.swing_clear`: the same for a swing's whole path in joint space
  (collisions, :mod:`nonholo.collision`);
- :meth:`Constraint.allows_wrap`: whether the passive joint may turn through 2π.

The search composes them in a :class:`ConstraintSet` (in the manner of toppra's constraint
list): a new constraint is one new class. Tables are read at a :class:`Resolution` the search
passes explicitly: coarse while ranking candidates, fine for the plan.

Units: SI (rad, rad/s, rad/s², rad/s³, N m; m and N for prismatic joints); inf means none.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .errors import InputError
from .integrate import SIDE, PassivePath, densify
from .model import UnderactuatedRobot
from .profiles import Profile
from .swing import Swing

#: Bounds taken from tables of nodes are tightened by this relative margin, so that the
#: limit also holds between nodes.
TABLE_MARGIN = 1e-4


class Resolution(Enum):
    """How densely a constraint reads a swing's table and the free rotation.

    COARSE ranks candidates: every 4th node of a table longer than 64 nodes, 8 points of the
    free rotation. FINE decides a plan: every node and the midpoints between them (quintic
    Hermite, :func:`~nonholo.integrate.densify`), 32 points of the free rotation.
    """

    COARSE = "coarse"
    FINE = "fine"

    @property
    def free_points(self) -> int:
        """Points of the free rotation at which its torques are checked."""
        return 8 if self is Resolution.COARSE else 32

    def table(self, path: PassivePath) -> PassivePath:
        """The s-table as read at this resolution."""
        if self is Resolution.FINE:
            return densify(path)
        if path.s.size <= 64:
            return path
        nodes = np.unique(np.append(np.arange(path.s.size)[::4], path.s.size - 1))
        left = None if path.ddtheta_left is None else path.ddtheta_left[:, nodes]
        return PassivePath(s=path.s[nodes], theta=path.theta[:, nodes],
                           dtheta=path.dtheta[:, nodes], ddtheta=path.ddtheta[:, nodes],
                           evaluations=0, ddtheta_left=left)


@dataclass(frozen=True)
class FreeRotation:
    """The free rotations of a batch of B candidates (Sec. 3.2): the active joints hold
    ``mid`` (B, n-1) rad while the passive joint turns from ``theta_pA`` towards ``theta_pB``
    (B,) rad at κ_A ``rate_pA`` (B,; dθ_pA/ds, rad); ``wrap``: it may pass through 2π, and
    then takes a turn more where the shorter way would last less than ``min_free`` (s)."""

    mid: np.ndarray
    theta_pA: np.ndarray
    rate_pA: np.ndarray
    theta_pB: np.ndarray
    wrap: bool
    min_free: float = 0.0


def _inf(B: int) -> np.ndarray:
    return np.full(B, np.inf)


class Constraint:
    """A constraint of a plan. Every method answers "no bound" here; a constraint overrides
    the ones it has. Arrays are batched over B candidates; bounds are on κ (1/s).

    Attributes:
        name: A short name for reports and refusals.
    """

    name: str = "constraint"

    def reads_table(self, robot: UnderactuatedRobot) -> bool:
        """Does it read the swings' s-tables (:meth:`swing_kappa`, :meth:`swing_ok` on the
        passive joint)? The search then keeps them; the default says no."""
        return False

    def closed_kappa(self, robot: UnderactuatedRobot, delta: np.ndarray, profile: Profile
                     ) -> np.ndarray:
        """Largest κ of swings of extent ``delta`` (B, n-1) with ``profile``, in closed form."""
        return _inf(np.atleast_2d(delta).shape[0])

    def swing_kappa(self, robot: UnderactuatedRobot, swing: Swing, path: PassivePath,
                    which: str) -> np.ndarray:
        """Largest κ of each swing of a batch from its s-table ``path`` (already at the
        search's resolution); ``which`` is ``"a"`` (Swing A) or ``"b"`` (Swing B). A bound
        read off the nodes holds between them too when tightened by :data:`TABLE_MARGIN`
        (the built-in limits are)."""
        return _inf(path.theta.shape[0])

    def free_rate_kappa(self, robot: UnderactuatedRobot, rate_pA: np.ndarray) -> np.ndarray:
        """Largest κ_A allowed by the free rotation's passive rate κ_A dθ_pA/ds alone."""
        return _inf(np.size(rate_pA))

    def free_kappa(self, robot: UnderactuatedRobot, rotation: FreeRotation,
                   resolution: Resolution) -> np.ndarray:
        """Largest κ_A allowed along the whole free rotation (beyond :meth:`free_rate_kappa`)."""
        return _inf(rotation.mid.shape[0])

    def swing_ok(self, robot: UnderactuatedRobot, mid: np.ndarray, path: PassivePath,
                 which: str) -> np.ndarray:
        """Whether each swing to or from ``mid`` (B, n-1) is admissible, whatever κ (B,)."""
        return np.ones(mid.shape[0], dtype=bool)

    def swing_clear(self, robot: UnderactuatedRobot, swing: Swing, path: PassivePath,
                    which: str, resolution: Resolution) -> np.ndarray:
        """Whether each swing of a batch (its active path and the passive joint's s-table, at
        full density) is admissible, whatever κ (B,): for constraints on the whole path in
        joint space, such as collisions, checked at ``resolution``."""
        return np.ones(path.theta.shape[0], dtype=bool)

    def allows_wrap(self, robot: UnderactuatedRobot) -> bool:
        """May the passive joint turn through 2π during the free rotation?"""
        return True

    def check_point(self, robot: UnderactuatedRobot, theta: np.ndarray, what: str) -> None:
        """Refuse (:class:`~nonholo.errors.InputError`) a start or goal that violates it."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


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


class JointLimit(Constraint):
    """A limit given per joint as an array ``limit`` (inf where a joint has none)."""

    def __init__(self, limit: np.ndarray) -> None:
        self.limit = np.asarray(limit, dtype=float)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.limit.tolist()})"


class AccelerationLimit(JointLimit):
    """Peak |θ̈_a| of each active joint, rad/s² (Sec. 5): κ² |Δθ_a| max|f''| <= a."""

    name = "acceleration"

    def closed_kappa(self, robot: UnderactuatedRobot, delta: np.ndarray, profile: Profile
                     ) -> np.ndarray:
        d = np.abs(np.atleast_2d(delta))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.min(np.sqrt(self.limit / (d * profile.peak_ddf)), axis=-1)



class JerkLimit(JointLimit):
    """Peak jerk of each active joint, rad/s³: κ³ |Δθ_a| max|f'''| <= j; no κ for a profile
    of unbounded jerk (bang-bang)."""

    name = "jerk"

    def closed_kappa(self, robot: UnderactuatedRobot, delta: np.ndarray, profile: Profile
                     ) -> np.ndarray:
        d = np.abs(np.atleast_2d(delta))
        if not np.isfinite(self.limit).any():
            return _inf(d.shape[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            kj = np.cbrt(self.limit / (d * profile.peak_dddf))
            return np.min(np.where(d > 0, np.nan_to_num(kj, nan=0.0), np.inf), axis=-1)



class VelocityLimit(JointLimit):
    """Peak |θ̇| of every joint, rad/s, the passive one included: κ |Δθ_a| max|f'| <= v_a in
    closed form; κ max_s |dθ_p/ds| <= v_p from the swings' tables; κ_A |dθ_pA/ds| <= v_p
    during the free rotation."""

    name = "velocity"

    def _passive(self, robot: UnderactuatedRobot) -> float:
        return float(self.limit[robot.p])

    def reads_table(self, robot: UnderactuatedRobot) -> bool:
        return bool(np.isfinite(self._passive(robot)))

    def closed_kappa(self, robot: UnderactuatedRobot, delta: np.ndarray, profile: Profile
                     ) -> np.ndarray:
        d = np.abs(np.atleast_2d(delta))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.min(self.limit[robot.a] / (d * profile.peak_df), axis=-1)

    def swing_kappa(self, robot: UnderactuatedRobot, swing: Swing, path: PassivePath,
                    which: str) -> np.ndarray:
        vp = self._passive(robot)
        if not np.isfinite(vp):
            return _inf(path.theta.shape[0])
        with np.errstate(divide="ignore"):
            return (1 - TABLE_MARGIN) * vp / np.abs(path.dtheta).max(axis=1)

    def free_rate_kappa(self, robot: UnderactuatedRobot, rate_pA: np.ndarray) -> np.ndarray:
        vp = self._passive(robot)
        if not np.isfinite(vp):
            return _inf(np.size(rate_pA))
        with np.errstate(divide="ignore"):
            return vp / np.abs(rate_pA)



def _torque_bound(tau_max: np.ndarray, T: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Largest κ² with |κ² T + G| <= tau_max elementwise (closed form), min over the last two
    axes (nodes, joints). T, G: (B, m, na); returns (B,); −1 where gravity alone exceeds it."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(T > 0, (tau_max - G) / T, np.inf)
        down = np.where(T < 0, (tau_max + G) / (-T), np.inf)
    k2 = np.minimum(up, down)
    k2 = np.where(np.abs(G) > tau_max, -1.0, k2)  # gravity alone exceeds the limit
    return k2.reshape(k2.shape[0], -1).min(axis=1)


def _gravity(robot: UnderactuatedRobot, th: np.ndarray) -> np.ndarray:
    """Gravity torques on the active joints at a batch of angles, (N, n-1)."""
    if not robot.gravity:
        return np.zeros((th.shape[0], robot.a.size))
    z = np.zeros_like(th)
    return robot.rnea(th, z, z)[:, robot.a]


class TorqueLimit(JointLimit):
    """Peak |τ| of each active joint, N m. By Eq. 1 with Eq. 7, τ_a(s) = κ² T(s) + G(s) along
    a swing (T the gravity-free inverse dynamics on the s-derivatives, G gravity), so
    |κ² T_i + G_i| <= τ_i is a closed-form bound on κ² at each node; during the free rotation
    the active joints hold θ_am against the passive joint's centripetal reaction."""

    name = "torque"

    def reads_table(self, robot: UnderactuatedRobot) -> bool:
        return bool(np.isfinite(self.limit).any())

    def swing_kappa(self, robot: UnderactuatedRobot, swing: Swing, path: PassivePath,
                    which: str) -> np.ndarray:
        if not self.reads_table(robot):
            return _inf(path.theta.shape[0])
        s_n, th_p, dth_p, ddth_p = path.s, path.theta, path.dtheta, path.ddtheta
        prof = swing.profile
        f, df, ddf = prof.f(s_n), prof.df(s_n), prof.ddf(s_n)
        if path.ddtheta_left is not None:  # kinks: the torque on either side of each node
            s_l = np.maximum(s_n - SIDE, 0.0)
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
        k2 = _torque_bound(self.limit, T, G) * (1 - TABLE_MARGIN)
        return np.sqrt(np.maximum(k2, 0.0))

    def free_kappa(self, robot: UnderactuatedRobot, rotation: FreeRotation,
                   resolution: Resolution) -> np.ndarray:
        B = rotation.mid.shape[0]
        if not self.reads_table(robot):
            return _inf(B)
        K = resolution.free_points
        th, dth = _free_angles(robot, rotation, K)
        T = robot.rnea(th, dth, np.zeros_like(th), gravity=False)[:, robot.a]
        G = _gravity(robot, th)
        k2 = _torque_bound(self.limit, T.reshape(B, K, -1), G.reshape(B, K, -1)) * (
            1 - TABLE_MARGIN)
        return np.sqrt(np.maximum(k2, 0.0))



def _free_angles(robot: UnderactuatedRobot, rot: FreeRotation, points: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles and rates (B·points, n) along each free rotation, at κ_A = 1."""
    B, na = rot.mid.shape
    sign = np.sign(rot.rate_pA)
    gap = sign * (rot.theta_pB - rot.theta_pA)
    if rot.wrap:
        gap = np.mod(gap, 2 * np.pi)
    gap = np.maximum(gap, 0.0)
    u = np.linspace(0.0, 1.0, points)
    phi = rot.theta_pA[:, None] + sign[:, None] * gap[:, None] * u[None, :]  # (B, K)
    th = robot.join(np.broadcast_to(rot.mid[:, None, :], (B, points, na)), phi)
    dth = robot.join(np.zeros((B, points, na)), np.broadcast_to(rot.rate_pA[:, None],
                                                                (B, points)))
    return th.reshape(B * points, -1), dth.reshape(B * points, -1)


class PositionLimit(Constraint):
    """Joint position limits, rad (m). They do not depend on κ: the active joints move along
    straight lines, so they stay inside the box of their end points; the passive joint's
    tables must stay inside its limits, and a passive joint with limits may not wrap through
    2π during the free rotation."""

    name = "position"

    def __init__(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)

    @classmethod
    def from_robot(cls, robot: UnderactuatedRobot) -> PositionLimit:
        return cls(robot.lower.copy(), robot.upper.copy())

    def _passive_bounded(self, robot: UnderactuatedRobot) -> bool:
        p = robot.p
        return bool(np.isfinite(self.lower[p]) or np.isfinite(self.upper[p]))

    def reads_table(self, robot: UnderactuatedRobot) -> bool:
        return self._passive_bounded(robot)

    def swing_ok(self, robot: UnderactuatedRobot, mid: np.ndarray, path: PassivePath,
                 which: str) -> np.ndarray:
        a = robot.a
        ok = np.all((mid >= self.lower[a]) & (mid <= self.upper[a]), axis=1)
        if self._passive_bounded(robot):
            lo, hi = self.lower[robot.p], self.upper[robot.p]
            ok &= (path.theta.min(axis=1) >= lo) & (path.theta.max(axis=1) <= hi)
        return ok

    def allows_wrap(self, robot: UnderactuatedRobot) -> bool:
        return not self._passive_bounded(robot)

    def check_point(self, robot: UnderactuatedRobot, theta: np.ndarray, what: str) -> None:
        bad = (theta < self.lower) | (theta > self.upper)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(
                f"{what}: joint '{robot.joint_names[i]}' at {theta[i]:g} is outside its "
                f"limits [{self.lower[i]:g}, {self.upper[i]:g}]"
            )

    def __repr__(self) -> str:
        return f"PositionLimit({self.lower.tolist()}, {self.upper.tolist()})"


@dataclass(frozen=True)
class ConstraintSet:
    """The constraints of a plan, composed: each bound is the least of its members', each
    admission needs all of them. ``robot`` is the arm they apply to."""

    robot: UnderactuatedRobot
    items: tuple[Constraint, ...]

    def __post_init__(self) -> None:
        for c in self.items:
            if not isinstance(c, Constraint):
                raise InputError(f"constraints must be nonholo.constraints.Constraint objects, "
                                 f"got {c!r}")

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(self.items)

    def of(self, kind: type) -> Constraint | None:
        """The first member of a class, or None."""
        return next((c for c in self.items if isinstance(c, kind)), None)

    @property
    def reads_table(self) -> bool:
        """Some member reads the swings' s-tables (a bounded passive joint's positions too)."""
        return any(c.reads_table(self.robot) for c in self.items)

    @property
    def wraps(self) -> bool:
        """The passive joint may turn through 2π (no position limits: the paper's case)."""
        return all(c.allows_wrap(self.robot) for c in self.items)

    def check_point(self, theta: np.ndarray, what: str) -> None:
        for c in self.items:
            c.check_point(self.robot, theta, what)

    def tightened(self, fraction: float, robot: UnderactuatedRobot | None = None
                  ) -> ConstraintSet:
        """The same constraints (on ``robot``, default this set's) with every per-joint limit
        (acceleration, velocity, jerk, torque) lowered by ``fraction`` (0 <= fraction < 1);
        position limits and constraints of your own as they are. A closed loop plans with
        the margin, so that what it measures may need a little more without passing a
        limit."""
        if not 0.0 <= fraction < 1.0:
            raise InputError(f"a limit margin must be in [0, 1), got {fraction!r}")
        items = tuple(type(c)(c.limit * (1.0 - fraction)) if type(c) in (
            AccelerationLimit, VelocityLimit, JerkLimit, TorqueLimit) else c for c in self.items)
        return ConstraintSet(robot if robot is not None else self.robot, items)

    def closed_kappa(self, delta: np.ndarray, profile: Profile) -> np.ndarray:
        """The closed-form bound of swings of extent ``delta`` (B, n-1) with ``profile``."""
        d = np.atleast_2d(delta)
        k = _inf(d.shape[0])
        for c in self.items:
            k = np.minimum(k, c.closed_kappa(self.robot, d, profile))
        return k

    def swing_kappa(self, swing: Swing, path: PassivePath, which: str,
                    resolution: Resolution) -> np.ndarray:
        """Largest κ of each swing of a batch: the closed-form bounds and those read off its
        s-table at ``resolution``. inf for a swing that does not move; 0 where none works."""
        k = self.closed_kappa(swing.delta, swing.profile)
        table = [c for c in self.items if c.reads_table(self.robot)]
        if not table:
            return k
        path = resolution.table(path)
        for c in table:
            k = np.minimum(k, c.swing_kappa(self.robot, swing, path, which))
        return k

    def free_rate_kappa(self, rate_pA: np.ndarray) -> np.ndarray:
        k = _inf(np.size(rate_pA))
        for c in self.items:
            k = np.minimum(k, c.free_rate_kappa(self.robot, rate_pA))
        return k

    def free_kappa(self, rotation: FreeRotation, resolution: Resolution) -> np.ndarray:
        """Largest κ_A the free rotation allows: its passive rate and along the rotation."""
        k = self.free_rate_kappa(rotation.rate_pA)
        for c in self.items:
            k = np.minimum(k, c.free_kappa(self.robot, rotation, resolution))
        return k

    def swing_ok(self, mid: np.ndarray, path: PassivePath, which: str,
                 swing: Swing | None = None, resolution: Resolution = Resolution.FINE
                 ) -> np.ndarray:
        """Admission of each swing to (``"a"``) or from (``"b"``) ``mid``; with ``swing``,
        its whole path too (:meth:`Constraint.swing_clear`, only where the other tests pass)."""
        ok = np.ones(mid.shape[0], dtype=bool)
        for c in self.items:
            ok &= c.swing_ok(self.robot, mid, path, which)
        if swing is not None:
            for c in self.items:
                if type(c).swing_clear is Constraint.swing_clear or not ok.any():
                    continue
                idx = np.flatnonzero(ok)
                shape = (ok.size, self.robot.a.size)
                sub = Swing(np.broadcast_to(swing.start, shape)[idx],
                            np.broadcast_to(swing.end, shape)[idx], swing.profile)
                ok[idx] &= c.swing_clear(self.robot, sub, path.rows(idx), which, resolution)
        return ok

    # Reports: the limits of the usual members as arrays (inf where a member is absent), the
    # least of all members of a class (a set may hold two velocity limits).
    def _array(self, kind: type, attr: str, size: int, least: bool = True) -> np.ndarray:
        out = np.full(size, np.inf if least else -np.inf)
        r = self.robot
        for c in self.items:
            if not isinstance(c, kind):
                continue
            v = np.asarray(getattr(c, attr), dtype=float)
            full = np.full(size, np.inf if least else -np.inf)
            if v.size == size or v.size == 1:
                full[:] = v
            elif size == r.n and v.size == r.a.size:  # a per-active-joint limit
                full[r.a] = v
            else:  # pragma: no cover - the constraint classes check their sizes
                raise InputError(f"{c!r} has {v.size} values for {size} joints")
            out = np.minimum(out, full) if least else np.maximum(out, full)
        return out

    @property
    def acceleration(self) -> np.ndarray:
        """(n-1,) peak |θ̈_a|, rad/s²."""
        return self._array(AccelerationLimit, "limit", self.robot.a.size)

    @property
    def velocity(self) -> np.ndarray:
        """(n,) peak |θ̇|, rad/s, the passive joint included."""
        return self._array(VelocityLimit, "limit", self.robot.n)

    @property
    def torque(self) -> np.ndarray:
        """(n-1,) peak |τ_a|, N m."""
        return self._array(TorqueLimit, "limit", self.robot.a.size)

    @property
    def jerk(self) -> np.ndarray:
        """(n-1,) peak jerk of the active joints, rad/s³."""
        return self._array(JerkLimit, "limit", self.robot.a.size)

    @property
    def lower(self) -> np.ndarray:
        """(n,) lower position limits, rad (−inf where none)."""
        return self._array(PositionLimit, "lower", self.robot.n, least=False)

    @property
    def upper(self) -> np.ndarray:
        """(n,) upper position limits, rad (inf where none)."""
        return self._array(PositionLimit, "upper", self.robot.n)


def make_constraints(
    robot: UnderactuatedRobot,
    max_acc: object,
    *,
    torque_limits: object | None = "urdf",
    velocity_limits: object | None = "urdf",
    jerk_limits: object | None = None,
    extra: Iterable[Constraint] | Sequence[Constraint] = (),
) -> ConstraintSet:
    """The constraints of a plan: the usual limits, then ``extra`` constraint objects.

    Args:
        max_acc: Active acceleration limit(s), rad/s²: a scalar or one per active joint.
        torque_limits: ``"urdf"`` (the URDF efforts; joints without one are not limited),
            None (no torque limit), or a scalar / one value per active joint (N m).
        velocity_limits: ``"urdf"`` (the URDF velocities), None, or one value per joint.
        jerk_limits: None (none; URDFs carry none), or a scalar / one per active joint
            (rad/s³).
        extra: More :class:`Constraint` objects (a user's own, collision, ...).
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
    items: list[Constraint] = [AccelerationLimit(acc), VelocityLimit(velocity), JerkLimit(jerk),
                               TorqueLimit(torque), PositionLimit.from_robot(robot)]
    return ConstraintSet(robot, tuple(items) + tuple(extra))
