"""The result types of planning and simulation: :class:`Plan`, :class:`Durations`,
:class:`Samples`, :class:`Check` and the motion's :class:`Phase`.

A :class:`Plan` is frozen: the self-check (:mod:`nonholo.check`) returns a new plan with its
:class:`Check` attached. Angles in rad, times in s, rates in rad/s, torques in N m.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np

from .connection import Connection
from .constants import SENSITIVE_AMPLIFICATION, TWO_PI
from .constraints import ConstraintSet
from .errors import InputError, NoPlanError
from .integrate import Integrator, PassivePath, QuinticSpline
from .model import UnderactuatedRobot
from .problem import Problem
from .profiles import Profile
from .search import SearchReport
from .swing import Swing

#: The most samples a plan's check takes along the plan (residual; simulation output).
MAX_CHECK_SAMPLES = 200_000


def times_at(total: float, rate: float) -> np.ndarray:
    """Times (s) at ``rate`` Hz from 0 to ``total`` inclusive (the last one at ``total``)."""
    m = int(np.floor(total * rate + 1e-9)) + 1
    t = np.arange(m) / rate
    return t if t[-1] >= total else np.append(t, total)


class Phase(IntEnum):
    """The phase of a positioning (Sec. 3.2), as stored in a ``phase`` array of samples."""

    SWING_A = 0
    FREE = 1
    SWING_B = 2
    REST = 3
    #: A polished motion (:mod:`nonholo.polish`): every joint at once, no swings.
    MOTION = 4

    @property
    def label(self) -> str:
        """A name for plots and viewers."""
        return ("Swing A", "free rotation", "Swing B", "at rest", "polished motion")[int(self)]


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

    Arrays are (m, n) in the model's joint order (rad, rad/s, rad/s², N m); ``phase`` holds
    :class:`Phase` values (0 Swing A, 1 free rotation, 2 Swing B, 3 at rest after the goal, 4 a
    polished motion).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    phase: np.ndarray


@dataclass(frozen=True)
class Check:
    """A plan's self-check by forward dynamics (:mod:`nonholo.check`): physics against physics.

    Attributes:
        residual_max: max |τ_p| along a dense sampling of the plan (N m): the passive joint's
            torque from Pinocchio's RNEA on the planned θ, θ̇, θ̈; zero up to integrator error.
        defect, defect_rate: exactness: the largest gap (rad, rad/s) between a segment of the
            plan re-simulated from the plan's own state (Pinocchio ABA, τ_p = 0, the plan's
            τ_a) and the plan at the segment's end.
        final_error: max over joints of |θ(T) − θ_goal| (rad) for an open-loop replay of the
            plan's torques from the start (to first order in the defects).
        final_rate: max over joints of |θ̇(T)| of that replay (rad/s).
        amplification: how much the motion amplifies a start error (the spectral norm of
            the state transition matrix from start to end; 1 for none).
        replay_rate: the rate (Hz) of the sampled torques of ``replay_error``.
        replay_error: where a replay of the torques sampled at ``replay_rate`` (linear between
            samples, as in a file written at that rate) ends: max |θ(T) − θ_goal| (rad).
        segments: segments of the multiple shooting.
        clearance: the smallest distance along the planned motion (m; between its samples too,
            :mod:`nonholo.collision`) to the scene or between the robot's checked pairs; NaN
            for a plan without collision checking ...
        clearance_pair: ... and which pair it was.
    """

    residual_max: float
    defect: float
    defect_rate: float
    final_error: float
    final_rate: float
    amplification: float
    replay_rate: float
    replay_error: float
    segments: int
    clearance: float = float("nan")
    clearance_pair: str = ""

    @property
    def sensitive(self) -> bool | None:
        """The motion amplifies a start error more than :data:`SENSITIVE_AMPLIFICATION`: run it
        closed loop. None when the check did not measure it (exactness alone)."""
        if np.isnan(self.amplification):
            return None
        return bool(self.amplification > SENSITIVE_AMPLIFICATION)

    def summary(self) -> dict[str, float | int | bool | None]:
        return {**dataclasses.asdict(self), "sensitive": self.sensitive}

    def scaled(self, factor: float) -> Check:
        """The check of the plan ``factor`` times as fast (:meth:`Plan.scaled`), without
        simulating it again: the original's multiple shooting, in the scaled plan's time (its
        swings' ``segments`` the same in s, as a fresh :func:`~nonholo.check.verify` cuts
        them; in the free rotation each :data:`~nonholo.check.SEGMENT_FREE` / ``factor`` s
        long, where a fresh check would cut them :data:`~nonholo.check.SEGMENT_FREE` long).
        Time-scaling commutes with it exactly: the scaled motion's torques are
        τ' = f² (τ − g) + g, so ABA gives θ̈' = f² θ̈ at the same angles with θ̇' = f θ̇, and
        every RK4 stage of a segment ``factor`` times as short is the original's, its rate
        rows × f. So ``defect`` (rad) is the same, ``defect_rate`` × f, the passive torque
        residual × f² (no gravity acts on the passive joint, Sec. 2), and where the replay of
        the exact torques ends is the same, its rate × f (``final_error``, ``final_rate``; to
        the second order of the transitions' finite differences).
        ``amplification`` (the transition's norm mixes angles and rates) and ``replay_error``
        (torques sampled at a fixed rate in s) do not scale: NaN."""
        f = float(factor)
        nan = float("nan")
        return dataclasses.replace(
            self, residual_max=self.residual_max * f * f, defect_rate=self.defect_rate * f,
            final_rate=self.final_rate * f, amplification=nan, replay_error=nan)


@dataclass(frozen=True)
class PolishReport:
    """What polishing a plan into a near-time-optimal motion did (:mod:`nonholo.polish`).

    Attributes:
        accepted: The polished motion replaced the exact plan.
        reason: Why it did not (empty when it did).
        exact_total: The exact plan's duration, s.
        polished_total: The polished motion's duration, s; when refused, the shortest the
            solves found (NaN when they found none).
        status: The optimiser's return status (IPOPT's): of the solve that gave the motion,
            or, when none passed, of the first solve.
        iterations: The optimiser's iterations, all tries.
        wall: Time spent polishing, s (the solves, the re-integration and the check).
        tries: (warm start, duration s or NaN, status) of each solve: from the exact plan,
            the posture seeds and, with ``variants``, straight lines to the goal and its
            turn-shifted copies; failed solves first, then in the order their motions were
            checked (shortest first). A motion not checked (longer than one that passed, or
            than the exact plan) has its solve's duration and says so in its status.
    """

    accepted: bool
    reason: str
    exact_total: float
    polished_total: float
    status: str
    iterations: int
    wall: float
    tries: tuple[tuple[str, float, str], ...] = ()

    def summary(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "tries": [list(t) for t in self.tries]}


@dataclass(frozen=True, eq=False)
class Plan:
    """A positioning plan (Sec. 3.2). Angles in rad, times in s, rates in rad/s.

    The passive angle is continuous (unwrapped): it ends at ``goal_unwrapped`` =
    goal + 2π·``turns``, the same configuration as the goal for a limitless revolute joint.
    ``wraps``: the passive joint may turn through 2π (it has no position limits).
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
    constraints: ConstraintSet
    integrator: Integrator
    search: SearchReport
    wraps: bool = True
    check: Check | None = None
    #: What sets each phase's speed: ``{"swing_a": ..., "free": ..., "swing_b": ...}``, e.g.
    #: "acceleration of joint1", "velocity of elbow_joint (passive)", "Eq. 11" (the factor
    #: follows from the other swing's).
    binding: dict[str, str] | None = None
    #: The passive joint's rate at t = 0, rad/s: 0 for a start at rest; otherwise the plan
    #: starts from the free rotation's state (active joints at rest, the passive joint
    #: turning), and Swing A's s-table holds for ``kappa_a`` alone (dθ_p/ds(0) = ω/κ_A).
    start_rate: float = 0.0
    #: The polish's report when one was asked for (:func:`~nonholo.planner.plan`'s
    #: ``polish``), on the exact plan it left in place or on the polished motion.
    polish: PolishReport | None = None
    #: "exact" (the two swings of Sec. 3) or "polished" (:class:`~nonholo.polish.PolishedPlan`).
    kind = "exact"

    @functools.cached_property
    def _splines(self) -> tuple[QuinticSpline, QuinticSpline]:
        return (self.path_a.spline(), self.path_b.spline())

    def with_check(self, check: Check) -> Plan:
        """The same plan with its self-check attached."""
        return dataclasses.replace(self, check=check)

    def scaled(self, factor: float) -> Plan:
        """The same motion ``factor`` times as fast: κ_A, κ_B and the passive rates times
        ``factor``, every duration divided by it (Sec. 3.1's time-scaling, both swings alike,
        so Eq. 11 holds). Exact: Eq. 8 contains no κ, so the s-tables hold for every factor.
        From a turning start the start rate scales too (Swing A's table starts from
        dθ_p/ds = ``start_rate`` / κ_A): this is the plan from the same posture with the
        passive joint turning ``factor`` times as fast. Its limits are not carried over (see
        :func:`~nonholo.check.held`); its check is, scaled alike
        (:meth:`Check.scaled`: the same simulation in scaled time; its amplification and
        sampled-file replay NaN).

        Raises:
            InputError: ``factor`` is not a positive finite number, or the plan is polished
                (its motion is not two swings of one profile each).
        """
        if self.kind != "exact":
            raise InputError("a polished plan cannot be time-scaled: its motion is not the two "
                             "swings of Sec. 3; scale its exact plan (plan.exact) instead")
        if isinstance(factor, bool) or not (isinstance(factor, (int, float, np.floating))
                                            and np.isfinite(factor) and factor > 0):
            raise InputError(f"the time-scaling factor must be a positive number, got "
                             f"{factor!r}")
        f = float(factor)
        d = self.durations
        return dataclasses.replace(
            self, kappa_a=self.kappa_a * f, kappa_b=self.kappa_b * f,
            passive_rate=self.passive_rate * f, start_rate=self.start_rate * f,
            durations=Durations(d.swing_a / f, d.free / f, d.swing_b / f),
            check=self.check.scaled(f) if self.check is not None else None)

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

    @property
    def start_velocity(self) -> np.ndarray:
        """θ̇ at t = 0 (n,), rad/s: zero but for the passive joint's ``start_rate``."""
        v = np.zeros(self.robot.n)
        v[self.robot.p] = self.start_rate
        return v

    def sample(self, t: np.ndarray | float) -> Samples:
        """θ, θ̇, θ̈ and the active torques (RNEA, with the model's gravity) at times ``t`` (s).

        Before 0 the arm rests at the start (a plan with a ``start_rate``: it is at the start
        at 0); after the total time, at the goal.
        """
        return self.sample_with_residual(t)[0]

    def sample_with_residual(self, t: np.ndarray | float) -> tuple[Samples, np.ndarray]:
        """:meth:`sample` and the passive joint's torque residual there (N m): RNEA's τ_p on
        the planned θ, θ̇, θ̈ (zero up to the integrator's error), from the same call."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        r = self.robot
        d = self.durations
        t1, t2, t3 = d.swing_a, d.swing_a + d.free, d.total
        phase = np.select([t < t1, t < t2, t < t3],
                          [Phase.SWING_A, Phase.FREE, Phase.SWING_B], Phase.REST)
        m = t.size
        na = r.a.size
        th_a, dth_a, ddth_a = np.empty((m, na)), np.zeros((m, na)), np.zeros((m, na))
        th_p, dth_p, ddth_p = np.empty(m), np.zeros(m), np.zeros(m)
        shift = TWO_PI * self.turns
        for ph, swing, kappa, t0, spl, off in (
            (Phase.SWING_A, self.swing_a, self.kappa_a, 0.0, self._splines[0], 0.0),
            (Phase.SWING_B, self.swing_b, self.kappa_b, t2, self._splines[1], shift),
        ):
            sel = phase == ph
            if ph == Phase.SWING_A:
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
        free = phase == Phase.FREE
        th_a[free] = self.intermediate
        th_p[free] = self.theta_pA + self.passive_rate * (t[free] - t1)
        dth_p[free] = self.passive_rate
        rest = phase == Phase.REST
        th_a[rest] = self.goal[r.a]
        th_p[rest] = self.goal_unwrapped[r.p]
        q, dq, ddq = r.join(th_a, th_p), r.join(dth_a, dth_p), r.join(ddth_a, ddth_p)
        tau = r.rnea(q, dq, ddq)
        residual = tau[:, r.p].copy()
        tau[:, r.p] = 0.0  # the passive joint has no actuator; its residual is checked apart
        return Samples(t=t, q=q, dq=dq, ddq=ddq, tau=tau, phase=phase.astype(int)), residual

    def sample_rate(self, rate: float = 1000.0) -> Samples:
        """Samples at ``rate`` Hz from 0 to the total time inclusive."""
        return self.sample(times_at(self.durations.total, rate))

    def passive_residual(self, points_per_second: float = 2000.0) -> float:
        """max |τ_p| (N m) by RNEA on the planned θ, θ̇, θ̈ along a dense sampling (at most
        :data:`MAX_CHECK_SAMPLES` points: a motion of hours is checked as densely in s)."""
        T = self.durations.total
        smp = self.sample_rate(min(points_per_second, MAX_CHECK_SAMPLES / max(T, 1e-12)))
        tau = self.robot.rnea(smp.q, smp.dq, smp.ddq)
        return float(np.abs(tau[:, self.robot.p]).max())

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
            "start_rate": self.start_rate,
            "turns": self.turns,
            "profiles": {k: {"name": sw.profile.name, **sw.profile.params}
                         for k, sw in (("a", self.swing_a), ("b", self.swing_b))},
            "search": {"method": self.search.method, "candidates": self.search.candidates,
                       "feasible": self.search.feasible,
                       "best_grid_total": self.search.best_grid_total,
                       "evaluations": self.search.evaluations},
        }
        if self.check is not None:
            out["check"] = self.check.summary()
        if self.binding is not None:
            out["binding"] = dict(self.binding)
        if self.polish is not None:
            out["polish"] = self.polish.summary()
        out["kind"] = self.kind
        return out


def build_plan(problem: Problem, mid: np.ndarray, conn: Connection, path_a: PassivePath,
               path_b: PassivePath, report: SearchReport,
               profiles: tuple[Profile, Profile] | None = None) -> Plan:
    """The plan of posture ``mid`` (n-1,) with its connection (a batch of one) and s-tables."""
    if not bool(conn.ok[0]):  # pragma: no cover - the search only returns feasible ones
        raise NoPlanError("the intermediate posture found does not meet the sign condition")
    pa, pb = profiles or problem.profiles
    sw_a, sw_b = problem.swings(mid[None], pa, pb)
    return Plan(
        robot=problem.robot, start=problem.start, goal=problem.goal, intermediate=mid.copy(),
        kappa_a=float(conn.kappa_a[0]), kappa_b=float(conn.kappa_b[0]),
        durations=Durations(float(conn.swing_a[0]), float(conn.free[0]),
                            float(conn.swing_b[0])),
        passive_rate=float(conn.kappa_a[0] * conn.rate_pA[0]), turns=int(conn.turns[0]),
        swing_a=Swing(sw_a.start[0], sw_a.end[0], pa),
        swing_b=Swing(sw_b.start[0], sw_b.end[0], pb),
        path_a=path_a, path_b=path_b, constraints=problem.constraints,
        integrator=problem.integrator, search=report, wraps=problem.wrap,
        start_rate=float(problem.start_rate),
    )
