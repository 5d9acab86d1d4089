"""Bi-directional time-scaled planning (Sec. 3.2, Eq. 9–11).

Swing A moves the active joints from θ_a0 to an intermediate posture θ_am; Eq. 8 integrated
forward from rest gives θ_pA and dθ_pA/ds (κ_A = 1). Swing B moves them from θ_am to θ_ad; Eq. 8
integrated backward from rest at the goal gives θ_pB and dθ_pB/ds. Where the two rates have the
same sign (the sign condition), time-scaling joins them (Eq. 9–11):

    κ_A / κ_B = (dθ_pB/ds) / (dθ_pA/ds)                                         (Eq. 11)

and the passive joint rotates freely at ω = κ_A dθ_pA/ds for the smallest non-negative pause
(θ_pB − θ_pA + 2nπ)/ω. The factors are as large as the acceleration limit allows: one swing's
peak active acceleration equals the limit, the other's is within it (Sec. 5).

θ_am is searched (one active joint: the paper's θ_a0 ± π at π/180; several: a scrambled Sobol
set) for the least total time, then refined locally; every candidate of a search is integrated
in one batch.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from scipy.interpolate import PPoly
from scipy.stats import qmc

from .errors import InputError, NoPlanError
from .integrate import RK4, Integrator, PassivePath, SwingJob, integrate_swings, quintic_hermite
from .limits import (
    Limits,
    check_within,
    closed_kappa_max,
    free_kappa_max,
    make_limits,
    positions_ok,
    swing_kappa_max,
)
from .model import UnderactuatedRobot
from .profiles import CYCLOID, BangBang, Cycloid, Profile, Trapezoid, make_profile
from .swing import Swing

TWO_PI = 2.0 * np.pi
#: RK4 steps of a plan by default: the simulation of the paper's example then lands within
#: 1e-7 rad, planar_3r's within 6e-7 rad (benchmarks/bench_accuracy.py); the paper used 256.
DEFAULT_STEPS = 128
#: RK4 steps of the fast search's ranking, one active joint (splined) and several.
SEARCH_STEPS_1D = 32
SEARCH_STEPS_ND = 16
#: The longest positioning time (s) a candidate may have: beyond, rates are numerical zeros.
MAX_TOTAL = 1e9
#: Extra shortest free rotation (s) while candidates are ranked with the search integrator.
COARSE_MARGIN = 1e-3
#: The paper's acceleration limit of the active joint (Sec. 5), rad/s².
PAPER_MAX_ACC = 4.0 * np.pi


@dataclass(frozen=True)
class Connection:
    """The joining of Swing A and Swing B for a batch of intermediate postures (Eq. 9–11).

    All arrays have shape (B,); ``ok`` marks the candidates meeting the sign condition.
    Times in s, rates in rad/s, angles in rad.
    """

    theta_pA: np.ndarray
    rate_pA: np.ndarray  # dθ_pA/ds, i.e. θ̇_pA for κ_A = 1
    theta_pB: np.ndarray
    rate_pB: np.ndarray  # dθ_pB/ds, i.e. θ̇_pB for κ_B = 1
    ok: np.ndarray
    kappa_a: np.ndarray
    kappa_b: np.ndarray
    swing_a: np.ndarray
    free: np.ndarray
    swing_b: np.ndarray
    total: np.ndarray
    turns: np.ndarray  # n with θ_pA + ω·pause = θ_pB + 2πn


def connect(
    theta_pA: np.ndarray,
    rate_pA: np.ndarray,
    theta_pB: np.ndarray,
    rate_pB: np.ndarray,
    kappa_a_max: np.ndarray,
    kappa_b_max: np.ndarray,
    wrap: bool = True,
    min_free: float = 0.0,
) -> Connection:
    """Eq. 9–11 and the free-rotation pause, vectorised over candidates.

    ``kappa_*_max`` are the largest factors each swing's limits allow (inf for no motion).
    A candidate is ``ok`` when the rates have the same (non-zero) sign and both factors are
    finite and positive; otherwise its times are inf. With ``wrap=False`` (a passive joint
    with position limits) the free rotation may not pass through 2π: the passive joint must
    already be heading from θ_pA towards θ_pB. ``min_free`` (s) is the shortest free
    rotation allowed: a shorter one waits for the next passage through θ_pB (one more turn),
    or, for a passive joint with limits, rules the candidate out. A margin there keeps a
    feedback controller from missing the passage when the arm arrives early (Sec. 4).
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = rate_pB / rate_pA  # κ_A / κ_B, Eq. 11
        kappa_b = np.minimum(kappa_b_max, kappa_a_max / ratio)
        kappa_a = ratio * kappa_b
        ok = (
            (rate_pA * rate_pB > 0)
            & np.isfinite(ratio)
            & np.isfinite(kappa_a) & np.isfinite(kappa_b)
            & (kappa_a > 0) & (kappa_b > 0)
        )
        omega = kappa_a * rate_pA
        ahead = np.sign(omega) * (theta_pB - theta_pA)
        if wrap:
            gap = np.mod(ahead, TWO_PI)
            gap = np.where(TWO_PI - gap < 1e-12, 0.0, gap)
        else:
            ok &= ahead >= -1e-12
            gap = np.maximum(ahead, 0.0)
        free = gap / np.abs(omega)
        if min_free > 0:
            short = free < min_free
            if wrap:
                free = np.where(short, free + TWO_PI / np.abs(omega), free)
            else:
                ok &= ~short
        turns = np.round((theta_pA + omega * free - theta_pB) / TWO_PI)
        t_a, t_b = 1.0 / kappa_a, 1.0 / kappa_b
        # A factor may underflow, or a rate be so small that the motion would outlast any
        # use (MAX_TOTAL): then there is no plan.
        ok &= np.isfinite(t_a + free + t_b) & (t_a + free + t_b < MAX_TOTAL)
        inf = np.full_like(free, np.inf)
        return Connection(
            theta_pA=theta_pA, rate_pA=rate_pA, theta_pB=theta_pB, rate_pB=rate_pB, ok=ok,
            kappa_a=np.where(ok, kappa_a, np.nan), kappa_b=np.where(ok, kappa_b, np.nan),
            swing_a=np.where(ok, t_a, inf), free=np.where(ok, free, inf),
            swing_b=np.where(ok, t_b, inf), total=np.where(ok, t_a + free + t_b, inf),
            turns=np.where(ok, turns, 0).astype(int),
        )


#: Swing A from a fixed start is the same for every goal of a map (Sec. 5's Fig. 4), so a
#: sweep integrates it once: the robot keeps this many Swing A batches.
_SWING_A_CACHE_SIZE = 4


def _swing_jobs(robot: UnderactuatedRobot, jobs: list[SwingJob], integrator: Integrator,
                table: bool, batched: bool = True, threads: int = 1) -> list[PassivePath]:
    """Integrate the jobs together (one Pinocchio call per stage for all of them). Swing A of
    a large batch is cached: it is the same for every goal of a map."""
    keys: list[tuple[object, ...] | None] = []
    for j in jobs:
        sw = j.swing
        big = not j.backward and sw.end.shape[0] >= 32
        keys.append((float(np.asarray(j.theta_rest).flat[0]), sw.start.tobytes(),
                     sw.end.tobytes(), repr(integrator), table, repr(sw.profile), batched)
                    if big else None)
    cache = robot.swing_a_cache
    out: list[PassivePath | None] = [
        cache[k].rows(slice(None)) if k is not None and k in cache else None for k in keys]
    todo = [i for i, o in enumerate(out) if o is None]
    if todo:
        done = integrate_swings(robot, [jobs[i] for i in todo], integrator=integrator,
                                table=table, batched=batched, threads=threads)
        for i, path in zip(todo, done):
            out[i] = path
            if keys[i] is not None:
                if len(cache) >= _SWING_A_CACHE_SIZE:
                    cache.pop(next(iter(cache)))
                cache[keys[i]] = path
    return out  # type: ignore[return-value]


def _mask(conn: Connection, keep: np.ndarray) -> Connection:
    """The connection with the candidates outside ``keep`` marked infeasible."""
    inf = np.where(keep, 0.0, np.inf)
    return Connection(
        theta_pA=conn.theta_pA, rate_pA=conn.rate_pA, theta_pB=conn.theta_pB,
        rate_pB=conn.rate_pB, ok=conn.ok & keep, kappa_a=np.where(keep, conn.kappa_a, np.nan),
        kappa_b=np.where(keep, conn.kappa_b, np.nan), swing_a=conn.swing_a + inf,
        free=conn.free + inf, swing_b=conn.swing_b + inf, total=conn.total + inf,
        turns=np.where(keep, conn.turns, 0),
    )


@dataclass(frozen=True)
class Ends:
    """The passive joint where Swing A ends and Swing B starts, for a batch of B postures.

    ``mid`` (B, n-1) rad; ``theta_p*`` rad and ``rate_p*`` (dθ_p/ds at κ = 1) rad, (B,);
    ``kappa_*_max`` the largest factors every limit allows (1/s, inf for no motion);
    ``inside`` the position limits along both swings; the swings' s-tables.
    """

    mid: np.ndarray
    theta_pA: np.ndarray
    rate_pA: np.ndarray
    theta_pB: np.ndarray
    rate_pB: np.ndarray
    kappa_a_max: np.ndarray
    kappa_b_max: np.ndarray
    inside: np.ndarray
    path_a: PassivePath
    path_b: PassivePath
    #: Swing A's own bound (without the free rotation's) and each swing's position check.
    kappa_a_swing: np.ndarray | None = None
    inside_a: np.ndarray | None = None
    inside_b: np.ndarray | None = None


@dataclass
class Problem:
    """One positioning problem: robot, start and goal (joint angles), limits and integrator."""

    robot: UnderactuatedRobot
    start: np.ndarray
    goal: np.ndarray
    limits: Limits
    integrator: Integrator = field(default_factory=RK4)
    #: The timing profiles of Swing A and Swing B.
    profiles: tuple[Profile, Profile] = (CYCLOID, CYCLOID)
    #: A cheaper integrator for ranking candidates (None: always ``integrator``).
    search_integrator: Integrator | None = None
    #: Batched Pinocchio calls (default) or the plain loop (benchmarks).
    batched: bool = True
    #: Shortest free rotation allowed, s (see :func:`connect`).
    min_free: float = 0.0
    #: Threads of each batched Pinocchio call.
    threads: int = 1
    evaluations: int = 0  # Eq. 8 evaluations spent so far

    @property
    def start_a(self) -> np.ndarray:
        return self.start[self.robot.a]

    @property
    def goal_a(self) -> np.ndarray:
        return self.goal[self.robot.a]

    def swings(self, mid: np.ndarray, profile_a: Profile | None = None,
               profile_b: Profile | None = None) -> tuple[Swing, Swing]:
        """Swing A (start -> mid) and Swing B (mid -> goal) for a batch of postures (B, n-1),
        with the problem's profiles unless others are given."""
        B = mid.shape[0]
        a = Swing(np.broadcast_to(self.start_a, mid.shape), mid, profile_a or self.profiles[0])
        b = Swing(mid, np.broadcast_to(self.goal_a, mid.shape), profile_b or self.profiles[1])
        assert a.start.shape == (B, mid.shape[1])
        return a, b

    @property
    def wrap(self) -> bool:
        """The passive joint may turn through 2π (no position limits: the paper's case)."""
        p = self.robot.p
        return not (np.isfinite(self.limits.lower[p]) or np.isfinite(self.limits.upper[p]))

    def ends(self, mid: np.ndarray, *, table: bool = False, coarse: bool = False) -> Ends:
        """Integrate both swings of every candidate posture in one batch: the passive joint's
        state where the swings meet and the largest factors the limits allow
        (:mod:`nonholo.limits`). ``coarse`` uses the search integrator."""
        return self.ends_many([(mid, *self.profiles)], table=table, coarse=coarse)[0]

    def ends_many(self, groups: list[tuple[np.ndarray, Profile, Profile]], *,
                  table: bool = False, coarse: bool = False) -> list[Ends]:
        """:meth:`ends` for several batches of postures, each with its own profiles for Swing
        A and Swing B, all integrated together."""
        integrator = (self.search_integrator if coarse and self.search_integrator is not None
                      else self.integrator)
        r, lim = self.robot, self.limits
        p = r.p
        # velocity, torque and passive-position limits are read off the swings' tables
        need_table = (table or not self.wrap or np.isfinite(lim.velocity[p])
                      or bool(np.isfinite(lim.torque).any()))
        mids = [np.atleast_2d(np.asarray(m, dtype=float)) for m, _, _ in groups]
        swings = [self.swings(m, pa, pb) for m, (_, pa, pb) in zip(mids, groups)]
        jobs = []
        for m, (sw_a, sw_b) in zip(mids, swings):
            jobs += [SwingJob(sw_a, np.full(m.shape[0], self.start[p])),
                     SwingJob(sw_b, np.full(m.shape[0], self.goal[p]), backward=True)]
        paths = _swing_jobs(r, jobs, integrator, need_table, self.batched, self.threads)
        out = []
        for i, (m, (sw_a, sw_b)) in enumerate(zip(mids, swings)):
            path_a, path_b = paths[2 * i], paths[2 * i + 1]
            self.evaluations += path_a.evaluations + path_b.evaluations
            th_a, rate_a = path_a.theta[:, -1], path_a.dtheta[:, -1]
            th_b, rate_b = path_b.theta[:, 0], path_b.dtheta[:, 0]
            k_sw = swing_kappa_max(r, lim, sw_a, path_a)
            k_a = np.minimum(k_sw, free_kappa_max(r, lim, m, th_a, rate_a, th_b, self.wrap))
            k_b = swing_kappa_max(r, lim, sw_b, path_b)
            in_a, in_b = positions_ok(r, lim, m, path_a), positions_ok(r, lim, m, path_b)
            out.append(Ends(m, th_a, rate_a, th_b, rate_b, k_a, k_b, in_a & in_b, path_a,
                            path_b, kappa_a_swing=k_sw, inside_a=in_a, inside_b=in_b))
        return out

    def connect(self, e: Ends, margin: float = 0.0) -> Connection:
        """Eq. 9–11 on the swings' ends, within the position limits; ``margin`` (s) lengthens
        the shortest free rotation allowed."""
        conn = connect(e.theta_pA, e.rate_pA, e.theta_pB, e.rate_pB, e.kappa_a_max,
                       e.kappa_b_max, wrap=self.wrap, min_free=self.min_free + margin)
        return conn if e.inside.all() else _mask(conn, e.inside)

    def evaluate(self, mid: np.ndarray, *, table: bool = False, coarse: bool = False
                 ) -> tuple[Connection, PassivePath, PassivePath]:
        """Integrate and connect a batch of candidate postures (:meth:`ends`, :meth:`connect`).

        With ``coarse``, the shortest free rotation is :data:`COARSE_MARGIN` longer: the search
        integrator's error would otherwise let a posture whose free rotation vanishes pass, and
        integrated accurately it may have to wait a full turn."""
        e = self.ends(mid, table=table, coarse=coarse)
        return self.connect(e, COARSE_MARGIN if coarse else 0.0), e.path_a, e.path_b

    def total(self, mid: np.ndarray, coarse: bool = False) -> np.ndarray:
        """Total positioning time of each candidate (inf where the sign condition fails)."""
        return self.evaluate(mid, coarse=coarse)[0].total


@dataclass(frozen=True)
class SearchReport:
    """What the search over θ_am looked at."""

    method: str
    candidates: int
    feasible: int  # candidates meeting the sign condition
    best_grid_total: float  # s, best candidate before refinement (predicted, one joint)
    refined_total: float  # s
    evaluations: int  # Eq. 8 evaluations (items), search and refinement


def _grid_candidates(problem: Problem, span: float, step: float) -> np.ndarray:
    k = np.arange(-int(round(span / step)), int(round(span / step)) + 1)
    k = k[k != 0]
    return problem.start_a[None, :] + (k * step)[:, None]


def _sobol_candidates(problem: Problem, count: int, span: float, seed: int) -> np.ndarray:
    na = problem.start_a.size
    robot = problem.robot
    lo = np.maximum(problem.start_a - span, robot.lower[robot.a])
    hi = np.minimum(problem.start_a + span, robot.upper[robot.a])
    m = int(np.ceil(np.log2(max(count, 2))))
    pts = qmc.Sobol(d=na, scramble=True, seed=seed).random_base2(m)
    return lo + pts * (hi - lo)


#: The cheap one-joint search (:func:`_search_1d`): node spacing (rad) and grid density.
_NODE_STEP = np.pi / 36.0
_DENSITY = 16
#: Distances (rad) short of a located edge at which :func:`_search_1d` takes finalists.
_EDGE_BACKOFF = (3e-5, 1e-4, 3e-4, 1e-3)


def _take(conn: Connection, i: int) -> Connection:
    """Candidate ``i`` of a connection, as a batch of one."""
    return Connection(**{f.name: getattr(conn, f.name)[i:i + 1] for f in fields(conn)})


def _local_minima(total: np.ndarray) -> np.ndarray:
    """Indices of the finite local minima of a 1-D array, best first."""
    t = np.where(np.isfinite(total), total, np.inf)
    left = np.concatenate([[np.inf], t[:-1]])
    right = np.concatenate([t[1:], [np.inf]])
    idx = np.flatnonzero(np.isfinite(t) & (t <= left) & (t <= right))
    return idx[np.argsort(t[idx], kind="stable")]


@dataclass(frozen=True)
class _Search1D:
    """What :func:`_search_1d` found: the accurate ends of its finalists, their connection,
    the best one's index, and the size of the interpolated set."""

    ends: Ends
    conn: Connection
    best: int
    assessed: int
    feasible: int
    grid_total: float  # the best predicted total on the paper's grid (every ``density``-th)
    profiles: tuple[Profile, Profile] = (CYCLOID, CYCLOID)  # the best one's


def _search_1d(problem: Problem, span: float, step: float, node_step: float,
               density: int, minima: int,
               variants: list[tuple[Profile, Profile]] | None = None) -> _Search1D | None:
    """One active joint: the search θ_a0 ± span at ``step`` (the paper's), made cheap.

    θ_pA, dθ_pA/ds, θ_pB and dθ_pB/ds are smooth functions of the intermediate posture θ_am
    (the solutions of Eq. 8 depend smoothly on the swing's end), so they are integrated with
    the search integrator at nodes ``node_step`` apart only, and interpolated (cubic splines)
    onto a grid ``density`` times finer than ``step``. The factors' limits other than the
    closed-form ones (acceleration, velocity and jerk of the active joint, Sec. 5) are
    interpolated as ratios to them. Eq. 9–11 on that grid ranks the postures. The ``minima``
    best local minima, their neighbours and, next to an edge of the free rotation, points just
    short of the edge are then integrated again with the plan's integrator, in one batch, and
    the best of those is the answer. None if no finalist meets the sign condition.

    ``variants`` (default: the problem's profiles) are (Swing A, Swing B) profile pairs: Swing
    A of the i-th and Swing B of the j-th are independent, so every pairing (i, j) is ranked
    from the swings of the variants alone (the profiles' joint optimisation).
    """
    from scipy.interpolate import CubicSpline

    r = problem.robot
    variants = variants or [problem.profiles]
    G = len(variants)
    x0 = float(problem.start_a[0])
    lo, hi = r.lower[r.a][0], r.upper[r.a][0]
    a, b = max(-span, lo - x0), min(span, hi - x0)
    m = max(4, int(np.ceil((b - a) / node_step)))
    nodes = np.linspace(a, b, m + 1)
    ends = problem.ends_many([(x0 + nodes[:, None], pa, pb) for pa, pb in variants],
                             coarse=True)
    xg = problem.goal_a[0] - x0
    lim = problem.limits
    k = np.arange(np.ceil(a / step * density), np.floor(b / step * density) + 1)
    k = k[k != 0]
    fine = k * (step / density)
    F = fine.size

    def bound(prof: Profile, d: np.ndarray) -> np.ndarray:  # the closed-form κ bound
        return closed_kappa_max(r, lim, d[:, None], prof)

    def ratio(k_all: np.ndarray, k_closed: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            q = np.where(np.isfinite(k_closed) & (k_closed > 0), k_all / k_closed, 1.0)
        return np.clip(np.nan_to_num(q, nan=1.0), 0.0, 1.0)

    # Every variant's swings on the fine grid: Swing A from row i, Swing B from row j.
    th_a, rate_a, k_a, in_a = (np.empty((G, F)) for _ in range(4))
    th_b, rate_b, k_b, in_b = (np.empty((G, F)) for _ in range(4))
    for g, ((pa, pb), e) in enumerate(zip(variants, ends)):
        spl = CubicSpline(nodes, np.stack([e.theta_pA, e.rate_pA, e.theta_pB, e.rate_pB], 1))
        th_a[g], rate_a[g], th_b[g], rate_b[g] = spl(fine).T
        k_a[g] = bound(pa, fine) * np.interp(fine, nodes,
                                             ratio(e.kappa_a_swing, bound(pa, nodes)))
        k_b[g] = bound(pb, xg - fine) * np.interp(fine, nodes,
                                                  ratio(e.kappa_b_max, bound(pb, xg - nodes)))
        in_a[g] = np.interp(fine, nodes, e.inside_a.astype(float))
        in_b[g] = np.interp(fine, nodes, e.inside_b.astype(float))
    vp = lim.velocity[r.p]
    if np.isfinite(vp):  # the free rotation's passive velocity limit (its torques: later)
        with np.errstate(divide="ignore"):
            k_a = np.minimum(k_a, vp / np.abs(rate_a))
    # All pairings at once: (G_A, G_B, F).
    pred = connect(th_a[:, None], rate_a[:, None], th_b[None], rate_b[None], k_a[:, None],
                   k_b[None], wrap=problem.wrap, min_free=problem.min_free)
    inside = (in_a[:, None] > 1 - 1e-9) & (in_b[None] > 1 - 1e-9)
    total = np.where(inside, pred.total, np.inf)
    feasible = int(np.isfinite(total).sum())
    if feasible == 0:
        return None
    # Finalists: each of the best local minima, its neighbours, and, where it lies next to
    # an edge (the free rotation shrinking to min_free, beyond which it waits a turn more or
    # is infeasible), points just short of the edge located on the splines: the optimum is
    # often there.
    omega = pred.kappa_a * np.broadcast_to(rate_a[:, None], total.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        ahead = np.sign(omega) * (th_b[None] - th_a[:, None])
    minima_all = [(total[ga, gb, i], ga, gb, i) for ga in range(G) for gb in range(G)
                  for i in _local_minima(total[ga, gb])[:minima]]
    picks: dict[tuple[int, int], list[float]] = {}
    for _, ga, gb, i in sorted(minima_all)[:minima]:
        row_w, row_h = omega[ga, gb], ahead[ga, gb]
        pick = picks.setdefault((ga, gb), [])
        pick.append(fine[i])
        at_edge = False
        branch = np.floor(row_h[i] / TWO_PI + 1e-12) if problem.wrap else 0.0
        for j in (i - 1, i + 1):
            if not (0 <= j < F) or not np.isfinite(row_w[j]) or row_w[j] == 0:
                continue
            e_i = (row_h[i] - TWO_PI * branch) / abs(row_w[i]) - problem.min_free
            e_j = (row_h[j] - TWO_PI * branch) / abs(row_w[j]) - problem.min_free
            if e_i >= 0 > e_j:
                edge = fine[i] + e_i / (e_i - e_j) * (fine[j] - fine[i])
                towards = np.sign(fine[i] - fine[j])
                pick += [edge + towards * d for d in _EDGE_BACKOFF]
                at_edge = True
        if not at_edge:  # a smooth minimum: its neighbours bracket it
            pick += [fine[j] for j in (i - 1, i + 1) if 0 <= j < F]
    keys = list(picks)
    fins = problem.ends_many([(x0 + np.unique(picks[key])[:, None], variants[key[0]][0],
                               variants[key[1]][1]) for key in keys], table=True)
    best: tuple[float, int, int] = (np.inf, -1, -1)
    conns = [problem.connect(f) for f in fins]
    for gi, c in enumerate(conns):
        i = int(np.argmin(c.total))
        if c.total[i] < best[0]:
            best = (float(c.total[i]), gi, i)
    if not np.isfinite(best[0]):
        return None
    _, gi, i = best
    on_grid = np.mod(k, density) == 0
    return _Search1D(ends=fins[gi], conn=conns[gi], best=i, assessed=F * G * G,
                     feasible=feasible,
                     grid_total=float(np.min(total[..., on_grid], initial=np.inf)),
                     profiles=(variants[keys[gi][0]][0], variants[keys[gi][1]][1]))


def _refine_nd(problem: Problem, starts: np.ndarray, start_totals: np.ndarray, step: float,
               iterations: int = 30, min_step: float = 1e-3, seed: int = 0,
               coarse: bool = False, scales: tuple[float, ...] = (1.0, 0.25),
               random_dirs: int | None = None) -> tuple[np.ndarray, float]:
    """Batched multi-start, multi-scale pattern search for several active joints.

    Every start keeps a step h. Each iteration evaluates, for every start still running and
    all in one batch, ±h along each joint and ``random_dirs`` (default 2(n-1)) fresh random
    unit directions, each at the lengths h·``scales``. A start moves to its best improvement
    and sets h to twice the length that found it (at most ``step``); when nothing improves, h
    shrinks by 3/min(scales). A start stops when h < ``min_step`` (rad). Returns the best
    posture found: never worse than the best start.
    """
    k, na = starts.shape
    rng = np.random.default_rng(seed)
    robot = problem.robot
    lo, hi = robot.lower[robot.a], robot.upper[robot.a]
    sc = np.asarray(scales, dtype=float)
    n_rand = 2 * na if random_dirs is None else int(random_dirs)
    centres, totals = starts.copy(), start_totals.astype(float).copy()
    h = np.full(k, step)
    for _ in range(iterations):
        running = np.flatnonzero(h >= min_step)
        if running.size == 0:
            break
        extra = rng.normal(size=(n_rand, na))
        dirs = np.concatenate([np.eye(na), -np.eye(na),
                               extra / np.linalg.norm(extra, axis=1, keepdims=True)])
        m = sc.size * len(dirs)
        unit = np.tile(dirs, (sc.size, 1))
        lengths = h[running][:, None] * np.repeat(sc, len(dirs))[None, :]  # (r, m)
        cands = np.clip(centres[running][:, None, :] + lengths[..., None] * unit[None], lo, hi)
        got = problem.total(cands.reshape(-1, na), coarse).reshape(running.size, m)
        best = np.argmin(got, axis=1)
        for j, i in enumerate(running):
            if got[j, best[j]] < totals[i]:
                centres[i], totals[i] = cands[j, best[j]], got[j, best[j]]
                h[i] = min(step, 2.0 * lengths[j, best[j]])
            else:
                h[i] *= sc.min() / 3.0
    i = int(np.argmin(totals))
    return centres[i], float(totals[i])


def _polish_scipy(problem: Problem, best: np.ndarray, total: float, step: float,
                  coarse: bool, max_evaluations: int = 24) -> tuple[np.ndarray, float]:
    """Local refinement of the total time with ``scipy.optimize.minimize`` (Nelder–Mead, a
    simplex of size ``step`` around ``best``), after the batched pattern search. Candidates
    failing the sign condition or the limits count as +inf; never returns a worse posture."""
    from scipy.optimize import minimize

    na = best.size
    simplex = np.vstack([best, best + step * np.eye(na)])

    def fun(x: np.ndarray) -> float:
        return float(problem.total(x[None], coarse)[0])

    res = minimize(fun, best, method="Nelder-Mead",
                   options={"initial_simplex": simplex, "maxfev": max_evaluations,
                            "xatol": 1e-5, "fatol": 1e-7})
    if np.isfinite(res.fun) and res.fun < total:
        return np.asarray(res.x, dtype=float), float(res.fun)
    return best, total


def _profile_pair(profile: Profile | str | tuple[Profile | str, Profile | str]
                  ) -> tuple[Profile, Profile]:
    """The (Swing A, Swing B) profiles of a ``profile`` argument: one for both, or a pair."""
    def one(p: Profile | str) -> Profile:
        return make_profile(p) if isinstance(p, str) else p
    if isinstance(profile, tuple):
        if len(profile) != 2:
            raise InputError(f"profile: give one profile or a pair (Swing A, Swing B), "
                             f"got {len(profile)}")
        return one(profile[0]), one(profile[1])
    return one(profile), one(profile)


def _family_grid(family: type, centre: Profile | None = None, level: int = 0) -> list[Profile]:
    """Profiles of a family to rank: a coarse grid of its parameters with the cycloid
    (level 0), or a finer grid around ``centre`` (level 1)."""
    if family is Cycloid or isinstance(centre, Cycloid) and level == 1:
        return [CYCLOID]
    if level == 0:  # the paper's cycloid competes too
        return [CYCLOID, *_family_grid(family, None, -1)]
    sig = (np.linspace(0.3, 0.7, 5) if level < 0
           else np.clip(centre.sigma + np.linspace(-0.05, 0.05, 5 if family is BangBang else 3),
                        0.05, 0.95))
    if family is BangBang:
        return [BangBang(float(s)) for s in np.unique(sig)]
    rho = (np.array([0.3, 0.6, 1.0]) if level < 0
           else np.clip(centre.rho + np.linspace(-0.125, 0.125, 3), 0.05, 1.0))
    return [Trapezoid(float(s), float(q)) for s in np.unique(sig) for q in np.unique(rho)]


def _optimise_profiles_at(problem: Problem, mid: np.ndarray, family: type,
                          profiles: tuple[Profile, Profile]) -> tuple[Profile, Profile]:
    """At a fixed intermediate posture, the family's profile pair of least total time: every
    Swing A of a grid against every Swing B (integrated once each, in one batch), twice (a
    coarse grid, then a finer one around the best); never worse than ``profiles``."""
    best = profiles
    for level in (0, 1):
        grid_a = _family_grid(family, best[0], level) + [best[0]]
        grid_b = _family_grid(family, best[1], level) + [best[1]]
        G = max(len(grid_a), len(grid_b))
        grid_a += [grid_a[-1]] * (G - len(grid_a))
        grid_b += [grid_b[-1]] * (G - len(grid_b))
        ends = problem.ends_many([(mid[None], pa, pb) for pa, pb in zip(grid_a, grid_b)],
                                 coarse=True)
        col = lambda name: np.array([getattr(e, name)[0] for e in ends])  # noqa: E731
        conn = connect(col("theta_pA")[:, None], col("rate_pA")[:, None],
                       col("theta_pB")[None], col("rate_pB")[None],
                       col("kappa_a_swing")[:, None], col("kappa_b_max")[None],
                       wrap=problem.wrap, min_free=problem.min_free + COARSE_MARGIN)
        ok = col("inside_a")[:, None] & col("inside_b")[None]
        total = np.where(ok, conn.total, np.inf)
        i, j = np.unravel_index(int(np.argmin(total)), total.shape)
        if np.isfinite(total[i, j]):
            best = (grid_a[i], grid_b[j])
    return best


def plan(
    robot: UnderactuatedRobot,
    start: Any,
    goal: Any,
    *,
    max_acc: Any = PAPER_MAX_ACC,
    torque_limits: Any = "urdf",
    velocity_limits: Any = "urdf",
    integrator: Integrator | None = None,
    span: float = np.pi,
    step: float = np.pi / 180.0,
    candidates: int = 256,
    seed: int = 0,
    starts: int = 2,
    refine: bool = True,
    search_steps: int | None = None,
    finalists: int = 8,
    batched: bool = True,
    min_free: float = 0.0,
    threads: int = 1,
    profile: Profile | str | tuple[Profile | str, Profile | str] = CYCLOID,
    optimize_profiles: bool = False,
    max_jerk: Any = None,
    verify: bool = True,
) -> Plan:
    """Plan a rest-to-rest positioning from ``start`` to ``goal`` (Sec. 3).

    Args:
        robot: The manipulator with its passive joint.
        start, goal: Joint angles (n,), rad, model order, passive joint included.
        max_acc: Peak |θ̈_a| per active joint (scalar or (n-1,)), rad/s². Default 4π (Sec. 5);
            URDFs carry no acceleration limits.
        torque_limits: ``"urdf"`` (default: the URDF efforts of the active joints; none where
            the URDF gives none or 0), None (unlimited), or N m per active joint (scalar or
            (n-1,)). Checked in closed form along both swings and the free rotation.
        velocity_limits: ``"urdf"`` (default: the URDF velocities; none where it gives none
            or 0), None, or rad/s per joint ((n,) or scalar), passive joint included.
        integrator: :class:`~nonholo.integrate.RK4` (default, :data:`DEFAULT_STEPS` steps)
            or :class:`~nonholo.integrate.Adaptive`.
        span, step: The one-active-joint search θ_a0 ± span at ``step`` (rad; paper: π, π/180).
        candidates: Size of the Sobol set for several active joints.
        seed: Seed of the Sobol set and of the refinement (deterministic for a given seed).
        starts: Number of best Sobol candidates refined (together, in one batch).
        refine: The fast search (default). One active joint: the swings are integrated at
            5° nodes with RK4 at ``search_steps``, splined onto a grid 16 times finer than
            ``step``, and the best local minima (with points just short of their edges) are
            integrated in full (:func:`_search_1d`). Several: the Sobol set is ranked with
            RK4 at ``search_steps``, the best ``starts`` are refined (pattern search, then
            Nelder–Mead), and the refined posture with the ``finalists`` best candidates is
            integrated in full. ``refine=False`` integrates every candidate with
            ``integrator``: the paper's exhaustive search (``--search grid``), the reference.
        search_steps: RK4 steps of the fast search's ranking (default: 32 for one active
            joint, whose splines need the accuracy; 16 for several).
        finalists: Sobol candidates integrated in full after the ranking (several joints).
        batched: One batched Pinocchio call per integrator stage for all candidates
            (default), or the plain loop over candidates (same numbers; for benchmarks).
        min_free: Shortest free rotation, s (default 0). The time-optimal plan often has
            almost none, which a feedback controller under errors may miss (then it waits a
            full turn); a margin such as 0.05 s costs little and avoids that.
        threads: Threads of each batched Pinocchio call (``rneaInParallel``). 1 by default:
            on 2 cores a second thread gains little for the small batches of the fast
            search, and a map already runs one process per core (benchmarks/bench_map.py).
        profile: The swings' timing (:mod:`nonholo.profiles`): a profile or a family name
            (``"cycloid"``, the paper's, default; ``"bangbang"``; ``"trapezoid"``) for both
            swings, or a pair (Swing A, Swing B).
        optimize_profiles: Optimise the total time over θ_am and each swing's profile
            parameters (end of Sec. 3.2), within the family of ``profile``; for the cycloid,
            which has none, the bang-bang family (the trapezoidal one under ``max_jerk``).
        max_jerk: Peak jerk of the active joints, rad/s³ (scalar or (n-1,)); default none.
        verify: Compute the plan's checks (passive torque residual, independent simulation).

    Raises:
        InputError: bad angles or limits. NoPlanError: no posture meets the sign condition.
    """
    start = robot.check_angles(start, "start")
    goal = robot.check_angles(goal, "goal")
    for name, value in (("span", span), ("step", step)):
        if not (isinstance(value, (int, float, np.floating)) and np.isfinite(value)
                and value > 0):
            raise InputError(f"the search {name} must be a positive angle in rad, got {value!r}")
    for name, value in (("candidates", candidates), ("starts", starts),
                        ("finalists", finalists), ("threads", threads),
                        ("search_steps", 1 if search_steps is None else search_steps)):
        if not (isinstance(value, (int, np.integer)) and value >= 1):
            raise InputError(f"{name} must be a whole number of at least 1, got {value!r}")
    if np.array_equal(start, goal):
        raise InputError("start equals goal: the arm is already there, nothing to plan")
    limits = make_limits(robot, max_acc, torque_limits=torque_limits,
                         velocity_limits=velocity_limits, jerk_limits=max_jerk)
    profiles = _profile_pair(profile)
    family = type(profiles[0])
    if max_jerk is not None and not optimize_profiles:
        for pr in profiles:
            if not np.isfinite(pr.peak_dddf):
                raise InputError(f"the {pr.name} profile's jerk is unbounded, so no plan meets "
                                 "a jerk limit: use the trapezoid profile (--profile trapezoid)")
    if optimize_profiles:
        if not refine:
            raise InputError("optimize_profiles needs the fast search: drop refine=False "
                             "(--search grid)")
        if family is Cycloid:
            family = Trapezoid if max_jerk is not None else BangBang
            profiles = (family(), family())
        elif type(profiles[1]) is not family:
            raise InputError("optimize_profiles needs one family for both swings, got "
                             f"{profiles[0].name} and {profiles[1].name}")
    check_within(robot, limits, start, "start")
    check_within(robot, limits, goal, "goal")
    integrator = integrator if integrator is not None else RK4(DEFAULT_STEPS)
    coarse_integrator = None
    if search_steps is None:
        search_steps = SEARCH_STEPS_1D if robot.a.size == 1 else SEARCH_STEPS_ND
    if refine and not (
            isinstance(integrator, RK4) and integrator.steps <= search_steps):
        coarse_integrator = RK4(int(search_steps))
    coarse = coarse_integrator is not None
    if not (np.isfinite(min_free) and min_free >= 0):
        raise InputError(f"min_free must be a non-negative time in s, got {min_free}")
    problem = Problem(robot, start, goal, limits, integrator, profiles=profiles,
                      search_integrator=coarse_integrator, batched=batched,
                      min_free=float(min_free), threads=int(threads))
    na = robot.a.size
    if na == 1 and refine:
        if optimize_profiles:
            # The cycloid's own search, then every pairing of a parameter grid (the cycloid
            # among them), then a finer grid around the best: the best of the three, so never
            # worse than the paper's profile.
            tries = [_search_1d(problem, span, step, _NODE_STEP, _DENSITY, minima=2,
                                variants=[(CYCLOID, CYCLOID)])]
            grid = _family_grid(family)
            tries.append(_search_1d(problem, span, step, _NODE_STEP, _DENSITY // 4, minima=4,
                                    variants=list(zip(grid, grid))))
            if tries[-1] is not None:
                ga, gb = (_family_grid(family, c, 1) for c in tries[-1].profiles)
                G = max(len(ga), len(gb))
                ga, gb = ga + [ga[-1]] * (G - len(ga)), gb + [gb[-1]] * (G - len(gb))
                tries.append(_search_1d(problem, span, step, _NODE_STEP, _DENSITY, minima=4,
                                        variants=list(zip(ga, gb))))
            tries = [t for t in tries if t is not None]
            found = min(tries, key=lambda t: t.conn.total[t.best]) if tries else None
        else:
            found = _search_1d(problem, span, step, _NODE_STEP, _DENSITY, minima=2)
        if found is not None:
            i = found.best
            conn = _take(found.conn, i)
            method = (f"grid ±{span:.4g} rad at {step:.4g} rad: RK4 {search_steps} at "
                      f"{_NODE_STEP:.4g} rad, splined to {found.assessed} postures, "
                      f"{found.conn.total.size} finalists integrated in full")
            report = SearchReport(method=method, candidates=found.assessed,
                                  feasible=found.feasible,
                                  best_grid_total=found.grid_total,
                                  refined_total=float(conn.total[0]),
                                  evaluations=problem.evaluations)
            result = Plan._build(problem, found.ends.mid[i], conn,
                                 found.ends.path_a.rows(slice(i, i + 1)),
                                 found.ends.path_b.rows(slice(i, i + 1)), report,
                                 found.profiles)
            return _finish(result, verify, problem, _grid_candidates(problem, span, step))
        # Nothing found by the cheap search (rare): the exhaustive one decides.
        problem.search_integrator, coarse, refine = None, False, False
    if na == 1:
        method = f"grid ±{span:.4g} rad at {step:.4g} rad"
        cands = _grid_candidates(problem, span, step)
    else:
        method = f"sobol {candidates} in ±{span:.4g} rad (seed {seed})"
        cands = _sobol_candidates(problem, candidates, span, seed)
    if coarse:
        method += f", ranked with RK4 {search_steps}"
    totals = problem.total(cands, coarse)
    feasible = int(np.isfinite(totals).sum())
    if feasible == 0:
        raise NoPlanError(
            f"no intermediate posture among {len(cands)} ({method}) gives passive rates of the "
            "same sign after Swing A and before Swing B (the sign condition of Sec. 3.2): "
            "this goal cannot be reached with two swings from this start within the limits; "
            "try another start or goal, wider limits, or a wider search"
        )
    order = np.argsort(totals)
    i = int(order[0])
    best, best_total = cands[i], float(totals[i])
    if refine:
        k = order[: min(starts, feasible)]
        best, t_nd = _refine_nd(problem, cands[k], totals[k], 0.125 * span, seed=seed,
                                coarse=coarse)
        best, _ = _polish_scipy(problem, best, t_nd, 1e-2, coarse)
        # Re-rank at full accuracy, in one batch: the refined posture and the best
        # candidates; the plan is built from the best of them.
        fin = np.concatenate([best[None], cands[order[: min(finalists, feasible)]]])
        e = problem.ends(fin, table=True)
        fin_conn = problem.connect(e)
        j = int(np.argmin(fin_conn.total))
        if not np.isfinite(fin_conn.total[j]):
            raise NoPlanError(
                f"the candidates of the search ({method}) fail the sign condition when "
                "integrated accurately; try a finer --steps or another goal"
            )
        mid, conn = fin[j], _take(fin_conn, j)
        path_a, path_b = e.path_a.rows(slice(j, j + 1)), e.path_b.rows(slice(j, j + 1))
        chosen = problem.profiles
        if optimize_profiles:
            # The profiles' parameters (and the cycloid) ranked at the posture found and
            # at the cycloid's own optimum, which may lie elsewhere.
            base = plan(robot, start, goal, max_acc=max_acc, torque_limits=torque_limits,
                        velocity_limits=velocity_limits, integrator=integrator,
                        span=span, step=step, candidates=candidates, seed=seed,
                        starts=starts, search_steps=search_steps, finalists=finalists,
                        batched=batched, min_free=min_free, threads=threads,
                        max_jerk=max_jerk, verify=False)
            for at in (mid, base.intermediate):
                pa, pb = _optimise_profiles_at(problem, at, family, problem.profiles)
                (e2,) = problem.ends_many([(at[None], pa, pb)], table=True)
                c2 = problem.connect(e2)
                if c2.total[0] < conn.total[0]:
                    mid, conn, path_a, path_b, chosen = (at, c2, e2.path_a, e2.path_b,
                                                         (pa, pb))
            method += f", then {family.__name__} profiles ranked at the best postures"
        report = SearchReport(method=method, candidates=len(cands), feasible=feasible,
                              best_grid_total=float(np.min(fin_conn.total[1:])),
                              refined_total=float(conn.total[0]),
                              evaluations=problem.evaluations)
        result = Plan._build(problem, mid, conn, path_a, path_b, report, chosen)
        return _finish(result, verify, problem, cands)
    conn, path_a, path_b = problem.evaluate(best[None], table=True)
    report = SearchReport(method=method, candidates=len(cands), feasible=feasible,
                          best_grid_total=best_total, refined_total=float(conn.total[0]),
                          evaluations=problem.evaluations)
    result = Plan._build(problem, best, conn, path_a, path_b, report)
    return _finish(result, verify, problem, cands)


#: A plan whose independent simulation ends farther than this from the goal (rad), or turning
#: faster than CHECK_RATE (rad/s), is refused rather than returned.
CHECK_ERROR = 1e-4
CHECK_RATE = 1e-3
#: The most samples a plan's check takes along the plan (residual; simulation output).
CHECK_SAMPLES = 200_000
#: How far (rad) another posture must be from one whose plan failed its check to be tried.
_RETRY_APART = 0.05


def _passes(c: Check) -> bool:
    return c.final_error <= CHECK_ERROR and c.final_rate <= CHECK_RATE


#: Other postures tried, best first, when the plan found fails its own check.
CHECK_RETRIES = 6


def _finish(result: Plan, verify: bool, problem: Problem, candidates: np.ndarray) -> Plan:
    """Verify the plan (when asked). When its own check fails (an open-loop unstable or
    sensitive motion, or too coarse an integrator), try the search's other candidate postures,
    integrated in full and best first, away from those that failed: the first verified one is
    the plan. If none passes, refuse: never a silently wrong plan."""
    if not verify:
        return result
    first = result.verify()
    if _passes(first):
        return result
    failed = [result.intermediate]
    cands = np.atleast_2d(candidates)
    if cands.size:
        conn, path_a, path_b = problem.evaluate(cands, table=True)
        for i in np.argsort(conn.total)[: 8 * CHECK_RETRIES]:
            if len(failed) > CHECK_RETRIES or not np.isfinite(conn.total[i]):
                break
            if min(np.linalg.norm(cands[i] - f) for f in failed) < _RETRY_APART:
                continue
            alt = Plan._build(problem, cands[i], _take(conn, int(i)),
                              path_a.rows(slice(i, i + 1)), path_b.rows(slice(i, i + 1)),
                              dataclasses.replace(result.search,
                                                  method=result.search.method + "; the best "
                                                  "plans failed their check, the next passed",
                                                  refined_total=float(conn.total[i])))
            if _passes(alt.verify()):
                return alt
            failed.append(cands[i])
    d = result.durations
    raise NoPlanError(
        f"the plan found fails its own check: the independent simulation ends "
        f"{first.final_error:.2g} rad from the goal and turning at {first.final_rate:.2g} rad/s "
        f"(allowed {CHECK_ERROR:g} rad, {CHECK_RATE:g} rad/s) after {d.total:.4g} s, "
        f"{d.free:.4g} s of it free rotation, and {len(failed) - 1} other postures failed too: "
        "the motion is open-loop unstable or too sensitive, or the integrator too coarse; try "
        "more integrator steps (--steps), a free-rotation margin (--min-free), or another goal"
    )


def _spline(path: PassivePath) -> PPoly:
    """Quintic Hermite interpolant of θ_p(s) through θ_p, dθ_p/ds, d²θ_p/ds² at the nodes
    (the first swing of the table), as a piecewise polynomial built in closed form."""
    return quintic_hermite(path.s, path.theta[0], path.dtheta[0], path.ddtheta[0],
                           path.ddtheta_from_left[0])


@dataclass(frozen=True)
class Durations:
    """Durations of the positioning, s."""

    swing_a: float
    free: float
    swing_b: float

    @property
    def total(self) -> float:
        return self.swing_a + self.free + self.swing_b


@dataclass(frozen=True)
class Samples:
    """A plan (or a simulation) sampled at times ``t``: angles, rates, accelerations, torques.

    Arrays are (m, n) in the model's joint order (rad, rad/s, rad/s², N m); ``phase`` is 0 for
    Swing A, 1 for the free rotation, 2 for Swing B, 3 at rest after the goal.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    phase: np.ndarray


@dataclass(frozen=True)
class Check:
    """A plan's self-check: physics against physics.

    Attributes:
        residual_max: max |τ_p| along a dense sampling of the plan (N m): the passive joint's
            torque from Pinocchio's RNEA on the planned θ, θ̇, θ̈; zero up to integrator error.
        final_error: max over joints of |θ_sim(T) − θ_goal| (rad), where θ_sim comes from an
            independent forward simulation (Pinocchio ABA, τ_p = 0, the plan's τ_a, DOP853).
        final_rate: max over joints of |θ̇_sim(T)| (rad/s).
    """

    residual_max: float
    final_error: float
    final_rate: float


@dataclass
class Plan:
    """A positioning plan (Sec. 3.2). Angles in rad, times in s, rates in rad/s.

    The passive angle is continuous (unwrapped): it ends at ``goal_unwrapped`` =
    goal + 2π·``turns``, the same configuration as the goal for a limitless revolute joint.
    """

    robot: UnderactuatedRobot
    start: np.ndarray
    goal: np.ndarray
    intermediate: np.ndarray  # θ_am, (n-1,)
    kappa_a: float
    kappa_b: float
    durations: Durations
    passive_rate: float  # ω during the free rotation
    turns: int
    swing_a: Swing
    swing_b: Swing
    path_a: PassivePath  # s-table of Swing A (κ = 1)
    path_b: PassivePath  # s-table of Swing B (κ = 1), not shifted by 2π·turns
    limits: Limits
    integrator: Integrator
    search: SearchReport
    check: Check | None = None
    _splines: tuple[PPoly, PPoly] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._splines = (_spline(self.path_a), _spline(self.path_b))

    @classmethod
    def _build(cls, problem: Problem, mid: np.ndarray, conn: Connection, path_a: PassivePath,
               path_b: PassivePath, report: SearchReport,
               profiles: tuple[Profile, Profile] | None = None) -> Plan:
        if not bool(conn.ok[0]):  # pragma: no cover - the search only returns feasible ones
            raise NoPlanError("the refined intermediate posture does not meet the sign condition")
        pa, pb = profiles or problem.profiles
        sw_a, sw_b = problem.swings(mid[None], pa, pb)
        return cls(
            robot=problem.robot, start=problem.start, goal=problem.goal, intermediate=mid.copy(),
            kappa_a=float(conn.kappa_a[0]), kappa_b=float(conn.kappa_b[0]),
            durations=Durations(float(conn.swing_a[0]), float(conn.free[0]),
                                float(conn.swing_b[0])),
            passive_rate=float(conn.kappa_a[0] * conn.rate_pA[0]), turns=int(conn.turns[0]),
            swing_a=Swing(sw_a.start[0], sw_a.end[0], pa),
            swing_b=Swing(sw_b.start[0], sw_b.end[0], pb),
            path_a=path_a, path_b=path_b, limits=problem.limits,
            integrator=problem.integrator, search=report,
        )

    def breaks(self) -> list[float]:
        """Times (s) where the plan's torques may jump: the phases' ends and the kinks of the
        swings' profiles (each at s/κ into its swing), ascending, from 0 to the total."""
        d = self.durations
        t2 = d.swing_a + d.free
        pts = [0.0, d.swing_a, t2, d.total]
        pts += [s / self.kappa_a for s in self.swing_a.profile.kinks]
        pts += [t2 + s / self.kappa_b for s in self.swing_b.profile.kinks]
        return sorted(pts)

    @property
    def goal_unwrapped(self) -> np.ndarray:
        """The goal with the passive angle shifted by 2π·turns: where the samples end."""
        g = self.goal.copy()
        g[self.robot.p] += TWO_PI * self.turns
        return g

    @property
    def theta_pA(self) -> float:
        """Passive angle at the end of Swing A (Eq. 9)."""
        return float(self.path_a.theta[0, -1])

    @property
    def theta_pB(self) -> float:
        """Passive angle at the start of Swing B (Eq. 10)."""
        return float(self.path_b.theta[0, 0])

    def sample(self, t: np.ndarray | float) -> Samples:
        """θ, θ̇, θ̈ and the active torques (RNEA, with the model's gravity) at times ``t`` (s).

        Before 0 the arm rests at the start; after the total time, at the goal.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        r = self.robot
        d = self.durations
        t1, t2, t3 = d.swing_a, d.swing_a + d.free, d.total
        phase = np.select([t < t1, t < t2, t < t3], [0, 1, 2], 3)
        m = t.size
        na = r.a.size
        th_a, dth_a, ddth_a = np.empty((m, na)), np.zeros((m, na)), np.zeros((m, na))
        th_p, dth_p, ddth_p = np.empty(m), np.zeros(m), np.zeros(m)
        shift = TWO_PI * self.turns
        for ph, swing, kappa, t0, spl, off in (
            (0, self.swing_a, self.kappa_a, 0.0, self._splines[0], 0.0),
            (2, self.swing_b, self.kappa_b, t2, self._splines[1], shift),
        ):
            sel = phase == ph
            if ph == 0:
                sel |= t < 0
            s = np.clip(kappa * (t[sel] - t0), 0.0, 1.0)
            moving = (t[sel] >= t0)
            dd = swing.delta
            th_a[sel] = swing.start + np.outer(swing.profile.f(s), dd)
            dth_a[sel] = kappa * np.outer(swing.profile.df(s) * moving, dd)
            ddth_a[sel] = kappa**2 * np.outer(swing.profile.ddf(s) * moving, dd)
            th_p[sel] = spl(s) + off
            dth_p[sel] = kappa * spl(s, 1) * moving
            ddth_p[sel] = kappa**2 * spl(s, 2) * moving
        free = phase == 1
        th_a[free] = self.intermediate
        th_p[free] = self.theta_pA + self.passive_rate * (t[free] - t1)
        dth_p[free] = self.passive_rate
        rest = phase == 3
        th_a[rest] = self.goal[r.a]
        th_p[rest] = self.goal_unwrapped[r.p]
        q, dq, ddq = r.join(th_a, th_p), r.join(dth_a, dth_p), r.join(ddth_a, ddth_p)
        tau = r.rnea(q, dq, ddq)
        tau[:, r.p] = 0.0  # the passive joint has no actuator; its residual is checked apart
        return Samples(t=t, q=q, dq=dq, ddq=ddq, tau=tau, phase=phase.astype(int))

    def sample_rate(self, rate: float = 1000.0) -> Samples:
        """Samples at ``rate`` Hz from 0 to the total time inclusive."""
        T = self.durations.total
        m = int(np.floor(T * rate + 1e-9)) + 1
        t = np.arange(m) / rate
        if t[-1] < T:
            t = np.append(t, T)
        return self.sample(t)

    def passive_residual(self, points_per_second: float = 2000.0) -> float:
        """max |τ_p| (N m) by RNEA on the planned θ, θ̇, θ̈ along a dense sampling (at most
        :data:`CHECK_SAMPLES` points: a motion of hours is checked as densely in s)."""
        T = self.durations.total
        smp = self.sample_rate(min(points_per_second, CHECK_SAMPLES / max(T, 1e-12)))
        tau = self.robot.rnea(smp.q, smp.dq, smp.ddq)
        return float(np.abs(tau[:, self.robot.p]).max())

    def verify(self) -> Check:
        """Compute and store :class:`Check` (residual and an independent simulation)."""
        from .simulate import simulate_open_loop

        def end(**kw: float) -> tuple[float, float]:
            sim = simulate_open_loop(self, **kw)
            return (float(np.abs(sim.q[-1] - self.goal_unwrapped).max()),
                    float(np.abs(sim.dq[-1]).max()))

        err, rate = end()
        if err > 0.1 * CHECK_ERROR or rate > 0.1 * CHECK_RATE:
            # Near the thresholds, the simulation's own error must not decide the verdict
            # (a sensitive arm amplifies it): redo it 100 times tighter, torques at 16 kHz.
            err, rate = end(rtol=1e-13, atol=1e-13, torque_rate=16000.0)
        self.check = Check(residual_max=self.passive_residual(), final_error=err,
                           final_rate=rate)
        return self.check

    def summary(self) -> dict[str, Any]:
        """The plan as plain data (the CLI's ``--json``)."""
        d = self.durations
        out: dict[str, Any] = {
            "robot": self.robot.name,
            "joints": self.robot.joint_names,
            "passive": self.robot.passive_name,
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "intermediate": self.intermediate.tolist(),
            "durations": {"swing_a": d.swing_a, "free": d.free, "swing_b": d.swing_b,
                          "total": d.total},
            "kappa": {"a": self.kappa_a, "b": self.kappa_b},
            "passive_rate": self.passive_rate,
            "turns": self.turns,
            "profiles": {k: {"name": sw.profile.name, **sw.profile.params}
                         for k, sw in (("a", self.swing_a), ("b", self.swing_b))},
            "search": {"method": self.search.method, "candidates": self.search.candidates,
                       "feasible": self.search.feasible,
                       "best_grid_total": self.search.best_grid_total,
                       "evaluations": self.search.evaluations},
        }
        if self.check is not None:
            out["check"] = {"residual_max": self.check.residual_max,
                            "final_error": self.check.final_error,
                            "final_rate": self.check.final_rate}
        return out
