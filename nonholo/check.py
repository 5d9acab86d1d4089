"""Every plan checks itself: physics against physics, independently of Eq. 8.

The check (:func:`verify`) re-simulates the plan by forward dynamics (Pinocchio's ABA with
τ_p = 0 and the plan's active torques τ_a, from RNEA on the planned motion) and reports two
things apart:

- **exactness**, by multiple shooting: the plan is cut into short segments (at its phases and
  kinks, and at most :data:`SEGMENT` s long); each segment is re-simulated from the plan's own
  state at its start, all segments together (one ``abaInParallel`` call per RK4 stage), and its
  end is compared with the plan's state there. The largest gaps (``defect`` rad,
  ``defect_rate`` rad/s) measure how well the plan satisfies the robot's dynamics; the passive
  torque residual (RNEA on the planned θ, θ̇, θ̈) is the same question asked differently.
- **open-loop sensitivity**: the same batch carries each segment perturbed along every state
  direction, so the segments' transition matrices give how much the motion amplifies an error
  from start to end (``amplification``), and, to first order, where a replay of the plan's
  torques ends (``final_error``, ``final_rate``) and where a replay of its torques sampled at
  ``replay_rate`` Hz (linear between samples, as in a file written at that rate) ends
  (``replay_error``).

A plan is refused only when it is not exact (:func:`passes`); the search's other postures are
tried first. An exact but sensitive plan is returned with its amplification stated: run it
closed loop (:func:`nonholo.simulate`). :func:`reference` is the slow, tight check: one
DOP853 simulation of the whole plan (:func:`~nonholo.replay.simulate_open_loop`).
"""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from .collision import CURVATURE_SAFETY, Clearance, Closest
from .connection import take
from .constraints import FreeRotation, JointLimit, Resolution
from .errors import InputError, NoPlanError
from .integrate import RK4
from .model import UnderactuatedRobot
from .problem import Problem
from .replay import simulate_open_loop
from .results import MAX_CHECK_SAMPLES, Check, Plan, build_plan, times_at
from .search import Found

log = logging.getLogger(__name__)

#: A plan is exact when re-simulating any segment from its own state lands within this of it
#: (rad; rad/s for the rates).
DEFECT_TOL = 1e-6
DEFECT_RATE_TOL = 1e-5
#: Longest segment of the multiple shooting (s), its RK4 steps, and the most segments.
SEGMENT = 0.025
SEGMENT_STEPS = 16
MAX_SEGMENTS = 8000
#: An exact plan's swings are cut alike in their path coordinate s instead, SEGMENT long at
#: κ = 1 (s; a swing at κ is the one at κ = 1 in time scaled by 1/κ, and so is its RK4: the
#: same defects in rad, its rates × κ), and its free rotation into segments of at most
#: SEGMENT_FREE s: the planned motion has no acceleration there, RK4 follows it at any step,
#: and a longer segment only lets a defect grow further.
SEGMENT_S = 0.025
SEGMENT_FREE = 0.1
#: RK4 steps of each segment's transition matrix (a divisor of SEGMENT_STEPS: its stages are
#: among the segment's), and the size of the perturbations that give it (rad, rad/s): the
#: sensitivity needs far less accuracy than the defects.
SENSITIVITY_STEPS = 4
PERTURBATION = 1e-6
#: Other postures tried, best first, when the plan found is not exact.
CHECK_RETRIES = 6
#: The most time (s) spent trying other postures after a failed check before refusing.
CHECK_BUDGET = 5.0
#: How far (rad) another posture must be from one whose plan failed its check to be tried.
RETRY_APART = 0.05
#: The default rate (Hz) of the sampled torques whose replay the check reports.
REPLAY_RATE = 1000.0


def _segments(plan: Plan) -> np.ndarray:
    """Segment bounds (K + 1,): the plan's breaks, each piece cut into equal segments of at
    most :data:`SEGMENT` s (an exact plan's swings :data:`SEGMENT_S` long in s, its free
    rotation :data:`SEGMENT_FREE` s; longer when a very long plan would need more than
    :data:`MAX_SEGMENTS`)."""
    breaks = np.array(plan.breaks())
    pieces = [(lo, hi) for lo, hi in zip(breaks[:-1], breaks[1:]) if hi > lo]
    seg = max(SEGMENT, (breaks[-1] - breaks[0]) / MAX_SEGMENTS)
    bounds = [pieces[0][0]]
    for lo, hi in pieces:
        k = max(1, int(np.ceil(_piece_segments(plan, lo, hi, seg) - 1e-9)))
        bounds.extend(lo + (hi - lo) * np.arange(1, k + 1) / k)
    return np.array(bounds)


def _piece_segments(plan: Plan, lo: float, hi: float, seg: float) -> float:
    """How many segments the piece of the plan from ``lo`` to ``hi`` (s, between two breaks)
    takes, at least (see :func:`_segments`)."""
    if plan.kind != "exact":
        return (hi - lo) / seg
    d = plan.durations
    t1, t2 = d.swing_a, d.swing_a + d.free
    if hi <= t1:
        return (hi - lo) * plan.kappa_a / SEGMENT_S
    if lo >= t2:
        return (hi - lo) * plan.kappa_b / SEGMENT_S
    return (hi - lo) / max(seg, SEGMENT_FREE)


def _stage_times(t0: np.ndarray, t1: np.ndarray, steps: int) -> np.ndarray:
    """RK4 stage times (K, 2·steps + 1) of each segment, its ends just inside it (so that a
    torque that jumps at a break is read on the segment's own side)."""
    u = np.linspace(0.0, 1.0, 2 * steps + 1)
    u[0], u[-1] = 1e-9, 1.0 - 1e-9
    return t0[:, None] + (t1 - t0)[:, None] * u[None, :]


def _file_torques(plan: Plan, t: np.ndarray, rate: float) -> np.ndarray:
    """The torques of a file sampled at ``rate`` Hz from 0 (and at the end), linear between
    samples, at times ``t``: only the samples around each time are evaluated, so a plan of
    hours costs no more than its stages. (len(t), n)."""
    T = plan.durations.total
    lo = np.clip(np.floor(t * rate + 1e-9), 0, None)
    t_lo = np.minimum(lo / rate, T)
    t_hi = np.minimum((lo + 1) / rate, T)  # the last sample is at T
    both = plan.sample(np.concatenate([t_lo, t_hi])).tau
    a, b = both[: t.size], both[t.size:]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(t_hi > t_lo, (t - t_lo) / (t_hi - t_lo), 0.0)
    return a + np.clip(w, 0.0, 1.0)[:, None] * (b - a)


def _rk4(robot: UnderactuatedRobot, x: np.ndarray, h: np.ndarray, tau: np.ndarray
         ) -> np.ndarray:
    """RK4 on forward dynamics (ABA, τ given at the stage times: (B, 2·steps + 1, n)) for a
    batch of B states (B, 2n) over steps of ``h`` (B, 1) s: one ``abaInParallel`` call per
    stage for the whole batch."""
    n = robot.n

    def f(x: np.ndarray, tq: np.ndarray) -> np.ndarray:
        return np.concatenate([x[:, n:], robot.aba(x[:, :n], x[:, n:], tq)], axis=1)

    for j in range((tau.shape[1] - 1) // 2):
        k1 = f(x, tau[:, 2 * j])
        k2 = f(x + 0.5 * h * k1, tau[:, 2 * j + 1])
        k3 = f(x + 0.5 * h * k2, tau[:, 2 * j + 1])
        k4 = f(x + h * k3, tau[:, 2 * j + 2])
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def replay_rate_of(rate: object) -> float:
    """A user's ``replay_rate`` (Hz) as a float, or :class:`~nonholo.errors.InputError`."""
    if not (isinstance(rate, (int, float, np.floating)) and np.isfinite(rate) and rate > 0):
        raise InputError(f"replay_rate must be a positive rate in Hz, got {rate!r}")
    return float(rate)


def verify(plan: Plan, rate: float = REPLAY_RATE, sensitivity: bool = True) -> Check:
    """The plan's :class:`~nonholo.results.Check`: exactness (multiple-shooting defects and
    the passive torque residual) and open-loop sensitivity (amplification; where replays of
    its torques, exact and sampled at ``rate`` Hz, end). See the module.

    ``sensitivity=False``: exactness alone, at about a third of the cost (what a plan run
    closed loop needs, e.g. a closed loop's re-plans): ``final_error``, ``final_rate``,
    ``amplification`` and ``replay_error`` are NaN."""
    r = plan.robot
    n = r.n
    bounds = _segments(plan)
    t0, t1 = bounds[:-1], bounds[1:]
    K = t0.size
    ref = plan.sample(bounds)
    x_plan = np.concatenate([ref.q, ref.dq], axis=1)  # (K + 1, 2n)
    # The plan's torques at every stage (and its passive residual there), and a file's.
    times = _stage_times(t0, t1, SEGMENT_STEPS)
    smp, residual = plan.sample_with_residual(times.ravel())
    exact = smp.tau.reshape(times.shape + (n,))
    closest = closest_along(plan)
    nan = float("nan")
    if sensitivity:
        d_exact, sens = _sensitivity(plan, x_plan, t0, t1, times, exact, rate)
    else:  # the plan's torques alone, no transition matrices
        h = ((t1 - t0) / SEGMENT_STEPS)[:, None]
        d_exact = _rk4(r, x_plan[:-1], h, exact) - x_plan[1:]
        sens = dict(final_error=nan, final_rate=nan, amplification=nan, replay_error=nan)
    return Check(
        residual_max=float(np.abs(residual).max()),
        defect=float(np.abs(d_exact[:, :n]).max()),
        defect_rate=float(np.abs(d_exact[:, n:]).max()),
        replay_rate=float(rate),
        segments=int(K),
        clearance=closest.distance if closest else nan,
        clearance_pair=closest.pair if closest else "",
        **sens,
    )


def _sensitivity(plan: Plan, x_plan: np.ndarray, t0: np.ndarray, t1: np.ndarray,
                 times: np.ndarray, exact: np.ndarray, rate: float
                 ) -> tuple[np.ndarray, dict[str, float]]:
    """The segments' defects with the plan's torques (K, 2n), and the sensitivity fields of
    :class:`~nonholo.results.Check` (see :func:`verify`)."""
    r = plan.robot
    n, P, K = r.n, 2 * r.n, t0.size
    sampled = _file_torques(plan, times.ravel(), rate).reshape(times.shape + (n,))
    # Exactness: every segment from the plan's state, with the plan's and the file's torques.
    h = np.tile((t1 - t0) / SEGMENT_STEPS, 2)[:, None]
    end = _rk4(r, np.concatenate([x_plan[:-1], x_plan[:-1]]), h,
               np.concatenate([exact, sampled]))
    d_exact, d_file = end[:K] - x_plan[1:], end[K:] - x_plan[1:]
    # Sensitivity: each segment's transition matrix, by perturbing every state direction.
    every = SEGMENT_STEPS // SENSITIVITY_STEPS
    xs = (x_plan[:-1, None, :] + PERTURBATION * np.eye(P)[None]).reshape(-1, P)
    hs = np.repeat((t1 - t0) / SENSITIVITY_STEPS, P)[:, None]
    ends = _rk4(r, np.concatenate([x_plan[:-1], xs]), np.concatenate([hs[::P], hs]),
                np.concatenate([exact[:, ::every], np.repeat(exact[:, ::every], P, axis=0)]))
    phi = np.transpose(ends[K:].reshape(K, P, P) - ends[:K, None, :], (0, 2, 1)) / PERTURBATION
    # A replay's deviation from the plan, to first order: e_{k+1} = Φ_k e_k + d_k.
    e_exact, e_file, total = np.zeros(P), np.zeros(P), np.eye(P)
    for k in range(K):
        e_exact = phi[k] @ e_exact + d_exact[k]
        e_file = phi[k] @ e_file + d_file[k]
        total = phi[k] @ total
    return d_exact, dict(
        # Where a replay ends against the goal: the plan's own end (the goal for an exact plan;
        # a polished motion's integration ends within its landing error) plus the drift.
        final_error=float(np.abs(x_plan[-1, :n] + e_exact[:n] - plan.goal_unwrapped).max()),
        final_rate=float(np.abs(x_plan[-1, n:] + e_exact[n:]).max()),
        amplification=float(np.linalg.norm(total, 2)) if np.isfinite(total).all() else np.inf,
        replay_error=float(np.abs(x_plan[-1, :n] + e_file[:n] - plan.goal_unwrapped).max()),
    )


#: The planned motion is sampled at this rate for its clearance (and between the samples as
#: :mod:`nonholo.collision` bounds it).
CLEARANCE_RATE = 200.0


def closest_along(plan: Plan, rate: float = CLEARANCE_RATE) -> Closest | None:
    """The smallest distance along the plan's motion to its scene and between its pairs, or
    None for a plan without collision checking."""
    c = plan.constraints.of(Clearance)
    if c is None:
        return None
    world = c.world  # type: ignore[attr-defined]
    t = np.linspace(0.0, plan.durations.total,
                    max(2, int(np.ceil(plan.durations.total * rate)) + 1))
    smp = plan.sample(t)
    # Between samples a joint may turn back (the passive joint; a polished motion's active
    # joints too): bounded by its accelerations (see nonholo.collision).
    curvature = CURVATURE_SAFETY * np.abs(smp.ddq).max(axis=0)
    return world.clear(smp.q, at=lambda u: plan.sample(u).q, params=t, curvature=curvature)


#: Limits are checked on the sampled motion at this many samples per second (at most
#: MAX_CHECK_SAMPLES along the plan) and held to within this relative margin ...
LIMIT_RATE = 2000.0
LIMIT_MARGIN = 1e-9
#: ... an exact plan's swings as densely in s as at κ = 1 (at a swing's κ its rates are κ ×
#: and its accelerations and torques less gravity κ² × those at κ = 1, at the same s), and its
#: free rotation, where they are smooth functions of the passive angle alone, at least
#: every this many radians of it (rad).
LIMIT_FREE_STEP = 0.002


def _limit_times(plan: Plan, rate: float, oversample: float = 1.0) -> np.ndarray:
    """The times (s) the limits are read at, from 0 to the total inclusive: ``oversample`` ×
    ``rate`` Hz, and in an exact plan ``oversample`` × ``rate`` points per unit of s in the
    swings and ``oversample`` points per :data:`LIMIT_FREE_STEP` of the free rotation (at most
    ``oversample`` × ``rate`` Hz)."""
    T, d = plan.durations.total, plan.durations
    rate = oversample * rate
    if plan.kind != "exact":
        return times_at(T, rate)
    t1, t2 = d.swing_a, d.swing_a + d.free
    parts = [np.zeros(1)]
    for lo, length, per_second in (
            (0.0, t1, rate * plan.kappa_a),
            (t1, d.free, min(rate, oversample * abs(plan.passive_rate) / LIMIT_FREE_STEP)),
            (t2, d.swing_b, rate * plan.kappa_b)):
        if length > 0:
            k = max(1, int(np.ceil(per_second * length - 1e-9)))
            parts.append(lo + length * np.arange(1, k + 1) / k)
    return np.concatenate(parts)


def limit_excess(plan: Plan) -> tuple[float, str]:
    """By how much the sampled motion exceeds its velocity, acceleration and torque limits,
    as the factor the time-scaling must slow down by (velocities scale as κ, accelerations and
    torques as κ²; 1 when within them), and which limit it is."""
    return _LimitSamples(plan).excess(1.0)


class _LimitSamples:
    """The plan's motion sampled for :func:`limit_excess`, at ``oversample`` × its rate, so
    that :meth:`excess` answers for the plan ``factor`` times as fast without sampling it
    again (its rates are f × these, its accelerations f² ×, its torques f² (τ − G) + G, G the
    gravity torques at the same angles): in the faster plan's own time the samples are
    f × ``oversample`` × the rate apart, as dense as :func:`limit_excess` takes them for any
    factor from 1 / ``oversample`` up."""

    def __init__(self, plan: Plan, oversample: float = 1.0) -> None:
        r, self.cons = plan.robot, plan.constraints
        self.robot = r
        T = plan.durations.total
        smp = plan.sample(_limit_times(
            plan, min(LIMIT_RATE, MAX_CHECK_SAMPLES / max(T, 1e-12)), oversample))
        a = r.a
        self.dq, self.ddq, self.tau = np.abs(smp.dq), np.abs(smp.ddq[:, a]), smp.tau[:, a]
        self.G = (r.rnea(smp.q, np.zeros_like(smp.q), np.zeros_like(smp.q))[:, a]
                  if r.gravity else np.zeros_like(self.tau))

    def excess(self, factor: float) -> tuple[float, str]:
        """:func:`limit_excess` of the plan ``factor`` times as fast."""
        r, cons, f = self.robot, self.cons, float(factor)
        worst, name = 1.0, ""
        a = r.a
        for what, value, limit, power, joints in (
                ("velocity", f * self.dq, cons.velocity, 1.0, np.arange(r.n)),
                ("acceleration", f * f * self.ddq, cons.acceleration, 2.0, a)):
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(np.isfinite(limit), value / limit, 0.0).max(axis=0)
            j = int(np.argmax(ratio))
            k = float(ratio[j]) ** (1.0 / power)
            if k > worst:
                worst, name = k, f"{what} of {r.joint_names[joints[j]]}"
        # Torques are τ = κ² T + G: where one passes its limit, slowing by f (T/f² + G) holds it
        # once f² >= |T| / (τ_max − |G|); gravity alone beyond the limit: no f does.
        limit = cons.torque
        if np.isfinite(limit).any():
            G = self.G
            tau = f * f * (self.tau - G) + G
            over = np.abs(tau) > limit
            with np.errstate(divide="ignore", invalid="ignore"):
                need = np.where(over, np.abs(tau - G) / (limit - np.abs(G)), 0.0)
            need = np.where(over & (np.abs(G) >= limit), np.inf, need)
            if over.any():
                k_, j = np.unravel_index(int(np.argmax(need)), need.shape)
                k = float(np.sqrt(need[k_, j]))
                if k > worst:
                    worst, name = k, f"torque of {r.joint_names[a[j]]}"
        return worst, name


def held(plan: Plan, tries: int = 4) -> Plan:
    """``plan`` slowed down until its sampled motion holds its limits (between the points the
    search bounds them at, a limit may be passed by a little): both factors scaled alike keep
    Eq. 11, so the plan stays exact. Refuses a plan no slowing brings within them."""
    for _ in range(tries):
        factor, name = limit_excess(plan)
        if factor <= 1.0 + LIMIT_MARGIN:
            return plan
        if plan.start_rate:
            raise NoPlanError(
                f"the sampled motion passes the {name} limit by {100.0 * (factor - 1.0):.3g} %, "
                "and a plan from a turning passive joint cannot be slowed (its Swing A holds "
                "for its κ_A alone)")
        f = factor * (1.0 + 1e-6)
        log.info("the sampled motion passes the %s limit by %.3g %%: slowing down by %.6g",
                 name, 100.0 * (factor - 1.0), f)
        plan = plan.scaled(1.0 / f)
    factor, name = limit_excess(plan)
    if factor > 1.0 + LIMIT_MARGIN:
        raise NoPlanError(f"the plan passes its {name} limit however it is slowed down "
                          "(gravity alone exceeds it); try another goal or wider limits")
    return plan


def _free_rotation(plan: Plan) -> FreeRotation:
    """The plan's free rotation, as the constraints bound it (a batch of one)."""
    return FreeRotation(plan.intermediate[None], np.array([plan.theta_pA]),
                        np.array([plan.path_a.dtheta[0, -1]]), np.array([plan.theta_pB]),
                        plan.wraps)


def kappa_bounds(plan: Plan) -> tuple[float, float]:
    """The largest κ_A and κ_B the plan's constraints allow it (1/s): their closed-form
    bounds and those read off its own s-tables (Resolution.FINE, as the search bounds its
    finalists), κ_A's with the free rotation's. The plan times ``factor`` (:meth:`Plan.scaled`)
    holds them while ``factor`` × its factors stays within these."""
    cons, out = plan.constraints, []
    for swing, path, which in ((plan.swing_a, plan.path_a, "a"), (plan.swing_b, plan.path_b,
                                                                    "b")):
        sw = type(swing)(swing.start[None], swing.end[None], swing.profile)
        k = float(cons.swing_kappa(sw, path, which, Resolution.FINE)[0])
        if which == "a":
            k = min(k, float(cons.free_kappa(_free_rotation(plan), Resolution.FINE)[0]))
        out.append(k)
    return out[0], out[1]


#: :class:`Retiming` samples the plan for the limits at this many times their rate, as densely
#: as :func:`limit_excess` samples a plan re-timed down to 1 / this of its rate (a slower
#: re-time is sampled afresh).
RETIME_OVERSAMPLE = 2.0


class Retiming:
    """A plan from a turning start, made ready to be re-timed to other start rates
    (:func:`retimed`) at the cost of a few array operations each: its factors' bounds
    (:func:`kappa_bounds`) and its motion sampled for the limits are computed here once (what
    a closed loop does with a plan made ahead, before the rate it is re-timed to is measured).
    The re-timed plans carry the plan's check scaled (:meth:`~nonholo.results.Check.scaled`).

    Raises:
        NoPlanError: the plan starts at rest.
    """

    def __init__(self, plan: Plan) -> None:
        if not plan.start_rate:
            raise NoPlanError("the plan starts at rest: only a plan from a turning passive "
                              "joint is re-timed to another start rate")
        self.plan = plan
        #: The largest κ_A and κ_B the constraints allow (1/s), and the largest factor.
        self.bounds = kappa_bounds(plan)
        self.fastest = min(self.bounds[0] / plan.kappa_a, self.bounds[1] / plan.kappa_b)
        self._limits = _LimitSamples(plan, RETIME_OVERSAMPLE)

    def at(self, start_rate: float) -> Plan:
        """The plan for the passive joint turning at ``start_rate`` (rad/s): see
        :func:`retimed`."""
        plan = self.plan
        factor = float(start_rate) / plan.start_rate
        if not (np.isfinite(factor) and factor > 0):
            raise NoPlanError(f"the passive joint turns at {float(start_rate):.4g} rad/s, the "
                              f"plan's start at {plan.start_rate:.4g} rad/s: no time-scaling "
                              "of it starts there")
        new = plan.scaled(factor)
        for which, k, bound in (("A", new.kappa_a, self.bounds[0]),
                                ("B", new.kappa_b, self.bounds[1])):
            if k > bound * (1.0 + LIMIT_MARGIN):
                raise NoPlanError(f"re-timed to {float(start_rate):.4g} rad/s, Swing {which}'s "
                                  f"factor {k:.4g} passes its bound {bound:.4g} 1/s")
        worst, name = (self._limits.excess(factor) if factor * RETIME_OVERSAMPLE >= 1.0
                       else limit_excess(new))
        if worst > 1.0 + LIMIT_MARGIN:
            raise NoPlanError(f"re-timed to {float(start_rate):.4g} rad/s, the sampled motion "
                              f"passes the {name} limit by {100.0 * (worst - 1.0):.3g} %")
        return new


def retimed(plan: Plan, start_rate: float) -> Plan:
    """A plan from a turning start, for the passive joint turning at ``start_rate`` (rad/s)
    instead: ``plan.scaled(start_rate / plan.start_rate)`` (exact, see
    :meth:`~nonholo.results.Plan.scaled`; its check scaled alike), from the same start
    posture. What a closed loop does with a plan made ahead from a predicted state when the
    passive joint turns at another rate: no search. To re-time one plan to several rates,
    :class:`Retiming` does the common work once.

    Raises:
        NoPlanError: the plan starts at rest, the rates have opposite signs, or the re-timed
            plan passes a limit (its factors beyond :func:`kappa_bounds`, or its sampled
            motion beyond a limit, :func:`limit_excess`); it names the limit.
    """
    return Retiming(plan).at(start_rate)


def binding(plan: Plan, problem: Problem) -> dict[str, str]:
    """What sets each phase's speed: the constraint whose bound the swing's factor reaches
    (per joint for the per-joint limits), or "Eq. 11" for the swing whose factor follows from
    the other's; the free rotation's rate is Swing A's."""
    r, cons = plan.robot, plan.constraints
    out: dict[str, str] = {}
    for key, swing, path, kappa, which in (("swing_a", plan.swing_a, plan.path_a, plan.kappa_a,
                                            "a"),
                                           ("swing_b", plan.swing_b, plan.path_b, plan.kappa_b,
                                            "b")):
        sw = type(swing)(swing.start[None], swing.end[None], swing.profile)
        table = Resolution.FINE.table(path)
        best, name = np.inf, "Eq. 11"
        for c in cons:
            parts = [(c, c.name)]
            if isinstance(c, JointLimit):
                idx = r.a if c.limit.size == r.a.size else np.arange(r.n)
                parts = [(type(c)(np.where(np.arange(c.limit.size) == k, c.limit, np.inf)),
                          f"{c.name} of {r.joint_names[idx[k]]}"
                          + (" (passive)" if idx[k] == r.p else ""))
                         for k in range(c.limit.size) if np.isfinite(c.limit[k])]
            for part, label in parts:
                k = float(np.minimum(part.closed_kappa(r, sw.delta, sw.profile),
                                     part.swing_kappa(r, sw, table, which) if part.reads_table(r)
                                     else np.inf)[0])
                if which == "a":
                    rot = _free_rotation(plan)
                    k = min(k, float(part.free_rate_kappa(r, rot.rate_pA)[0]),
                            float(part.free_kappa(r, rot, Resolution.FINE)[0]))
                if k < best:
                    best, name = k, label
        out[key] = name if kappa >= (1 - 1e-6) * best else "Eq. 11"
    if plan.start_rate and out["swing_a"] == "Eq. 11":
        # From a turning start κ_A is searched with the posture (its table holds for it
        # alone), and κ_B follows from it by Eq. 11.
        out["swing_a"] = "the search (from a turning start, κ_A is chosen with the posture)"
    for key, other, label in (("swing_a", "swing_b", "Swing B"), ("swing_b", "swing_a", "Swing A")):
        if out[key] == "Eq. 11" and out[other] != "Eq. 11":
            out[key] = f"Eq. 11, from {label}'s {out[other]}"
    out["free"] = "the passive rate of Swing A's end"
    return out


def finished(plan: Plan, problem: Problem) -> Plan:
    """A plan built from the search, its limits held on the sampled motion (:func:`held`) and
    what sets its speed said (:func:`binding`)."""
    plan = held(plan)
    return dataclasses.replace(plan, binding=binding(plan, problem))


def reference(plan: Plan) -> tuple[float, float]:
    """The tight reference: one DOP853 simulation of the whole plan's torques from rest at the
    start (rtol = atol = 1e-13, torques splined at 16 kHz). Where it ends: max |θ(T) − goal|
    (rad) and max |θ̇(T)| (rad/s)."""
    sim = simulate_open_loop(plan, rtol=1e-13, atol=1e-13, torque_rate=16000.0)
    return (float(np.abs(sim.q[-1] - plan.goal_unwrapped).max()),
            float(np.abs(sim.dq[-1]).max()))


def reference_defects(plan: Plan, rtol: float = 1e-12) -> tuple[float, float]:
    """The multiple-shooting defects of :func:`verify` by a tight reference: each segment
    re-simulated from the plan's state with DOP853 (``rtol``, atol 1e-14) on the plan's
    torques (splined at 16 kHz within the segment), one segment at a time. Slow; for tests
    and benchmarks. Returns the largest gaps (rad, rad/s)."""
    from scipy.integrate import solve_ivp
    from scipy.interpolate import CubicSpline

    r = plan.robot
    n = r.n
    bounds = _segments(plan)
    ref = plan.sample(bounds)
    worst_q = worst_v = 0.0
    for k, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):
        t = np.linspace(lo, hi, min(max(8, int(np.ceil((hi - lo) * 16000.0))), 4000) + 1)
        inner = t.copy()
        inner[0], inner[-1] = lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo)
        spl = CubicSpline(t, plan.sample(inner).tau, axis=0)

        def rhs(tt: float, y: np.ndarray) -> np.ndarray:
            return np.concatenate([y[n:], r.forward_dynamics(y[:n], y[n:], spl(tt))])

        y0 = np.concatenate([ref.q[k], ref.dq[k]])
        sol = solve_ivp(rhs, (lo, hi), y0, method="DOP853", rtol=rtol, atol=1e-14)
        gap = sol.y[:, -1] - np.concatenate([ref.q[k + 1], ref.dq[k + 1]])
        worst_q = max(worst_q, float(np.abs(gap[:n]).max()))
        worst_v = max(worst_v, float(np.abs(gap[n:]).max()))
    return worst_q, worst_v


def passes(check: Check) -> bool:
    """The plan satisfies the robot's dynamics: every segment re-simulated from the plan's
    own state lands on it (:data:`DEFECT_TOL`, :data:`DEFECT_RATE_TOL`)."""
    return check.defect <= DEFECT_TOL and check.defect_rate <= DEFECT_RATE_TOL


def keeps_clearance(plan: Plan, check: Check) -> bool:
    """The plan's motion keeps its clearance (:class:`~nonholo.collision.Clearance`), as its
    check measured it; True for a plan without collision checking."""
    c = plan.constraints.of(Clearance)
    return c is None or not np.isfinite(check.clearance) or \
        check.clearance >= c.clearance - 1e-9  # type: ignore[attr-defined]


def verified(plan: Plan, problem: Problem, found: Found, rate: float = REPLAY_RATE,
             sensitivity: bool = True) -> Plan:
    """``plan`` with its check when it is exact; otherwise the first of the search's other
    candidate postures (integrated in full, best first, away from those that failed) whose
    plan is. If none is, refuse: never a silently wrong plan. ``rate``, ``sensitivity``: see
    :func:`verify`."""
    first = verify(plan, rate, sensitivity)
    if passes(first) and keeps_clearance(plan, first):
        if first.sensitive:
            log.info("the plan is exact but sensitive: it amplifies a start error %.3g-fold; "
                     "run it closed loop", first.amplification)
        return plan.with_check(first)
    # Not exact: the integration was too coarse for this motion. The same posture integrated
    # with more steps first, then the search's other postures.
    if isinstance(problem.integrator, RK4):
        for factor in (2, 4):
            finer = dataclasses.replace(
                problem, integrator=problem.integrator.with_steps(factor * problem.integrator.steps))
            (e,) = finer.ends_many([(plan.intermediate[None], plan.swing_a.profile,
                                     plan.swing_b.profile)], table=True)
            conn = finer.connect(e)
            if not conn.ok[0]:
                continue
            alt = finished(build_plan(finer, plan.intermediate, conn, e.path_a, e.path_b,
                                      plan.search, (plan.swing_a.profile, plan.swing_b.profile)),
                           finer)
            check = verify(alt, rate, sensitivity)
            if passes(check) and keeps_clearance(alt, check):
                log.info("the plan is exact when integrated with RK4 at %d steps",
                         finer.integrator.steps)
                return alt.with_check(check)
    log.info("the plan at θ_am = %s is not exact (a segment re-simulated lands %.2g rad "
             "off); trying the search's other postures", np.round(plan.intermediate, 4).tolist(),
             first.defect)
    failed = [plan.intermediate]
    cands = np.atleast_2d(found.candidates)
    began = time.perf_counter()
    if cands.size:
        conn, path_a, path_b = problem.evaluate(cands, table=True)
        for i in np.argsort(conn.total)[: 8 * CHECK_RETRIES]:
            if (len(failed) > CHECK_RETRIES or not np.isfinite(conn.total[i])
                    or time.perf_counter() - began > CHECK_BUDGET):
                break
            if min(np.linalg.norm(cands[i] - f) for f in failed) < RETRY_APART:
                continue
            report = dataclasses.replace(
                plan.search, method=plan.search.method + "; the best plans failed their "
                "check, the next passed", refined_total=float(conn.total[i]))
            alt = finished(build_plan(problem, cands[i], take(conn, int(i)),
                                      path_a.rows(slice(i, i + 1)), path_b.rows(slice(i, i + 1)),
                                      report), problem)
            check = verify(alt, rate, sensitivity)
            if passes(check) and keeps_clearance(alt, check):
                log.info("the posture %s passes its check (%.4g s instead of %.4g s)",
                         np.round(cands[i], 4).tolist(), alt.durations.total,
                         plan.durations.total)
                return alt.with_check(check)
            failed.append(cands[i])
    d = plan.durations
    if passes(first):  # exact, but closer than the clearance along the sampled motion
        c = plan.constraints.of(Clearance)
        raise NoPlanError(
            f"the plan found comes {first.clearance * 100:.3g} cm close ({first.clearance_pair})"
            f" along its motion, within the clearance of {c.clearance * 100:.3g} cm "  # type: ignore[union-attr]
            f"(and {len(failed) - 1} other postures failed too): try another goal or a smaller "
            "--clearance")
    raise NoPlanError(
        f"the plan found fails its own check: re-simulated by forward dynamics from its own "
        f"states, a segment lands {first.defect:.2g} rad and {first.defect_rate:.2g} rad/s off "
        f"the plan (allowed {DEFECT_TOL:g} rad, {DEFECT_RATE_TOL:g} rad/s) in a motion of "
        f"{d.total:.4g} s, and {len(failed) - 1} other postures failed too (tried in "
        f"{time.perf_counter() - began:.2g} s): the integrator is too coarse for this motion; "
        "try more integrator steps (--steps) or another goal"
    )
