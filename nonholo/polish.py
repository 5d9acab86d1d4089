"""Near-time-optimal motions: the exact plan polished by a free-time optimal control solve.

The two swings of Sec. 3 are exact but not time-optimal; an optimal control solver is
time-optimal but only from a good guess. :func:`polish_plan` starts the solver from the
exact plan (with ``postures``, also from the exact plans whose intermediate posture lies on
the other sides of the start and goal; with ``variants``, from straight lines to the goal
and to its turn-shifted copies, the passive goal ± 2π): a minimum-time problem on the loaded
URDF's dynamics (Pinocchio: nothing written by hand for an arm), rest to rest,

    min T   s.t.   θ̈_a(t) piecewise linear between N + 1 nodes (the controls U_k, rad/s²),
                   θ̈_p = −(m_pa θ̈_a + b_p) / m_pp (Eq. 4: the passive joint's torque zero),
                   |U_k| ≤ the acceleration limits, |U_{k+1} − U_k| ≤ jerk · T/N,
                   velocities, positions (the passive joint's bounds too) and the active
                   torques (RNEA, Eq. 1) within their limits at the nodes,
                   θ(0) = start, θ(T) = goal, θ̇(0) = θ̇(T) = 0,

by direct multiple shooting (each interval RK4 with ``substeps`` steps, the states at the
nodes free) and IPOPT through CasADi (an optional extra: ``pip install nonholo[polish]``).
The defects' Jacobian is chained in numpy from Pinocchio's analytic RNEA derivatives
(``computeRNEADerivatives``, the implicit function theorem on τ_p = 0) and handed to IPOPT
through one callback; IPOPT builds a limited-memory Hessian.

Accelerations continuous in time (piecewise linear, not piecewise constant) keep the torques
continuous, so that a file of them sampled at 1 kHz replays the motion. The solution is
re-integrated finely from the start (RK4, :data:`FINE_STEPS` per interval) into a
:class:`PolishedPlan`, a :class:`~nonholo.results.Plan` like any other (sample, torques,
files, viewer, closed loop) that the same independent check re-verifies. It replaces the
exact plan only if it passes that check, holds its limits on the sampled motion, lands within
:data:`LANDING_TOL` of the goal and is shorter; otherwise the exact plan stands, with the
reason in its :class:`~nonholo.results.PolishReport`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .check import keeps_clearance, limit_excess, passes, replay_rate_of, verify
from .collision import Clearance
from .constants import TWO_PI
from .constraints import (
    AccelerationLimit,
    Constraint,
    ConstraintSet,
    JerkLimit,
    PositionLimit,
    TorqueLimit,
    VelocityLimit,
)
from .errors import InputError, NoPlanError
from .integrate import PassivePath
from .model import UnderactuatedRobot
from .profiles import CYCLOID, Profile, family_of
from .problem import Problem, SwingACache
from .results import Durations, Phase, Plan, PolishReport, Samples, build_plan
from .search import Found

log = logging.getLogger(__name__)

#: A polished motion must land this close to the goal (rad), by its own integration.
LANDING_TOL = 1e-4
#: RK4 steps per node interval of the re-integration that becomes the plan.
FINE_STEPS = 8
#: Velocity and torque limits are imposed at the nodes; between them the motion may pass a
#: bound it touches by a little, so the solve keeps this fraction of them.
NODE_MARGIN = 0.995
#: Weight of the controls' smoothing term, relative to the time (it makes the singular arcs
#: unique and does not move the optimum measurably) ... and how much a retry raises it: on an
#: arc along a velocity or torque bound the controls may chatter from node to node, and pass
#: the bound between the nodes.
SMOOTHING = 1e-4
RETRY_SMOOTHING = 10.0
#: The longest RK4 step of the solve (s) when its substeps are not given: longer steps let the
#: solve find motions its refinement on the fine integration must then change by much.
SOLVE_STEP = 0.04
#: Scales of the solver's variables: rates (rad/s) and accelerations by their limits.
RATE_SCALE = 10.0
#: The controls' bound, scaled: a hair inside the acceleration limit, for the sampled motion
#: (a quintic Hermite of the re-integrated one) passes a bound it rides by ~1e-8.
U_MAX = 1.0 - 1e-6


@dataclass(frozen=True)
class PolishOptions:
    """How :func:`polish_plan` solves.

    Attributes:
        nodes: Node intervals N of the multiple shooting (the controls are N + 1 nodes).
        substeps: RK4 steps per interval in the solve; default (None) as many as keep a step
            within :data:`SOLVE_STEP` over the exact plan's duration.
        max_iter: IPOPT's iteration cap, per solve.
        postures: Besides the exact plan, start from up to this many other exact plans: the
            search's best plan with its intermediate posture θ_am on another side of the start
            and the goal (below both, between them, above both) along the active joint that
            moves most (then the next). A locally optimal motion keeps the shape of its warm
            start, so another side often polishes into a shorter motion. Plans over
            :data:`SEED_LENGTH` times the exact plan's duration are left out. Each costs a
            solve; for one active joint the sides come from the plan's own search, for
            several each side is searched. None (the default): 2 for one active joint, 0 for
            several (their searches cost seconds).
        variants: Besides the exact plan, start from straight lines (every joint, on the
            cycloid's time law) to the goal and, for a passive joint without position limits,
            to its turn-shifted copies (the passive goal ± 2π): up to four warm starts instead
            of one (each solved again up to twice when a limit is passed between the nodes),
            slower from their poorer guesses; the shortest motion that passes wins.
        tol: IPOPT's tolerance.
        max_wall: IPOPT's wall-time cap, per solve, s.
    """

    nodes: int = 50
    substeps: int | None = None
    max_iter: int = 200
    postures: int | None = None
    variants: bool = False
    tol: float = 1e-6
    max_wall: float = 20.0

    def __post_init__(self) -> None:
        def whole(x: object, least: int) -> bool:
            return (isinstance(x, (int, np.integer)) and not isinstance(x, bool)
                    and int(x) >= least)

        def positive(x: object) -> bool:
            return (isinstance(x, (int, float, np.integer, np.floating))
                    and not isinstance(x, bool) and bool(np.isfinite(x)) and float(x) > 0)

        if not whole(self.nodes, 4):
            raise InputError(f"polish nodes must be an integer >= 4, got {self.nodes!r}")
        if self.substeps is not None and not whole(self.substeps, 1):
            raise InputError(f"polish substeps must be an integer >= 1, got {self.substeps!r}")
        if self.postures is not None and not whole(self.postures, 0):
            raise InputError(f"polish postures must be an integer >= 0, got {self.postures!r}")
        if not whole(self.max_iter, 1):
            raise InputError(f"polish max_iter must be an integer >= 1, got {self.max_iter!r}")
        if not isinstance(self.variants, bool):
            raise InputError(f"polish variants must be True or False, got {self.variants!r}")
        if not (positive(self.tol) and positive(self.max_wall)):
            raise InputError(f"polish tol and max_wall must be positive numbers, got "
                             f"{self.tol!r} and {self.max_wall!r}")

    def seeds_for(self, robot: UnderactuatedRobot) -> int:
        """The posture seeds tried on ``robot`` (see ``postures``)."""
        if self.postures is not None:
            return int(self.postures)
        return 2 if robot.a.size == 1 else 0


# ------------------------------------------------------------------------ the dynamics

class _Dynamics:
    """θ̈_p (Eq. 4 with τ_p = 0) and the active torques (Eq. 1) with their Jacobians, from
    Pinocchio's ``computeRNEADerivatives`` on the loaded model. Derivatives are in the
    tangent space: for a continuous joint (q = cos, sin) that is the angle."""

    def __init__(self, robot: UnderactuatedRobot) -> None:
        import pinocchio as pin

        self.robot = robot
        self.n, self.p, self.a = robot.n, robot.p, np.asarray(robot.a)
        self.model0 = robot.model0  # no gravity: τ_p has none (Sec. 2)
        self.data0 = self.model0.createData()
        self.model = robot.model
        self.data = self.model.createData()
        self._derivatives = pin.computeRNEADerivatives

    def passive(self, q: np.ndarray, v: np.ndarray, u: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """(B,) θ̈_p and (B, 2n + na) its derivative by [θ, θ̇, θ̈_a], for (B, n), (B, n),
        (B, na) states and active accelerations."""
        app, J, _, _ = self._passive(q, v, u)
        return app, J

    def _passive(self, q: np.ndarray, v: np.ndarray, u: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`passive`, with the configurations (nq, B) and the accelerations (B, n)."""
        r, p, a = self.robot, self.p, self.a
        app = r.passive_acceleration(q, v, u)
        Q = r.configuration(q)
        acc = r.join(u, app)
        B, n = q.shape[0], self.n
        # Pinocchio returns views of its data's buffers: copied out at once, as one block.
        D = np.empty((B, 3, n, n))  # ∂τ/∂q, ∂τ/∂v, M (upper triangle)
        for b in range(B):
            D[b] = self._derivatives(self.model0, self.data0, Q[:, b], v[b], acc[b])
        row, col = D[:, 2, p, :], D[:, 2, :, p]  # M[p, j]: row p for j >= p, column p below
        J = np.concatenate([D[:, 0, p, :], D[:, 1, p, :],
                            np.where(a > p, row[:, a], col[:, a])], axis=1)
        J *= (-1.0 / row[:, p])[:, None]
        return app, J, Q, acc

    def torques(self, q: np.ndarray, v: np.ndarray, u: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """(B, na) active torques (with the model's gravity) of the motion whose passive
        acceleration follows Eq. 4, and (B, na, 2n + na) their derivative by [θ, θ̇, θ̈_a]."""
        n, p, a = self.n, self.p, self.a
        _, Jp, Q, acc = self._passive(q, v, u)
        B = q.shape[0]
        D = np.empty((B, 3, n, n))
        for b in range(B):
            D[b] = self._derivatives(self.model, self.data, Q[:, b], v[b], acc[b])
        tau = self.robot.rnea(q, v, acc)[:, a]  # with the model's gravity, as D
        dq, dv, M = D[:, 0][:, a], D[:, 1][:, a], D[:, 2]
        M = np.triu(M) + np.transpose(np.triu(M, 1), (0, 2, 1))  # (B, n, n), symmetric
        c = M[:, a, p][:, :, None]  # through θ̈_p
        J = np.concatenate([dq + c * Jp[:, None, :n], dv + c * Jp[:, None, n:2 * n],
                            M[:, a][:, :, a] + c * Jp[:, None, 2 * n:]], axis=2)
        return tau, J


# ------------------------------------------------------------------ multiple shooting

class _Shooting:
    """The defects g(w) of the multiple shooting and their sparse Jacobian, in numpy.

    w = [vec X (N+1, 2n) / xs, vec U (N+1, na) / us, T]; interval k runs RK4 (M steps of
    T/(N M)) from X_k under θ̈_a linear from U_k to U_{k+1}; g_k = (X_{k+1} − RK4) / xs.
    The sensitivities are propagated stage by stage, batched over the intervals."""

    def __init__(self, dyn: _Dynamics, N: int, M: int, xs: np.ndarray, us: np.ndarray) -> None:
        self.dyn, self.N, self.M = dyn, N, M
        self.n, self.nx, self.na = dyn.n, 2 * dyn.n, dyn.a.size
        self.xs, self.us = xs, us
        nx, na = self.nx, self.na
        self.iu = nx * (N + 1)
        self.nw = self.iu + na * (N + 1) + 1
        self.ng = nx * N
        rows, cols = [], []
        for k in range(N):
            r = k * nx + np.arange(nx)
            rows += [np.repeat(r, nx), r, np.repeat(r, 2 * na), r]
            cols += [np.tile(k * nx + np.arange(nx), nx), (k + 1) * nx + np.arange(nx),
                     np.tile(self.iu + k * na + np.arange(2 * na), nx),
                     np.full(nx, self.nw - 1)]
        self.rows, self.cols = np.concatenate(rows), np.concatenate(cols)
        self.perm = np.lexsort((self.rows, self.cols))  # triplet order -> CCS order
        self._key: bytes | None = None
        self._g = self._J = np.empty(0)

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        N, nx, na = self.N, self.nx, self.na
        X = w[:self.iu].reshape(N + 1, nx) * self.xs
        U = w[self.iu:self.nw - 1].reshape(N + 1, na) * self.us
        return X, U, float(w[-1])

    def _rate(self, y: np.ndarray, u: np.ndarray, app: np.ndarray) -> np.ndarray:
        """d[θ, θ̇]/dt (B, 2n) of states ``y`` under active accelerations ``u`` and passive
        ``app``."""
        return np.concatenate([y[:, self.n:], self.dyn.robot.join(u, app)], axis=1)

    def _f(self, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n, a, p = self.n, self.dyn.a, self.dyn.p
        app, J = self.dyn.passive(y[:, :n], y[:, n:], u)
        dy = self._rate(y, u, app)
        F = np.zeros((y.shape[0], self.nx, self.nx + self.na))
        F[:, np.arange(n), n + np.arange(n)] = 1.0
        F[:, n + a, self.nx + np.arange(self.na)] = 1.0
        F[:, n + p, :] = J
        return dy, F

    def evaluate(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = w.tobytes()
        if key == self._key:
            return self._g, self._J
        N, M, nx, na = self.N, self.M, self.nx, self.na
        X, U, T = self.unpack(w)
        u0, u1 = U[:-1], U[1:]
        h = T / (N * M)
        c = 1.0 / (N * M)  # dh/dT
        nd = nx + 2 * na + 1  # sensitivity columns [x_k | U_k | U_k+1 | T]
        x = X[:-1].copy()
        D = np.zeros((N, nx, nd))
        D[:, :, :nx] = np.eye(nx)

        def stage(y: np.ndarray, Dy: np.ndarray, frac: float) -> tuple[np.ndarray, np.ndarray]:
            dy, F = self._f(y, (1.0 - frac) * u0 + frac * u1)
            Dk = np.einsum("bij,bjk->bik", F[:, :, :nx], Dy)
            Fu = F[:, :, nx:]
            Dk[:, :, nx:nx + na] += (1.0 - frac) * Fu
            Dk[:, :, nx + na:nx + 2 * na] += frac * Fu
            return dy, Dk

        for m in range(M):
            f0, fh, f1 = m / M, (m + 0.5) / M, (m + 1.0) / M
            k1, D1 = stage(x, D, f0)
            y, Dy = x + h / 2 * k1, D + h / 2 * D1
            Dy[:, :, -1] += c / 2 * k1
            k2, D2 = stage(y, Dy, fh)
            y, Dy = x + h / 2 * k2, D + h / 2 * D2
            Dy[:, :, -1] += c / 2 * k2
            k3, D3 = stage(y, Dy, fh)
            y, Dy = x + h * k3, D + h * D3
            Dy[:, :, -1] += c * k3
            k4, D4 = stage(y, Dy, f1)
            ks = k1 + 2 * k2 + 2 * k3 + k4
            D = D + h / 6 * (D1 + 2 * D2 + 2 * D3 + D4)
            D[:, :, -1] += c / 6 * ks
            x = x + h / 6 * ks
        g = ((X[1:] - x) / self.xs).ravel()
        inv = (1.0 / self.xs)[None, :, None]
        bx = -(D[:, :, :nx] * inv) * self.xs[None, None, :]
        bu = -(D[:, :, nx:nx + 2 * na] * inv) * np.tile(self.us, 2)[None, None, :]
        bt = -(D[:, :, -1] / self.xs)
        vals = np.concatenate([bx.reshape(N, -1), np.ones((N, nx)), bu.reshape(N, -1), bt],
                              axis=1).ravel()
        self._key, self._g, self._J = key, g, vals[self.perm]
        return g, self._J

    def states(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each interval integrated from its node (no sensitivities): the states (N, M + 1,
        2n) at its RK4 steps and the accelerations there (N, M + 1, n)."""
        N, M, n = self.N, self.M, self.n
        X, U, T = self.unpack(w)
        u0, u1 = U[:-1], U[1:]
        h = T / (N * M)

        def f(y: np.ndarray, frac: float) -> np.ndarray:
            u = (1.0 - frac) * u0 + frac * u1
            return self._rate(y, u, self.dyn.robot.passive_acceleration(y[:, :n], y[:, n:], u))

        xs = np.empty((N, M + 1, self.nx))
        acc = np.empty((N, M + 1, n))
        x = X[:-1].copy()
        for m in range(M):
            xs[:, m] = x
            k1 = f(x, m / M)
            acc[:, m] = k1[:, n:]
            k2 = f(x + h / 2 * k1, (m + 0.5) / M)
            k3 = f(x + h / 2 * k2, (m + 0.5) / M)
            k4 = f(x + h * k3, (m + 1.0) / M)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs[:, M] = x
        acc[:, M] = f(x, 1.0)[:, n:]
        return xs, acc


def _callbacks(sh: _Shooting, dyn: _Dynamics, torque_rows: bool) -> tuple[Any, Any]:
    """CasADi callbacks: the defects (with their Jacobian) and, if asked, the active
    torques at the nodes (with theirs)."""
    import casadi as ca

    class Jac(ca.Callback):  # type: ignore[misc]
        def __init__(self, name: str, nout: int, sp: Any, fun: Any, opts: dict) -> None:
            ca.Callback.__init__(self)
            self.nout, self.sp, self.fun = nout, sp, fun
            self.construct(name, opts)

        def get_n_in(self) -> int:
            return 2

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(sh.nw, 1) if i == 0 else ca.Sparsity.dense(self.nout, 1)

        def get_sparsity_out(self, i: int) -> Any:
            return self.sp

        def eval(self, arg: list) -> list:
            return [ca.DM(self.sp, self.fun(np.array(arg[0]).ravel()))]

    class Fun(ca.Callback):  # type: ignore[misc]
        def __init__(self, name: str, nout: int, sp: Any, value: Any, jac: Any) -> None:
            ca.Callback.__init__(self)
            self.nout, self.sp, self.value, self.jac = nout, sp, value, jac
            self.construct(name, {})

        def get_n_in(self) -> int:
            return 1

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int) -> Any:
            return ca.Sparsity.dense(sh.nw, 1)

        def get_sparsity_out(self, i: int) -> Any:
            return ca.Sparsity.dense(self.nout, 1)

        def eval(self, arg: list) -> list:
            return [ca.DM(self.value(np.array(arg[0]).ravel()))]

        def has_jac_sparsity(self, oind: int, iind: int) -> bool:
            return True  # without it CasADi takes a callback's Jacobian as dense

        def get_jac_sparsity(self, oind: int, iind: int, symmetric: bool) -> Any:
            return self.sp

        def has_jacobian(self) -> bool:
            return True

        def get_jacobian(self, name: str, inames: Any, onames: Any, opts: dict) -> Any:
            self._jac = Jac(name, self.nout, self.sp, self.jac, opts)  # keep a reference
            return self._jac

    sp = ca.Sparsity.triplet(sh.ng, sh.nw, sh.rows.tolist(), sh.cols.tolist())
    shoot = Fun("defects", sh.ng, sp, lambda w: sh.evaluate(w)[0], lambda w: sh.evaluate(w)[1])
    if not torque_rows:
        return shoot, None
    N, n, nx, na = sh.N, sh.n, sh.nx, sh.na
    # Torque j at node k reads X_k and U_k.
    rows = np.repeat(np.arange((N + 1) * na), nx + na)
    cols = np.concatenate([np.concatenate([kk * nx + np.arange(nx), sh.iu + kk * na
                                           + np.arange(na)]) for kk in range(N + 1)
                           for _ in range(na)])
    perm = np.lexsort((rows, cols))
    tsp = ca.Sparsity.triplet((N + 1) * na, sh.nw, rows.tolist(), cols.tolist())
    cache: dict[str, Any] = {}

    def both(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = w.tobytes()
        if cache.get("key") != key:
            X, U, _ = sh.unpack(w)
            tau, J = dyn.torques(X[:, :n], X[:, n:], U)
            J = J * np.concatenate([sh.xs, sh.us])[None, None, :]  # by the scaled variables
            cache.update(key=key, tau=tau.ravel(), J=J.reshape(-1)[perm])
        return cache["tau"], cache["J"]

    torque = Fun("torques", (N + 1) * na, tsp, lambda w: both(w)[0], lambda w: both(w)[1])
    return shoot, torque


# ----------------------------------------------------------------------- the plan

@dataclass(frozen=True, eq=False)
class PolishedPlan(Plan):
    """A polished motion (:mod:`nonholo.polish`): all joints at once, no swings.

    It keeps the exact plan's fields (its swings, tables and search, which a re-plan from it
    reuses) and overrides its timing: ``durations.swing_a`` is the whole motion (free
    rotation and Swing B zero), :meth:`sample` reads the re-integrated motion, and
    :meth:`breaks` are the nodes, where the jerk may jump. ``exact`` is the plan it
    polished."""

    exact: Plan | None = None
    #: Knots (m,) of the re-integrated motion (s) and its θ, θ̇, θ̈ there ((m, n) each).
    knots: np.ndarray | None = None
    q_knots: np.ndarray | None = None
    dq_knots: np.ndarray | None = None
    ddq_knots: np.ndarray | None = None
    #: Times of the N + 1 nodes (s) and the active accelerations there (N + 1, na), rad/s².
    nodes: np.ndarray | None = None
    controls: np.ndarray | None = None
    kind = "polished"

    def breaks(self) -> list[float]:
        assert self.nodes is not None
        return [float(t) for t in self.nodes]

    def sample_with_residual(self, t: np.ndarray | float) -> tuple[Samples, np.ndarray]:
        assert self.knots is not None and self.q_knots is not None
        assert self.dq_knots is not None and self.ddq_knots is not None
        t = np.atleast_1d(np.asarray(t, dtype=float))
        r, x = self.robot, self.knots
        T = float(x[-1])
        tt = np.clip(t, 0.0, T)
        i = np.clip(np.searchsorted(x, tt, side="right") - 1, 0, x.size - 2)
        h = (x[i + 1] - x[i])[:, None]
        s = ((tt - x[i]) / h[:, 0])[:, None]
        q0, q1 = self.q_knots[i], self.q_knots[i + 1]
        v0, v1 = self.dq_knots[i] * h, self.dq_knots[i + 1] * h
        a0, a1 = self.ddq_knots[i] * h * h, self.ddq_knots[i + 1] * h * h
        # The quintic Hermite of (θ, θ̇, θ̈) at both knots, in s ∈ [0, 1], and its derivatives.
        c3 = 10 * (q1 - q0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
        c4 = -15 * (q1 - q0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
        c5 = 6 * (q1 - q0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
        q = q0 + s * (v0 + s * (0.5 * a0 + s * (c3 + s * (c4 + s * c5))))
        dq = (v0 + s * (a0 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h
        ddq = (a0 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))) / (h * h)
        moving = (t >= 0.0) & (t <= T)  # at T: the motion's end (its last torque)
        dq[~moving] = 0.0
        ddq[~moving] = 0.0
        phase = np.where(moving, Phase.MOTION, Phase.REST)
        phase[t < 0.0] = Phase.MOTION
        tau = r.rnea(q, dq, ddq)
        residual = tau[:, r.p].copy()
        tau[:, r.p] = 0.0
        return Samples(t=t, q=q, dq=dq, ddq=ddq, tau=tau, phase=phase.astype(int)), residual

    def summary(self) -> dict[str, Any]:
        out = super().summary()
        out["durations"] = {"motion": self.durations.total, "total": self.durations.total}
        assert self.exact is not None
        out["exact_total"] = self.exact.durations.total
        for key in ("intermediate", "kappa", "passive_rate", "profiles"):
            out.pop(key, None)
        out["nodes"] = int(len(self.breaks()) - 1)
        return out


# ----------------------------------------------------------------------- the solve

def _warm_start(plan: Plan, start: _Start, N: int, xs: np.ndarray, us: np.ndarray
                ) -> np.ndarray:
    """A first guess at the nodes (scaled): the exact plan itself, another exact plan (a
    posture seed, over its own duration), or (``start.line``) every joint on a straight line
    from the start to the goal with the passive goal shifted by ``start.shift`` turns, on the
    cycloid's time law over the exact plan's duration (not dynamically consistent: IPOPT
    repairs it)."""
    r = plan.robot
    src = start.seed if start.seed is not None else plan
    T0 = src.durations.total
    tk = np.linspace(0.0, T0, N + 1)
    if start.line:
        u = tk / T0
        s = u - np.sin(TWO_PI * u) / TWO_PI
        ds = (1.0 - np.cos(TWO_PI * u)) / T0
        dds = TWO_PI * np.sin(TWO_PI * u) / T0**2
        goal = plan.goal_unwrapped.copy()
        goal[r.p] += TWO_PI * start.shift
        d = goal - plan.start
        q, dq, ddq = plan.start + np.outer(s, d), np.outer(ds, d), np.outer(dds, d)
    else:
        smp = src.sample(tk)
        q, dq, ddq = smp.q, smp.dq, smp.ddq
    U = np.clip(ddq[:, r.a] / us, -1.0, 1.0)
    X = np.concatenate([q, dq], axis=1) / xs
    return np.concatenate([X.ravel(), U.ravel(), [T0]])


@dataclass
class _Bounds:
    """The solve's scaling and the limits it held (for the refinement after it)."""

    xs: np.ndarray
    us: np.ndarray
    jerk_step: np.ndarray  # (na,) |ΔU| / T allowed per interval, scaled; inf for none
    substeps: int  # RK4 steps per interval of the solve


def _solve(plan: Plan, start: _Start, options: PolishOptions, dyn: _Dynamics,
           margin: tuple[float, float] = (NODE_MARGIN, NODE_MARGIN),
           w_start: _Solution | None = None, smoothing: float = SMOOTHING
           ) -> tuple[_Solution | None, _Bounds, str, int]:
    """One IPOPT solve from the warm start ``start`` (or from an earlier solution
    ``w_start``, its multipliers too), the velocity and torque limits kept to ``margin``
    (velocity, torque) of theirs at the nodes: (its solution, or None when it failed; the
    scaling and limits; status; iterations)."""
    import casadi as ca

    shift = start.shift
    r, cons = plan.robot, plan.constraints
    n, na, N = r.n, r.a.size, options.nodes
    acc = np.broadcast_to(cons.acceleration, (na,)).astype(float)
    vel = np.broadcast_to(cons.velocity, (n,)).astype(float)
    tq = np.broadcast_to(cons.torque, (na,)).astype(float)
    jerk = np.broadcast_to(cons.jerk, (na,)).astype(float)
    lower = np.broadcast_to(cons.lower, (n,)).astype(float)
    upper = np.broadcast_to(cons.upper, (n,)).astype(float)
    xs = np.concatenate([np.ones(n), np.full(n, RATE_SCALE)])
    us = acc.copy()
    jerk_step = np.where(np.isfinite(jerk), jerk / us / N, np.inf)  # |ΔU| / T, scaled
    T0 = plan.durations.total
    # A posture seed may be longer than the exact plan: T is capped at the seed's duration
    # (a motion longer than the exact plan is refused afterwards).
    cap = start.seed.durations.total if start.seed is not None else T0
    substeps = options.substeps or max(1, int(np.ceil(max(T0, cap) / (N * SOLVE_STEP)
                                                      - 1e-9)))
    sh = _Shooting(dyn, N, substeps, xs, us)
    shoot, torque = _callbacks(sh, dyn, bool(np.isfinite(tq).any()))
    w = ca.MX.sym("w", sh.nw)
    w0 = (_warm_start(plan, start, N, xs, us) if w_start is None else w_start.w.copy())
    Us = ca.reshape(w[sh.iu:sh.nw - 1], na, N + 1)  # column k: node k (row-major U)
    T = w[-1]
    dU = Us[:, 1:] - Us[:, :-1]
    J = T + smoothing * T0 * ca.sumsqr(dU)
    g, lbg, ubg = [shoot(w)], [np.zeros(sh.ng)], [np.zeros(sh.ng)]
    for j in np.flatnonzero(np.isfinite(jerk)):
        # |U_k+1 − U_k| ≤ jerk · T / N (the jerk of a linear piece, rad/s³).
        g += [dU[j, :].T - jerk_step[j] * T, dU[j, :].T + jerk_step[j] * T]
        lbg += [np.full(N, -np.inf), np.zeros(N)]
        ubg += [np.zeros(N), np.full(N, np.inf)]
    if torque is not None:
        lim = np.where(np.isfinite(tq), margin[1] * tq, np.inf)
        g.append(torque(w))
        lbg.append(np.tile(-lim, N + 1))
        ubg.append(np.tile(lim, N + 1))
    goal = plan.goal_unwrapped.copy()
    goal[r.p] += TWO_PI * shift
    lbx = np.tile(np.concatenate([lower, -margin[0] * vel]) / xs, (N + 1, 1))
    ubx = np.tile(np.concatenate([upper, margin[0] * vel]) / xs, (N + 1, 1))
    lbx[0] = ubx[0] = np.concatenate([plan.start, plan.start_velocity]) / xs
    lbx[-1] = ubx[-1] = np.concatenate([goal, np.zeros(n)]) / xs
    w0[:sh.iu] = np.clip(w0[:sh.iu], lbx.ravel(), ubx.ravel())
    lbu, ubu = np.full((N + 1, na), -U_MAX), np.full((N + 1, na), U_MAX)
    # Under a jerk limit the motion starts and ends with zero acceleration (rest to rest).
    lbu[[0, -1]] = np.where(np.isfinite(jerk), 0.0, -U_MAX)
    ubu[[0, -1]] = np.where(np.isfinite(jerk), 0.0, U_MAX)
    w0[sh.iu:sh.nw - 1] = np.clip(w0[sh.iu:sh.nw - 1], lbu.ravel(), ubu.ravel())
    lbw = np.concatenate([lbx.ravel(), lbu.ravel(), [0.2 * min(T0, cap)]])
    ubw = np.concatenate([ubx.ravel(), ubu.ravel(), [cap]])
    ipopt = {
        "hessian_approximation": "limited-memory", "limited_memory_max_history": 6,
        "tol": options.tol, "constr_viol_tol": 1e-10, "acceptable_tol": 1e-6,
        "acceptable_constr_viol_tol": 1e-9, "acceptable_iter": 5,
        "max_iter": options.max_iter if start.seed is None else min(options.max_iter, SEED_ITER),
        "max_wall_time": options.max_wall, "print_level": 0,
        "mu_strategy": "adaptive", "nlp_scaling_method": "gradient-based",
        "bound_push": 1e-6, "bound_frac": 1e-6, "mu_init": 1e-3 if w_start is None else 1e-5,
        "warm_start_init_point": "yes", "sb": "yes",
    }
    solver = ca.nlpsol("polish", "ipopt", {"x": w, "f": J, "g": ca.vertcat(*g)},
                       {"ipopt": ipopt, "print_time": False})
    warm = {} if w_start is None else {"lam_x0": w_start.lam_x, "lam_g0": w_start.lam_g}
    sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg),
                 **warm)
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    iters = int(stats.get("iter_count", 0))
    bounds = _Bounds(xs, us, jerk_step, substeps)
    if not stats.get("success", False):
        return None, bounds, status, iters
    return (_Solution(np.array(sol["x"]).ravel(), np.array(sol["lam_x"]).ravel(),
                      np.array(sol["lam_g"]).ravel()), bounds, status, iters)


@dataclass(frozen=True)
class _Solution:
    """A solve's variables (scaled) and its multipliers (a retry's warm start)."""

    w: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray


#: The refinement's Newton steps, and the defect (scaled) it must reach.
REFINE_STEPS = 6
REFINE_TOL = 1e-11


def _refine(sh: _Shooting, w: np.ndarray, bounds: _Bounds) -> tuple[np.ndarray, float]:
    """The solve's solution made exact on the fine shooting ``sh`` (RK4 with
    :data:`FINE_STEPS` per interval): minimum-norm Newton steps on its defects, over the
    interior nodes' states, the controls and the duration, with the bounds the solution
    touches held as equalities (a control on its acceleration bound stays there; a jump
    ΔU on its jerk bound stays on it as T moves: both are linear). The ends stay at the
    start and the goal. Returns w and the largest defect left (scaled)."""
    from scipy.sparse import coo_matrix, csc_matrix, vstack
    from scipy.sparse.linalg import spsolve

    N, nx, na = sh.N, sh.nx, sh.na
    w = w.copy()
    free = np.ones(sh.nw, dtype=bool)
    free[:nx] = free[N * nx:sh.iu] = False  # the start and the goal
    cols_free = np.flatnonzero(free)
    where = np.full(sh.nw, -1)
    where[cols_free] = np.arange(cols_free.size)

    def active() -> Any:
        """The touched bounds as rows A δ = 0 over the free variables."""
        U = w[sh.iu:sh.nw - 1].reshape(N + 1, na)
        r_, c_, v_ = [], [], []
        row = 0
        held = np.abs(U) >= U_MAX - 1e-7
        held[[0, -1]] |= np.isfinite(bounds.jerk_step)[None, :]  # at rest under a jerk limit
        for k, j in zip(*np.nonzero(held)):
            r_.append(row)
            c_.append(where[sh.iu + k * na + j])
            v_.append(1.0)
            row += 1
        step = bounds.jerk_step * w[-1]
        dU = np.diff(U, axis=0)
        for k, j in zip(*np.nonzero(np.abs(dU) >= (1.0 - 1e-7) * step[None, :])):
            # d(U_k+1 − U_k) − sign · jerk_step · dT = 0
            r_ += [row, row, row]
            c_ += [where[sh.iu + (k + 1) * na + j], where[sh.iu + k * na + j],
                   where[sh.nw - 1]]
            v_ += [1.0, -1.0, -float(np.sign(dU[k, j])) * bounds.jerk_step[j]]
            row += 1
        return coo_matrix((v_, (r_, c_)), shape=(row, cols_free.size))

    rows, cols = sh.rows[sh.perm], sh.cols[sh.perm]
    worst = np.inf
    for _ in range(REFINE_STEPS):
        g, vals = sh.evaluate(w)
        worst = float(np.abs(g).max())
        if worst <= REFINE_TOL:
            break
        J = csc_matrix((vals, (rows, cols)), shape=(sh.ng, sh.nw))[:, cols_free]
        A = active()
        K = vstack([J, A]).tocsc()
        rhs = np.concatenate([g, np.zeros(A.shape[0])])
        with np.errstate(all="ignore"):
            y = spsolve((K @ K.T).tocsc(), rhs)
        if not np.all(np.isfinite(y)):
            break  # the touched bounds leave too little to close the defects
        w[cols_free] -= K.T @ y
        np.clip(w[sh.iu:sh.nw - 1], -U_MAX, U_MAX, out=w[sh.iu:sh.nw - 1])
    else:
        worst = float(np.abs(sh.evaluate(w)[0]).max())
    return w, worst


def _jerk_excess(plan: Plan) -> str:
    """The joint whose jerk limit the motion passes (its accelerations are linear between
    the nodes: the jerk of each piece), or ''."""
    r = plan.robot
    jerk = np.broadcast_to(plan.constraints.jerk, (r.a.size,))
    if not np.isfinite(jerk).any():
        return ""
    t = np.asarray(plan.breaks())
    ddq = plan.sample(t).ddq[:, r.a]  # at T too: the motion's end (U_N), not the rest
    slope = np.abs(np.diff(ddq, axis=0)) / np.diff(t)[:, None]
    bad = np.flatnonzero((slope > jerk * (1.0 + 1e-6)).any(axis=0))
    return r.joint_names[int(r.a[bad[0]])] if bad.size else ""


def _positions_held(plan: Plan) -> str:
    """The joint whose position limit the sampled motion passes, or ''."""
    r, cons = plan.robot, plan.constraints
    T = plan.durations.total
    q = plan.sample(np.linspace(0.0, T, max(2, int(np.ceil(T * 2000.0)) + 1))).q
    lo, hi = np.broadcast_to(cons.lower, (r.n,)), np.broadcast_to(cons.upper, (r.n,))
    bad = np.flatnonzero((q < lo - 1e-9).any(axis=0) | (q > hi + 1e-9).any(axis=0))
    return r.joint_names[int(bad[0])] if bad.size else ""


def require_casadi() -> None:
    """Raise :class:`~nonholo.errors.InputError` when CasADi (with IPOPT) is not installed."""
    try:
        import casadi
    except ImportError:
        raise InputError("polishing needs CasADi (IPOPT): pip install 'nonholo[polish]'"
                         ) from None
    if not casadi.has_nlpsol("ipopt"):
        raise InputError("this CasADi has no IPOPT plugin: pip install 'nonholo[polish]' "
                         "(the PyPI wheel has it)")


def polish_plan(plan: Plan, options: PolishOptions | None = None, replay_rate: float = 1000.0,
                searched: tuple[Problem, Found] | None = None) -> Plan:
    """The exact ``plan`` polished into a near-time-optimal motion (see the module): a
    :class:`PolishedPlan` when the solve succeeds and its motion passes the independent
    check, holds its limits, lands within :data:`LANDING_TOL` and is shorter; otherwise
    ``plan`` itself. Either way with its :class:`~nonholo.results.PolishReport` in
    ``.polish`` (the reason when the exact plan stands). ``searched``: the plan's problem
    and its search's answer with ``alternatives`` (what :func:`~nonholo.planner.plan` passes),
    whose sides' bests are the posture seeds; searched again when not given.

    Raises:
        InputError: CasADi is not installed (``pip install nonholo[polish]``), the plan
            starts from a turning passive joint, or it has no finite acceleration limit.
    """
    require_casadi()
    options = options if options is not None else PolishOptions()
    replay_rate = replay_rate_of(replay_rate)
    if not isinstance(options, PolishOptions):
        raise InputError(f"polish options must be a nonholo.PolishOptions, got {options!r}")
    if plan.kind != "exact":
        raise InputError("this plan is polished already")
    if plan.start_rate:
        raise InputError("a plan from a turning passive joint (start_rate) is not polished: "
                         "polish plans that start at rest")
    r = plan.robot
    if not np.all(np.isfinite(plan.constraints.acceleration)):
        raise InputError("polishing needs a finite acceleration limit on every active joint "
                         "(max_acc)")
    began = time.perf_counter()
    T0 = plan.durations.total
    unknown = [type(c).__name__ for c in plan.constraints.items if type(c) not in _HELD]
    if unknown:
        # A constraint of the user's own bounds the swings' factors; the solve cannot hold it.
        reason = (f"the polish holds the planner's own limits only, not {', '.join(unknown)}: "
                  "the exact plan keeps them")
        log.warning("the polish left the exact plan in place: %s", reason)
        return dataclasses.replace(plan, polish=PolishReport(
            False, reason, T0, float("nan"), "", 0, time.perf_counter() - began))
    dyn = _Dynamics(r)
    starts = [_Start("exact plan", 0, False)] + _posture_seeds(
        plan, options.seeds_for(r), *(searched if searched is not None else (None, None)))
    if options.variants:
        starts += [_Start(f"straight line{label}", d, True)
                   for d, label in ((0, ""), (-1, " -2π"), (1, " +2π")) if d == 0 or plan.wraps]
    tries: list[tuple[str, float, str]] = []
    best: PolishedPlan | None = None
    reasons: list[str] = []
    status = ""  # IPOPT's, of the best motion (or of the first solve when none passes)
    its = 0

    def stopped(start: _Start, st: str, it: int) -> None:
        tries.append((start.label, float("nan"), st))
        reasons.append(f"IPOPT stopped with '{st}' after {it} iterations from the "
                       f"{start.label}")

    # Every start solved first; then their motions checked shortest first, and no further
    # than the shortest that passes (a check costs about a third of a solve).
    solved: list[tuple[float, int, _Start, _Solution, _Bounds, str, int]] = []
    for n, start in enumerate(starts):
        sol, bounds, st, it = _solve(plan, start, options, dyn)
        its += it
        status = status or st
        if sol is None:
            stopped(start, st, it)
            continue
        solved.append((float(sol.w[-1]), n, start, sol, bounds, st, it))
    for T, _, start, sol, bounds, st, it in sorted(solved, key=lambda x: x[:2]):
        if best is not None and T >= best.durations.total * (1.0 + 1e-6):
            tries.append((start.label, T, f"{st} (not checked: longer than the best)"))
            continue
        if not T < T0 * (1.0 - 1e-9):  # a posture seed's solve may end longer
            tries.append((start.label, T, f"{st} (not checked: no shorter than the exact "
                          "plan)"))
            reasons.append(f"the solve is no shorter than the exact plan ({T:.4g} s)")
            continue
        margin, smoothing = [NODE_MARGIN, NODE_MARGIN], SMOOTHING
        for retry in range(MARGIN_RETRIES + 1):
            got = _candidate(plan, start, options, dyn, sol.w, bounds, replay_rate)
            tries.append((start.label, got.total, st))
            if got.plan is not None:
                if best is None or got.plan.durations.total < best.durations.total:
                    best, status = got.plan, st
                break
            reasons.append(got.reason)
            if (retry == MARGIN_RETRIES or got.excess <= 1.0
                    or got.limit not in ("velocity", "torque")):
                break
            # A limit passed between the nodes: solve again, from this solution, with that
            # limit tightened at the nodes by the excess (velocities scale as the excess,
            # torques as its square), and smoother controls from the second retry on (it
            # changes the optimum the multipliers belong to, and the first tightening alone
            # usually does).
            k = 0 if got.limit == "velocity" else 1
            margin[k] /= got.excess ** (1 + k) * (1.0 + 1e-3)
            smoothing *= RETRY_SMOOTHING if retry else 1.0
            again, bounds, st, it = _solve(plan, start, options, dyn, (margin[0], margin[1]),
                                           sol, smoothing)
            its += it
            if again is None:
                stopped(start, st, it)
                break
            sol = again
    if best is None:
        reason = "; ".join(dict.fromkeys(reasons)) or "no warm start was tried"
        log.warning("the polish left the exact plan in place: %s", reason)
        done = [t for _, t, _ in tries if np.isfinite(t)]
        report = PolishReport(False, reason, T0, min(done) if done else float("nan"),
                              status, its, time.perf_counter() - began, tuple(tries))
        return dataclasses.replace(plan, polish=report)
    report = PolishReport(True, "", T0, best.durations.total, status, its,
                          time.perf_counter() - began, tuple(tries))
    return dataclasses.replace(best, polish=report)


#: The constraints the solve holds (limits at the nodes; the clearance by the check after it).
_HELD = (AccelerationLimit, VelocityLimit, TorqueLimit, JerkLimit, PositionLimit, Clearance)

#: Solves again with tightened node limits when the sampled motion passes one between nodes.
MARGIN_RETRIES = 2


@dataclass
class _Outcome:
    """One warm start's result: the plan (None when refused), why not, its duration (NaN
    without a solution), and the limit excess that refused it (1 for none) and its kind."""

    plan: PolishedPlan | None
    reason: str
    total: float
    excess: float = 1.0
    limit: str = ""


@dataclass(frozen=True)
class _Start:
    """A warm start: its name, the shift of the passive goal (turns), a straight line or an
    exact plan: the plan polished, or another (``seed``, see :func:`_posture_seeds`)."""

    label: str
    shift: int
    line: bool
    seed: Plan | None = None


#: A posture seed longer than this many times the exact plan is not tried (its motion is
#: far from time-optimal: the solve from it is slow and rarely ends shorter).
SEED_LENGTH = 3.0
#: IPOPT's iteration cap from a posture seed (at most ``max_iter``): a seed that does not
#: converge quickly rarely ends shorter.
SEED_ITER = 60
#: A posture seed this close to the exact plan's posture (rad) is the same start: left out.
SEED_APART = 0.05


class _PostureBox(Constraint):
    """The intermediate posture θ_am within a box (rad; inf for none), the start and the
    goal wherever they are: the region of one posture seed."""

    name = "posture region"

    def __init__(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.lower, self.upper = lower, upper

    def swing_ok(self, robot: UnderactuatedRobot, mid: np.ndarray, path: PassivePath,
                 which: str) -> np.ndarray:
        return np.all((mid >= self.lower) & (mid <= self.upper), axis=1)


def _seed(plan: Plan, problem: Problem, found: Found, label: str, others: list[Plan | None]
          ) -> _Start | None:
    """The exact plan of a search's answer as a posture seed, or None when it is the plan's
    own posture or another seed's (within :data:`SEED_APART`), over :data:`SEED_LENGTH`
    times the plan's duration, or cannot be built."""
    postures = [plan.intermediate] + [o.intermediate for o in others if o is not None]
    if any(np.abs(found.mid - np.asarray(m)).max() <= SEED_APART for m in postures):
        return None
    try:
        seed = build_plan(problem, found.mid, found.conn, found.path_a, found.path_b,
                          found.report, found.profiles)
    except NoPlanError:
        return None
    if seed.durations.total > SEED_LENGTH * plan.durations.total:
        return None
    return _Start(label, seed.turns - plan.turns, False, seed)


def _side(plan: Plan, j: int, x: float) -> str:
    """Which side of the start and goal active joint ``j``'s value ``x`` lies on."""
    lo, hi = sorted((float(plan.start[plan.robot.a[j]]), float(plan.goal[plan.robot.a[j]])))
    return "below" if x < lo else "above" if x > hi else "between"


def _posture_seeds(plan: Plan, count: int, problem: Problem | None = None,
                   found: Found | None = None) -> list[_Start]:
    """Up to ``count`` other exact plans (the posture seeds of :class:`PolishOptions`): the
    search's best plan with θ_am on each side of the start and the goal (below both, between
    them, above both) other than the exact plan's own, with the plan's constraints, profiles
    (a family's optimised again when either swing has one) and integrator, shortest first;
    plans over :data:`SEED_LENGTH` times the exact plan's duration, or within
    :data:`SEED_APART` of its posture or of another seed's, left out.

    One active joint: the sides' bests of the plan's own search (``found``, from
    ``search(..., alternatives=True)`` on ``problem``; its fast search again here, with
    default search options, when not given). Several: for the joint that moves most (then
    the next), a search on each side."""
    from .search import SearchOptions, _search_one_joint, _several, ranking_integrator

    if count <= 0:
        return []
    r = plan.robot
    s, g, m = plan.start[r.a], plan.goal[r.a], np.asarray(plan.intermediate, dtype=float)
    profiles = (plan.swing_a.profile, plan.swing_b.profile)
    # Profiles of a family (either swing's, the other may be the cycloid): optimised again.
    family = family_of(profiles)
    options = SearchOptions()
    cache = SwingACache(16)  # the searches integrate the same Swing A candidates

    def problem_with(cons: ConstraintSet, profs: tuple[Profile, Profile]) -> Problem:
        p = Problem(r, plan.start, plan.goal, cons, plan.integrator, profiles=profs,
                    cache=cache)
        p.ranking = ranking_integrator(p, options)
        return p

    seeds: list[_Start] = []
    if r.a.size == 1:
        if problem is None or found is None:
            # The plan's fast search again (without its exhaustive fallback: that has no
            # sides); a plan searched without sides has no seeds.
            problem = problem_with(plan.constraints, profiles)
            try:
                found = _search_one_joint(problem, options, family, alternatives=True)
            except NoPlanError:
                found = None
            if found is None:
                return []
        for f in sorted(found.alternatives, key=lambda f: f.conn.total[0]):  # shortest first
            if len(seeds) >= count:
                break
            seed = _seed(plan, problem, f, f"{r.joint_names[r.a[0]]} "
                         f"{_side(plan, 0, float(f.mid[0]))} the start and goal",
                         [c.seed for c in seeds])
            if seed is not None:
                seeds.append(seed)
    else:
        for j in np.argsort(-np.abs(g - s), kind="stable"):
            lo, hi = min(s[j], g[j]), max(s[j], g[j])
            for a, b, side in ((-np.inf, lo, "below"), (lo, hi, "between"),
                               (hi, np.inf, "above")):
                if len(seeds) >= count or not b - a > 1e-9 or a <= m[j] <= b:
                    continue
                lower, upper = np.full(r.a.size, -np.inf), np.full(r.a.size, np.inf)
                lower[j], upper[j] = a, b
                cons = ConstraintSet(r, plan.constraints.items + (_PostureBox(lower, upper),))
                # The plan's own search on this side, without the wider fallbacks (a side
                # without a plan is skipped).
                side_problem = problem_with(cons, (CYCLOID, CYCLOID) if family is None
                                            else profiles)
                try:
                    f = _several(side_problem, options, family,
                                 problem_with(cons, (CYCLOID, CYCLOID)))
                except NoPlanError:
                    continue
                seed = _seed(plan, side_problem, f, f"{r.joint_names[r.a[j]]} {side} the "
                             "start and goal", [c.seed for c in seeds])
                if seed is not None:
                    seeds.append(seed)
    return seeds


def _candidate(plan: Plan, start: _Start, options: PolishOptions, dyn: _Dynamics,
               w: np.ndarray, bounds: _Bounds, replay_rate: float) -> _Outcome:
    """The solve's solution refined, re-integrated into a :class:`PolishedPlan` and checked
    (see :func:`polish_plan`)."""
    r, T0 = plan.robot, plan.durations.total
    shift = start.shift
    # At least as fine as the solve (a long motion or few nodes take more substeps).
    m = max(FINE_STEPS, 4 * bounds.substeps)
    fine = _Shooting(dyn, options.nodes, m, bounds.xs, bounds.us)
    w, left = _refine(fine, w, bounds)
    X, U, T = fine.unpack(w)
    if not left <= REFINE_TOL * 1e3:
        return _Outcome(None, f"the solve's motion does not close on the fine integration (a "
                        f"defect of {left:.2g} is left): try more nodes", T)
    if not T < T0 * (1.0 - 1e-9):
        return _Outcome(None, f"the solve is no shorter than the exact plan ({T:.4g} s)", T)
    xs, acc = fine.states(w)
    states = np.concatenate([xs[:, :m].reshape(-1, 2 * r.n), X[-1:]])
    ddq = np.concatenate([acc[:, :m].reshape(-1, r.n), acc[-1:, m]])
    # Where the last interval's integration ends against the goal (rad).
    landing = float(np.abs(xs[-1, m, :r.n] - X[-1, :r.n]).max())
    cand = PolishedPlan(
        **{f.name: getattr(plan, f.name) for f in dataclasses.fields(Plan)
           if f.name not in ("check", "polish", "durations", "turns", "binding")},
        durations=Durations(T, 0.0, 0.0), turns=plan.turns + int(shift),
        binding={"motion": "the optimiser (minimum time)"},
        exact=plan, knots=np.linspace(0.0, T, options.nodes * m + 1),
        q_knots=states[:, :r.n], dq_knots=states[:, r.n:], ddq_knots=ddq,
        nodes=np.linspace(0.0, T, options.nodes + 1), controls=U,
    )
    if not landing <= LANDING_TOL:
        return _Outcome(None, f"its integration lands {landing:.2g} rad from the goal (allowed "
                        f"{LANDING_TOL:g}): try more nodes", T)
    factor, name = limit_excess(cand)
    if factor > 1.0 + 1e-6:
        return _Outcome(None, f"its sampled motion passes the {name} limit by "
                        f"{100 * (factor - 1):.3g} %", T, factor, name.split()[0])
    jerk = _jerk_excess(cand)
    if jerk:
        return _Outcome(None, f"its sampled motion passes the jerk limit of {jerk}", T)
    joint = _positions_held(cand)
    if joint:
        return _Outcome(None, f"its sampled motion leaves the position limits of {joint}", T)
    chk = verify(cand, replay_rate)
    if not passes(chk):
        return _Outcome(None, f"its check lands a segment {chk.defect:.2g} rad and "
                        f"{chk.defect_rate:.2g} rad/s off (re-simulated by forward dynamics)", T)
    if not keeps_clearance(cand, chk):
        where = (f"comes {100 * chk.clearance:.3g} cm close" if chk.clearance >= 0
                 else f"passes {-100 * chk.clearance:.3g} cm into")
        return _Outcome(None, f"its motion {where} ({chk.clearance_pair}), within the "
                        "clearance (the solve does not hold it; the check does)", T)
    if chk.final_error > LANDING_TOL:
        return _Outcome(None, f"a replay of its torques ends {chk.final_error:.2g} rad from the "
                        "goal", T)
    return _Outcome(cand.with_check(chk), "", T)  # type: ignore[arg-type]
