"""Planning from a turning passive joint: the free rotation's own state as a start.

The active joints rest at θ_a0 while the passive joint turns at ω (rad/s): the state of a
free rotation, or of an arm whose passive joint was left turning. Swing A then starts from
dθ_p/ds = ω/κ_A, so Eq. 8's solution along it depends on κ_A (from rest it does not, Sec. 3.1):
the search runs over the pair (θ_am, κ_A). Swing B, from rest at the goal, is as ever.

For a pair, the passive joint leaves Swing A at θ_pA turning at ω_m = κ_A dθ_pA/ds; Eq. 11
fixes κ_B = ω_m / (dθ_pB/ds), which must be within Swing B's limits (κ_A cannot be lowered to
meet them without changing Swing A's table), and the free rotation waits for θ_pB.

The search: postures (one active joint: θ_a0 ± span every 5°; several: the Sobol set), each
with a geometric ladder of κ_A up to its closed-form bound, ranked with a cheap RK4. One active
joint: the ends are smooth functions of (θ_am, log κ_A), so they are splined onto a grid 10 ×
8 times denser, where the free rotation's edges (it shrinks to ``min_free``; the optimum is
often there) are resolved, and the grid's best local minima are taken with small shifts in
κ_A. Several: points just short of those edges along each of the best postures' ladders, and
a batched pattern search in (θ_am, log κ_A) from the best pairs. The candidates are then
integrated in full (the finalists, best first).

Near a seed (``near``: the (θ_am, κ_A) of a plan made from a nearby state, e.g. the one a
closed loop planned ahead from a predicted state) the same steps run on a small window about
it (:data:`NEAR_NODES` postures :data:`NEAR_STEP` apart, :data:`NEAR_KAPPAS` factors over
± :data:`NEAR_LOG` in log κ_A), with fewer finalists: a fraction of the search's time. Its
caller falls back on the whole search when nothing there passes.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from .connection import Connection, connect, mask, take, take_rows
from .constants import TWO_PI
from .errors import NoPlanError
from .problem import Ends, Problem
from .search import (Found, SearchOptions, SearchReport, _sobol_candidates, on_wider_sets,
                     posture_range, ranking_integrator)

log = logging.getLogger(__name__)

#: Node spacing of the postures for one active joint (rad).
NODE_STEP = np.pi / 36.0
#: κ_A ladder per posture: this many factors from KAPPA_LOW to 1 times the closed-form bound.
KAPPAS = 12
#: ... several active joints: fewer factors per posture (the pattern search refines them).
KAPPAS_ND = 8
KAPPA_LOW = 0.08
#: Both factors are kept this far below their bounds: the plan cannot be slowed afterwards
#: (its Swing A holds for its κ_A alone), so the margin absorbs a limit passed between the
#: nodes the bound was read at.
KAPPA_MARGIN = 2e-3
#: Relative steps in κ_A short of a located edge of the free rotation.
EDGE_BACKOFF = (1e-4, 1e-3, 1e-2)
#: RK4 steps of the ranking (unless the options say): the pairs are not splined, so the
#: ranking only orders them, and the finalists are integrated in full.
RANKING_STEPS = 16
#: Pairs integrated in full.
FINALISTS = 12
#: Postures (the best by their ladder's best pair) whose edges along κ_A are located.
EDGE_POSTURES = 16


#: The window of a search near a seed: postures this far apart (rad), this many each side of
#: the seed's (one active joint; several: the seed's posture, refined by the pattern search
#: from steps of NEAR_STEP), κ_A ladders of NEAR_KAPPAS factors over exp(± NEAR_LOG) times the
#: seed's, the local minima taken as finalists (one active joint) ...
NEAR_STEP = NODE_STEP / 4.0
NEAR_NODES = 3
NEAR_KAPPAS = 9
NEAR_LOG = 0.4
NEAR_MINIMA = 2
#: ... the best nodes of the window integrated in full besides, and (several active joints)
#: the pattern search's starts.
NEAR_FINALISTS = 2
NEAR_STARTS = 2


def connect_turning(problem: Problem, e: Ends, kappa_a: np.ndarray,
                    margin: float = 0.0) -> Connection:
    """Eq. 9–11 for pairs (posture, κ_A) whose κ_A is fixed: infeasible where κ_A exceeds
    Swing A's bound (or the free rotation's), or where the κ_B it implies exceeds Swing B's."""
    keep = kappa_a <= (1.0 - KAPPA_MARGIN) * e.kappa_a_max
    with np.errstate(invalid="ignore"):
        conn = connect(e.theta_pA, e.rate_pA, e.theta_pB, e.rate_pB,
                       np.where(keep, kappa_a, np.nan), (1.0 - KAPPA_MARGIN) * e.kappa_b_max,
                       wrap=problem.wrap, min_free=problem.min_free + margin)
        keep &= conn.ok & (conn.kappa_a >= kappa_a * (1.0 - 1e-12)) & e.inside
    return mask(conn, keep)


@dataclass(frozen=True)
class Finalist:
    """A pair integrated in full: the posture, its connection (a batch of one) and tables."""

    mid: np.ndarray
    conn: Connection
    ends: Ends


def _postures(problem: Problem, options: SearchOptions) -> np.ndarray:
    r = problem.robot
    if r.a.size == 1:
        x0 = float(problem.start_a[0])
        a, b = posture_range(problem, options.span)
        m = max(4, int(np.ceil((b - a) / NODE_STEP)))
        nodes = np.linspace(a, b, m + 1)
        nodes = nodes[np.abs(nodes) > 1e-9]
        return x0 + nodes[:, None]
    return _sobol_candidates(problem, options.candidates, options.span, options.seed)


def _edges(problem: Problem, e: Ends, conn: Connection, kappa: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """(posture index, κ_A) just short of each edge along a posture's ladder where the free
    rotation shrinks to ``min_free`` (beyond it: a turn more, or infeasible)."""
    M, K = kappa.shape
    omega = (kappa.ravel() * e.rate_pA).reshape(M, K)
    with np.errstate(invalid="ignore", divide="ignore"):
        ahead = (np.sign(omega) * (e.theta_pB - e.theta_pA).reshape(M, K))
        branch = np.floor(ahead / TWO_PI + 1e-12) if problem.wrap else np.zeros_like(ahead)
    ok = conn.ok.reshape(M, K)
    idx, kap = [], []
    for i in range(M):
        for k in range(K - 1):
            for j, n in ((k, k + 1), (k + 1, k)):  # the feasible side j, the other n
                if not ok[i, j] or not np.isfinite(omega[i, n]) or omega[i, n] == 0:
                    continue
                e_j = (ahead[i, j] - TWO_PI * branch[i, j]) / abs(omega[i, j]) - problem.min_free
                e_n = (ahead[i, n] - TWO_PI * branch[i, j]) / abs(omega[i, n]) - problem.min_free
                if e_j >= 0 > e_n:
                    w = e_j / (e_j - e_n)
                    edge = kappa[i, j] + w * (kappa[i, n] - kappa[i, j])
                    for d in EDGE_BACKOFF:
                        idx.append(i)
                        kap.append(edge - np.sign(kappa[i, n] - kappa[i, j]) * d * edge)
    return np.array(idx, dtype=int), np.array(kap, dtype=float)


#: The one-joint search's fine grid: postures every NODE_STEP / FINE_POSTURES, κ_A ladders
#: FINE_KAPPAS times denser, both splined from the nodes.
FINE_POSTURES = 10
FINE_KAPPAS = 8
#: Local minima of the fine grid taken as finalists, each with these relative shifts in κ_A.
MINIMA = 8
SHIFTS = (0.0, -1e-3, 1e-3, -1e-2, 1e-2)


def _local_minima_2d(total: np.ndarray) -> np.ndarray:
    """Flat indices of the finite local minima of a 2-D array (4-neighbourhood), best first."""
    t = np.where(np.isfinite(total), total, np.inf)
    pad = np.pad(t, 1, constant_values=np.inf)
    c = pad[1:-1, 1:-1]
    ok = (np.isfinite(c) & (c <= pad[:-2, 1:-1]) & (c <= pad[2:, 1:-1])
          & (c <= pad[1:-1, :-2]) & (c <= pad[1:-1, 2:]))
    idx = np.flatnonzero(ok)
    return idx[np.argsort(t.ravel()[idx], kind="stable")]


def _splined_1d(problem: Problem, mids: np.ndarray, ladder: np.ndarray, top: np.ndarray,
                e: Ends, minima: int = MINIMA
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """One active joint: the ends of the (posture, κ_A/κ_cl) node grid splined onto a grid
    :data:`FINE_POSTURES` × :data:`FINE_KAPPAS` times denser (they are smooth functions of
    both, as along θ_am from rest), joined there; the best ``minima`` local minima with small
    shifts in κ_A are returned as (postures (F, 1), κ_A (F,), their minimum's total there
    (F,) s) with the fine grid's size."""
    from .integrate import not_a_knot

    cons = problem.constraints
    x = mids[:, 0] - problem.start_a[0]
    M, K = len(x), ladder.size
    lg = np.log(ladder)
    fl = np.linspace(lg[0], lg[-1], FINE_KAPPAS * (K - 1) + 1)
    # Each side of the start apart (the swing's extent changes sign there): its nodes and
    # a grid FINE_POSTURES times denser between its outer ones.
    sides = []
    for sel in (x < 0, x > 0):
        idx = np.flatnonzero(sel)
        if idx.size >= 4:
            xs = x[idx]
            sides.append((idx, np.linspace(xs.min(), xs.max(),
                                           FINE_POSTURES * (idx.size - 1) + 1)))
    if not sides:
        return np.empty((0, 1)), np.empty(0), np.empty(0), 0
    fx = np.concatenate([f for _, f in sides])

    def grid2(v: np.ndarray) -> np.ndarray:  # (M, K) -> (Fm, Fk), along κ then posture
        along_k = not_a_knot(lg, v.reshape(M, K).T, fl)  # (Fk, M)
        return np.concatenate([not_a_knot(x[idx], along_k[:, idx].T, f) for idx, f in sides])

    def grid1(v: np.ndarray) -> np.ndarray:  # (M,) -> (Fm,)
        return np.concatenate([not_a_knot(x[idx], v[idx][:, None], f)[:, 0]
                               for idx, f in sides])

    th_a, rate_a = grid2(e.theta_pA), grid2(e.rate_pA)
    rep = slice(None, None, K)  # Swing B: one per posture
    th_b, rate_b = grid1(e.theta_pB[rep]), grid1(e.rate_pB[rep])
    with np.errstate(divide="ignore", invalid="ignore"):
        rho_a = grid2(np.where(np.isfinite(e.kappa_a_max), e.kappa_a_max, 1e9)
                      / np.repeat(top, K))
        cl_b = cons.closed_kappa((problem.goal_a[0] - mids[:, 0])[:, None],
                                 problem.profiles[1])
        rho_b = np.clip(np.nan_to_num(e.kappa_b_max[rep] / cl_b, nan=1.0, posinf=1.0), 0, 1)
    fine_top = cons.closed_kappa(fx[:, None], problem.profiles[0])
    fine_top = np.where(np.isfinite(fine_top), fine_top, 10.0)
    k_b = cons.closed_kappa((problem.goal_a[0] - problem.start_a[0] - fx)[:, None],
                            problem.profiles[1]) * grid1(rho_b)
    inside = (grid2(e.inside.astype(float)) > 1 - 1e-9)
    kap = fine_top[:, None] * np.exp(fl)[None, :]
    keep = inside & (np.exp(fl)[None, :] <= (1.0 - KAPPA_MARGIN) * rho_a)
    with np.errstate(invalid="ignore"):
        conn = connect(th_a, rate_a, th_b[:, None], rate_b[:, None], np.where(keep, kap, np.nan),
                       (1.0 - KAPPA_MARGIN) * k_b[:, None], wrap=problem.wrap,
                       min_free=problem.min_free)
        keep &= conn.ok & (conn.kappa_a >= kap * (1.0 - 1e-12))
    total = np.where(keep, conn.total, np.inf)
    picks = _local_minima_2d(total)[:minima]
    i, j = np.unravel_index(picks, total.shape)
    pm = np.repeat(fx[i], len(SHIFTS))
    pk = (kap[i, j][:, None] * (1.0 + np.array(SHIFTS))[None, :]).ravel()
    return (problem.start_a[0] + pm[:, None], pk, np.repeat(total[i, j], len(SHIFTS)),
            int(total.size))


#: Several active joints: the best pairs refined together by a pattern search in
#: (θ_am, log κ_A), with these first steps (rad, and in log κ_A), halved when no step improves.
REFINE_STARTS = 6
REFINE_STEP = 0.2
REFINE_LOG_STEP = 0.2
REFINE_ITERATIONS = 12


def _refine(problem: Problem, mids: np.ndarray, kappa: np.ndarray, totals: np.ndarray,
            step: float = REFINE_STEP, log_step: float = REFINE_LOG_STEP
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A batched pattern search over (θ_am, log κ_A) from several pairs at once, with the
    ranking integrator: every start tries ± its step along each posture axis and in log κ_A,
    all in one batch, moves to its best improvement or halves its step. Returns the pairs
    reached, with small shifts in κ_A, and their ranked totals (they are integrated in full
    with the finalists)."""
    x = np.concatenate([mids, np.log(kappa)[:, None]], axis=1)
    f = totals.astype(float).copy()
    S, D = x.shape
    h = np.tile(np.r_[np.full(D - 1, step), log_step], (S, 1))
    eye = np.eye(D)
    for _ in range(REFINE_ITERATIONS):
        trial = (x[:, None, :] + np.concatenate([eye, -eye])[None] * h[:, None, :]
                 ).reshape(-1, D)
        e = problem.ends_turning(trial[:, :-1], np.exp(trial[:, -1])[:, None], coarse=True)
        t = connect_turning(problem, e, np.exp(trial[:, -1])).total.reshape(S, 2 * D)
        j = np.argmin(t, axis=1)
        better = t[np.arange(S), j] < f
        x[better] = trial.reshape(S, 2 * D, D)[better, j[better]]
        f[better] = t[np.arange(S), j][better]
        h[~better] *= 0.5
    shift = 1.0 + np.array(SHIFTS)  # next to an edge, the full integration may fall off it
    return (np.repeat(x[:, :-1], shift.size, axis=0),
            (np.exp(x[:, -1])[:, None] * shift).ravel(), np.repeat(f, shift.size))


def _near_postures(problem: Problem, mid: np.ndarray, span: float) -> np.ndarray:
    """The postures of a search near ``mid``: one active joint, :data:`NEAR_NODES` each side
    :data:`NEAR_STEP` apart within θ_a0 ± ``span`` and the joint's limits (as the whole
    search's, the start posture itself left out); several, ``mid`` alone."""
    r = problem.robot
    if r.a.size > 1:
        return np.asarray(mid, dtype=float)[None].copy()
    a, b = posture_range(problem, span)
    x0 = float(problem.start_a[0])
    offsets = float(mid[0]) - x0 + NEAR_STEP * np.arange(-NEAR_NODES, NEAR_NODES + 1)
    keep = (offsets >= a) & (offsets <= b) & (np.abs(offsets) > 1e-9)
    return x0 + offsets[keep][:, None]


def search_turning(problem: Problem, options: SearchOptions,
                   near: tuple[np.ndarray, float] | None = None
                   ) -> tuple[list[Finalist], SearchReport]:
    """Search (θ_am, κ_A) from a turning start (see the module), or only near the pair
    ``near`` = (θ_am (n-1,) rad, κ_A 1/s). Returns the finalists that can be joined, best
    first, and the report. Several active joints: where the Sobol set has no pair that can
    be joined, the whole search runs again on the wider sets the search from rest tries
    (:func:`~nonholo.search.on_wider_sets`) before refusing.

    Raises:
        NoPlanError: no pair can be joined within the limits.
    """
    if near is not None or problem.robot.a.size == 1:
        return _search_turning(problem, options, near)
    return on_wider_sets(lambda o: _search_turning(problem, o), options,
                         "the turning passive joint's Sobol set")


def _search_turning(problem: Problem, options: SearchOptions,
                    near: tuple[np.ndarray, float] | None = None
                    ) -> tuple[list[Finalist], SearchReport]:
    """:func:`search_turning` on the options' candidate set alone."""
    cons = problem.constraints
    if options.ranking_steps is None:
        problem.ranking = ranking_integrator(
            problem, dataclasses.replace(options, ranking_steps=RANKING_STEPS))
    mids = (_postures(problem, options) if near is None
            else _near_postures(problem, near[0], options.span))
    if not mids.shape[0]:
        raise NoPlanError("no posture of the window about the seed lies within the active "
                          "joint's limits")
    prof_a = problem.profiles[0]
    top = cons.closed_kappa(mids - problem.start_a[None], prof_a)  # (M,)
    top = np.where(np.isfinite(top), top, 10.0)  # an unlimited swing: up to 10 /s
    if near is None:
        K = KAPPAS if problem.robot.a.size == 1 else KAPPAS_ND
        ladder = np.geomspace(KAPPA_LOW, 1.0, K)
    else:  # the seed's factor relative to its posture's bound, and around it
        K = NEAR_KAPPAS
        seed_top = float(cons.closed_kappa(np.asarray(near[0], float)[None]
                                           - problem.start_a[None], prof_a)[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = float(near[1]) / (seed_top if np.isfinite(seed_top) else 10.0)
        rel = float(np.clip(rel, KAPPA_LOW, 1.0)) if np.isfinite(rel) else 1.0
        ladder = rel * np.exp(np.linspace(-NEAR_LOG, NEAR_LOG, K))
    kappa = top[:, None] * ladder[None, :]
    e = problem.ends_turning(mids, kappa, coarse=True)
    conn = connect_turning(problem, e, kappa.ravel())
    feasible = int(np.isfinite(conn.total).sum())
    best_of = np.min(conn.total.reshape(len(mids), K), axis=1)
    # One active joint: the splines (below) resolve the edges; several: located here.
    keep = np.argsort(best_of, kind="stable")[:EDGE_POSTURES if mids.shape[1] > 1 else 0]
    keep = keep[np.isfinite(best_of[keep])]
    sub = np.repeat(keep * K, K) + np.tile(np.arange(K), keep.size)
    ei, ek = _edges(problem, e.rows(sub), take_rows(conn, sub), kappa[keep])
    ei = keep[ei]
    # Ranked: the ladder's best pairs and the edge points (those ranked too, with the
    # ranking integrator), then the best distinct ones in full.
    cand_i = [np.repeat(np.arange(len(mids)), K)]
    cand_k = [kappa.ravel()]
    cand_t = [conn.total]
    if ei.size:
        e2 = problem.ends_turning(mids[ei], ek[:, None], coarse=True)
        c2 = connect_turning(problem, e2, ek)
        cand_i.append(ei)
        cand_k.append(ek)
        cand_t.append(c2.total)
        feasible += int(np.isfinite(c2.total).sum())
    ci, ck, ct = (np.concatenate(x) for x in (cand_i, cand_k, cand_t))
    method = (f"postures × {K} κ_A from a passive rate of {problem.start_rate:.4g} rad/s "
              f"({len(mids)} postures{'' if near is None else ' near a seed'}, "
              f"{ei.size} edge points)")
    extra_mid = np.empty((0, mids.shape[1]))
    extra_k = extra_t = np.empty(0)
    if problem.robot.a.size == 1 and feasible:
        extra_mid, extra_k, extra_t, size = _splined_1d(problem, mids, ladder, top, e,
                                                        MINIMA if near is None else NEAR_MINIMA)
        method += f", splined to {size} pairs"
    if feasible == 0:
        raise NoPlanError(
            f"no intermediate posture and Swing A speed ({len(ci)} pairs: {method}) joins the "
            f"turning passive joint to the goal within the limits (the passive rates after "
            "Swing A and before Swing B have opposite signs, or Swing B's factor that Eq. 11 "
            "then fixes exceeds its limits); try another goal, wider limits, or a wider search")
    order = np.argsort(ct, kind="stable")
    if near is not None:
        taken, starts_of = NEAR_FINALISTS, NEAR_STARTS
    else:
        taken, starts_of = FINALISTS if not extra_k.size else FINALISTS // 3, REFINE_STARTS
    order = order[np.isfinite(ct[order])][:taken]
    if mids.shape[1] > 1 and order.size and starts_of:
        starts = order[:starts_of]
        extra_mid, extra_k, extra_t = _refine(problem, mids[ci[starts]], ck[starts], ct[starts],
                                     *((REFINE_STEP, REFINE_LOG_STEP) if near is None
                                       else (NEAR_STEP, REFINE_LOG_STEP / 4.0)))
        method += f", {starts.size} refined by a pattern search"
    fin_mid = np.concatenate([mids[ci[order]], extra_mid])
    fin_k = np.concatenate([ck[order], extra_k])
    out = _in_full(problem, fin_mid, fin_k, np.concatenate([ct[order], extra_t]),
                   FIRST_ROUND if near is None else fin_k.size)
    report = SearchReport(method=method, candidates=int(len(ci)), feasible=feasible,
                          best_grid_total=float(ct[order[0]]) if order.size else np.inf,
                          refined_total=float(out[0].conn.total[0]) if out else np.inf,
                          evaluations=problem.evaluations, near=near is not None)
    if not out:
        raise NoPlanError(
            f"the pairs the search ranked ({method}) cannot be joined when integrated "
            "accurately; try a finer --steps or another goal")
    return out, report


#: Finalists integrated in full in rounds, best ranked first: the first round's size, and
#: how much (relative) a later candidate's ranked total may exceed the best total found in
#: full so far and still be integrated before the finalists are returned (the ranked totals
#: come from the ranking integrator; the rest are integrated only when every finalist
#: before them failed its check).
FIRST_ROUND = 10
RANKED_SLACK = 0.01


class _Finalists(list):  # type: ignore[type-arg]
    """Finalists best first, the ones the ranking put far behind integrated on demand: a
    list of those integrated so far that grows when iterated past its end."""

    def __init__(self, first: list[Finalist], rest: Callable[[], list[Finalist]]) -> None:
        super().__init__(first)
        self._rest: Callable[[], list[Finalist]] | None = rest

    def __iter__(self) -> Iterator[Finalist]:
        i = 0
        while True:
            if i == len(self) and self._rest is not None:
                more, self._rest = self._rest(), None
                self.extend(more)
            if i >= len(self):
                return
            yield self[i]
            i += 1


def _in_full(problem: Problem, mid: np.ndarray, kappa: np.ndarray, ranked: np.ndarray,
             first_round: int = FIRST_ROUND) -> list[Finalist]:
    """The candidates integrated in full, best first: in ranked order, the first
    ``first_round`` and every one ranked within :data:`RANKED_SLACK` of the best total
    found; the others only when iterated to (:class:`_Finalists`). (Each round is one pass
    of the integrator, whose cost is mostly per step: a search near a seed, with few
    candidates, integrates them in one.)"""
    order = np.argsort(ranked, kind="stable")

    def run(idx: np.ndarray) -> list[Finalist]:
        if not idx.size:
            return []
        ef = problem.ends_turning(mid[idx], kappa[idx][:, None], table=True)
        cf = connect_turning(problem, ef, kappa[idx])
        return [Finalist(mid[idx[j]], take(cf, int(j)), ef.rows(slice(int(j), int(j) + 1)))
                for j in np.argsort(cf.total, kind="stable") if np.isfinite(cf.total[j])]

    first, rest = order[:first_round], order[first_round:]
    out = run(first)
    best = out[0].conn.total[0] if out else np.inf
    close = rest[ranked[rest] <= best * (1.0 + RANKED_SLACK)] if np.isfinite(best) else rest
    if close.size:
        out = sorted(out + run(close), key=lambda f: float(f.conn.total[0]))
        rest = rest[~np.isin(rest, close)]
    return _Finalists(out, lambda: run(rest))


def found(problem: Problem, fin: Finalist, report: SearchReport) -> Found:
    """A finalist as the search's answer (for :func:`~nonholo.results.build_plan`)."""
    return Found(fin.mid, fin.conn, fin.ends.path_a, fin.ends.path_b, problem.profiles, report,
                 fin.mid[None])
