"""A robust choice of the intermediate posture: the plan a closed loop lands soonest under
model errors within a set.

A closed loop that identifies the model during Swing A (:class:`~nonholo.feedback.
LandingController`) runs Swing A at the planned κ_A on the true robot, then waits for the
true θ_pB and starts Swing B with κ_B from the measured rate (Sec. 4). On a model j of the
set, Swing A ends at θ_pA^j turning at ω_j = κ_A dθ_pA^j/ds, and that controller then takes

    T_j = 1/κ_A + gap_j/|ω_j| + 1/κ_B^j,   κ_B^j = ω_j / (dθ_pB^j/ds),

gap_j the free rotation from θ_pA^j to the next passage through θ_pB^j (at least ``min_free``
long). The nominal optimum often has almost no free rotation, or a rate that a small error
turns around: on another model it misses the passage and waits a full turn, or cannot wait at
all (κ_B^j beyond Swing B's limits, or rates of opposite signs). The robust search ranks the
postures by max_j T_j, with κ_A lowered (in closed form) so that κ_B^j is within Swing B's
limits on every model.

The models are the nominal one and those of an :class:`Uncertainty` (every link's mass, and/or
rotational inertia, off by the given fractions). One active joint: the swings' ends on every
model at 5° nodes, splined onto the fast search's fine grid
(:func:`~nonholo.search.splined_ends`); several: the Sobol set. The best postures are then
integrated in full on every model and the best of them is the plan (on the nominal model).
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass

import numpy as np

from .connection import Connection, connect, take
from .constraints import ConstraintSet
from .errors import InputError, NoPlanError
from .model import UnderactuatedRobot, perturbed
from .problem import Ends, Problem
from .profiles import Profile
from .search import (_DENSITY, _NODE_STEP, NEAR_MINIMA, NEAR_NODE_STEP, Found, SearchOptions,
                     SearchReport, _local_minima, _sobol_candidates, near_refined,
                     near_window, posture_range, splined_ends)

#: Postures integrated in full on every model (the robust ranking's best local minima, each
#: with its neighbours on the fine grid).
MINIMA = 4
#: Several active joints: the best Sobol candidates integrated in full.
FINALISTS = 12
#: One active joint with profile variants: the best pairings whose minima are integrated.
PAIRINGS = 3


@dataclass(frozen=True)
class Uncertainty:
    """The model errors a robust plan allows for: every link's mass off by each fraction of
    ``mass`` (its rotational inertia about the centre of mass kept), and every link's
    rotational inertia off by each fraction of ``inertia`` (its mass kept)."""

    mass: tuple[float, ...] = (-0.1, 0.1)
    inertia: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        for name in ("mass", "inertia"):
            values = getattr(self, name)
            try:
                ok = all(np.isfinite(v) and v > -1.0 for v in values)
            except TypeError:
                ok = False
            if not ok:
                raise InputError(f"Uncertainty.{name} must be fractions greater than -1, "
                                 f"got {values!r}")
        if not (self.mass or self.inertia):
            raise InputError("an Uncertainty needs at least one mass or inertia error")

    def models(self, robot: UnderactuatedRobot) -> list[UnderactuatedRobot]:
        """The models besides the nominal one (made once per robot and uncertainty: a
        closed loop re-plans on the same ones)."""
        known = _MODELS.setdefault(robot, {})
        if self not in known:
            out = [perturbed(robot, mass_error=m, name=f"{robot.name} (mass {m:+g})")
                   for m in self.mass if m]
            out += [perturbed(robot, inertia_error=i, name=f"{robot.name} (inertia {i:+g})")
                    for i in self.inertia if i]
            known[self] = out
        return list(known[self])


#: Uncertainty.models per robot (kept while the robot is).
_MODELS: weakref.WeakKeyDictionary[UnderactuatedRobot, dict[Uncertainty, list[
    UnderactuatedRobot]]] = weakref.WeakKeyDictionary()


def _on(problem: Problem, robot: UnderactuatedRobot) -> Problem:
    """The same problem on another model of the arm."""
    return dataclasses.replace(problem, robot=robot,
                               constraints=ConstraintSet(robot, problem.constraints.items),
                               evaluations=0)


@dataclass(frozen=True)
class _Worst:
    """The robust ranking of a batch of postures: κ_A, the nominal connection at that κ_A,
    and the worst time over the models (inf where some model cannot be joined)."""

    kappa_a: np.ndarray
    nominal: Connection
    worst: np.ndarray


def _worst(problem: Problem, ends: list[tuple[np.ndarray, ...]]) -> _Worst:
    """``ends`` per model (nominal first): θ_pA, rate_pA, κ_A bound (Swing A and the free
    rotation), θ_pB, rate_pB, κ_B bound, admitted. Each array (F,)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        th_a, rate_a, k_a, th_b, rate_b, k_b, ok = ends[0]
        kappa = np.minimum(k_a, k_b * rate_b / rate_a)  # the nominal plan's κ_A (Eq. 11)
        for th_a, rate_a, k_a, th_b, rate_b, k_b, ok in ends[1:]:
            same = rate_a * rate_b > 0
            kappa = np.where(same, np.minimum(kappa, np.minimum(k_a, k_b * rate_b / rate_a)),
                             np.nan)
        kappa = np.where(np.isfinite(kappa) & (kappa > 0), kappa, np.nan)
        worst = np.zeros_like(kappa)
        nominal = None
        for j, (th_a, rate_a, k_a, th_b, rate_b, k_b, ok) in enumerate(ends):
            c = connect(th_a, rate_a, th_b, rate_b, kappa, np.full_like(kappa, np.inf),
                        wrap=problem.wrap, min_free=problem.min_free)
            t = np.where(ok & c.ok & (c.kappa_b <= k_b * (1 + 1e-9)), c.total, np.inf)
            worst = np.maximum(worst, t)
            if j == 0:
                nominal = c
    assert nominal is not None
    return _Worst(kappa, nominal, np.where(np.isfinite(worst), worst, np.inf))


def _tuple(e: Ends) -> tuple[np.ndarray, ...]:
    return (e.theta_pA, e.rate_pA, e.kappa_a_max, e.theta_pB, e.rate_pB, e.kappa_b_max,
            e.inside)


def robust_search(problem: Problem, options: SearchOptions, uncertainty: Uncertainty,
                  variants: list[tuple[Profile, Profile]] | None = None,
                  near: np.ndarray | None = None) -> Found:
    """The posture (and κ_A) with the least worst-case time over the nominal model and those
    of ``uncertainty`` (see the module). The plan is built on the nominal model.

    ``variants`` (one active joint): (Swing A, Swing B) profile pairs whose every pairing
    (Swing A of one, Swing B of another) is ranked too, as the profiles' optimisation does
    (near a seed, the problem's own pair, when among them, is always a finalist).

    ``near``: a posture (n-1,) rad, e.g. of a plan from a nearby start, about which alone the
    search looks, a fraction of the whole search's time. One active joint: within
    :func:`~nonholo.search.near_window`, its finalists integrated in full on the nominal
    model, the other models' ends at them splined from the ranking (the report's worst time
    is then as accurate as the ranking integrator). Several: the worst time's pattern search
    from it (:func:`~nonholo.search.near_refined`), the refined posture and the seed
    integrated in full on every model.

    Raises:
        NoPlanError: no posture can be joined on every model.
    """
    r = problem.robot
    problems = [problem] + [_on(problem, m) for m in uncertainty.models(r)]
    for p in problems[1:]:
        p.ranking = problem.ranking
    x0 = float(problem.start_a[0])
    chosen = problem.profiles
    if near is not None and r.a.size != 1:
        def worst(x: np.ndarray) -> np.ndarray:
            return _worst(problem, [_tuple(p.ends(x, coarse=True)) for p in problems]).worst

        cands, ranked, how = near_refined(problem, near, options.seed, worst)
        method = f"robust over {len(problems)} models: {how}"
        f = _finalists(problem, problems, cands, chosen, method, len(cands),
                       int(np.isfinite(ranked)), ranked)
        if f is None:
            raise NoPlanError(f"no posture near the seed ({method}) can be joined to the goal "
                              f"on every model of the uncertainty {uncertainty}")
        return _seeded(f[1])
    if r.a.size == 1:
        pairs = variants or [problem.profiles]
        if near is None:
            a, b = posture_range(problem, options.span)
            node_step, minima = _NODE_STEP, MINIMA
        else:
            a, b = near_window(problem, near)
            node_step, minima = NEAR_NODE_STEP, NEAR_MINIMA
        m = max(4, int(np.ceil((b - a) / node_step)))
        nodes = np.linspace(a, b, m + 1)
        k = np.arange(np.ceil(a / options.step * _DENSITY),
                      np.floor(b / options.step * _DENSITY) + 1)
        fine = k[k != 0] * (options.step / _DENSITY)
        ends = []
        for p in problems:
            sps = [splined_ends(p, e, nodes, fine, pa, pb) for e, (pa, pb) in zip(
                p.ends_many([(x0 + nodes[:, None], pa, pb) for pa, pb in pairs], coarse=True,
                            cache=p is problem), pairs)]
            A = [np.stack([getattr(sp, f) for sp in sps])[:, None] for f in
                 ("theta_pA", "rate_pA", "kappa_a", "inside_a")]
            B = [np.stack([getattr(sp, f) for sp in sps])[None] for f in
                 ("theta_pB", "rate_pB", "kappa_b", "inside_b")]
            ends.append((A[0], A[1], A[2], B[0], B[1], B[2], (A[3] > 1 - 1e-9) & (B[3] > 1 - 1e-9)))
        ranked = _worst(problem, ends)  # (G_A, G_B, F): Swing A of pair i with B of pair j
        best = ranked.worst.min(axis=2)
        picks: dict[tuple[int, int], list[int]] = {}
        top = [int(f) for f in np.argsort(best, axis=None, kind="stable")[:PAIRINGS]]
        if near is not None and problem.profiles in pairs:
            # Near a seed, the request's own profiles are finalists too: never worse than
            # keeping them.
            own = pairs.index(problem.profiles) * (len(pairs) + 1)
            top += [own] if own not in top else []
        for flat in top:
            ga, gb = np.unravel_index(int(flat), best.shape)
            if not np.isfinite(best[ga, gb]):
                continue
            row = picks.setdefault((int(ga), int(gb)), [])
            for i in _local_minima(ranked.worst[ga, gb])[:minima]:
                row += [j for j in (i - 1, i, i + 1) if 0 <= j < fine.size]
        size = fine.size * len(pairs) ** 2
        where = (f"±{options.span:.4g} rad" if near is None else
                 f"{x0 + a:.4g} to {x0 + b:.4g} rad (near a seed)")
        method = (f"robust over {len(problems)} models: {where}, RK4 "
                  f"{options.steps_for(1)} at {node_step:.4g} rad splined to {fine.size} "
                  f"postures" + (f" × {len(pairs) ** 2} profile pairings" if variants else ""))
        feasible = int(np.isfinite(ranked.worst).sum())
        groups = []
        for (ga, gb), row in picks.items():
            idx = np.unique(row)
            # Near a seed, the models besides the nominal one as ranked (their splines).
            others = None if near is None else [
                (*(x[ga, 0, idx] for x in e[:3]), *(x[0, gb, idx] for x in e[3:6]),
                 e[6][ga, gb, idx]) for e in ends[1:]]
            groups.append((x0 + fine[idx][:, None], (pairs[ga][0], pairs[gb][1]), others))
        best_found = _finalists_of(problem, problems, groups, method, size, feasible,
                                   float(np.min(ranked.worst))) or (np.inf, None)
        if best_found[1] is None:
            raise NoPlanError(
                f"no intermediate posture ({method}) can be joined to the goal on every model "
                f"of the uncertainty {uncertainty}: try a smaller uncertainty or another goal")
        return best_found[1] if near is None else _seeded(best_found[1])
    sobol = _sobol_candidates(problem, options.candidates, options.span, options.seed)
    ranked = _worst(problem, [_tuple(p.ends(sobol, coarse=True, cache=p is problem))
                              for p in problems])
    order = np.argsort(ranked.worst, kind="stable")
    cands = sobol[order[np.isfinite(ranked.worst[order])][:FINALISTS]]
    size = len(sobol)
    method = (f"robust over {len(problems)} models: sobol {options.candidates} in "
              f"±{options.span:.4g} rad (seed {options.seed})")
    feasible = int(np.isfinite(ranked.worst).sum())
    f = _finalists(problem, problems, cands, chosen, method, size, feasible,
                   float(np.min(ranked.worst))) if cands.size else None
    if f is None:
        raise NoPlanError(
            f"no intermediate posture ({method}) can be joined to the goal on every model of "
            f"the uncertainty {uncertainty}: try a smaller uncertainty or another goal")
    return f[1]


def _seeded(found: Found) -> Found:
    """``found``, its report saying it was searched near a seed alone."""
    return dataclasses.replace(found, report=dataclasses.replace(found.report, near=True))


def _finalists(problem: Problem, problems: list[Problem], cands: np.ndarray,
               profiles: tuple[Profile, Profile], method: str, size: int, feasible: int,
               ranked_best: float, others: list[tuple[np.ndarray, ...]] | None = None
               ) -> tuple[float, Found] | None:
    """The candidates integrated in full on every model with ``profiles`` (on the nominal one
    alone when the other models' ends at the candidates are given, ``others``: see
    :func:`_worst`): the best one's worst time and its answer (on the nominal model), or None
    where none can be joined."""
    return _finalists_of(problem, problems, [(cands, profiles, others)], method, size,
                         feasible, ranked_best)


def _finalists_of(problem: Problem, problems: list[Problem],
                  groups: list[tuple[np.ndarray, tuple[Profile, Profile],
                                     list[tuple[np.ndarray, ...]] | None]],
                  method: str, size: int, feasible: int, ranked_best: float
                  ) -> tuple[float, Found] | None:
    """:func:`_finalists` of several groups (candidates, their profiles, the other models'
    ends or None), every model's integrated in one batch: the best of them all."""
    full: list[list[Ends | None]] = [[None] * len(groups) for _ in problems]
    for m, p in enumerate(problems):
        todo = [g for g, (_, _, others) in enumerate(groups) if m == 0 or others is None]
        if todo:
            got = p.ends_many([(groups[g][0], *groups[g][1]) for g in todo], table=p is problem)
            for g, e in zip(todo, got):
                full[m][g] = e
    ranked = []  # each group's best: (worst time, group, index, its ranking)
    for g, (cands, profiles, others) in enumerate(groups):
        mine = [_tuple(full[0][g])] + (others if others is not None else
                                       [_tuple(full[m][g]) for m in range(1, len(problems))])
        final = _worst(problem, mine)
        i = int(np.argmin(final.worst))
        if np.isfinite(final.worst[i]):
            ranked.append((float(final.worst[i]), g, i, final))
    for worst, g, i, final in sorted(ranked, key=lambda x: (x[0], x[1])):
        cands, profiles, _ = groups[g]
        e = full[0][g]
        conn = take(problem.connect(dataclasses.replace(
            e, kappa_a_max=np.minimum(e.kappa_a_max, final.kappa_a))), i)
        if not bool(conn.ok[0]):
            continue
        report = SearchReport(method=method, candidates=size, feasible=feasible,
                              best_grid_total=ranked_best, refined_total=float(conn.total[0]),
                              evaluations=sum(p.evaluations for p in problems),
                              worst_total=worst)
        return worst, Found(cands[i], conn, e.path_a.rows(slice(i, i + 1)),
                            e.path_b.rows(slice(i, i + 1)), profiles, report, cands)
    return None


def worst_case(problem: Problem, found: Found, uncertainty: Uncertainty) -> float:
    """The worst time over the models (s) of the plan ``found`` (its posture and κ_A)."""
    mid = found.mid[None]
    ends = [p.ends(mid) for p in [problem] + [_on(problem, m)
                                              for m in uncertainty.models(problem.robot)]]
    tup = [_tuple(e) for e in ends]
    tup[0] = tup[0][:2] + (found.conn.kappa_a,) + tup[0][3:]
    return float(_worst(problem, tup).worst[0])
