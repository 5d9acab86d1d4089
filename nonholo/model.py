"""The manipulator model of Sec. 2: a Pinocchio model with one passive joint, Eq. 1–4.

The user speaks in joint angles θ: one number per joint, radians (metres for a prismatic active
joint), in the Pinocchio model's joint order. Pinocchio speaks in configurations q: a URDF
``continuous`` joint has nq = 2 (cos θ, sin θ) and nv = 1. :class:`UnderactuatedRobot` converts
between the two and evaluates, from Pinocchio alone, the blocks of Eq. 1–2

    M(θ) = [[M_aa, m_paᵀ], [m_pa, m_pp]],   b(θ, θ̇) = [b_a; b_p]

and the passive joint's acceleration by Eq. 4,

    θ̈_p = −m_pp⁻¹ (m_pa θ̈_a + b_p).

b is the Coriolis and centrifugal term of Eq. 3 (errata: Ṁθ̇ − ½[θ̇ᵀ ∂M/∂θ_i θ̇]_i), i.e.
Pinocchio's nonLinearEffects with gravity switched off. Gravity on the *active* joints is kept for
their torques (Eq. 1); gravity on the passive joint is refused (Sec. 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
import pinocchio as pin

from .errors import (
    GravityOnPassiveError,
    InputError,
    IntegrableConstraintError,
    NotRevoluteError,
    PassiveJointError,
    UnsupportedRobotError,
)

#: Samples used to decide integrability and gravity on the passive joint (seeded, deterministic).
ASSUMPTION_SAMPLES = 16
#: Relative tolerance below which a variation of M with θ_p, or a gravity torque, counts as zero.
CHECK_RTOL = 1e-9


@dataclass(frozen=True)
class Blocks:
    """The partition of Eq. 1–2 at one state (SI units: kg m², N m).

    Attributes:
        M_aa: (n-1, n-1) inertia of the active joints.
        m_pa: (n-1,) coupling row between passive and active joints.
        m_pp: Passive joint's own inertia (> 0).
        b_a: (n-1,) Coriolis and centrifugal torques on the active joints (no gravity).
        b_p: Coriolis and centrifugal torque on the passive joint.
    """

    M_aa: np.ndarray
    m_pa: np.ndarray
    m_pp: float
    b_a: np.ndarray
    b_p: float


def _joint_kind(joint: pin.JointModel) -> str:
    """'revolute', 'prismatic' or the Pinocchio short name for anything else."""
    name = joint.shortname()
    if name.startswith("JointModelR"):  # RX, RY, RZ, RUBX.., RevoluteUnaligned, ...Unbounded...
        return "revolute"
    if name.startswith("JointModelP") and not name.startswith("JointModelPlanar"):
        return "prismatic"
    return name


class UnderactuatedRobot:
    """A fixed-base serial manipulator with exactly one passive joint (Sec. 2).

    Args:
        model: A Pinocchio model whose joints all have one degree of freedom. It is copied.
        passive: Name of the passive joint (a Pinocchio joint name, i.e. the URDF joint name).
        gravity: Keep the model's gravity (True) or switch it off (False, e.g. a space robot).
        name: A label for messages and outputs.
        urdf_path: The URDF the model came from, for viewers.
        package_dirs: Folders in which ``package://`` mesh paths resolve, for viewers.
        locked: The joints already locked out of ``model`` (for reports only).
        srdf_path: The robot's SRDF (its disabled collision pairs), where it has one.

    Raises:
        UnsupportedRobotError: a joint with more (or fewer) than one degree of freedom.
        InputError: ``passive`` names no joint.
        NotRevoluteError, IntegrableConstraintError, GravityOnPassiveError: the passive joint is
            outside the method (Sec. 2).
    """

    def __init__(
        self,
        model: pin.Model,
        passive: str,
        *,
        gravity: bool = True,
        name: str | None = None,
        urdf_path: str | Path | None = None,
        package_dirs: tuple[str, ...] = (),
        locked: dict[str, float] | None = None,
        srdf_path: str | Path | None = None,
    ) -> None:
        self.name = name or model.name
        self.srdf_path = None if srdf_path is None else Path(srdf_path)
        #: Joints fixed by ``buildReducedModel`` (name -> value), for reports.
        self.locked = dict(locked or {})
        self.urdf_path = None if urdf_path is None else Path(urdf_path)
        self.package_dirs = tuple(package_dirs)
        self.model = pin.Model(model)
        if not gravity:
            self.model.gravity = pin.Motion.Zero()
        # Eq. 3 and Eq. 8 use the model without gravity: b is quadratic in θ̇.
        self.model0 = pin.Model(self.model)
        self.model0.gravity = pin.Motion.Zero()
        self.data = self.model.createData()
        self.data0 = self.model0.createData()
        #: Gravity acts on some joint: the model has gravity and the arm is not one whose every
        #: revolute axis is vertical and every prismatic axis horizontal (a horizontal planar
        #: arm, as in the paper), where g(θ) is zero in every configuration.
        self.gravity = (gravity and bool(np.any(self.model.gravity.linear != 0.0))
                        and not self._gravity_free_structure())

        joints = [self.model.joints[i] for i in range(1, self.model.njoints)]
        self.joint_names: list[str] = [self.model.names[i] for i in range(1, self.model.njoints)]
        if not joints:
            raise UnsupportedRobotError(f"robot '{self.name}' has no joints")
        for jname, joint in zip(self.joint_names, joints):
            if joint.nv != 1:
                raise UnsupportedRobotError(
                    f"joint '{jname}' of robot '{self.name}' has {joint.nv} degrees of freedom "
                    f"({joint.shortname()}); the method needs 1-DoF joints only "
                    "(lock or remove the others)"
                )
        self.n = self.model.nv
        self.kinds = [_joint_kind(j) for j in joints]
        for jname, kind in zip(self.joint_names, self.kinds):
            if kind not in ("revolute", "prismatic"):
                raise UnsupportedRobotError(
                    f"joint '{jname}' of robot '{self.name}' is a {kind}; "
                    "only revolute, continuous and prismatic joints are supported"
                )
        # q-layout: plain joints map θ_i -> q[iq]; continuous joints map θ_i -> (cos, sin).
        iq = np.array([j.idx_q for j in joints])
        nq = np.array([j.nq for j in joints])
        self._plain = np.flatnonzero(nq == 1)
        self._plain_q = iq[self._plain]
        self._circ = np.flatnonzero(nq == 2)
        self._circ_q = iq[self._circ]
        self.continuous = nq == 2
        self._lower = np.tril_indices(self.n, -1)  # M's lower triangle, from the upper

        if passive not in self.joint_names:
            raise InputError(
                f"robot '{self.name}' has no joint '{passive}'; its joints are: "
                + ", ".join(self.joint_names)
            )
        self.passive_name = passive
        self.p = self.joint_names.index(passive)
        self.a = np.array([i for i in range(self.n) if i != self.p], dtype=int)
        self.active_names = [self.joint_names[i] for i in self.a]
        if self.kinds[self.p] != "revolute":
            raise NotRevoluteError(
                f"passive joint '{passive}' is {self.kinds[self.p]}; the method needs a revolute "
                "passive joint (Sec. 2): choose a revolute or continuous joint"
            )
        lower = self.model.lowerPositionLimit[self._v_to_q()]
        upper = self.model.upperPositionLimit[self._v_to_q()]
        # Continuous joints have no limits; exporters write lower = upper (often 0) for none.
        unbounded = self.continuous | ~(lower < upper)
        lower = np.where(unbounded, -np.inf, lower)
        upper = np.where(unbounded, np.inf, upper)
        #: Position limits per joint (θ units); ±inf where the URDF gives none (or lower >= upper).
        self.lower = lower
        self.upper = upper
        vel = np.asarray(self.model.velocityLimit, dtype=float).copy()
        eff = np.asarray(self.model.effortLimit, dtype=float).copy()
        #: Velocity limits per joint (rad/s or m/s); inf where the URDF gives none (or 0).
        self.velocity_limit = np.where(vel > 0, vel, np.inf)
        #: Torque limits per joint (N m or N) from the URDF effort; inf where none (or 0).
        self.effort_limit = np.where(eff > 0, eff, np.inf)
        self._pools: dict[int, pin.ModelPool] = {}
        self._check_method_applies()

    def _gravity_free_structure(self) -> bool:
        """True when g(θ) ≡ 0 by the arm's structure: every revolute axis parallel to gravity
        and every prismatic axis perpendicular to it (at the neutral configuration, hence at
        all: rotations about vertical axes keep vertical axes vertical and horizontal ones
        horizontal, and translations keep every axis)."""
        g = np.asarray(self.model.gravity.linear, dtype=float)
        g = g / np.linalg.norm(g)
        q0 = pin.neutral(self.model0)
        J = pin.computeJointJacobians(self.model0, self.data0, q0)  # (6, nv), world frame
        for i in range(self.model0.nv):
            lin, ang = J[:3, i], J[3:, i]
            if np.linalg.norm(ang) > 1e-12:  # revolute: the axis is the angular part
                if np.linalg.norm(np.cross(ang / np.linalg.norm(ang), g)) > 1e-12:
                    return False
            elif abs(float(np.dot(lin, g))) > 1e-12 * max(1.0, np.linalg.norm(lin)):
                return False
        return True

    # ---------------------------------------------------------------- conversions

    def _v_to_q(self) -> np.ndarray:
        return np.array([self.model.joints[i].idx_q for i in range(1, self.model.njoints)])

    def configuration(self, theta: np.ndarray) -> np.ndarray:
        """Joint angles θ, shape (n,) or (B, n), to Pinocchio configurations q, (nq,) or (nq, B)."""
        theta = np.asarray(theta, dtype=float)
        batch = theta.ndim == 2
        th = theta.T if batch else theta
        q = np.empty((self.model.nq,) + th.shape[1:], order="F")
        q[self._plain_q] = th[self._plain]
        q[self._circ_q] = np.cos(th[self._circ])
        q[self._circ_q + 1] = np.sin(th[self._circ])
        return q

    def angles(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configurations q, (nq,) or (nq, B), to joint angles, (n,) or (B, n).

        A continuous joint's angle comes back in (−π, π].
        """
        q = np.asarray(q, dtype=float)
        th = np.empty((self.n,) + q.shape[1:])
        th[self._plain] = q[self._plain_q]
        th[self._circ] = np.arctan2(q[self._circ_q + 1], q[self._circ_q])
        return th.T if q.ndim == 2 else th

    def join(self, theta_a: np.ndarray, theta_p: np.ndarray) -> np.ndarray:
        """Stack active values (..., n-1) and passive values (...) into joint order (..., n)."""
        theta_a = np.asarray(theta_a, dtype=float)
        theta_p = np.asarray(theta_p, dtype=float)
        shape = np.broadcast_shapes(theta_a.shape[:-1], theta_p.shape)
        out = np.empty(shape + (self.n,))
        out[..., self.a] = theta_a
        out[..., self.p] = theta_p
        return out

    def check_angles(self, theta: object, what: str) -> np.ndarray:
        """Validate a user's angle vector: n finite numbers. Returns it as a float array."""
        try:
            arr = np.asarray(theta, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{what}: expected {self.n} numbers, got {theta!r}") from exc
        if arr.shape != (self.n,):
            got = f"{arr.size}" if arr.ndim == 1 else f"an array of shape {arr.shape}"
            raise InputError(
                f"{what}: expected {self.n} angles (one per joint: {', '.join(self.joint_names)}), "
                f"got {got}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{what}: angles must be finite numbers, got {arr.tolist()}")
        return arr

    # ---------------------------------------------------------------- dynamics (Eq. 1–4)

    def mass_matrix(self, theta: np.ndarray) -> np.ndarray:
        """M(θ) of Eq. 1–2, (n, n), kg m² (kg for prismatic rows), by Pinocchio's CRBA."""
        M = pin.crba(self.model0, self.data0, self.configuration(theta)).copy()
        M[self._lower] = M.T[self._lower]  # CRBA fills the upper triangle
        return M

    def coriolis(self, theta: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
        """b(θ, θ̇) of Eq. 3 (Coriolis and centrifugal, no gravity), (n,), N m."""
        return pin.nonLinearEffects(
            self.model0, self.data0, self.configuration(theta), np.asarray(dtheta, float)
        ).copy()

    def gravity_torque(self, theta: np.ndarray) -> np.ndarray:
        """Generalized gravity g(θ) of the model as loaded (zero if gravity is off), (n,), N m."""
        return pin.computeGeneralizedGravity(
            self.model, self.data, self.configuration(theta)
        ).copy()

    def partition(self, theta: np.ndarray, dtheta: np.ndarray) -> Blocks:
        """The blocks of Eq. 1–2 at (θ, θ̇)."""
        M = self.mass_matrix(theta)
        b = self.coriolis(theta, dtheta)
        a, p = self.a, self.p
        return Blocks(
            M_aa=M[np.ix_(a, a)], m_pa=M[p, a], m_pp=float(M[p, p]), b_a=b[a], b_p=float(b[p])
        )

    def _pool(self, gravity: bool, threads: int = 1) -> pin.ModelPool:
        """A ``pinocchio.ModelPool`` of the model (with or without gravity), of at least
        ``threads`` model/data copies (``rneaInParallel`` needs one per thread)."""
        key = int(gravity)
        pool = self._pools.get(key)
        if pool is None or pool.size() < threads:
            pool = pin.ModelPool(self.model if gravity else self.model0, max(1, threads))
            self._pools[key] = pool
        return pool

    def rnea(
        self, theta: np.ndarray, dtheta: np.ndarray, ddtheta: np.ndarray, *, gravity: bool = True
    ) -> np.ndarray:
        """Inverse dynamics τ = M θ̈ + b + g, batched: inputs (B, n) give (B, n); (n,) gives (n,).

        One ``pinocchio.rneaInParallel`` call for a batch. ``gravity=False`` drops g.
        """
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 1:
            return self.rnea(theta[None], np.atleast_2d(dtheta), np.atleast_2d(ddtheta),
                             gravity=gravity)[0]
        q = self.configuration(theta)
        v = np.asfortranarray(np.asarray(dtheta, dtype=float).T)
        a = np.asfortranarray(np.asarray(ddtheta, dtype=float).T)
        tau = np.empty((self.n, theta.shape[0]), order="F")
        pin.rneaInParallel(1, self._pool(gravity), q, v, a, tau)
        return tau.T

    def aba(self, theta: np.ndarray, dtheta: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics θ̈ = M⁻¹(τ − b − g) with the model's gravity, batched: (B, n) in,
        (B, n) out, by one ``pinocchio.abaInParallel`` call (Pinocchio's ABA)."""
        q = self.configuration(np.asarray(theta, dtype=float))
        v = np.asfortranarray(np.asarray(dtheta, dtype=float).T)
        t = np.asfortranarray(np.asarray(tau, dtype=float).T)
        out = np.empty((self.n, q.shape[1]), order="F")
        pin.abaInParallel(1, self._pool(True), q, v, t, out)
        return out.T

    def passive_acceleration(
        self, theta: np.ndarray, dtheta: np.ndarray, ddtheta_a: np.ndarray
    ) -> np.ndarray:
        """θ̈_p by Eq. 4, batched over the leading axis; the same formula in s gives Eq. 8.

        Args:
            theta: (B, n) joint angles.
            dtheta: (B, n) joint velocities (rad/s, or d/ds).
            ddtheta_a: (B, n-1) active joint accelerations (rad/s², or d²/ds²).

        Returns:
            (B,) passive accelerations. One batched RNEA of 2B items: the first B give
            m_pa θ̈_a + b_p (θ̈_p = 0), the last B give the column M e_p, hence m_pp.
        """
        theta = np.asarray(theta, dtype=float)
        B = theta.shape[0]
        th2 = np.concatenate([theta, theta])
        v2 = np.zeros((2 * B, self.n))
        v2[:B] = dtheta
        a2 = np.zeros((2 * B, self.n))
        a2[:B, self.a] = ddtheta_a
        a2[B:, self.p] = 1.0
        tau = self.rnea(th2, v2, a2, gravity=False)
        return -tau[:B, self.p] / tau[B:, self.p]

    def forward_dynamics(
        self, theta: np.ndarray, dtheta: np.ndarray, tau: np.ndarray
    ) -> np.ndarray:
        """θ̈ = M⁻¹(τ − b − g) by Pinocchio's ABA, with the model's gravity, (n,)."""
        return pin.aba(
            self.model, self.data, self.configuration(theta), np.asarray(dtheta, float),
            np.asarray(tau, float),
        ).copy()

    # ---------------------------------------------------------------- kinematics

    def chain_points(self, theta: np.ndarray) -> np.ndarray:
        """World positions (m) of every joint origin and of the passive link's tip, for each
        row of joint angles ``theta`` (m, n): (m, njoints + 1, 3), the universe first.

        The tip is the passive joint's origin plus twice the vector to the centre of mass of
        the links it carries (the far end of a uniform link such as planar_2r's).
        """
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        model, data = self.model, self.model.createData()
        pj = self.p + 1  # Pinocchio joint index of the passive joint
        subtree = [j for j in range(pj, model.njoints) if pj in model.supports[j]]
        masses = np.array([model.inertias[j].mass for j in subtree])
        out = np.empty((theta.shape[0], model.njoints + 1, 3))
        for k in range(theta.shape[0]):
            pin.forwardKinematics(model, data, self.configuration(theta[k]))
            for j in range(model.njoints):
                out[k, j] = data.oMi[j].translation
            coms = np.array([data.oMi[j].act(model.inertias[j].lever) for j in subtree])
            com = masses @ coms / max(masses.sum(), 1e-12)
            out[k, -1] = out[k, pj] + 2.0 * (com - out[k, pj])
        return out

    # ---------------------------------------------------------------- Sec. 2 assumptions

    def sample_angles(self, count: int, seed: int = 0) -> np.ndarray:
        """Deterministic random joint angles within the limits (±π where unbounded; ±0.5 m)."""
        rng = np.random.default_rng(seed)
        span = np.where(np.array(self.kinds) == "prismatic", 0.5, np.pi)
        lo = np.where(np.isfinite(self.lower), self.lower, -span)
        hi = np.where(np.isfinite(self.upper), self.upper, span)
        return rng.uniform(lo, hi, size=(count, self.n))

    def _check_method_applies(self) -> None:
        thetas = self.sample_angles(ASSUMPTION_SAMPLES)
        p = self.p
        # m_pp > 0: something beyond the passive joint must have inertia about its axis.
        Ms = np.array([self.mass_matrix(t) for t in thetas])
        scale = float(np.abs(Ms).max()) or 1.0
        if np.min(Ms[:, p, p]) <= CHECK_RTOL * scale:
            raise PassiveJointError(
                f"passive joint '{self.passive_name}' carries no inertia (m_pp = 0): "
                "the links beyond it are massless; choose another passive joint"
            )
        # Integrability (Oriolo and Nakamura; Sec. 2): M must depend on θ_p.
        shifted = thetas.copy()
        variation = 0.0
        for shift in (0.7, 1.9, 3.1):
            shifted[:, p] = thetas[:, p] + shift
            Ms2 = np.array([self.mass_matrix(t) for t in shifted])
            variation = max(variation, float(np.abs(Ms2 - Ms).max()))
        if variation <= CHECK_RTOL * scale:
            raise IntegrableConstraintError(
                f"passive joint '{self.passive_name}': the inertia matrix does not depend on its "
                "angle, so the constraint (Eq. 2) is integrable and the passive joint cannot be "
                "positioned by this method (Oriolo and Nakamura, Sec. 2); this is the case for "
                "the first joint of a chain, or a link whose centre of mass is on the passive "
                "axis: choose another passive joint"
            )
        # Gravity on the passive joint (Sec. 2).
        if self.gravity:
            g = np.array([self.gravity_torque(t) for t in thetas])
            gscale = max(1.0, float(np.abs(g).max()))
            worst = int(np.argmax(np.abs(g[:, p])))
            if abs(g[worst, p]) > CHECK_RTOL * gscale:
                raise GravityOnPassiveError(
                    f"gravity exerts up to {abs(g[worst, p]):.3g} N m on passive joint "
                    f"'{self.passive_name}' (e.g. at θ = {np.round(thetas[worst], 3).tolist()}); "
                    "the method needs a passive joint with no gravity torque (Sec. 2): switch "
                    "gravity off (--gravity off, gravity=False) for a space or horizontal set-up, "
                    "or choose a passive joint whose axis is vertical"
                )

    def __repr__(self) -> str:
        return (
            f"UnderactuatedRobot({self.name!r}, joints={self.joint_names}, "
            f"passive={self.passive_name!r}, gravity={self.gravity})"
        )


def _per_link(value: object, links: int, what: str, shape: tuple[int, ...] = ()) -> np.ndarray:
    """A per-link setting: one value for every link, or one per link (their joints' order)."""
    try:
        if np.asarray(value).dtype == bool:
            raise TypeError
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers, got {value!r}") from None
    if arr.shape == shape:
        arr = np.broadcast_to(arr, (links,) + shape)
    if arr.shape != (links,) + shape:
        one = "one value" if not shape else f"one {shape[0]}-vector"
        raise InputError(f"{what}: expected {one} for every link or one per link "
                         f"({links} links: the bodies moved by each joint), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"{what} must be finite, got {value!r}")
    return arr


def perturbed(robot: UnderactuatedRobot, *, mass_error: float | ArrayLike = 0.0,
              inertia_error: float | ArrayLike = 0.0, com_error: ArrayLike | None = None,
              name: str | None = None) -> UnderactuatedRobot:
    """A robot differing from the model (a simulation's "true" robot, or one of a set a robust
    plan allows for): each link's mass × (1 + mass_error) with its rotational inertia about
    the centre of mass unchanged, that inertia × (1 + inertia_error) with the mass unchanged,
    and its centre of mass moved by ``com_error`` (m, in the frame of the joint moving it, as in
    Pinocchio's ``model.inertias``). Each is one value for every link or one per link, in the
    order of the joints moving them (``com_error``: a 3-vector, or one per link, (n, 3)).
    Named ``name`` (default: the robot's name with "(true)")."""
    links = robot.model.njoints - 1
    mass = _per_link(mass_error, links, "mass_error")
    rot = _per_link(inertia_error, links, "inertia_error")
    com = (np.zeros((links, 3)) if com_error is None
           else _per_link(com_error, links, "com_error", (3,)))
    if (mass <= -1.0).any() or (rot <= -1.0).any():
        raise InputError("mass and inertia errors must be greater than -1 (a factor 1 + F > 0)")
    model = pin.Model(robot.model)
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(
            inertia.mass * (1.0 + mass[i - 1]), inertia.lever + com[i - 1],
            inertia.inertia * (1.0 + rot[i - 1]),
        )
    return UnderactuatedRobot(model, robot.passive_name, gravity=robot.gravity,
                              name=name or f"{robot.name} (true)", urdf_path=robot.urdf_path,
                              package_dirs=robot.package_dirs, locked=robot.locked,
                              srdf_path=robot.srdf_path)
