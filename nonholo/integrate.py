"""Eq. 8: the passive joint along a swing, integrated in the scaled time s (Sec. 3.1).

    d²θ_p/ds² = −m_pp(θ)⁻¹ { m_pa(θ) d²θ_a/ds² + b_p(θ, dθ/ds) }

Eq. 8 contains neither t nor κ, so one integration over s ∈ [0, 1] serves every time-scaling
factor: θ_p at the end of a swing does not depend on κ and θ̇_p = κ dθ_p/ds (Eq. 9–10).
Swing A is integrated forward from rest at s = 0; Swing B backward from rest at s = 1.

Two integrators: the paper's fixed-step :class:`RK4` and an adaptive high-order
:class:`Adaptive` (scipy's DOP853 with a tolerance). Both integrate a whole batch of swings at
once. Eq. 8 is Eq. 4 in s: the adaptive integrator evaluates it with
:meth:`~nonholo.model.UnderactuatedRobot.passive_acceleration`; the RK4 kernel evaluates the
same formula with the stage buffers and m_pp prepared per chunk of steps
(:func:`_rk4`), through one batched Pinocchio call per stage (``kernel="batched"``) or one
scalar call per swing (``kernel="plain"``, the loop benchmarks measure against).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .errors import InputError
from .model import UnderactuatedRobot
from .profiles import profile_grid
from .swing import Swing

#: The RK4 kernels: one batched ``rneaInParallel`` call per stage, or a loop of ``pin.rnea``.
KERNELS = ("batched", "plain")


@dataclass(frozen=True)
class RK4:
    """Classical fourth-order Runge–Kutta with ``steps`` equal steps in s (the paper's: 256).

    Attributes:
        steps: Steps per swing (a node on every kink of the profile, see
            :func:`~nonholo.profiles.profile_grid`).
        kernel: ``"batched"`` (one Pinocchio call per stage for every swing of a batch) or
            ``"plain"`` (one scalar call per swing; the same numbers, for benchmarks).
        threads: Threads of each batched Pinocchio call (``rneaInParallel``).
    """

    steps: int = 256
    kernel: str = "batched"
    threads: int = 1

    def __post_init__(self) -> None:
        if not (isinstance(self.steps, (int, np.integer)) and self.steps >= 1):
            raise InputError(f"RK4 needs a whole number of at least one step, got {self.steps!r}")
        if self.kernel not in KERNELS:
            raise InputError(f"unknown RK4 kernel {self.kernel!r}: use {' or '.join(KERNELS)}")
        if not (isinstance(self.threads, (int, np.integer)) and self.threads >= 1):
            raise InputError(f"threads must be a whole number of at least 1, got {self.threads!r}")

    def with_steps(self, steps: int) -> RK4:
        """The same integrator (kernel, threads) with another number of steps."""
        return dataclasses.replace(self, steps=int(steps))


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
        ddtheta: (B, m) d²θ_p/ds² by Eq. 8 at the nodes, rad; at a kink of the profile (where
            f'' jumps) the limit from the right (and at s = 1 from the left).
        evaluations: Eq. 8 evaluations spent (batched stages × B).
        ddtheta_left: (B, m) the limits from the left (at s = 0 from the right), or None where
            the profile has no kinks (then equal to ``ddtheta``).
    """

    s: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray
    evaluations: int
    ddtheta_left: np.ndarray | None = None

    @property
    def ddtheta_from_left(self) -> np.ndarray:
        """d²θ_p/ds² at the nodes as limits from the left (``ddtheta`` without kinks)."""
        return self.ddtheta if self.ddtheta_left is None else self.ddtheta_left

    def spline(self, row: int = 0) -> QuinticSpline:
        """Quintic Hermite interpolant of θ_p(s) of swing ``row`` through θ_p, dθ_p/ds and
        d²θ_p/ds² at the nodes (one-sided second derivatives at kinks), in closed form."""
        return quintic_hermite(self.s, self.theta[row], self.dtheta[row], self.ddtheta[row],
                               self.ddtheta_from_left[row])

    def rows(self, i: np.ndarray | slice) -> PassivePath:
        """The swings ``i`` of the batch."""
        left = None if self.ddtheta_left is None else self.ddtheta_left[i]
        return PassivePath(s=self.s, theta=self.theta[i], dtheta=self.dtheta[i],
                           ddtheta=self.ddtheta[i], evaluations=0, ddtheta_left=left)


def _quintic_coefficients(x: np.ndarray, y: np.ndarray, dy: np.ndarray, ddy: np.ndarray,
                          ddy_left: np.ndarray | None = None) -> np.ndarray:
    """Power-basis coefficients (6, ..., m-1), highest first, of the piecewise quintic through
    values and first and second derivatives at ascending nodes ``x`` (last axis); each piece
    ends on ``ddy_left`` where given (second derivatives that jump at kinks)."""
    h = np.diff(x)
    ddy_end = ddy if ddy_left is None else ddy_left
    y0, y1, d0, d1, a0, a1 = (y[..., :-1], y[..., 1:], dy[..., :-1], dy[..., 1:],
                              ddy[..., :-1], ddy_end[..., 1:])
    c2 = 0.5 * a0
    D = y1 - (y0 + d0 * h + c2 * h**2)
    Dd = d1 - (d0 + 2.0 * c2 * h)
    Ddd = a1 - a0
    c3 = (10.0 * D - 4.0 * h * Dd + 0.5 * h**2 * Ddd) / h**3
    c4 = (-15.0 * D + 7.0 * h * Dd - h**2 * Ddd) / h**4
    c5 = (6.0 * D - 3.0 * h * Dd + 0.5 * h**2 * Ddd) / h**5
    return np.stack([c5, c4, c3, c2, d0, y0])


class QuinticSpline:
    """A piecewise quintic in power form (coefficients (6, m-1), highest first, on ascending
    breakpoints ``x`` (m,)): what ``scipy.interpolate.PPoly`` evaluates, without importing
    scipy. ``spline(s, nu)`` is the ``nu``-th derivative (nu <= 5); outside the breakpoints the
    end pieces extrapolate."""

    def __init__(self, c: np.ndarray, x: np.ndarray) -> None:
        self.c = np.asarray(c, dtype=float)
        self.x = np.asarray(x, dtype=float)

    def __call__(self, s: np.ndarray | float, nu: int = 0) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        i = np.clip(np.searchsorted(self.x, s, side="right") - 1, 0, self.x.size - 2)
        t = s - self.x[i]
        k = self.c.shape[0] - 1  # degree
        out = np.zeros(np.shape(s))
        for j in range(k - nu + 1):  # Horner on the nu-th derivative's coefficients
            power = k - j  # the power of this coefficient in the polynomial itself
            factor = float(np.prod(np.arange(power - nu + 1, power + 1))) if nu else 1.0
            out = out * t + factor * self.c[j][i]
        return out


def not_a_knot(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The not-a-knot cubic spline through ``y`` (m, k) at ascending nodes ``x`` (m,), m >= 4,
    evaluated at ``at`` (F,): (F, k). The interpolant of ``scipy.interpolate.CubicSpline``
    (its default boundary condition), without importing scipy."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    dx = np.diff(x)
    slope = np.diff(y, axis=0) / dx[:, None]
    m = x.size
    A = np.zeros((m, m))
    b = np.empty_like(y)
    i = np.arange(1, m - 1)
    A[i, i - 1] = dx[1:]
    A[i, i] = 2.0 * (dx[:-1] + dx[1:])
    A[i, i + 1] = dx[:-1]
    b[1:-1] = 3.0 * (dx[1:, None] * slope[:-1] + dx[:-1, None] * slope[1:])
    d = x[2] - x[0]
    A[0, 0], A[0, 1] = dx[1], d
    b[0] = ((dx[0] + 2.0 * d) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d
    d = x[-1] - x[-3]
    A[-1, -1], A[-1, -2] = dx[-2], d
    b[-1] = ((dx[-1] ** 2 * slope[-2] + (2.0 * d + dx[-1]) * dx[-2] * slope[-1]) / d)
    s = np.linalg.solve(A, b)  # the slopes at the nodes
    j = np.clip(np.searchsorted(x, at, side="right") - 1, 0, m - 2)
    h = dx[j][:, None]
    t = (np.asarray(at, dtype=float) - x[j])[:, None]
    c2 = (3.0 * slope[j] - 2.0 * s[j] - s[j + 1]) / h
    c3 = (s[j] + s[j + 1] - 2.0 * slope[j]) / h**2
    return y[j] + t * (s[j] + t * (c2 + t * c3))


def quintic_hermite(x: np.ndarray, y: np.ndarray, dy: np.ndarray, ddy: np.ndarray,
                    ddy_left: np.ndarray | None = None) -> QuinticSpline:
    """The piecewise quintic through values, first and second derivatives at ascending nodes
    ``x`` (the interpolant of ``BPoly.from_derivatives``, built vectorised); with
    ``ddy_left``, second derivatives that jump at the nodes (limits from the left)."""
    return QuinticSpline(_quintic_coefficients(x, y, dy, ddy, ddy_left), x)


def densify(path: PassivePath) -> PassivePath:
    """The s-table with the midpoints of its nodes added (2m - 1 nodes), the passive angle and
    its s-derivatives there from the quintic Hermite interpolant: limits read off a table are
    then checked twice as densely."""
    c = _quintic_coefficients(path.s, path.theta, path.dtheta, path.ddtheta,
                              path.ddtheta_left)  # (6, B, m-1)
    t = 0.5 * np.diff(path.s)
    powers = t[None, :] ** np.arange(5, -1, -1)[:, None]  # (6, m-1): t^5 .. t^0
    mid = np.einsum("kbi,ki->bi", c, powers)
    dpow = np.arange(5, 0, -1)[:, None] * t[None, :] ** np.arange(4, -1, -1)[:, None]
    dmid = np.einsum("kbi,ki->bi", c[:5], dpow)
    ddpow = (np.array([20.0, 12.0, 6.0, 2.0])[:, None] * t[None, :] ** np.arange(3, -1, -1)[:, None])
    ddmid = np.einsum("kbi,ki->bi", c[:4], ddpow)

    def weave(at_nodes: np.ndarray, at_mid: np.ndarray) -> np.ndarray:
        out = np.empty(at_nodes.shape[:-1] + (2 * at_nodes.shape[-1] - 1,))
        out[..., ::2], out[..., 1::2] = at_nodes, at_mid
        return out

    left = None if path.ddtheta_left is None else weave(path.ddtheta_left, ddmid)
    return PassivePath(s=weave(path.s, path.s[:-1] + t), theta=weave(path.theta, mid),
                       dtheta=weave(path.dtheta, dmid), ddtheta=weave(path.ddtheta, ddmid),
                       evaluations=0, ddtheta_left=left)


#: How far from a node (in s) the profile is read on one side of it: past any kink there.
SIDE = 1e-12
#: Bytes of precomputed stage buffers per chunk of RK4 steps (see :func:`_rk4_batched`).
_CHUNK_BYTES = 4 << 20


@dataclass(frozen=True)
class SwingJob:
    """One batch of swings to integrate: from rest at s = 0 (Swing A) or, ``backward``, at
    s = 1 (Swing B). ``theta_rest`` (B,) rad.

    ``rate0`` (B,), rad: the passive joint's dθ_p/ds at the job's first node instead of rest
    (a forward swing starting while the passive joint turns at ω: dθ_p/ds = ω/κ, so the table
    then holds for that κ alone). None: at rest.
    """

    swing: Swing
    theta_rest: np.ndarray
    backward: bool = False
    rate0: np.ndarray | None = None


#: An inverse-dynamics backend of the RK4 kernel: (q (nq, B), v (n, B), a (n, B), out (n, B)),
#: Fortran-ordered, on the gravity-free model.
Rnea = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]


def _rnea_backend(robot: UnderactuatedRobot, integrator: RK4) -> Rnea:
    """The kernel's inverse dynamics: one ``rneaInParallel`` call for a batch, or (``plain``)
    one ``pin.rnea`` call per column."""
    if integrator.kernel == "plain":
        model, data = robot.model0, robot.data0

        def plain(q: np.ndarray, v: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
            for b in range(q.shape[1]):
                out[:, b] = pin.rnea(model, data, q[:, b], v[:, b], a[:, b])
        return plain
    threads = int(integrator.threads)
    pool = robot._pool(False, threads)
    rnea = pin.rneaInParallel

    def batched(q: np.ndarray, v: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
        rnea(threads, pool, q, v, a, out)
    return batched


def _rk4(robot: UnderactuatedRobot, jobs: list[SwingJob], integrator: RK4
         ) -> tuple[list[PassivePath], int]:
    """RK4 on Eq. 8 for several batches of swings at once (forward and backward alike), one
    inverse-dynamics call per stage for all of them (:func:`_rnea_backend`).

    Eq. 4 in s, with less work per stage than evaluating it afresh:

    - the active joints' θ_a(s), dθ_a/ds, d²θ_a/ds² do not depend on the passive state, so for
      a chunk of steps every stage's configuration, velocity and acceleration buffers are
      filled at once (vectorised over the stages); a stage only writes the passive joint's row;
    - m_pp, the passive joint's diagonal of M(θ), is the inertia of the links beyond it about
      its axis: it depends on the joints distal to the passive one only, all active, so it is
      known at every stage beforehand (one batched call per chunk);
    - Swing A (forward) and Swing B (backward, negative steps) share the stages: each job has
      N steps.

    Each job's nodes come from :func:`~nonholo.profiles.profile_grid`, with a node on every
    kink of its profile; a step's first stage sees the profile just after its start node and
    its last stage just before its end node, so a jump of f'' at a node is never straddled.
    At kink nodes the table keeps both one-sided d²θ_p/ds² (``ddtheta_left``).

    Returns one :class:`PassivePath` per job (nodes ascending) and the number of batched
    calls (stages).
    """
    r = robot
    N = int(integrator.steps)
    n, nq, p = r.n, r.model.nq, r.p
    iq = int(r.model.idx_qs[p + 1])
    circ = bool(r.continuous[p])
    sizes = [j.swing.start.shape[0] for j in jobs]
    B = sum(sizes)
    cut = np.cumsum([0, *sizes])
    groups = [(slice(int(cut[i]), int(cut[i + 1])), j) for i, j in enumerate(jobs)]
    # Each job's nodes in the order of integration, as an (N+1, B) array per item.
    S = np.empty((N + 1, B))
    kinky = np.zeros(N + 1, dtype=bool)  # nodes that are a kink of some job's profile
    for sl, job in groups:
        nodes = profile_grid(job.swing.profile, N)
        if job.swing.profile.kinks:
            at = np.isin(nodes, job.swing.profile.kinks)
            kinky |= at[::-1] if job.backward else at
        S[:, sl] = (nodes[::-1] if job.backward else nodes)[:, None]
    any_kinks = bool(kinky.any())
    kinky[N] = True  # the last node too: only its arriving side exists
    m_pp_const = None
    if len(r.model.subtrees[p + 1]) == 1:  # the passive joint ends the chain: m_pp constant
        m_pp_const = -float(r.mass_matrix(np.zeros(n))[p, p])
    H = np.diff(S, axis=0)  # (N, B) steps, negative for backward jobs
    HH, H6 = 0.5 * H, H / 6.0
    side = SIDE * np.sign(H)
    start = np.concatenate([j.swing.start for j in jobs])
    delta = np.concatenate([j.swing.delta for j in jobs])
    rnea = _rnea_backend(r, integrator)
    tau = np.empty((n, B), order="F")
    t_p = tau[p]
    YT = np.empty((N + 1, 2, B))  # θ_p and dθ_p/ds at the nodes
    D_start = np.empty((N + 1, B))  # d²θ_p/ds² at each node, seen from the step leaving it
    D_end = np.empty((N + 1, B))  # ... and from the step arriving at it
    Y = np.zeros((2, B))
    Y[0] = np.concatenate([np.broadcast_to(np.asarray(j.theta_rest, float), (b,))
                           for j, b in zip(jobs, sizes)])
    Y[1] = np.concatenate([np.zeros(b) if j.rate0 is None
                           else np.broadcast_to(np.asarray(j.rate0, float), (b,))
                           for j, b in zip(jobs, sizes)])
    YT[0] = Y
    Ys, tmp, F1, F2, F3, F4 = (np.empty((2, B)) for _ in range(6))
    per_stage = B * (nq + 2 * n) * 8
    chunk = max(1, min(N, _CHUNK_BYTES // (3 * per_stage)))
    calls = 0
    for k0 in range(0, N, chunk):
        k1 = min(N, k0 + chunk)
        steps = k1 - k0
        if any_kinks:  # per step: just after its start, its middle, just before its end
            K, per = 3 * steps, 3
            s = np.empty((K, B))
            s[0::3] = S[k0:k1] + side[k0:k1]
            s[1::3] = S[k0:k1] + 0.5 * H[k0:k1]
            s[2::3] = S[k0 + 1:k1 + 1] - side[k0:k1]
        else:  # smooth profiles: a step's end is the next one's start
            K, per = 2 * steps + 1, 2
            s = np.empty((K, B))
            s[0::2] = S[k0:k1 + 1]
            s[1::2] = S[k0:k1] + 0.5 * H[k0:k1]
        f, df, ddf = (np.empty((K, B)) for _ in range(3))
        for sl, job in groups:
            prof = job.swing.profile
            f[:, sl], df[:, sl], ddf[:, sl] = prof.f(s[:, sl]), prof.df(s[:, sl]), prof.ddf(
                s[:, sl])
        th = np.zeros((K, B, n))
        th[:, :, r.a] = start[None] + f[:, :, None] * delta[None]
        Q = np.ascontiguousarray(r.configuration(th.reshape(K * B, n)).T).reshape(K, B, nq)
        V = np.zeros((K, B, n))
        V[:, :, r.a] = df[:, :, None] * delta[None]
        A = np.zeros((K, B, n))
        # m_pp at every stage (θ_p = 0 in Q: m_pp does not depend on it): M e_p, v = 0;
        # a constant when no joint lies beyond the passive one.
        if m_pp_const is not None:
            m_pp = np.broadcast_to(m_pp_const, (K, B))
        else:
            E = np.zeros((n, K * B), order="F")
            E[p] = 1.0
            M_p = np.empty((n, K * B), order="F")
            rnea(np.asfortranarray(Q.reshape(K * B, nq).T), np.zeros_like(E), E, M_p)
            m_pp = -M_p[p].reshape(K, B)  # negated: Eq. 8 is −τ_p / m_pp
        A[:, :, r.a] = ddf[:, :, None] * delta[None]
        if B == 1:  # one swing: the same steps on Python floats (a fifth of the overhead)
            Y[:, 0] = _rk4_one(r, Q[:, 0], V[:, 0], A[:, 0], m_pp[:, 0], iq, circ,
                               H[k0:k1, 0], kinky[k0 + 1:k1 + 1], per, float(Y[0, 0]),
                               float(Y[1, 0]), YT[k0 + 1:k1 + 1, :, 0], D_start[k0:k1, 0],
                               D_end[k0 + 1:k1 + 1, 0])
            calls += 4 * (k1 - k0) + int(kinky[k0 + 1:k1 + 1].sum())
            continue
        # Per stage: Fortran-ordered (nq, B) views and the passive rows a stage writes.
        Qt, Vt, At = [Q[j].T for j in range(K)], [V[j].T for j in range(K)], [A[j].T for j in range(K)]
        rows = [Q[j, :, iq] for j in range(K)]
        rows_s = [Q[j, :, iq + 1] for j in range(K)] if circ else rows
        vrow = [V[j, :, p] for j in range(K)]

        def rhs(j: int, Y: np.ndarray, F: np.ndarray) -> None:
            """F = dY/ds at stage j for the state Y = (θ_p, dθ_p/ds), (2, B)."""
            if circ:
                np.cos(Y[0], out=rows[j])
                np.sin(Y[0], out=rows_s[j])
            else:
                rows[j][...] = Y[0]
            vrow[j][...] = Y[1]
            rnea(Qt[j], Vt[j], At[j], tau)
            F[0] = Y[1]
            np.divide(t_p, m_pp[j], out=F[1])

        for k in range(k0, k1):
            j = per * (k - k0)
            h, hh, h6 = H[k], HH[k], H6[k]
            rhs(j, Y, F1)
            np.multiply(F1, hh, out=tmp)
            np.add(Y, tmp, out=Ys)
            rhs(j + 1, Ys, F2)
            np.multiply(F2, hh, out=tmp)
            np.add(Y, tmp, out=Ys)
            rhs(j + 1, Ys, F3)
            np.multiply(F3, h, out=tmp)
            np.add(Y, tmp, out=Ys)
            rhs(j + 2, Ys, F4)
            np.add(F2, F3, out=tmp)
            tmp *= 2.0
            tmp += F1
            tmp += F4
            tmp *= h6
            D_start[k] = F1[1]
            Y += tmp
            YT[k + 1] = Y
            if kinky[k + 1]:  # the arriving side of a kink (and the end)
                rhs(j + 2, Y, F1)
                D_end[k + 1] = F1[1]
                calls += 1
        calls += 4 * (k1 - k0)
    D_start[N] = D_end[N]
    D_end[0] = D_start[0]
    same = ~kinky
    same[0] = same[N] = False
    D_end[same] = D_start[same]
    out = []
    for sl, job in groups:
        th, dth, ds, de = YT[:, 0, sl].T, YT[:, 1, sl].T, D_start[:, sl].T, D_end[:, sl].T
        nodes = S[:, sl.start]
        # Right-hand limits (seen from larger s) and left-hand ones, nodes ascending.
        right, left = (ds, de) if not job.backward else (de, ds)
        if job.backward:
            nodes, th, dth, right, left = (nodes[::-1], th[:, ::-1], dth[:, ::-1],
                                           right[:, ::-1], left[:, ::-1])
        has_kinks = bool(job.swing.profile.kinks)
        out.append(PassivePath(
            s=np.ascontiguousarray(nodes), theta=np.ascontiguousarray(th),
            dtheta=np.ascontiguousarray(dth), ddtheta=np.ascontiguousarray(right),
            evaluations=0, ddtheta_left=np.ascontiguousarray(left) if has_kinks else None))
    return out, calls




def _rk4_one(robot: UnderactuatedRobot, Q: np.ndarray, V: np.ndarray, A: np.ndarray,
             m_pp: np.ndarray, iq: int, circ: bool, H: np.ndarray, kinky: np.ndarray,
             per: int, y0: float, y1: float, YT: np.ndarray, D_start: np.ndarray,
             D_end: np.ndarray) -> tuple[float, float]:
    """The steps of :func:`_rk4` for a single swing (B = 1), with its stage buffers Q, V, A
    ((K, nq), (K, n), (K, n): the active rows filled) and m_pp (K, negated): the same
    arithmetic in the same order on floats (the batch's numbers to rounding: ``math.cos`` and
    numpy's may differ in the last bit), one ``pinocchio.rnea`` per stage, whatever kernel
    and threads the integrator names. Fills YT (steps, 2), D_start (steps,) and D_end
    (steps,: where ``kinky``) in place; returns the final (θ_p, dθ_p/ds)."""
    import math

    model, data, p = robot.model0, robot.data0, robot.p
    rnea = pin.rnea
    mpp = m_pp.tolist()
    qs, vs, as_ = list(Q), list(V), list(A)

    def acc(j: int, th: float, dth: float) -> float:
        q, v = qs[j], vs[j]
        if circ:
            q[iq] = math.cos(th)
            q[iq + 1] = math.sin(th)
        else:
            q[iq] = th
        v[p] = dth
        return float(rnea(model, data, q, v, as_[j])[p]) / mpp[j]

    for k, h in enumerate(H.tolist()):
        j = per * k
        hh, h6 = 0.5 * h, h / 6.0
        f1 = acc(j, y0, y1)
        a2, b2 = y0 + y1 * hh, y1 + f1 * hh
        f2 = acc(j + 1, a2, b2)
        a3, b3 = y0 + b2 * hh, y1 + f2 * hh
        f3 = acc(j + 1, a3, b3)
        a4, b4 = y0 + b3 * h, y1 + f3 * h
        f4 = acc(j + 2, a4, b4)
        y0 += ((b2 + b3) * 2.0 + y1 + b4) * h6
        y1 += ((f2 + f3) * 2.0 + f1 + f4) * h6
        D_start[k] = f1
        YT[k, 0], YT[k, 1] = y0, y1
        if kinky[k]:  # the arriving side of a kink (and the end)
            D_end[k] = acc(j + 2, y0, y1)
    return y0, y1


class Eq8:
    """Eq. 8 for a batch of B swings at one s (the adaptive integrator's right-hand side):
    (s, θ_p, dθ_p/ds), each (B,), to d²θ_p/ds² (B,) by Eq. 4
    (:meth:`~nonholo.model.UnderactuatedRobot.passive_acceleration`) on the swings' active
    s-derivatives. With the path coordinate of Eq. 12–15 it reads
    d²θ_p/ds² = −m_p⁻¹ (m_a d²x_a/ds² + b), since m_pa d²θ_a/ds² = m_a x'' + m_pa g'' x'².
    """

    def __init__(self, robot: UnderactuatedRobot, swing: Swing) -> None:
        self.robot = robot
        self.swing = _as_batch(swing)
        self.calls = 0

    def __call__(self, s: float, theta_p: np.ndarray, dtheta_p: np.ndarray) -> np.ndarray:
        r = self.robot
        self.calls += 1
        th_a, dth_a, ddth_a = self.swing.active(s)
        theta = r.join(th_a, np.asarray(theta_p, dtype=float))
        dtheta = r.join(dth_a, np.asarray(dtheta_p, dtype=float))
        return r.passive_acceleration(theta, dtheta, ddth_a)


def integrate_swings(robot: UnderactuatedRobot, jobs: list[SwingJob], *,
                     integrator: Integrator = RK4(), table: bool = True) -> list[PassivePath]:
    """Integrate several batches of swings (:class:`SwingJob`); with RK4 all of them share
    each stage's inverse-dynamics call (Swing A and Swing B of a search together).

    ``table``: keep the nodes (for sampling and limits); otherwise the adaptive integrator
    keeps only the two ends (RK4 keeps its nodes in any case).
    """
    swings = [_as_batch(j.swing) for j in jobs]
    jobs = [SwingJob(sw, np.broadcast_to(np.asarray(j.theta_rest, dtype=float),
                                         (sw.start.shape[0],)).copy(), j.backward,
                     None if j.rate0 is None else np.broadcast_to(
                         np.asarray(j.rate0, dtype=float), (sw.start.shape[0],)).copy())
            for sw, j in zip(swings, jobs)]
    if isinstance(integrator, RK4):
        tables, calls = _rk4(robot, jobs, integrator)
        return [dataclasses.replace(t, evaluations=calls * j.swing.start.shape[0])
                for t, j in zip(tables, jobs)]
    if isinstance(integrator, Adaptive):
        return [_adaptive(robot, j, integrator, table) for j in jobs]
    raise TypeError(f"unknown integrator {integrator!r}")


def _as_batch(swing: Swing) -> Swing:
    """The swing as a batch: (B, n-1) ends."""
    if np.ndim(swing.start) == 2:
        return swing
    return Swing(swing.start[None], swing.end[None], swing.profile)


def _adaptive(robot: UnderactuatedRobot, job: SwingJob, integrator: Adaptive, table: bool
              ) -> PassivePath:
    """DOP853 (or another ``solve_ivp`` method) on Eq. 8 for one batch of swings."""
    from scipy.integrate import solve_ivp

    swing = job.swing
    B = swing.start.shape[0]
    th0 = job.theta_rest
    s0, s1 = (1.0, 0.0) if job.backward else (0.0, 1.0)
    rhs = Eq8(robot, swing)

    def fun(s: float, yv: np.ndarray) -> np.ndarray:
        y, v = yv[:B], yv[B:]
        return np.concatenate([v, rhs(s, y, v)])

    m = int(integrator.table_points) if table else 2
    nodes = np.linspace(s0, s1, max(m, 2))
    v0 = np.zeros(B) if job.rate0 is None else np.asarray(job.rate0, dtype=float)
    sol = solve_ivp(fun, (s0, s1), np.concatenate([th0, v0]),
                    method=integrator.method, t_eval=nodes, rtol=integrator.rtol,
                    atol=integrator.atol)
    if not sol.success:  # pragma: no cover - DOP853 on a smooth ODE
        raise RuntimeError(f"Eq. 8 integration failed: {sol.message}")
    th, dth = sol.y[:B], sol.y[B:]
    ddth = np.column_stack([rhs(s, th[:, k], dth[:, k]) for k, s in enumerate(nodes)])
    if job.backward:
        nodes, th, dth, ddth = nodes[::-1], th[:, ::-1], dth[:, ::-1], ddth[:, ::-1]
    return PassivePath(s=np.asarray(nodes, dtype=float), theta=np.ascontiguousarray(th),
                       dtheta=np.ascontiguousarray(dth), ddtheta=np.ascontiguousarray(ddth),
                       evaluations=int(rhs.calls * B))


def eq8(robot: UnderactuatedRobot, swing: Swing, s: float, theta_p: np.ndarray,
        dtheta_p: np.ndarray) -> np.ndarray:
    """d²θ_p/ds² by Eq. 8 for a batch of swings at one s: (B,) in, (B,) out."""
    return Eq8(robot, swing)(s, theta_p, dtheta_p)


def integrate_swing(robot: UnderactuatedRobot, swing: Swing, theta_rest: np.ndarray | float, *,
                    backward: bool = False, integrator: Integrator = RK4(),
                    table: bool = True, rate0: np.ndarray | float | None = None
                    ) -> PassivePath:
    """Integrate Eq. 8 along a (batched) swing from the passive joint at rest.

    Args:
        robot: The manipulator.
        swing: B swings (``start``/``end`` of shape (B, n-1), or (n-1,) for B = 1).
        theta_rest: (B,) or scalar passive angle where it is at rest: at s = 0 (forward,
            Swing A) or at s = 1 (``backward=True``, Swing B), rad.
        integrator: :class:`RK4` (its kernel and threads included) or :class:`Adaptive`.
        table: Keep the nodes (for sampling); otherwise the adaptive integrator keeps only the
            two ends (RK4 keeps its nodes in any case).
        rate0: dθ_p/ds at the first node (rad; ω/κ for a passive joint turning at ω rad/s
            when a swing of factor κ starts); default at rest.
    """
    if rate0 is not None:
        rate0 = np.asarray(rate0, dtype=float)
    return integrate_swings(robot, [SwingJob(swing, theta_rest, backward, rate0)],
                            integrator=integrator, table=table)[0]
