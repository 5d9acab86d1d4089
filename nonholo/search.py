"""The search over the intermediate posture θ_am (Sec. 3.2) and the swings' profiles.

One active joint: the paper's θ_a0 ± π at π/180 (``mode="grid"``, every candidate integrated in
full), or the fast search (default), which integrates the swings at 5° nodes with a cheaper
integrator, splines them onto a grid 16 times finer than the paper's and integrates only the
best local minima in full. Several active joints: a scrambled Sobol set ranked with a cheap
integrator, a batched multi-start pattern search, Nelder–Mead, and a finalist batch at full
accuracy. Every candidate set is integrated in one batch (:class:`~nonholo.problem.Problem`).

Each swing's profile parameters can be optimised with the posture (end of Sec. 3.2): Swing A
and Swing B are separable, so every Swing A of a parameter grid is ranked against every Swing B.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from .connection import Connection, connect, take
from .constants import MAX_TOTAL, TWO_PI
from .constraints import Resolution
from .errors import InputError, NoPlanError
from .integrate import RK4, PassivePath, not_a_knot
from .problem import COARSE_MARGIN, Ends, Problem
from .profiles import CYCLOID, BangBang, Cycloid, Profile, Trapezoid, make_profile

log = logging.getLogger(__name__)
T = TypeVar("T")

#: RK4 steps of the fast search's ranking, one active joint (splined) and several.
RANKING_STEPS_1D = 32
RANKING_STEPS_ND = 16
#: Several joints: ranked candidates integrated in full at most, when the first finalists are
#: all ruled out in full (by a constraint the ranking does not read, such as collisions).
MORE_FINALISTS = 64
#: The search modes.
MODES = ("fast", "grid")
#: Where no Sobol candidate can be joined: the wider sets tried before refusing (count, seed
#: offset).
WIDER = ((1024, 1), (1024, 2), (4096, 3))


def _positive_angle(name: str, value: object) -> float:
    if not (isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
            and np.isfinite(value) and value > 0):
        raise InputError(f"the search {name} must be a positive angle in rad, got {value!r}")
    return float(value)


def _count(name: str, value: object) -> int:
    if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1):
        raise InputError(f"{name} must be a whole number of at least 1, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class SearchOptions:
    """How the search over θ_am runs (validated on construction).

    Attributes:
        mode: ``"fast"`` (default; see the module) or ``"grid"``: the paper's exhaustive
            search, every candidate integrated with the plan's integrator (the reference).
        span, step: One active joint: θ_a0 ± span at ``step``, rad (the paper's π, π/180).
        candidates: Size of the Sobol set for several active joints.
        seed: Seed of the Sobol set and of the pattern search (deterministic per seed).
        starts: Best Sobol candidates refined together (several joints, fast mode).
        finalists: Sobol candidates integrated in full after the ranking (several joints).
        ranking_steps: RK4 steps of the fast search's ranking (default: 32 for one active
            joint, whose splines need the accuracy; 16 for several).
        min_free: Shortest free rotation, s (default 0). The time-optimal plan often has
            almost none, which a feedback controller under errors may miss; a margin such as
            0.05 s costs little.
    """

    mode: str = "fast"
    span: float = np.pi
    step: float = np.pi / 180.0
    candidates: int = 256
    seed: int = 0
    starts: int = 2
    finalists: int = 8
    ranking_steps: int | None = None
    min_free: float = 0.0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"unknown search mode {self.mode!r}: use fast or grid")
        _positive_angle("span", self.span)
        _positive_angle("step", self.step)
        for name in ("candidates", "starts", "finalists"):
            _count(name, getattr(self, name))
        if self.ranking_steps is not None:
            _count("ranking_steps", self.ranking_steps)
        if not (isinstance(self.seed, (int, np.integer)) and not isinstance(self.seed, bool)
                and self.seed >= 0):
            raise InputError(f"seed must be a whole number >= 0, got {self.seed!r}")
        if not (isinstance(self.min_free, (int, float, np.floating))
                and np.isfinite(self.min_free) and self.min_free >= 0):
            raise InputError(f"min_free must be a non-negative time in s, got {self.min_free!r}")

    def steps_for(self, active: int) -> int:
        """The ranking's RK4 steps for ``active`` active joints."""
        if self.ranking_steps is not None:
            return int(self.ranking_steps)
        return RANKING_STEPS_1D if active == 1 else RANKING_STEPS_ND


@dataclass(frozen=True)
class SearchReport:
    """What the search over θ_am looked at."""

    method: str
    candidates: int
    feasible: int  # candidates meeting the sign condition
    best_grid_total: float  # s, best candidate before refinement (predicted, one joint)
    refined_total: float  # s
    evaluations: int  # Eq. 8 evaluations (items), search and refinement
    #: A robust search's worst time over its models (s), NaN for the others.
    worst_total: float = float("nan")
    #: Only a window about a seed was searched (``replan(..., near=)``); False for the whole
    #: search, also where ``replan`` fell back to it.
    near: bool = False


@dataclass(frozen=True)
class Found:
    """The search's answer: the posture, its connection (a batch of one), both swings'
    s-tables and profiles, the report, and the candidate set (tried, best first, when the
    plan fails its check)."""

    mid: np.ndarray
    conn: Connection
    path_a: PassivePath
    path_b: PassivePath
    profiles: tuple[Profile, Profile]
    report: SearchReport
    candidates: np.ndarray
    #: With ``search(..., alternatives=True)`` and one active joint: the best plan of each
    #: side of the start and goal (θ_am below both, between, above both) that has one, the
    #: answer's own side among them (the polish's posture seeds).
    alternatives: tuple[Found, ...] = ()


def ranking_integrator(problem: Problem, options: SearchOptions) -> RK4 | None:
    """The cheaper integrator of the fast search, or None where the plan's is as cheap."""
    if options.mode != "fast":
        return None
    steps = options.steps_for(problem.robot.a.size)
    base = problem.integrator
    if isinstance(base, RK4):
        return None if base.steps <= steps else base.with_steps(steps)
    return RK4(steps)


def profile_pair(profile: Profile | str | tuple[Profile | str, Profile | str]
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


def _grid_candidates(problem: Problem, span: float, step: float) -> np.ndarray:
    k = np.arange(-int(round(span / step)), int(round(span / step)) + 1)
    k = k[k != 0]
    return problem.start_a[None, :] + (k * step)[:, None]


def _sobol_candidates(problem: Problem, count: int, span: float, seed: int) -> np.ndarray:
    na = problem.start_a.size
    robot = problem.robot
    lo = np.maximum(problem.start_a - span, robot.lower[robot.a])
    hi = np.minimum(problem.start_a + span, robot.upper[robot.a])
    from scipy.stats import qmc  # quasi-Monte-Carlo: imported only for an n-D search

    m = int(np.ceil(np.log2(max(count, 2))))
    pts = qmc.Sobol(d=na, scramble=True, seed=seed).random_base2(m)
    return lo + pts * (hi - lo)



#: The cheap one-joint search (:func:`_search_1d`): node spacing (rad) and grid density.
_NODE_STEP = np.pi / 36.0
#: A search near a seed posture from rest: the window's half-width (rad; on every joint), and
#: (one active joint) its nodes' spacing (rad) and the local minima whose neighbours are
#: integrated in full.
NEAR_SPAN = 0.1
NEAR_NODE_STEP = _NODE_STEP / 4.0
NEAR_MINIMA = 1
_DENSITY = 16
#: Distances (rad) short of a located edge at which :func:`_search_1d` takes finalists.
_EDGE_BACKOFF = (3e-5, 1e-4, 3e-4, 1e-3)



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
    #: With ``sides``: the best of each side (below, between, above; None for none) as
    #: (ends, connection, index, profiles).
    sides: tuple[tuple[Ends, Connection, int, tuple[Profile, Profile]] | None, ...] = ()


@dataclass(frozen=True)
class SplinedEnds:
    """Both swings' ends on a fine grid of one-joint postures, splined from nodes (see
    :func:`splined_ends`); each (F,): angles rad, rates dθ_p/ds rad, factors' bounds 1/s
    (Swing A's with the free rotation's rate bound), admissions as weights in [0, 1]."""

    theta_pA: np.ndarray
    rate_pA: np.ndarray
    kappa_a: np.ndarray
    inside_a: np.ndarray
    theta_pB: np.ndarray
    rate_pB: np.ndarray
    kappa_b: np.ndarray
    inside_b: np.ndarray


def splined_ends(problem: Problem, e: Ends, nodes: np.ndarray, fine: np.ndarray,
                 pa: Profile, pb: Profile) -> SplinedEnds:
    """One active joint: the ends ``e`` at posture offsets ``nodes`` (from θ_a0, rad)
    interpolated onto the offsets ``fine``: the passive states by not-a-knot cubic splines
    (smooth functions of the posture), the factors' bounds other than the closed-form ones as
    interpolated ratios to them, the admissions linearly. The free rotation's bounds that
    depend on its passive rate alone (e.g. the passive velocity limit) are applied; the rest
    (its torques) are for the finalists."""
    cons = problem.constraints
    xg = problem.goal_a[0] - problem.start_a[0]

    def bound(prof: Profile, d: np.ndarray) -> np.ndarray:  # the closed-form κ bound
        return cons.closed_kappa(d[:, None], prof)

    def ratio(k_all: np.ndarray, k_closed: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            q = np.where(np.isfinite(k_closed) & (k_closed > 0), k_all / k_closed, 1.0)
        return np.clip(np.nan_to_num(q, nan=1.0), 0.0, 1.0)

    th_a, rate_a, th_b, rate_b = not_a_knot(
        nodes, np.stack([e.theta_pA, e.rate_pA, e.theta_pB, e.rate_pB], 1), fine).T
    k_a = bound(pa, fine) * np.interp(fine, nodes, ratio(e.kappa_a_swing, bound(pa, nodes)))
    k_a = np.minimum(k_a, cons.free_rate_kappa(rate_a))
    k_b = bound(pb, xg - fine) * np.interp(fine, nodes,
                                           ratio(e.kappa_b_max, bound(pb, xg - nodes)))
    return SplinedEnds(th_a, rate_a, k_a, np.interp(fine, nodes, e.inside_a.astype(float)),
                       th_b, rate_b, k_b, np.interp(fine, nodes, e.inside_b.astype(float)))


def posture_range(problem: Problem, span: float) -> tuple[float, float]:
    """One active joint: the postures θ_a0 ± ``span`` within the joint's limits, as offsets
    from the start θ_a0 (rad)."""
    r = problem.robot
    x0 = float(problem.start_a[0])
    return max(-span, r.lower[r.a][0] - x0), min(span, r.upper[r.a][0] - x0)


def near_box(problem: Problem, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The postures a search near the seed posture ``near`` (n-1,) rad looks at: within
    :data:`NEAR_SPAN` of it on every active joint and within the joints' limits (lower,
    upper), rad.

    Raises:
        NoPlanError: the seed lies beyond the joints' limits.
    """
    r = problem.robot
    c = np.asarray(near, dtype=float).reshape(-1)
    lo = np.maximum(c - NEAR_SPAN, r.lower[r.a])
    hi = np.minimum(c + NEAR_SPAN, r.upper[r.a])
    if not np.all(hi > lo):
        raise NoPlanError(f"the seed posture {np.round(c, 4).tolist()} rad lies beyond the "
                          "joints' limits")
    return lo, hi


def near_window(problem: Problem, near: np.ndarray) -> tuple[float, float]:
    """One active joint: :func:`near_box` as offsets from the start (rad).

    Raises:
        NoPlanError: the seed lies beyond the joint's limits.
    """
    lo, hi = near_box(problem, near)
    x0 = float(problem.start_a[0])
    return float(lo[0]) - x0, float(hi[0]) - x0


#: A search near a seed posture with several active joints: the pattern search's first step,
#: its smallest one (rad), its most rounds, and its random directions per round (besides ±
#: each joint's, at one length).
NEAR_ND_STEP, NEAR_ND_MIN_STEP, NEAR_ND_ROUNDS, NEAR_ND_RANDOM = NEAR_SPAN / 2.0, 2e-3, 12, 2


def near_refined(problem: Problem, near: np.ndarray, seed: int,
                 objective: Callable[[np.ndarray], np.ndarray] | None = None
                 ) -> tuple[np.ndarray, float, str]:
    """Several active joints: the pattern search (:func:`_refine_nd`) from the seed posture
    ``near`` (n-1,) rad within :func:`near_box`, on ``objective`` (default the ranking's
    total time). Returns the candidates to integrate in full, (k, n-1) rad (the refined
    posture, then the seed within the box where the search moved), the refined posture's
    objective (s, at the ranking's accuracy) and the method's description."""
    lo, hi = near_box(problem, near)
    c = np.clip(np.asarray(near, dtype=float).reshape(1, -1), lo, hi)
    f = objective if objective is not None else (
        lambda x: problem.total(x, coarse=True))
    best, value = _refine_nd(problem, c, f(c), NEAR_ND_STEP, iterations=NEAR_ND_ROUNDS,
                             min_step=NEAR_ND_MIN_STEP, seed=seed, scales=(1.0,),
                             random_dirs=NEAR_ND_RANDOM, objective=f, bounds=(lo, hi))
    cands = best[None] if np.array_equal(best, c[0]) else np.stack([best, c[0]])
    return cands, value, f"pattern search near a seed posture (within ±{NEAR_SPAN:.4g} rad)"


def _search_near_several(problem: Problem, options: SearchOptions, near: np.ndarray
                         ) -> Found:
    """The fast search of several active joints near a seed posture (:func:`near_refined`),
    its candidates integrated in full.

    Raises:
        NoPlanError: none can be joined to the goal.
    """
    fin, ranked, method = near_refined(problem, near, options.seed)
    e = problem.ends(fin, table=True)
    conn = problem.connect(e)
    j = int(np.argmin(conn.total))
    if not np.isfinite(conn.total[j]):
        raise NoPlanError("no posture near the seed can be joined to the goal")
    report = SearchReport(method=method, candidates=len(fin), feasible=int(
        np.isfinite(conn.total).sum()), best_grid_total=ranked,
        refined_total=float(conn.total[j]), evaluations=problem.evaluations, near=True)
    return Found(fin[j], take(conn, j), e.path_a.rows(slice(j, j + 1)),
                 e.path_b.rows(slice(j, j + 1)), problem.profiles, report, fin[np.argsort(
                     conn.total, kind="stable")])


def _search_1d(problem: Problem, span: float, step: float, node_step: float,
               density: int, minima: int,
               variants: list[tuple[Profile, Profile]] | None = None,
               sides: tuple[float, float] | None = None,
               window: tuple[float, float] | None = None) -> _Search1D | None:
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

    ``sides`` (lo, hi): also the best posture of each side apart (below lo, between, above
    hi; the polish's posture seeds), from the same grid and finalists of their own.

    ``window`` (a, b): the postures θ_a0 + a to θ_a0 + b instead (rad; :func:`near_window`).
    """
    variants = variants or [problem.profiles]
    G = len(variants)
    x0 = float(problem.start_a[0])
    a, b = posture_range(problem, span) if window is None else window
    m = max(4, int(np.ceil((b - a) / node_step)))
    nodes = np.linspace(a, b, m + 1)
    ends = problem.ends_many([(x0 + nodes[:, None], pa, pb) for pa, pb in variants],
                             coarse=True, cache=True)
    k = np.arange(np.ceil(a / step * density), np.floor(b / step * density) + 1)
    k = k[k != 0]
    fine = k * (step / density)
    F = fine.size

    # Every variant's swings on the fine grid: Swing A from row i, Swing B from row j.
    th_a, rate_a, k_a, in_a = (np.empty((G, F)) for _ in range(4))
    th_b, rate_b, k_b, in_b = (np.empty((G, F)) for _ in range(4))
    for g, ((pa, pb), e) in enumerate(zip(variants, ends)):
        sp = splined_ends(problem, e, nodes, fine, pa, pb)
        th_a[g], rate_a[g], k_a[g], in_a[g] = sp.theta_pA, sp.rate_pA, sp.kappa_a, sp.inside_a
        th_b[g], rate_b[g], k_b[g], in_b[g] = sp.theta_pB, sp.rate_pB, sp.kappa_b, sp.inside_b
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

    def picks_of(tot: np.ndarray) -> dict[tuple[int, int], list[float]]:
        minima_all = [(tot[ga, gb, i], ga, gb, i) for ga in range(G) for gb in range(G)
                      for i in _local_minima(tot[ga, gb])[:minima]]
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
        return picks

    # The finalists of the whole grid, then (``sides``) of each side's part of it apart, all
    # integrated in one batch; the answer is the whole grid's best, as without sides.
    sets = [picks_of(total)]
    if sides is not None:
        side = np.digitize(x0 + fine, sides)  # 0 below, 1 between, 2 above
        for k in range(3):  # each side's minima, their neighbours and edges on that side
            picks = picks_of(np.where(side == k, total, np.inf))
            on = {key: [x for x in v if np.digitize(x0 + x, sides) == k]
                  for key, v in picks.items()}
            sets.append({key: v for key, v in on.items() if v})
    keys = [(n, key) for n, picks in enumerate(sets) for key in picks]
    fins = problem.ends_many([(x0 + np.unique(sets[n][key])[:, None], variants[key[0]][0],
                               variants[key[1]][1]) for n, key in keys], table=True)
    conns = [problem.connect(f) for f in fins]
    bests: list[tuple[float, int, int]] = [(np.inf, -1, -1) for _ in sets]
    for gi, ((n, _), c) in enumerate(zip(keys, conns)):
        i = int(np.argmin(c.total))
        if c.total[i] < bests[n][0]:
            bests[n] = (float(c.total[i]), gi, i)
    if not np.isfinite(bests[0][0]):
        return None

    def answer(b: tuple[float, int, int]) -> tuple[Ends, Connection, int, tuple[Profile, Profile]]:
        _, gi, i = b
        key = keys[gi][1]
        return fins[gi], conns[gi], i, (variants[key[0]][0], variants[key[1]][1])

    on_grid = np.mod(k, density) == 0
    ends, conn, i, profiles = answer(bests[0])
    return _Search1D(ends=ends, conn=conn, best=i, assessed=F * G * G, feasible=feasible,
                     grid_total=float(np.min(total[..., on_grid], initial=np.inf)),
                     profiles=profiles,
                     sides=tuple(answer(b) if np.isfinite(b[0]) else None for b in bests[1:]))


def _refine_nd(problem: Problem, starts: np.ndarray, start_totals: np.ndarray, step: float,
               iterations: int = 30, min_step: float = 1e-3, seed: int = 0,
               scales: tuple[float, ...] = (1.0, 0.25),
               random_dirs: int | None = None,
               objective: Callable[[np.ndarray], np.ndarray] | None = None,
               bounds: tuple[np.ndarray, np.ndarray] | None = None
               ) -> tuple[np.ndarray, float]:
    """Batched multi-start, multi-scale pattern search for several active joints.

    Every start keeps a step h. Each iteration evaluates, for every start still running and
    all in one batch, ±h along each joint and ``random_dirs`` (default 2(n-1)) fresh random
    unit directions, each at the lengths h·``scales``. A start moves to its best improvement
    and sets h to twice the length that found it (at most ``step``); when nothing improves, h
    shrinks by 3/min(scales). A start stops when h < ``min_step`` (rad). Returns the best
    posture found: never worse than the best start.

    ``objective`` maps postures (B, n-1) to the times to minimise, s (default the ranking's
    total time); ``bounds`` (lower, upper) rad keep the postures within (default the active
    joints' limits).
    """
    k, na = starts.shape
    rng = np.random.default_rng(seed)
    robot = problem.robot
    lo, hi = bounds if bounds is not None else (robot.lower[robot.a], robot.upper[robot.a])
    if objective is None:
        def objective(x: np.ndarray) -> np.ndarray:
            return problem.total(x, coarse=True)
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
        got = objective(cands.reshape(-1, na)).reshape(running.size, m)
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
                  max_evaluations: int = 24) -> tuple[np.ndarray, float]:
    """Local refinement of the total time with ``scipy.optimize.minimize`` (Nelder–Mead, a
    simplex of size ``step`` around ``best``), after the batched pattern search. Candidates
    failing the sign condition or the limits count as +inf; never returns a worse posture."""
    from scipy.optimize import minimize

    na = best.size
    simplex = np.vstack([best, best + step * np.eye(na)])

    def fun(x: np.ndarray) -> float:
        return float(problem.total(x[None], coarse=True)[0])

    res = minimize(fun, best, method="Nelder-Mead",
                   options={"initial_simplex": simplex, "maxfev": max_evaluations,
                            "xatol": 1e-5, "fatol": 1e-7})
    if np.isfinite(res.fun) and res.fun < total:
        return np.asarray(res.x, dtype=float), float(res.fun)
    return best, total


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




def refusal_reasons(problem: Problem, cands: np.ndarray) -> dict[str, int]:
    """Why each candidate posture cannot be joined, counted by reason (a candidate counts
    once, for the first reason that rules it out)."""
    e = problem.ends(cands, coarse=True, resolution=Resolution.COARSE)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        same_sign = e.rate_pA * e.rate_pB > 0
        ratio = e.rate_pB / e.rate_pA
        kb = np.minimum(e.kappa_b_max, e.kappa_a_max / ratio)
        ka = ratio * kb
        limited = ~(np.isfinite(ka) & np.isfinite(kb) & (ka > 0) & (kb > 0))
        ahead = np.sign(e.rate_pA) * (e.theta_pB - e.theta_pA)
    conn = problem.connect(e)
    cons, r = problem.constraints, problem.robot
    active_in = np.all((cands >= cons.lower[r.a]) & (cands <= cons.upper[r.a]), axis=1)
    lo, hi = cons.lower[r.p], cons.upper[r.p]
    passive_in = np.ones(len(cands), dtype=bool)
    for path in (e.path_a, e.path_b):
        passive_in &= (path.theta.min(axis=1) >= lo) & (path.theta.max(axis=1) <= hi)
    reasons = [
        ("put an active joint outside its position limits", ~active_in),
        ("fail the sign condition (passive rates of opposite signs after Swing A and before "
         "Swing B, Sec. 3.2)", ~same_sign),
        ("take the passive joint outside its position limits in a swing", ~passive_in),
        ("are ruled out by a constraint's swing_ok or swing_clear (a joint origin under the "
         "floor, or a constraint of yours)", ~e.inside),
        ("would turn the passive joint through its limits in the free rotation",
         np.full(len(cands), not problem.wrap) & (ahead < -1e-12)),
        ("allow no time-scaling within the limits (a torque limit that gravity alone "
         "exceeds, or a bound of zero)", limited),
        (f"would take over {MAX_TOTAL:g} s (passive rates of numerical zero)",
         np.ones(len(cands), dtype=bool)),
    ]
    left = ~conn.ok
    out: dict[str, int] = {}
    for name, hit in reasons:
        k = int((left & hit).sum())
        if k:
            out[name] = k
        left &= ~hit
    return out


def _no_feasible(problem: Problem, cands: np.ndarray, method: str,
                 tried: str = "") -> NoPlanError:
    counts = refusal_reasons(problem, cands)
    why = "; ".join(f"{k} {name}" for name, k in counts.items())
    return NoPlanError(
        f"no intermediate posture among {len(cands)} ({method}{tried}) can be joined to the "
        f"goal with two swings within the limits: {why}; try another start or goal, wider "
        "limits, or a wider search"
    )


def _search_one_joint(problem: Problem, options: SearchOptions, family: type | None,
                      alternatives: bool = False, near: np.ndarray | None = None
                      ) -> Found | None:
    """The fast one-joint search (with the profiles' optimisation when ``family``); None
    when it finds nothing (the exhaustive search then decides). ``alternatives``: the answer
    carries the best plan of each side of the start and goal (:attr:`Found.alternatives`).
    ``near``: only about this posture (:func:`near_window`)."""
    span, step = options.span, options.step
    x0, x1 = float(problem.start_a[0]), float(problem.goal_a[0])
    sides = (min(x0, x1), max(x0, x1)) if alternatives else None
    window = near_window(problem, near) if near is not None else None
    node, few = (_NODE_STEP, 0) if window is None else (NEAR_NODE_STEP, NEAR_MINIMA)
    if family is not None:
        # The cycloid's own search, then every pairing of a parameter grid (the cycloid
        # among them), then a finer grid around the best (near a seed, also the seed's own
        # profiles): the best of them, so never worse than the paper's profile.
        tries = [_search_1d(problem, span, step, node, _DENSITY, minima=few or 2,
                            variants=[(CYCLOID, CYCLOID)], sides=sides, window=window)]
        if window is not None and problem.profiles != (CYCLOID, CYCLOID):
            # Near a seed: its own profiles compete too (never worse than keeping them).
            tries.append(_search_1d(problem, span, step, node, _DENSITY, minima=few,
                                    sides=sides, window=window))
        grid = _family_grid(family)
        tries.append(_search_1d(problem, span, step, node, _DENSITY // 4, minima=few or 4,
                                variants=list(zip(grid, grid)), sides=sides, window=window))
        if tries[-1] is not None:
            ga, gb = (_family_grid(family, c, 1) for c in tries[-1].profiles)
            G = max(len(ga), len(gb))
            ga, gb = ga + [ga[-1]] * (G - len(ga)), gb + [gb[-1]] * (G - len(gb))
            tries.append(_search_1d(problem, span, step, node, _DENSITY, minima=few or 4,
                                    variants=list(zip(ga, gb)), sides=sides, window=window))
        tries = [t for t in tries if t is not None]
        found = min(tries, key=lambda t: t.conn.total[t.best]) if tries else None
    else:
        found = _search_1d(problem, span, step, node, _DENSITY, minima=few or 2, sides=sides,
                           window=window)
        tries = [found] if found is not None else []
    if found is None:
        return None
    i = found.best
    conn = take(found.conn, i)
    where = (f"±{span:.4g} rad" if window is None else
             f"{x0 + window[0]:.4g} to {x0 + window[1]:.4g} rad (near a seed)")
    method = (f"grid {where} at {step:.4g} rad: RK4 "
              f"{options.steps_for(1)} at {node:.4g} rad, splined to "
              f"{found.assessed} postures, {found.conn.total.size} finalists integrated in full"
              + (f", the {family.__name__} family's profiles ranked" if family else ""))
    report = SearchReport(method=method, candidates=found.assessed, feasible=found.feasible,
                          best_grid_total=found.grid_total, refined_total=float(conn.total[0]),
                          evaluations=problem.evaluations, near=window is not None)

    def one(ends: Ends, c: Connection, j: int, profiles: tuple[Profile, Profile]) -> Found:
        return Found(ends.mid[j], take(c, j), ends.path_a.rows(slice(j, j + 1)),
                     ends.path_b.rows(slice(j, j + 1)), profiles, report,
                     ends.mid[j][None])

    alts = []
    for k in range(3 if alternatives else 0):  # each side's best over the tries
        best = [t.sides[k] for t in tries if t.sides[k] is not None]
        if best:
            alts.append(one(*min(best, key=lambda b: b[1].total[b[2]])))
    return dataclasses.replace(
        one(found.ends, found.conn, i, found.profiles),
        candidates=_grid_candidates(problem, span, step), alternatives=tuple(alts))


def _search_exhaustive(problem: Problem, options: SearchOptions) -> Found:
    """The paper's search (one joint: the grid; several: the Sobol set), every candidate
    integrated with the plan's integrator; the best is the plan."""
    if problem.robot.a.size == 1:
        method = f"grid ±{options.span:.4g} rad at {options.step:.4g} rad"
        cands = _grid_candidates(problem, options.span, options.step)
    else:
        method = f"sobol {options.candidates} in ±{options.span:.4g} rad (seed {options.seed})"
        cands = _sobol_candidates(problem, options.candidates, options.span, options.seed)
    totals = problem.total(cands, resolution=Resolution.COARSE, cache=True)
    feasible = int(np.isfinite(totals).sum())
    if feasible == 0:
        raise _no_feasible(problem, cands, method)
    order = np.argsort(totals, kind="stable")[:feasible]
    # The best in full; where a constraint read only in full rules it out (a collision on
    # the path), the next ones, a batch at a time.
    for lo in (0, *range(1, min(feasible, MORE_FINALISTS), 8)):
        batch = order[lo:lo + 8] if lo else order[:1]
        conn, path_a, path_b = problem.evaluate(cands[batch], table=True)
        j = int(np.argmin(conn.total))
        if np.isfinite(conn.total[j]):
            break
    else:
        raise NoPlanError(
            f"the best {min(feasible, MORE_FINALISTS)} of {len(cands)} candidate postures "
            f"({method}) are all ruled out when integrated and checked in full (the sign "
            "condition, or a constraint the ranking does not read, such as a collision)")
    i = int(batch[j])
    conn, path_a, path_b = take(conn, j), path_a.rows(slice(j, j + 1)), path_b.rows(slice(j, j + 1))
    report = SearchReport(method=method, candidates=len(cands), feasible=feasible,
                          best_grid_total=float(totals[i]), refined_total=float(conn.total[0]),
                          evaluations=problem.evaluations)
    return Found(cands[i], conn, path_a, path_b, problem.profiles, report, cands)


def _search_several(problem: Problem, options: SearchOptions, family: type | None,
                    cycloid: Found | None) -> Found:
    """The fast search for several active joints: the Sobol set ranked with the ranking
    integrator, the best ``starts`` refined (pattern search, Nelder–Mead), the refined posture
    and the ``finalists`` best candidates integrated in full; with ``family``, the profiles'
    parameters ranked at the best posture and at the cycloid's own optimum ``cycloid``."""
    span, seed = options.span, options.seed
    steps = options.steps_for(problem.robot.a.size)
    ranked = f", ranked with RK4 {steps}" if problem.ranking is not None else ""
    method = f"sobol {options.candidates} in ±{span:.4g} rad (seed {seed}){ranked}"
    cands = _sobol_candidates(problem, options.candidates, span, seed)
    totals = problem.total(cands, coarse=True, cache=True)
    feasible = int(np.isfinite(totals).sum())
    if feasible == 0:
        raise _no_feasible(problem, cands, method)
    order = np.argsort(totals)
    k = order[: min(options.starts, feasible)]
    best, t_nd = _refine_nd(problem, cands[k], totals[k], 0.125 * span, seed=seed)
    best, _ = _polish_scipy(problem, best, t_nd, 1e-2)
    # Re-rank at full accuracy, in one batch: the refined posture and the best
    # candidates; the plan is built from the best of them.
    fin = np.concatenate([best[None], cands[order[: min(options.finalists, feasible)]]])
    e = problem.ends(fin, table=True)
    fin_conn = problem.connect(e)
    first_totals = fin_conn.total
    j = int(np.argmin(fin_conn.total))
    # A constraint read only in full (a collision on the path) may rule all of them out:
    # the next ranked candidates then, a batch at a time.
    done = min(options.finalists, feasible)
    while not np.isfinite(fin_conn.total[j]) and done < min(feasible, MORE_FINALISTS):
        fin = cands[order[done: min(done + options.finalists, feasible)]]
        done += len(fin)
        e = problem.ends(fin, table=True)
        fin_conn = problem.connect(e)
        j = int(np.argmin(fin_conn.total))
    if not np.isfinite(fin_conn.total[j]):
        raise NoPlanError(
            f"the best {done} candidates of the search ({method}) fail the sign condition "
            "when integrated accurately, or a constraint checked in full only (a collision "
            "on the path); try a finer --steps or another goal"
        )
    mid, conn = fin[j], take(fin_conn, j)
    path_a, path_b = e.path_a.rows(slice(j, j + 1)), e.path_b.rows(slice(j, j + 1))
    chosen = problem.profiles
    if family is not None and cycloid is not None:
        # The profiles' parameters (and the cycloid) ranked at the posture found and at the
        # cycloid's own optimum, which may lie elsewhere.
        for at in (mid, cycloid.mid):
            pa, pb = _optimise_profiles_at(problem, at, family, problem.profiles)
            (e2,) = problem.ends_many([(at[None], pa, pb)], table=True)
            c2 = problem.connect(e2)
            if c2.total[0] < conn.total[0]:
                mid, conn, path_a, path_b, chosen = at, c2, e2.path_a, e2.path_b, (pa, pb)
        method += f", then {family.__name__} profiles ranked at the best postures"
    report = SearchReport(method=method, candidates=len(cands), feasible=feasible,
                          best_grid_total=float(np.min(first_totals[1:]))
                          if first_totals.size > 1 else float(first_totals[0]),
                          refined_total=float(conn.total[0]), evaluations=problem.evaluations)
    return Found(mid, conn, path_a, path_b, chosen, report, cands)


def search(problem: Problem, options: SearchOptions, family: type | None = None,
           cycloid: Problem | None = None, alternatives: bool = False,
           near: np.ndarray | None = None) -> Found:
    """Search θ_am (and, with ``family``, each swing's profile parameters) for the least total
    time. ``problem.ranking`` is the fast search's integrator (see :func:`ranking_integrator`).

    Several active joints with ``family``: ``cycloid`` is the same problem with the paper's
    profiles, whose own optimum is ranked too. ``alternatives`` (one active joint, the fast
    search): see :attr:`Found.alternatives`. ``near`` (the fast search): a posture (n-1,)
    rad about which alone the search looks (one active joint: :func:`near_window`; several:
    :func:`near_refined`, without ``family``).

    Raises:
        NoPlanError: no candidate meets the sign condition within the constraints (with
            ``near``: none of the window's).
    """
    if near is not None:
        if options.mode != "fast":
            raise InputError("a search near a seed posture is the fast search")
        if problem.robot.a.size != 1:
            if family is not None:
                raise InputError("a search near a seed posture with several active joints "
                                 "keeps the profiles: give no profile family")
            return _search_near_several(problem, options, near)
        found = _search_one_joint(problem, options, family, alternatives, near)
        if found is None:
            raise NoPlanError("no posture near the seed can be joined to the goal")
        return found
    if options.mode == "grid":
        return _search_exhaustive(problem, options)
    if problem.robot.a.size == 1:
        found = _search_one_joint(problem, options, family, alternatives)
        if found is not None:
            return found
        log.info("the fast search found no posture; falling back to the exhaustive search "
                 "(every candidate integrated with the plan's integrator)")
        fallback = Problem(problem.robot, problem.start, problem.goal, problem.constraints,
                           problem.integrator, problem.profiles, None, problem.min_free,
                           problem.cache, problem.evaluations)
        return _search_exhaustive(fallback, options)
    return on_wider_sets(lambda o: _several(problem, o, family, cycloid), options,
                         "the Sobol set")


def on_wider_sets(run: Callable[[SearchOptions], T], options: SearchOptions, what: str) -> T:
    """``run(options)``, and where it refuses (:class:`NoPlanError`), ``run`` again on the
    :data:`WIDER` candidate sets (more points, other scrambles) before refusing: a refusal
    must not be one another seed or count would beat. ``what`` names the first set in the
    log."""
    try:
        return run(options)
    except NoPlanError as first:
        tried = []
        for count, offset in WIDER:
            wider = dataclasses.replace(options, candidates=max(count, options.candidates),
                                        seed=options.seed + offset)
            tried.append(f"{wider.candidates} candidates with seed {wider.seed}")
            log.info("no plan from %s (%s); searching again with %s", what, first, tried[-1])
            try:
                return run(wider)
            except NoPlanError:
                continue
        raise NoPlanError(f"{first}; searched again with {', '.join(tried)}: no plan") from None


def _several(problem: Problem, options: SearchOptions, family: type | None,
             cycloid: Problem | None) -> Found:
    base = None
    if family is not None and cycloid is not None:
        base = _search_several(cycloid, options, None, None)
    return _search_several(problem, options, family, base)
