"""One positioning problem (Sec. 3.2): both swings of a batch of intermediate postures,
integrated together, and their joining under the constraints.

For a batch of candidate postures θ_am, Swing A (θ_a0 → θ_am) is integrated forward from rest
(Eq. 8, κ_A = 1) and Swing B (θ_am → θ_ad) backward from rest at the goal; the constraints
(:mod:`nonholo.constraints`) bound each swing's factor and the free rotation's; Eq. 9–11
(:mod:`nonholo.connection`) join them.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from .connection import Connection, connect, mask
from .constraints import ConstraintSet, FreeRotation, Resolution
from .integrate import RK4, Integrator, PassivePath, SwingJob, integrate_swings
from .model import UnderactuatedRobot
from .profiles import CYCLOID, Profile
from .swing import Swing

#: Extra shortest free rotation (s) while candidates are ranked with the ranking integrator:
#: its error would otherwise let a posture whose free rotation vanishes pass, and integrated
#: accurately it may have to wait a full turn.
COARSE_MARGIN = 1e-3


class SwingACache:
    """Swing A tables already integrated, keyed on everything that determines them (robot,
    start, postures, integrator, profile). Swing A from a fixed start to a fixed candidate set
    is the same for every goal (the paper's Fig. 4 map), so a sweep that passes one cache to
    every plan integrates it once. The ``size`` most recent batches are kept."""

    def __init__(self, size: int = 4) -> None:
        self.size = int(size)
        self._store: OrderedDict[tuple[object, ...], PassivePath] = OrderedDict()
        self.hits = 0

    def __len__(self) -> int:
        return len(self._store)

    def clear(self) -> None:
        self._store.clear()

    def integrate(self, robot: UnderactuatedRobot, jobs: list[SwingJob],
                  integrator: Integrator, table: bool, keep: list[bool]) -> list[PassivePath]:
        """Integrate the jobs together; forward jobs marked in ``keep`` come from (or go to)
        the cache."""
        keys: list[tuple[object, ...] | None] = []
        for j, k in zip(jobs, keep):
            sw = j.swing
            keys.append((robot, float(np.asarray(j.theta_rest).flat[0]),
                         sw.start.tobytes(), sw.end.tobytes(), repr(integrator), table,
                         repr(sw.profile)) if k and not j.backward else None)
        out: list[PassivePath | None] = []
        for key in keys:
            hit = self._store.get(key) if key is not None else None
            if hit is not None:
                self._store.move_to_end(key)  # type: ignore[arg-type]
                self.hits += 1
            out.append(None if hit is None else hit.rows(slice(None)))
        todo = [i for i, o in enumerate(out) if o is None]
        if todo:
            done = integrate_swings(robot, [jobs[i] for i in todo], integrator=integrator,
                                    table=table)
            for i, path in zip(todo, done):
                out[i] = path
                if keys[i] is not None:
                    self._store[keys[i]] = path  # type: ignore[index]
                    while len(self._store) > self.size:
                        self._store.popitem(last=False)
        return out  # type: ignore[return-value]


@dataclass(frozen=True)
class Ends:
    """The passive joint where Swing A ends and Swing B starts, for a batch of B postures.

    ``mid`` (B, n-1) rad; ``theta_p*`` rad and ``rate_p*`` (dθ_p/ds at κ = 1) rad, (B,);
    ``kappa_*_max`` the largest factors every constraint allows (1/s, inf for no motion),
    Swing A's including the free rotation's and ``kappa_a_swing`` without it; ``inside_*``
    each swing's admission (positions); the swings' s-tables.
    """

    mid: np.ndarray
    theta_pA: np.ndarray
    rate_pA: np.ndarray
    theta_pB: np.ndarray
    rate_pB: np.ndarray
    kappa_a_max: np.ndarray
    kappa_b_max: np.ndarray
    path_a: PassivePath
    path_b: PassivePath
    kappa_a_swing: np.ndarray
    inside_a: np.ndarray
    inside_b: np.ndarray

    @property
    def inside(self) -> np.ndarray:
        return self.inside_a & self.inside_b

    def rows(self, i: np.ndarray | slice) -> Ends:
        """The postures ``i`` of the batch."""
        return Ends(self.mid[i], self.theta_pA[i], self.rate_pA[i], self.theta_pB[i],
                    self.rate_pB[i], self.kappa_a_max[i], self.kappa_b_max[i],
                    self.path_a.rows(i), self.path_b.rows(i), self.kappa_a_swing[i],
                    self.inside_a[i], self.inside_b[i])


@dataclass
class Problem:
    """One positioning problem: robot, start and goal (joint angles, rad), constraints, the
    plan's integrator and the cheaper one that ranks candidates (None: the plan's)."""

    robot: UnderactuatedRobot
    start: np.ndarray
    goal: np.ndarray
    constraints: ConstraintSet
    integrator: Integrator = field(default_factory=RK4)
    #: The timing profiles of Swing A and Swing B.
    profiles: tuple[Profile, Profile] = (CYCLOID, CYCLOID)
    #: A cheaper integrator for ranking candidates (None: always ``integrator``).
    ranking: Integrator | None = None
    #: Shortest free rotation allowed, s (see :func:`~nonholo.connection.connect`).
    min_free: float = 0.0
    cache: SwingACache = field(default_factory=SwingACache)
    evaluations: int = 0  # Eq. 8 evaluations spent so far
    #: The passive joint's rate at the start, rad/s (0: from rest). Otherwise Swing A's
    #: s-table depends on κ_A (dθ_p/ds(0) = ω/κ_A): see :meth:`ends_turning`.
    start_rate: float = 0.0

    @property
    def start_a(self) -> np.ndarray:
        return self.start[self.robot.a]

    @property
    def goal_a(self) -> np.ndarray:
        return self.goal[self.robot.a]

    @property
    def wrap(self) -> bool:
        """The passive joint may turn through 2π (no position limits: the paper's case)."""
        return self.constraints.wraps

    def swings(self, mid: np.ndarray, profile_a: Profile | None = None,
               profile_b: Profile | None = None) -> tuple[Swing, Swing]:
        """Swing A (start -> mid) and Swing B (mid -> goal) for a batch of postures (B, n-1),
        with the problem's profiles unless others are given."""
        a = Swing(np.broadcast_to(self.start_a, mid.shape), mid, profile_a or self.profiles[0])
        b = Swing(mid, np.broadcast_to(self.goal_a, mid.shape), profile_b or self.profiles[1])
        return a, b

    def ends(self, mid: np.ndarray, *, table: bool = False, coarse: bool = False,
             resolution: Resolution | None = None, cache: bool = False) -> Ends:
        """Integrate both swings of every candidate posture in one batch (see
        :meth:`ends_many`)."""
        return self.ends_many([(mid, *self.profiles)], table=table, coarse=coarse,
                              resolution=resolution, cache=cache)[0]

    def ends_many(self, groups: list[tuple[np.ndarray, Profile, Profile]], *,
                  table: bool = False, coarse: bool = False,
                  resolution: Resolution | None = None, cache: bool = False) -> list[Ends]:
        """The passive joint's state where the swings meet and the largest factors the
        constraints allow, for several batches of postures, each with its own profiles for
        Swing A and Swing B, all integrated together.

        Args:
            coarse: Integrate with the ranking integrator (when there is one).
            resolution: How densely the constraints read the tables; default COARSE with
                ``coarse``, else FINE.
            table: Keep the s-tables (the adaptive integrator otherwise keeps the ends only).
            cache: Keep (or take) Swing A of these batches in the problem's cache: a
                candidate set that every goal of a sweep shares.
        """
        if self.start_rate:
            raise ValueError("a start with the passive joint turning: its Swing A depends on "
                             "κ_A, use ends_turning")
        integrator = (self.ranking if coarse and self.ranking is not None
                      else self.integrator)
        res = resolution or (Resolution.COARSE if coarse else Resolution.FINE)
        r, cons = self.robot, self.constraints
        p = r.p
        need_table = table or cons.reads_table
        mids = [np.atleast_2d(np.asarray(m, dtype=float)) for m, _, _ in groups]
        swings = [self.swings(m, pa, pb) for m, (_, pa, pb) in zip(mids, groups)]
        jobs = []
        for m, (sw_a, sw_b) in zip(mids, swings):
            jobs += [SwingJob(sw_a, np.full(m.shape[0], self.start[p])),
                     SwingJob(sw_b, np.full(m.shape[0], self.goal[p]), backward=True)]
        paths = self.cache.integrate(r, jobs, integrator, need_table, [cache] * len(jobs))
        out = []
        for i, (m, (sw_a, sw_b)) in enumerate(zip(mids, swings)):
            path_a, path_b = paths[2 * i], paths[2 * i + 1]
            self.evaluations += path_a.evaluations + path_b.evaluations
            out.append(self._assess(m, sw_a, path_a, *self._assess_b(sw_b, path_b, res), res))
        return out

    def _assess_b(self, sw_b: Swing, path_b: PassivePath, res: Resolution
                  ) -> tuple[PassivePath, np.ndarray, np.ndarray]:
        """Swing B's table with its largest factor and its admission."""
        cons = self.constraints
        return (path_b, cons.swing_kappa(sw_b, path_b, "b", res),
                cons.swing_ok(sw_b.start, path_b, "b", sw_b, res))

    def _assess(self, m: np.ndarray, sw_a: Swing, path_a: PassivePath, path_b: PassivePath,
                k_b: np.ndarray, in_b: np.ndarray, res: Resolution) -> Ends:
        """The ends of both swings of postures ``m`` with their factors' bounds."""
        cons = self.constraints
        th_a, rate_a = path_a.theta[:, -1], path_a.dtheta[:, -1]
        th_b, rate_b = path_b.theta[:, 0], path_b.dtheta[:, 0]
        k_sw = cons.swing_kappa(sw_a, path_a, "a", res)
        k_a = np.minimum(k_sw, cons.free_kappa(
            FreeRotation(m, th_a, rate_a, th_b, self.wrap, self.min_free), res))
        in_a = cons.swing_ok(m, path_a, "a", sw_a, res)
        return Ends(m, th_a, rate_a, th_b, rate_b, k_a, k_b, path_a, path_b,
                    kappa_a_swing=k_sw, inside_a=in_a, inside_b=in_b)

    def ends_turning(self, mid: np.ndarray, kappa_a: np.ndarray, *, table: bool = False,
                     coarse: bool = False) -> Ends:
        """The ends of candidates (posture, κ_A) from a start where the passive joint turns at
        ``start_rate``: Swing A of every pair integrated from dθ_p/ds = ω/κ_A (its table holds
        for that κ_A alone), Swing B once per posture (it does not depend on κ_A).

        Args:
            mid: (M, n-1) postures θ_am, rad.
            kappa_a: (M, K) Swing A's factors for each posture, 1/s.

        Returns the ends of the M·K pairs, posture-major (pair ``i·K + k``). Swing B is
        integrated once per distinct posture (rows of ``mid`` may repeat)."""
        integrator = (self.ranking if coarse and self.ranking is not None
                      else self.integrator)
        res = Resolution.COARSE if coarse else Resolution.FINE
        r, p = self.robot, self.robot.p
        mid = np.atleast_2d(np.asarray(mid, dtype=float))
        kappa_a = np.asarray(kappa_a, dtype=float).reshape(mid.shape[0], -1)
        M, K = kappa_a.shape
        need_table = table or self.constraints.reads_table
        pairs = np.repeat(mid, K, axis=0)
        sw_a, _ = self.swings(pairs)
        distinct, which = np.unique(mid, axis=0, return_inverse=True)
        _, sw_b = self.swings(distinct)
        jobs = [SwingJob(sw_a, np.full(M * K, self.start[p]),
                         rate0=self.start_rate / kappa_a.ravel()),
                SwingJob(sw_b, np.full(distinct.shape[0], self.goal[p]), backward=True)]
        path_a, path_b = integrate_swings(r, jobs, integrator=integrator, table=need_table)
        self.evaluations += path_a.evaluations + path_b.evaluations
        path_b, k_b, in_b = self._assess_b(sw_b, path_b, res)
        rep = np.repeat(np.asarray(which).ravel(), K)
        return self._assess(pairs, sw_a, path_a, path_b.rows(rep), k_b[rep], in_b[rep], res)

    def connect(self, e: Ends, margin: float = 0.0) -> Connection:
        """Eq. 9–11 on the swings' ends, within the constraints' admissions; ``margin`` (s)
        lengthens the shortest free rotation allowed."""
        conn = connect(e.theta_pA, e.rate_pA, e.theta_pB, e.rate_pB, e.kappa_a_max,
                       e.kappa_b_max, wrap=self.wrap, min_free=self.min_free + margin)
        inside = e.inside
        return conn if inside.all() else mask(conn, inside)

    def evaluate(self, mid: np.ndarray, *, table: bool = False, coarse: bool = False,
                 resolution: Resolution | None = None, cache: bool = False
                 ) -> tuple[Connection, PassivePath, PassivePath]:
        """Integrate and connect a batch of candidate postures (:meth:`ends`, :meth:`connect`).

        With ``coarse`` (and a ranking integrator), the shortest free rotation is
        :data:`COARSE_MARGIN` longer."""
        e = self.ends(mid, table=table, coarse=coarse, resolution=resolution, cache=cache)
        margin = COARSE_MARGIN if coarse and self.ranking is not None else 0.0
        return self.connect(e, margin), e.path_a, e.path_b

    def total(self, mid: np.ndarray, coarse: bool = False,
              resolution: Resolution | None = None, cache: bool = False) -> np.ndarray:
        """Total positioning time of each candidate (inf where the sign condition fails)."""
        return self.evaluate(mid, coarse=coarse, resolution=resolution, cache=cache)[0].total
