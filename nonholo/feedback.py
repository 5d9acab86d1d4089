"""Feedback control (Sec. 4): path tracking in the single coordinate x_a, with switching.

Each swing of a plan is a path θ_a = g(x_a) (Eq. 12) and a desired passive path
θ_p = θ_pd(x_a) (Eq. 16), read off the swing's stored s-table:

    dθ_pd/dx_a = θ_pd'(s) / x_a'(s),
    d²θ_pd/dx_a² = (θ_pd''(s) − θ_pd'(s) x_a''(s) / x_a'(s)) / x_a'(s)²     (errata, Sec. 4.2)

with s found from x_a (x_a is monotonic in s). The tracking law (Eq. 21 with Eq. 22) is

    ẍ_a = −(ë_p + m_p⁻¹ b + d²θ_pd/dx_a² ẋ_a²) / (m_p⁻¹ m_a + dθ_pd/dx_a),
    ë_p = −k_V ė_p − k_P e_p,   e_p = θ_p − θ_pd(x_a),   ė_p = θ̇_p − dθ_pd/dx_a ẋ_a,

with m_a, m_p, b of Eq. 14–15 from Pinocchio. It is singular at both ends of each swing (Sec.
4.3), so a swing runs three laws in turn, all functions of the state:

1. from rest, time-based feed-forward ẍ_a = ẍ_ad(t) on the swing's (re-)scaled timing (with a
   servo on x_ad(t)), blended continuously into Eq. 21 over s ∈ [s_on, s_on + s_blend];
2. Eq. 21;
3. from s_off on, Eq. 28: ẍ_a = ẋ_a0² / ẋ_ad²(x_a0) · ẍ_ad(x_a), with (x_a0, ẋ_a0) taken at the
   hand-over; this brings the active joints to rest exactly at the swing's end (a time-scaled
   copy of the nominal), whatever their speed.

Between the swings the active joints hold θ_am while the passive joint turns freely; Swing B
starts when the passive joint reaches θ_pB, re-scaled with κ_B = θ̇_pB(measured) / θ̇_pB^(κ=1)
(Sec. 4). Active torques come by computed torque on the controller's model: θ̈_p by Eq. 4 for
the commanded θ̈_a, then τ_a from RNEA, so that τ_p = 0 in the model.

A swing without Eq. 21 (by default Swing A, as in the paper's experiment) runs the time-based
feed-forward to its end. The feed-forward controller replays the whole plan in time (active
joints servoed on θ_a(t)).
"""

from __future__ import annotations

import dataclasses
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from .check import Retiming, passes
from .errors import InputError, NoPlanError
from .estimate import AngleHistory, Observer, window
from .integrate import PassivePath, QuinticSpline, _as_batch, integrate_swing
from .profiles import family_of
from .model import UnderactuatedRobot
from .constants import TWO_PI
from .results import Phase, Plan
from .robust import Uncertainty
from .swing import Swing, reduced_constraint

# Codes of the law in force, as stored in a simulation's ``law`` array.
LAW_HOLD = 0  # active joints held (before, between and after the swings)
LAW_TIME = 1  # time-based feed-forward on the swing's timing
LAW_BLEND = 2  # blend of the above into Eq. 21
LAW_TRACK = 3  # Eq. 21 (path tracking)
LAW_EQ28 = 4  # Eq. 28 (state feedback in x_a) to the end of the swing
LAW_NAMES = {LAW_HOLD: "hold", LAW_TIME: "feedforward", LAW_BLEND: "blend",
             LAW_TRACK: "eq21", LAW_EQ28: "eq28"}


@dataclass(frozen=True)
class Gains:
    """Gains and switching points of the feedback controller.

    Attributes:
        k_p, k_v: PD gains of the error dynamics Eq. 22 (1/s², 1/s).
        s_on: Where (in the swing's s) Eq. 21 starts to take over from the feed-forward.
        s_blend: Width in s of the continuous blend into Eq. 21.
        s_off: Where Eq. 21 hands over to Eq. 28 (the errata: this decides the final error).
        servo_kp, servo_kv: PD gains (1/s², 1/s) holding the active joints on their path
            (off-path deviation, holds between and after the swings, feed-forward tracking).
        max_acc_factor: |ẍ_a| of Eq. 21 is clipped to this multiple of the swing's nominal
            peak, so a near-singular coefficient cannot command an absurd acceleration.
        k_s: Gain (1/s) holding Eq. 28 on its own invariant ẋ_a² = c ẋ_ad²(x_a): the term
            k_s (√c ẋ_ad(x_a) − ẋ_a) is zero on the law's exact solution and keeps a sampled
            controller from ending the swing with speed left (which Eq. 28 alone, a
            neutrally stable law, lets drift).
        swings: Swings on which Eq. 21 is used ("a", "b"); the others run the time-based
            feed-forward to their end. Default: Swing B only, as in the paper's experiment
            (Sec. 5); Eq. 21 in Swing A re-times it freely, and the κ_B re-scaling then
            inherits that speed.
    """

    k_p: float = 400.0
    k_v: float = 40.0
    s_on: float = 0.1
    s_blend: float = 0.1
    s_off: float = 0.6
    servo_kp: float = 900.0
    servo_kv: float = 60.0
    max_acc_factor: float = 4.0
    k_s: float = 30.0
    swings: tuple[str, ...] = ("b",)


class DesiredPath:
    """θ_pd(x_a) of one swing with its first two x_a-derivatives (Sec. 4.2), by table lookup.

    Args:
        swing: The planned swing (its path g and timing x(s)).
        table: The swing's s-table (κ = 1), one swing.
        offset: Added to θ_pd (2π·n for a passive joint that turned n times before).
    """

    def __init__(self, swing: Swing, table: PassivePath, offset: float = 0.0) -> None:
        self.swing = swing
        self.spline: QuinticSpline = table.spline()
        self.offset = float(offset)
        self.length = float(swing.length)
        # x(s) is monotonic; a dense table inverts it, Newton steps polish.
        self._s = np.linspace(0.0, 1.0, 4097)
        self._x = self.length * swing.profile.f(self._s)

    def s_of_x(self, x: float) -> float:
        """The s at which the swing's path coordinate equals ``x`` (clipped to [0, 1])."""
        if x <= 0.0:
            return 0.0
        if x >= self.length:
            return 1.0
        s = float(np.interp(x, self._x, self._s))
        prof, L = self.swing.profile, self.length
        for _ in range(3):
            f, df, _ = prof.at(s)
            if df < 1e-6:
                break
            s = min(max(s - (L * f - x) / (L * df), 0.0), 1.0)
        return s

    def at(self, x: float) -> tuple[float, float, float, float]:
        """θ_pd, dθ_pd/dx_a, d²θ_pd/dx_a² and s at path coordinate ``x``."""
        s = self.s_of_x(x)
        th = float(self.spline(s)) + self.offset
        d1 = float(self.spline(s, 1))
        d2 = float(self.spline(s, 2))
        _, df, ddf = self.swing.profile.at(s)
        xs, xss = self.length * df, self.length * ddf
        if xs <= 0.0:
            return th, np.inf, np.inf, s
        return th, d1 / xs, (d2 - d1 * xss / xs) / xs**2, s


def next_passage(plan: Plan, theta_p: float, rate: float) -> tuple[float, float]:
    """The passive angle of the next passage through the plan's θ_pB from ``theta_p``
    turning at ``rate`` (rad, rad/s; the plan's own direction when it does not turn), and
    the direction (±1) counted in."""
    sign = float(np.sign(rate) if rate != 0 else np.sign(plan.path_b.dtheta[0, 0]))
    gap = sign * (plan.theta_pB - theta_p)
    if plan.wraps:
        gap = np.mod(gap, TWO_PI)
    return float(theta_p + sign * gap), sign


def passage_wait(plan: Plan, theta_p: float, rate: float) -> float:
    """The time until the passive joint, at ``theta_p`` turning at ``rate``, passes the
    plan's θ_pB, s (inf when it turns away from it, or not at all)."""
    target, sign = next_passage(plan, theta_p, rate)
    if rate == 0 or np.sign(rate) != sign:
        return np.inf
    return float(abs(target - theta_p) / abs(rate))


@dataclass
class _SwingRun:
    """What the controller keeps about the swing in progress."""

    name: str
    swing: Swing
    path: DesiredPath
    kappa: float
    t0: float
    track: bool
    x0: float | None = None  # Eq. 28 reference point
    v0: float | None = None


class Controller:
    """The feedback (Sec. 4) or feed-forward controller of one plan.

    ``command(t, θ, θ̇)`` returns the active torques (n,) with τ_p = 0 and updates the
    controller's state (which swing, which law). The controller knows only its model
    (``plan.robot``), not the true robot.
    """

    def __init__(self, plan: Plan, law: str = "feedback", gains: Gains | None = None,
                 start_phase: str = "a") -> None:
        if law not in ("feedback", "feedforward"):
            raise InputError(f"unknown controller '{law}': use feedback or feedforward")
        if start_phase not in ("a", "b"):
            raise InputError(f"unknown start phase '{start_phase}': use a or b")
        if plan.kind != "exact" and law == "feedback":
            raise InputError("a polished plan has no swings for the Sec. 4 law to track: run "
                             "it with the landing controller or feed-forward")
        if plan.kind != "exact" and start_phase != "a":
            raise InputError("a polished plan has no Swing B to start from: start it from the "
                             "beginning (start_phase='a', --from a)")
        self.plan = plan
        self.robot: UnderactuatedRobot = plan.robot
        self.law = law
        self.gains = gains or Gains()
        self.wrap = plan.wraps
        d = plan.durations
        self.t_b = d.swing_a + d.free
        #: The phase the controller is in (:class:`~nonholo.results.Phase`).
        self.phase = Phase.SWING_A if start_phase == "a" else Phase.SWING_B
        self.run: _SwingRun | None = None
        self.passive_target: float | None = None
        self.turn_offset = 0.0  # 2π·n added to Swing B's table
        self.e_p = 0.0
        self.de_p = 0.0
        self.code = LAW_HOLD
        self.kappa_b = plan.kappa_b
        self._last_acc = np.zeros(self.robot.n)
        self._period = 0.0
        self._rate_sign = 1.0
        # Started at Swing B (Fig. 7): it begins at the first sample, re-scaled from there.
        self._pending_b = law == "feedback" and start_phase == "b"
        if law == "feedback" and start_phase == "a":
            self._begin("a", 0.0, plan.kappa_a, 0.0)
        self._t_offset = self.t_b if start_phase == "b" else 0.0

    # --------------------------------------------------------------- swings

    def _begin(self, name: str, t: float, kappa: float, offset: float) -> None:
        p = self.plan
        swing, table = (p.swing_a, p.path_a) if name == "a" else (p.swing_b, p.path_b)
        self.run = _SwingRun(name, swing, DesiredPath(swing, table, offset), kappa, t,
                             track=name in self.gains.swings)
        self.phase = Phase.SWING_A if name == "a" else Phase.SWING_B

    def _time_law(self, run: _SwingRun, t: float, x: float, xd: float) -> float:
        """Feed-forward on the swing's timing x_ad(t) = L f(κ (t − t0)), servoed (ẍ_a)."""
        g = self.gains
        s = min(max(run.kappa * (t - run.t0), 0.0), 1.0)
        f, df, ddf = run.swing.profile.at(s)
        L, k = run.path.length, run.kappa
        return (k * k * L * ddf + g.servo_kp * (L * f - x) + g.servo_kv * (k * L * df - xd))

    def _nominal_peak(self, run: _SwingRun) -> float:
        return run.kappa**2 * run.path.length * run.swing.profile.peak_ddf

    # --------------------------------------------------------------- the laws

    def _feedback_xdd(self, run: _SwingRun, t: float, theta: np.ndarray,
                      dtheta: np.ndarray) -> tuple[float, float, float]:
        """ẍ_a commanded in a swing, and the path coordinate and its rate."""
        r, g = self.robot, self.gains
        u = run.swing.direction
        x = float(u @ (theta[r.a] - run.swing.start))
        xd = float(u @ dtheta[r.a])
        th_pd, d1, d2, s = run.path.at(x)
        tp, dtp = theta[r.p], dtheta[r.p]
        self.e_p = tp - th_pd  # Eq. 17
        self.de_p = dtp - d1 * xd if np.isfinite(d1) else np.nan  # Eq. 18
        if not run.track:
            self.code = LAW_TIME
            return self._time_law(run, t, x, xd), x, xd
        if s >= g.s_off or run.x0 is not None:
            # Eq. 28 from the hand-over point on (state feedback in x_a, time-free).
            if run.x0 is None:
                run.x0, run.v0 = x, max(xd, 1e-9)
            prof, L = run.swing.profile, run.path.length
            _, df0, _ = prof.at(run.path.s_of_x(run.x0))
            _, df, ddf = prof.at(s)
            self.code = LAW_EQ28
            left = L - x
            if (self._period > 0 and xd > 0 and left < 2.0 * xd * self._period) or not df0 > 0:
                # Last samples of the swing: brake to rest exactly at its end, so that a
                # sampled controller does not overrun it with the speed of its last sample.
                # (Also a hand-over where the profile's rate vanishes, at its very end: Eq. 28
                # has no time scale there.)
                return float(-xd**2 / (2.0 * max(left, 1e-12))), x, xd
            scale = run.v0 / (L * df0)  # √c: the time-scaling factor Eq. 28 runs at
            eq28 = scale**2 * L * ddf
            return float(eq28 + g.k_s * (scale * L * df - xd)), x, xd
        ff = self._time_law(run, t, x, xd)
        if s < g.s_on or not np.isfinite(d1):
            self.code = LAW_TIME
            return ff, x, xd
        rc = reduced_constraint(r, run.swing, x, tp, xd, dtp)
        coef = rc.m_a / rc.m_p + d1
        edd = -g.k_v * self.de_p - g.k_p * self.e_p  # Eq. 22
        cap = g.max_acc_factor * self._nominal_peak(run)
        num = edd + rc.b / rc.m_p + d2 * xd**2
        if abs(coef) < 1e-12 or not np.isfinite(coef):
            # Eq. 21's coefficient vanishes (the singularity the errata warns of): it cannot
            # steer the passive joint here; command the largest allowed acceleration against
            # the error, or the feed-forward when there is none.
            track = ff if num == 0 or not np.isfinite(num) else -np.sign(num * coef) * cap
        else:
            track = -num / coef  # Eq. 21
        track = float(np.clip(track, -cap, cap)) if np.isfinite(track) else ff
        w = (s - g.s_on) / g.s_blend if g.s_blend > 0 else 1.0
        if w < 1.0:
            w = w * w * (3.0 - 2.0 * w)  # smoothstep: a continuous switch
            self.code = LAW_BLEND
            return (1.0 - w) * ff + w * track, x, xd
        self.code = LAW_TRACK
        return track, x, xd

    def _active_acc_feedback(self, t: float, theta: np.ndarray, dtheta: np.ndarray
                             ) -> np.ndarray:
        r, g, p = self.robot, self.gains, self.plan
        if self.phase in (Phase.SWING_A, Phase.SWING_B) and self.run is not None:
            run = self.run
            xdd, x, xd = self._feedback_xdd(run, t, theta, dtheta)
            t_end = t
            if run.track:
                done = x >= run.path.length or (run.x0 is not None and xd <= 0.0)
            else:
                t_end = run.t0 + 1.0 / run.kappa
                done = t >= t_end
            if not done:
                # θ̈_a = g' ẍ + g'' ẋ² (Eq. 13) + servo on the off-path deviation
                u = run.swing.direction
                dev = theta[r.a] - run.swing.g(x)
                ddev = dtheta[r.a] - u * xd
                return u * xdd - g.servo_kp * dev - g.servo_kv * ddev
            self._end_swing(t, theta, dtheta, t_end)
        if self.phase == Phase.FREE and self.passive_target is not None:
            ahead = self._rate_sign * (theta[r.p] - self.passive_target)
            if ahead >= 0.0:
                # Swing B starts when the passive joint reaches θ_pB: between two samples,
                # at the crossing time interpolated with the measured rate.
                t_cross = t - ahead / max(abs(dtheta[r.p]), 1e-12)
                self._start_b(t_cross, dtheta[r.p])
                return self._active_acc_feedback(t, theta, dtheta)
        if self._pending_b:
            self._pending_b = False
            self._start_b(t, dtheta[r.p], at_target=True)
            return self._active_acc_feedback(t, theta, dtheta)
        # hold: θ_am between the swings, the goal after Swing B
        self.code = LAW_HOLD
        self.e_p = self.de_p = np.nan
        hold = p.intermediate if self.phase == Phase.FREE else p.goal[r.a]
        return -g.servo_kp * (theta[r.a] - hold) - g.servo_kv * dtheta[r.a]

    def _end_swing(self, t: float, theta: np.ndarray, dtheta: np.ndarray,
                   t_end: float) -> None:
        """A swing is over (at ``t_end`` <= t, the current sample). After Swing A, the next
        passage of the passive joint through θ_pB is the target, counted from where the
        joint was at ``t_end``, so that a swing ending between two samples does not miss a
        passage that happened since."""
        r = self.robot
        assert self.run is not None
        if self.run.name == "a":
            self.phase = Phase.FREE
            rate = dtheta[r.p]
            self._target(theta[r.p] - rate * (t - t_end), rate)
        else:
            self.phase = Phase.REST
        self.run = None

    def _target(self, theta_p: float, rate: float) -> None:
        """The next passage through the plan's θ_pB, counted from the passive angle
        ``theta_p`` turning at ``rate`` (rad, rad/s), becomes Swing B's trigger."""
        p = self.plan
        self.passive_target, self._rate_sign = next_passage(p, theta_p, rate)
        self.turn_offset = self.passive_target - p.theta_pB

    def adopt(self, plan: Plan, theta_p: float, rate: float) -> float:
        """Go on (in the free rotation) with ``plan``: the same motion on another model with
        its own Swing B table (e.g. on an identified robot), its θ_pB the new trigger from the
        passive angle ``theta_p`` turning at ``rate``. Returns the wait until the passage, s
        (inf for a passive joint turning away from it, or not at all)."""
        if self.phase != Phase.FREE:
            raise InputError("a plan can be adopted in the free rotation only")
        self.plan = plan
        self.robot = plan.robot
        self._target(theta_p, rate)
        return passage_wait(plan, theta_p, rate)

    def _start_b(self, t: float, rate: float, at_target: bool = False) -> None:
        p = self.plan
        rate_b = p.path_b.dtheta[0, 0]  # dθ_pB/ds at κ_B = 1
        kappa = rate / rate_b if rate * rate_b > 0 else p.kappa_b
        self.kappa_b = float(kappa)
        if at_target:
            self.turn_offset = TWO_PI * p.turns
        self._begin("b", t, kappa, self.turn_offset)
        self.passive_target = None

    def _active_acc_feedforward(self, t: float, theta: np.ndarray, dtheta: np.ndarray
                                ) -> np.ndarray:
        r, g = self.robot, self.gains
        ref = self.plan.sample(t + self._t_offset)
        self.phase = Phase(int(ref.phase[0]))
        self.code = (LAW_TIME if self.phase in (Phase.SWING_A, Phase.SWING_B, Phase.MOTION)
                     else LAW_HOLD)
        self.e_p = theta[r.p] - ref.q[0, r.p]
        self.de_p = dtheta[r.p] - ref.dq[0, r.p]
        return (ref.ddq[0, r.a] - g.servo_kp * (theta[r.a] - ref.q[0, r.a])
                - g.servo_kv * (dtheta[r.a] - ref.dq[0, r.a]))

    def command(self, t: float, theta: np.ndarray, dtheta: np.ndarray,
                hold: float = 0.0) -> np.ndarray:
        """Active torques (n,), τ_p = 0, by computed torque on the controller's model.

        ``hold`` is the time the torque will be held (the control period of a zero-order
        hold): the laws are then evaluated at the state predicted half a period ahead, which
        removes the half-period lag a zero-order hold adds.
        """
        r = self.robot
        self._period = hold
        if hold > 0.0:
            h = 0.5 * hold
            acc = self._last_acc
            theta = theta + h * dtheta + 0.5 * h * h * acc
            dtheta = dtheta + h * acc
            t = t + h
        if self.law == "feedback":
            dda = self._active_acc_feedback(t, theta, dtheta)
        else:
            dda = self._active_acc_feedforward(t, theta, dtheta)
        ddp = r.passive_acceleration(theta[None], dtheta[None], dda[None])[0]  # Eq. 4
        full = r.join(dda, ddp)
        self._last_acc = full
        tau = r.rnea(theta, dtheta, full)
        tau[r.p] = 0.0
        return tau

    @property
    def finished(self) -> bool:
        """Both swings done: the controller only holds the goal."""
        return self.phase == Phase.REST


# ------------------------------------------------------------------ the landing controller


@dataclass(frozen=True)
class Landing:
    """Settings of the landing controller (:class:`LandingController`).

    Attributes:
        tolerance: Landed: every joint within this of the goal (rad; a limitless passive
            joint modulo 2π) ...
        rate_tolerance: ... and every joint slower than this, rad/s.
        start_tolerance: A start further than this off the plan's (rad), or with the passive
            joint turning faster than ``rate_tolerance``, is re-planned from the measured
            state before the motion begins (from rest, searched first near the plan's
            posture with its profiles: ``replan(..., near=)``; over everything where the
            time found there is more than ``robust_factor`` × the plan's; for a robust
            plan with optimised profiles and one active joint, see ``near_factor``).
        near_factor: From a measured start, a robust plan near the plan's posture that keeps
            its optimised profiles (one active joint) is taken while its worst time is at
            most this multiple of the plan's; beyond, the family's profiles are ranked
            again near the plan's posture (``replan(..., near=, reprofile=True)``), and
            only where that is more than ``robust_factor`` × the plan's does the whole
            robust search run. (The profiles' optimum moves with the start: from starts
            0.05 rad off over the Fig. 4 grid, bang-bang, the profiles kept cost more than
            1.05 × the plan's in 18 of 110 cases; ranked again near it, 12 of the 16 of
            those with a robust whole search came within 1 % of that search, against 3 kept,
            in a fifth of its time: ``benchmarks/bench_start_replan.py``. The factor
            compares with the plan's time, not the whole search's, which is not known.)
            The whole robust search is subject to ``budget``.
        budget: The wall time (s) the plan from a measured start at rest may take (None:
            ``latency``, when the loop needs it; the arm waits at rest for any longer). The
            whole robust search runs where the time spent so far and its estimate
            (:data:`WHOLE_BASE`, :data:`WHOLE_COST`) fit in it. Where it does not, and the
            plan found near the plan's posture is beyond ``robust_factor`` × the plan's (or
            there is none), the whole nominal search runs instead (the plan's profiles kept;
            about a third of the robust one's time with the cycloid on the paper's arm, less
            with others), and its plan is taken unless the one found near costs at most
            ``robust_factor`` × its time (a nominal plan found near: the shorter of the two).
            Ranking the profiles again is not bounded (a fraction of the whole search, and the
            time it saves is most often more than the wait). ``math.inf``: the whole robust
            search whatever it costs.
        latency: A re-plan's result is used this long after the state it starts from was
            measured (s): the arm holds meanwhile, and a plan from the turning passive joint
            starts from the angle predicted then. A re-plan whose computation takes longer
            would arrive late (the simulation reports the wall times).
        uncertainty: Model errors the plan from the start allows for
            (:class:`~nonholo.robust.Uncertainty`, default every mass ±10 %): when the
            controller is made (before the motion, from the plan's start at rest) the motion
            is planned for the least worst-case time over them (the nominal plan where no
            robust one exists), and so is a re-plan from a measured start. None: the plan
            as it is, re-planned only from a start off it, for the least nominal time.
        robust_factor: The robust plan is taken while its worst time over the uncertainty
            is at most this multiple of the nominal plan's time.
        identify: Identify the inertial parameters from the swings before Swing B
            (:class:`~nonholo.identify.InertialFit`) and go on with the identified model.
        passive_weight, ridge: The fit's settings (see :class:`~nonholo.identify.InertialFit`).
            None: 100 with exact angles, 1 with a ``resolution`` (fitted angles' noise in a
            heavily weighted passive row biases the fit towards zero inertia: a link's
            first moment 25 % low at 100 on the paper's arm with a 16-bit encoder, 0.4 % at 1).
        kappa_tolerance: Waiting for θ_pB is allowed while the κ_B it implies is within this
            multiple of Swing B's bound (1: the limits hold).
        limit_margin: The re-plans plan with every per-joint limit (acceleration, velocity,
            jerk, torque) lowered by this fraction, so that the κ_B a measured rate asks for
            after a re-planned swing stays within the true limits.
        wait_margin: A new swing from the turning passive joint (Swing C) replaces the wait
            only when it arrives at least this much earlier (s).
        min_free: The re-plans' shortest free rotation (s), so that a model error left after
            the identification does not make the arm miss the passage and wait a turn.
        max_swing_c: Swings from the turning passive joint, at most.
        lookahead: Swing C is planned ahead, this long (s) before the end of the time-based
            swing before it (at the earliest half-way through the swing, so that the
            identification has data), from the end state predicted on the identified model
            (starting ``latency`` after the end, as a Swing C planned there would): the
            re-plan then has that long and the latency to run while the arm moves (unless
            the predicted wait is within half of ``wait_margin``). At the swing's end
            it is **re-timed** to the measured state when it can be: with the active joints
            at rest the passive joint keeps its rate, so it reaches the plan's start angle
            at a time known at the measurement, and the plan scaled to the measured rate
            (:meth:`~nonholo.results.Plan.scaled`, exact, its check scaled alike; the bounds
            and the samples of its limits prepared with the plan made ahead,
            :class:`~nonholo.check.Retiming`: under a millisecond) starts there, if that is
            at least ``latency`` and at most ``latency`` + ``wait_margin`` later and the faster plan
            (a passive joint faster than predicted) holds the limits. Otherwise it is taken
            as it is when the measured passive angle and rate are within ``ahead_tolerance``
            (rad, rad/s) of the prediction, and re-planned from the measured state beyond,
            searching first near the plan made ahead (``replan(..., near=)``, a fraction of
            the whole search's time). 0: Swing C is planned at the swing's end only.
        ahead_tolerance: See ``lookahead``.
        ahead_slack: The Swing C planned ahead starts this much later (s) than a plan made
            at the swing's end would (``latency`` after it), so that it can be re-timed
            when the passive joint runs a little ahead of its prediction.
        max_corrections: Corrective motions after Swing B (the arm not landed), at most ...
        max_correction_time: ... each at most this long, s.
        resolution: Resolution of the angle measurements, rad (an encoder's step). With
            r > 0 the loop does not trust measured rates (differenced quantised angles are
            off by up to r / period): it fits the measured angles (:mod:`nonholo.estimate`)
            over a window W sized for a rate deviation of ``0.1 × rate_tolerance``. Its
            decisions at a swing's end wait W into the free rotation and take the passive
            state from a line through it (at most ``latency`` into it); the free rotation
            and a re-plan's wait take the passive joint's state from such lines, the landed
            check after Swing B a line through the last W; the swings run on the
            controller's own α-β observer (:class:`~nonholo.estimate.Observer`, on its
            identified model, from the first sample's measured rates); the prediction of a
            swing's end and the identification take centred quintic fits (half-width
            max(1.5 W, 50 ms), that late). Angles continuous (not wrapped). Needs the
            control period (``command(..., hold=period)``). None: the simulation's encoder
            resolution (:func:`~nonholo.simulate.simulate`), 0 elsewhere; 0: the measured
            rates as they come.
    """

    tolerance: float = 5e-3
    rate_tolerance: float = 5e-3
    start_tolerance: float = 1e-4
    latency: float = 0.05
    uncertainty: Uncertainty | None = Uncertainty()
    robust_factor: float = 1.5
    near_factor: float = 1.05
    identify: bool = True
    passive_weight: float | None = None
    ridge: float = 1e-6
    kappa_tolerance: float = 1.0
    limit_margin: float = 0.1
    wait_margin: float = 0.2
    min_free: float = 0.1
    max_swing_c: int = 2
    lookahead: float = 0.3
    ahead_tolerance: float = 0.02
    ahead_slack: float = 0.0
    max_corrections: int = 2
    max_correction_time: float = 10.0
    resolution: float | None = None
    budget: float | None = None

    def __post_init__(self) -> None:
        if self.passive_weight is not None and not (
                isinstance(self.passive_weight, (int, float))
                and not isinstance(self.passive_weight, bool) and np.isfinite(self.passive_weight)
                and self.passive_weight > 0):
            raise InputError(f"Landing.passive_weight must be a positive number or None, got "
                             f"{self.passive_weight!r}")
        for name in ("tolerance", "rate_tolerance", "start_tolerance",
                     "kappa_tolerance", "max_correction_time", "robust_factor",
                     "near_factor"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise InputError(f"Landing.{name} must be a positive number, got {v!r}")
        if self.uncertainty is not None and not isinstance(self.uncertainty, Uncertainty):
            raise InputError(f"Landing.uncertainty must be a nonholo.Uncertainty or None, got "
                             f"{self.uncertainty!r}")
        if not (isinstance(self.limit_margin, (int, float)) and 0 <= self.limit_margin < 1):
            raise InputError(f"Landing.limit_margin must be in [0, 1), got {self.limit_margin!r}")
        for name in ("latency", "ridge", "wait_margin", "min_free", "lookahead",
                     "ahead_tolerance", "ahead_slack"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise InputError(f"Landing.{name} must be a non-negative number, got {v!r}")
        if self.resolution is not None and not (
                isinstance(self.resolution, (int, float)) and not isinstance(self.resolution, bool)
                and np.isfinite(self.resolution)
                and self.resolution >= 0):
            raise InputError(f"Landing.resolution must be a non-negative number (rad) or None, "
                             f"got {self.resolution!r}")
        if self.budget is not None and not (
                isinstance(self.budget, (int, float)) and not isinstance(self.budget, bool)
                and not np.isnan(self.budget) and self.budget > 0):
            raise InputError(f"Landing.budget must be a positive wall time in s (math.inf: "
                             f"unbounded) or None (the latency), got {self.budget!r}")
        for name in ("max_swing_c", "max_corrections"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 0):
                raise InputError(f"Landing.{name} must be a whole number >= 0, got {v!r}")


#: After Swing B the landing is judged once the active joints are slower than this fraction
#: of the rate tolerance, or this long (s) after the swing's end.
SETTLED = 0.1
SETTLE_TIME = 0.25

#: The identification's passive row weight with exact angles, and with fitted ones.
PASSIVE_WEIGHT = 100.0
PASSIVE_WEIGHT_FITTED = 1.0

#: The plan from a measured start at rest: the whole searches' estimated cost (robust and
#: nominal), as multiples of the first search's wall time (near the plan's posture, the
#: profiles kept): WHOLE_BASE + WHOLE_COST × the profile pairs the robust one ranks (the
#: plan's and its family's: 1 for the cycloid, 7 bang-bang, 17 trapezoid). Measured by
#: ``benchmarks/bench_start_replan.py``: 3.8 ×, 16.6 × and 43 ×.
WHOLE_BASE = 1.5
WHOLE_COST = 2.2

#: Kinds of :class:`Replan`.
REPLAN_KINDS = ("before", "start", "identified", "swing c ahead", "swing c re-timed",
                "swing c", "correction")
#: Time step of the prediction of a swing's end state (s, RK4).
PREDICT_STEP = 0.01
#: Swing C is planned ahead unless the predicted wait for θ_pB is within this fraction of
#: ``wait_margin``: the wait measured at the swing's end may be a little longer than
#: predicted, and a Swing C planned there without a plan made ahead (to re-time, or to search
#: near) takes the whole search's time.
AHEAD_WAIT = 0.5
#: With a measurement resolution: the window's rate deviation, a fraction of the rate
#: tolerance, and the longest span of a line through a holding phase's angles (s).
RATE_SIGMA = 0.1
LINE_SPAN = 1.0
#: ... and the half-width of the centred (quintic) fits: a multiple of that window, and at
#: least CENTRED_MIN (s; the acceleration's noise grows as the window shrinks, faster than
#: the resolution: finer encoders would get noisier rows).
CENTRED_SPAN = 1.5
CENTRED_MIN = 0.05


@dataclass(frozen=True)
class Replan:
    """One re-plan of the landing controller.

    Attributes:
        t: When it was made, s (simulation time): the sample whose measurement it starts
            from (with a ``Landing.resolution``, from fits of the samples up to then).
        kind: ``"before"`` (when the controller is made, before the motion: the plan
            for the ``Landing.uncertainty``, from the plan's start at rest), ``"start"``
            (from the measured start, off the plan's: at rest, searched first near the plan
            made before; turning: the turning search), ``"identified"`` (the identification
            at the end of a swing and Swing B re-integrated on the identified model: the wait
            for θ_pB), ``"swing c ahead"`` (a plan from the turning passive joint, made
            during the swing before it from its predicted end state), ``"swing c re-timed"``
            (that plan re-timed to the measured state at the swing's end), ``"swing c"`` (the same
            at the swing's end, from the measured state), ``"correction"`` (after Swing B,
            the arm not landed).
        wall: Its computation's wall time, s.
        remaining: The time to the goal it predicts from ``t``, s (inf: none).
        used: Whether the controller went on with it.
        budget: The time the loop gave its computation before the result was needed, s:
            the latency, for a plan made ahead the time left in the swing and the latency,
            for a re-timed one the time until it starts; inf for the plan made before the
            motion. A wall time beyond it would delay the arm by the difference.
    """

    t: float
    kind: str
    wall: float
    remaining: float
    used: bool
    budget: float


def _law(plan: Plan) -> str:
    """The inner law of a plan in the landing controller: Sec. 4 along the swings of an
    exact plan; feed-forward with the active joints servoed along a polished motion (no
    swings), whose end the corrections take from."""
    return "feedback" if plan.kind == "exact" else "feedforward"


def _shorter(a: Plan | None, b: Plan | None) -> Plan | None:
    """The plan of the two with the shorter (nominal) time; the other where one is None."""
    if a is None or b is None:
        return a if b is None else b
    return a if a.durations.total <= b.durations.total else b


class LandingController:
    """A closed loop that brings the arm to the goal, at rest, under model errors.

    It runs the plan's swings as :class:`Controller` ("feedback": Swing A time-based, Swing B by
    Eq. 21 and Eq. 28) and re-plans from the measured state (:func:`~nonholo.planner.replan`)
    where the arm is not where the plan said:

    1. At the start, when the measured start is off the plan's: the plan from there.
    2. Through every swing before Swing B, the samples feed an online identification of the
       inertial parameters (:class:`~nonholo.identify.InertialFit`: the passive joint's
       torque is zero exactly). At the swing's end the controller goes on with the identified
       model: Swing B is re-integrated on it (its θ_pB and rate), and the free rotation waits
       for that θ_pB (Swing B's κ_B from the measured rate, Sec. 4) ...
    3. ... unless a new swing from the turning passive joint (Swing C: the plan from the
       active joints at rest and the passive joint turning at the measured rate) gets there
       sooner, or the wait is impossible (the passive joint turning the wrong way, or a κ_B
       beyond Swing B's limits). Swing C runs as a plan of its own, and at its end step 2
       applies again.
    4. After Swing B, once the active joints have settled, when the arm has not landed
       (:class:`Landing` tolerances): a corrective motion planned from the measured state, at
       most ``max_corrections`` times.

    ``replans`` lists every re-plan with its wall time. The controller knows only its model
    (the plan's robot, then the identified one), never the true robot.
    """

    def __init__(self, plan: Plan, gains: Gains | None = None,
                 landing: Landing | None = None) -> None:
        from .identify import InertialFit

        self.plan = plan
        self.gains = gains or Gains()
        self.settings = landing or Landing()
        if not isinstance(self.settings, Landing):
            raise InputError(f"landing must be a nonholo.feedback.Landing, got {landing!r}")
        self.robot: UnderactuatedRobot = plan.robot
        self.wrap = plan.wraps
        self.replans: list[Replan] = []
        cfg = self.settings
        weight = cfg.passive_weight
        if weight is None:
            weight = PASSIVE_WEIGHT_FITTED if (cfg.resolution or 0.0) > 0 else PASSIVE_WEIGHT
        self.fit = (InertialFit(plan.robot, ridge=cfg.ridge, passive_weight=weight)
                    if cfg.identify else None)
        self.inner = Controller(plan, _law(plan), self.gains)
        self.t0 = 0.0
        self.swing_c = 0
        self.corrections = 0
        self.done = False
        self._started = False
        self._waiting = False
        self._b_done: float | None = None
        self._prev: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None
        #: Swing C planned ahead: (plan, predicted θ_p and θ̇_p, predicted end time, replans
        #: index, its Retiming), and the swing it was planned in.
        self._ahead: tuple[Plan, float, float, float, int, Retiming | None] | None = None
        self._ahead_of: _SwingRun | None = None
        #: With a measurement resolution: the angles' history, its line window and centred
        #: half-width (s, set at the first sample from the control period), when the line
        #: of the current phase begins, when the decision of a swing's end is due, and the
        #: torques of the recent samples in swings (t, τ, start of their run of samples)
        #: waiting for the centred fit of their instant.
        self._history: AngleHistory | None = None
        self._window = self._half = 0.0
        self._phase_at = 0.0
        self._phase_was: Phase | None = None
        self._decide_at: float | None = None
        self._torques: deque[tuple[float, np.ndarray, float]] = deque()
        self._observer: Observer | None = None
        self._before_motion()

    # The state the simulation records, from the swing in progress.
    @property
    def phase(self) -> Phase:
        return self.inner.phase

    @property
    def code(self) -> int:
        return self.inner.code

    @property
    def e_p(self) -> float:
        """The swing's path error (rad); NaN while a re-plan's motion waits to begin."""
        return np.nan if self._waiting else self.inner.e_p

    @property
    def de_p(self) -> float:
        return np.nan if self._waiting else self.inner.de_p

    @property
    def kappa_b(self) -> float:
        return self.inner.kappa_b

    @property
    def finished(self) -> bool:
        """Landed (or out of corrections): the controller only holds the goal."""
        return self.done

    @property
    def motion(self) -> tuple[float, Plan]:
        """When the plan the controller goes on with starts (s, controller time), and that
        plan."""
        return self.t0, self.inner.plan

    def _options(self) -> Any:
        from .search import SearchOptions

        return SearchOptions(min_free=self.settings.min_free)

    def _replan(self, theta: np.ndarray, rate: float, active: np.ndarray | None = None,
                goal: np.ndarray | None = None, uncertainty: Uncertainty | None = None,
                latency: float | None = None, near: Plan | None = None,
                reprofile: bool = False, fallback: bool = True) -> tuple[Plan | None, float]:
        """A plan of the current request on the current model from the measured ``theta``
        with the active joints at ``active`` (default as measured) and the passive joint
        turning at ``rate``, from the angle it will have when the plan starts (``latency``
        later, default the setting's), searched first near the plan ``near`` (one from a
        nearby state, see :func:`~nonholo.planner.replan`; ``reprofile`` and ``fallback`` as
        there);
        (None, wall) when there is none."""
        import time

        from .planner import replan

        start = np.array(theta, dtype=float)
        if active is not None:
            start[self.robot.a] = active
        start[self.robot.p] += rate * (self.settings.latency if latency is None else latency)
        began = time.perf_counter()
        try:
            new = replan(self.inner.plan, start, start_rate=rate, robot=self.robot, goal=goal,
                         search_options=self._options(), uncertainty=uncertainty,
                         constraints=self.plan.constraints.tightened(
                             self.settings.limit_margin, self.robot),
                         near=near, sensitivity=False, reprofile=reprofile,
                         fallback=fallback)
        except (NoPlanError, InputError):
            new = None
        return new, time.perf_counter() - began

    def _use(self, plan: Plan, t0: float) -> None:
        """Run ``plan`` from (controller time) ``t0`` on; it holds its start until then."""
        self._torques.clear()  # rows of the swings before: their fits are made or lost
        self.inner = Controller(plan, _law(plan), self.gains)
        self.t0 = float(t0)

    # ---------------------------------------------------------------- decisions

    def _robust(self, theta: np.ndarray) -> tuple[Plan | None, float]:
        """From ``theta`` at rest: the plan for the uncertainty, unless its worst case costs
        more than ``robust_factor`` × the nominal plan's time (then the nominal one, and
        Swing C if the arm misses); (None, wall) when there is neither."""
        new, wall = self._replan(theta, 0.0)
        safe, more = self._replan(theta, 0.0, uncertainty=self.settings.uncertainty)
        return self._safer(safe, new), wall + more

    def _before_motion(self) -> None:
        """With an uncertainty, the plan for it from the plan's start, made before the motion
        (a polished plan is run as it is: a robust re-plan would be an exact one)."""
        p = self.plan
        if self.settings.uncertainty is None or p.kind != "exact":
            return
        new, wall = self._robust(p.start)
        self.replans.append(Replan(0.0, "before", wall, new.durations.total if new is not None
                                   else np.inf, new is not None, np.inf))
        if new is not None:
            self._use(new, 0.0)

    def _at_start(self, t: float, theta: np.ndarray, dtheta: np.ndarray) -> None:
        r, cfg, p = self.robot, self.settings, self.inner.plan
        rate = float(dtheta[r.p])
        turning = abs(rate) > cfg.rate_tolerance
        if float(np.abs(theta - p.start).max()) <= cfg.start_tolerance and not turning:
            return
        if turning or p.kind != "exact":
            new, wall = self._replan(theta, rate if turning else 0.0)
        else:
            new, wall = self._from_rest(theta)
        self.replans.append(Replan(t, "start", wall, cfg.latency + new.durations.total
                                   if new is not None else np.inf, new is not None,
                                   cfg.latency))
        if new is not None:
            self._use(new, t + cfg.latency)

    def _from_rest(self, theta: np.ndarray) -> tuple[Plan | None, float]:
        """The plan from the measured start ``theta`` at rest (see ``Landing.start_tolerance``,
        ``near_factor`` and ``budget``) and the wall time it took, s."""
        import time

        from .planner import _variants

        r, cfg, p = self.robot, self.settings, self.inner.plan
        began = time.perf_counter()
        budget = cfg.latency if cfg.budget is None else cfg.budget
        # Near the plan made before, for what it was made for (the window alone: where
        # nothing passes there, the whole searches below, within the budget).
        robust = cfg.uncertainty is not None and np.isfinite(p.search.worst_total)
        new, _ = self._replan(theta, 0.0, near=p, uncertainty=cfg.uncertainty if robust else None,
                              fallback=False)
        unit = time.perf_counter() - began  # the window's cost: the whole searches' estimate
        worst = (lambda q: q.search.worst_total) if robust else (lambda q: q.durations.total)
        family = family_of((p.swing_a.profile, p.swing_b.profile)) if r.a.size == 1 else None
        pairs = 1 + len(_variants(family) or ())  # ranked by the whole robust search
        kept = robust and family is not None and new is not None
        factor = cfg.near_factor if kept else cfg.robust_factor
        if kept and not worst(new) <= factor * worst(p):
            # Other profiles may be better there: the family's ranked again near it (the
            # kept ones among them), the better of the two taken.
            again, _ = self._replan(theta, 0.0, near=p, uncertainty=cfg.uncertainty,
                                    reprofile=True, fallback=False)
            if again is not None and worst(again) < worst(new):
                new = again
            factor = cfg.robust_factor
        if new is None or not worst(new) <= factor * worst(p):
            # Nothing passes there, or the time jumped (a passage missed, an edge passed; the
            # optimum may lie outside the window, or other profiles be better there: the
            # robust search ranks the family's again): the whole search.
            cost = WHOLE_BASE + WHOLE_COST * pairs  # the robust and nominal whole searches
            if (cfg.uncertainty is not None
                    and time.perf_counter() - began + cost * unit <= budget):
                new = self._robust(theta)[0]
            else:  # no uncertainty, or beyond the budget: the nominal whole search against
                # the window's plan (robust: only with an uncertainty)
                nominal = self._replan(theta, 0.0)[0]
                new = self._safer(new, nominal) if robust else _shorter(new, nominal)
        return new, time.perf_counter() - began

    def _safer(self, safe: Plan | None, nominal: Plan | None) -> Plan | None:
        """The robust plan ``safe`` unless its worst case costs more than ``robust_factor`` ×
        the ``nominal`` plan's time."""
        if safe is not None and (nominal is None or safe.search.worst_total
                                 <= self.settings.robust_factor * nominal.durations.total):
            return safe
        return nominal

    def _identified(self) -> tuple[Plan, float]:
        """The current model (identified from the swings so far) and the current plan on it:
        Swing B re-integrated there, with the largest κ_B the true limits allow."""
        from .constraints import ConstraintSet, Resolution

        cur = self.inner.plan
        if self.fit is not None and self.fit.rows > 0:
            self.robot = self.fit.robot()
        r = self.robot
        tab = integrate_swing(r, cur.swing_b, cur.goal[r.p], backward=True,
                              integrator=cur.integrator)
        cons = ConstraintSet(r, tuple(self.plan.constraints.items))  # the true limits
        kb_max = float(cons.swing_kappa(_as_batch(cur.swing_b), tab, "b", Resolution.FINE)[0])
        return dataclasses.replace(cur, robot=r, path_b=tab, constraints=cons), kb_max

    def _wait(self, plan: Plan, kb_max: float, theta_p: float, rate: float
              ) -> tuple[float, float]:
        """(wait for θ_pB, time to the goal waiting: inf where the wait is impossible or
        Swing B's κ_B beyond ``kappa_tolerance`` × its bound), s."""
        wait = passage_wait(plan, theta_p, rate)
        rate_b = float(plan.path_b.dtheta[0, 0])
        kb = rate / rate_b if rate * rate_b > 0 else np.inf
        ok = np.isfinite(wait) and kb <= self.settings.kappa_tolerance * kb_max
        return wait, (wait + 1.0 / kb if ok else np.inf)

    def _predict_end(self, t: float, theta: np.ndarray, dtheta: np.ndarray
                     ) -> tuple[float, float, float]:
        """(θ_p, θ̇_p, time left, s) at the end of the time-based swing in progress,
        predicted on the current model (Eq. 4, RK4) from the measured passive state with the
        active joints on the swing's timing."""
        run = self.inner.run
        assert run is not None
        r, k = self.robot, run.kappa
        left = run.t0 + 1.0 / k - (t - self.t0)
        steps = max(4, int(np.ceil(left / PREDICT_STEP)))
        h = left / steps

        def f(tau: float, y: np.ndarray) -> np.ndarray:
            s = min(max(k * tau, 0.0), 1.0)
            qa, dqa, ddqa = run.swing.active(s)
            acc = r.passive_acceleration(r.join(qa, y[0])[None], r.join(k * dqa, y[1])[None],
                                         (k * k * ddqa)[None])[0]
            return np.array([y[1], acc])

        y = np.array([theta[r.p], dtheta[r.p]], dtype=float)
        tau = t - self.t0 - run.t0
        for _ in range(steps):
            k1 = f(tau, y)
            k2 = f(tau + 0.5 * h, y + 0.5 * h * k1)
            k3 = f(tau + 0.5 * h, y + 0.5 * h * k2)
            k4 = f(tau + h, y + h * k3)
            y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            tau += h
        return float(y[0]), float(y[1]), float(left)

    def _plan_ahead(self, t: float, theta: np.ndarray, dtheta: np.ndarray) -> None:
        """Swing C from the predicted end of the swing in progress, unless the wait predicted
        there is well within the margin (:data:`AHEAD_WAIT`; see :class:`Landing`)."""
        import time

        cfg, cur = self.settings, self.inner.plan
        began = time.perf_counter()
        on_model, kb_max = self._identified()
        t_meas = t
        if self._history is not None:  # the centred fit, W late: unbiased rates
            fit = self._history.centred(self._half)
            if fit is not None:
                t_meas, theta, dtheta = fit[0], fit[1], fit[2]
        theta_p, rate, left = self._predict_end(t_meas, theta, dtheta)
        left -= t - t_meas
        wait, t_wait = self._wait(on_model, kb_max, theta_p, rate)
        if np.isfinite(t_wait) and wait <= AHEAD_WAIT * cfg.wait_margin:
            return
        end = np.array(theta, dtype=float)
        end[self.robot.p] = theta_p
        lead = cfg.latency + cfg.ahead_slack
        new, _ = self._replan(end, rate, active=cur.intermediate, latency=lead)
        if new is None:
            return
        try:  # what the re-time at the swing's end needs, computed now
            retiming: Retiming | None = Retiming(new)
        except NoPlanError:
            retiming = None
        self.replans.append(Replan(t, "swing c ahead", time.perf_counter() - began,
                                   left + lead + new.durations.total, False, left + lead))
        self._ahead = (new, theta_p, rate, t + left, len(self.replans) - 1, retiming)

    def _after_swing(self, t: float, theta: np.ndarray, dtheta: np.ndarray) -> bool:
        """At the end of a swing before Swing B: identify, re-integrate Swing B, wait or
        take Swing C (planned ahead, or now). True when a new plan was taken up."""
        import time

        cfg, cur = self.settings, self.inner.plan
        began = time.perf_counter()
        on_model, kb_max = self._identified()
        r = self.robot
        rate = float(dtheta[r.p])
        self.inner.adopt(on_model, float(theta[r.p]), rate)
        wait, t_wait = self._wait(on_model, kb_max, float(theta[r.p]), rate)
        self.replans.append(Replan(t, "identified", time.perf_counter() - began, t_wait, True,
                                   cfg.latency))
        ahead, self._ahead = self._ahead, None
        if self.swing_c >= cfg.max_swing_c or (np.isfinite(t_wait) and wait <= cfg.wait_margin):
            return False
        # The plan made ahead: re-timed to the measured state, or as it is within tolerance.
        t_ahead, taken, as_is = np.inf, None, None
        if ahead is not None:
            early, theta_p, rate_p, t_end, index, retiming = ahead
            as_is = (early, t_end + cfg.latency + cfg.ahead_slack, index, None)
            again = self._retimed(retiming, t, theta, rate) if retiming is not None else None
            if again is not None:
                plan_c, begin, wall = again
                t_ahead = begin - t + plan_c.durations.total
                self.replans.append(Replan(t, "swing c re-timed", wall, t_ahead, False,
                                           begin - t))
                taken = (plan_c, begin, index, len(self.replans) - 1)
            else:
                off = float(theta[r.p]) - (theta_p + rate_p * (t - t_end))
                if max(abs(off), abs(rate - rate_p)) <= cfg.ahead_tolerance:
                    t_ahead = as_is[1] - t + early.durations.total
                    taken = as_is
            if taken is not None:
                # Taken when it beats the wait and is no longer than the motion it replaces
                # (a longer one may be a poor optimum of its predicted start, e.g. a turn
                # more past an edge of the free rotation: planned again from the measured
                # state below, the better of the two taken).
                if t_ahead + cfg.wait_margin < t_wait and t_ahead <= cur.durations.total:
                    return self._take_ahead(*taken)
                if not t_ahead + cfg.wait_margin < t_wait:
                    return False
        # From the measured state, near the plan made ahead when there is one. (When it was
        # within tolerance but longer than the motion, the whole search instead would find
        # other optima at about 3x the time; measured: the same landings, bench_closed_loop.)
        new, wall = self._replan(theta, rate, active=cur.intermediate,
                                 near=ahead[0] if ahead is not None else None)
        t_c = cfg.latency + new.durations.total if new is not None else np.inf
        if as_is is not None and t_ahead <= t_c:  # (also when nothing else was found)
            self.replans.append(Replan(t, "swing c", wall, t_c, False, cfg.latency))
            return self._take_ahead(*(taken or as_is))
        take = new is not None and t_c + cfg.wait_margin < t_wait
        self.replans.append(Replan(t, "swing c", wall, t_c, take, cfg.latency))
        if take:
            assert new is not None
            self.swing_c += 1
            self._use(new, t + cfg.latency)
        return take

    def _take_ahead(self, plan: Plan, begin: float, index: int, retimed: int | None) -> bool:
        """Go on with the Swing C planned ahead (``replans[index]``), or that plan re-timed
        (``replans[retimed]``), from ``begin`` (controller time)."""
        for i in (index, retimed):
            if i is not None:
                self.replans[i] = dataclasses.replace(self.replans[i], used=True)
        self.swing_c += 1
        self._use(plan, begin)
        return True

    def _retimed(self, retiming: Retiming, t: float, theta: np.ndarray, rate: float
                 ) -> tuple[Plan, float, float] | None:
        """The Swing C planned ahead re-timed to the measured passive state, no search
        (see :class:`Landing`; its check carried over, scaled: the same simulation in scaled
        time): (plan, when it starts, the wall time), or None where it cannot be (the start
        too soon or too late, a limit passed, its check failed)."""
        import time

        cfg, p, early = self.settings, self.robot.p, retiming.plan
        began = time.perf_counter()
        if not rate or rate * early.start_rate <= 0:
            return None
        lead = float(early.start[p] - theta[p]) / rate  # until the plan's start angle
        if not cfg.latency <= lead <= cfg.latency + cfg.wait_margin:
            return None
        try:
            new = retiming.at(rate)
        except NoPlanError:
            return None
        if new.durations.free < min(cfg.min_free, early.durations.free) * (1.0 - 1e-9):
            return None  # faster, its free rotation below the loop's shortest
        if new.check is None or not passes(new.check):
            return None
        return new, t + lead, time.perf_counter() - began

    def _after_b(self, t: float, theta: np.ndarray, dtheta: np.ndarray) -> bool:
        """Swing B is over: landed, or a corrective motion. True when one was taken up."""
        r, cfg = self.robot, self.settings
        if self._b_done is None:
            self._b_done = t
        if self._history is not None:  # a line through the window's angles
            if t - self._b_done < self._window:
                return False
            line = self._history.line(t - self._window)
            if line is not None:
                theta, dtheta = line
        if (float(np.abs(dtheta[r.a]).max()) > SETTLED * cfg.rate_tolerance
                and t - self._b_done < SETTLE_TIME):
            return False  # the active joints still come to rest: judge the settled state
        self._b_done = None
        err = theta - self.plan.goal
        if self.wrap:
            err[r.p] = (err[r.p] + np.pi) % TWO_PI - np.pi
        if (float(np.abs(err).max()) <= cfg.tolerance
                and float(np.abs(dtheta).max()) <= cfg.rate_tolerance):
            self.done = True
            return False
        if self.corrections >= cfg.max_corrections:
            self.done = True
            return False
        self.corrections += 1
        rate = float(dtheta[r.p])
        turning = abs(rate) > cfg.rate_tolerance
        new, wall = self._replan(theta, rate if turning else 0.0, active=self.plan.goal[r.a],
                                 goal=self.plan.goal)
        ok = new is not None and new.durations.total <= cfg.max_correction_time
        self.replans.append(Replan(t, "correction", wall, cfg.latency + new.durations.total
                                   if new is not None else np.inf, ok, cfg.latency))
        if not ok:
            self.done = True
            return False
        assert new is not None
        self._use(new, t + cfg.latency)
        return True

    # ---------------------------------------------------------------- the loop

    def _maybe_ahead(self, t: float, theta: np.ndarray, dtheta: np.ndarray) -> None:
        """Plan Swing C ahead once per time-based swing before Swing B, ``lookahead`` before
        its end and at least half-way through it."""
        cfg, run = self.settings, self.inner.run
        if (cfg.lookahead <= 0 or run is None or run.name != "a" or run.track
                or run is self._ahead_of or self.swing_c >= cfg.max_swing_c):
            return
        duration = 1.0 / run.kappa
        elapsed = t - self.t0 - run.t0
        left = duration - elapsed
        if 0.0 < left <= cfg.lookahead and elapsed >= 0.5 * duration:
            self._ahead_of = run
            self._plan_ahead(t, theta, dtheta)

    def command(self, t: float, theta: np.ndarray, dtheta: np.ndarray,
                hold: float = 0.0) -> np.ndarray:
        """Active torques (n,), τ_p = 0 (see :meth:`Controller.command`), with the re-plans
        and the identification of the class description."""
        theta = np.asarray(theta, dtype=float)
        dtheta = np.asarray(dtheta, dtype=float)
        if not self._started:
            self._started = True
            self._at_start(t, theta, dtheta)
            res = self.settings.resolution or 0.0
            if res > 0 and not hold > 0:
                raise InputError("Landing.resolution needs the control period: call "
                                 "command(t, theta, dtheta, hold=period)")
            if res > 0:
                w = window(res, hold, RATE_SIGMA * self.settings.rate_tolerance)
                # Whole samples: the fits are centred on one.
                self._window = hold * max(1, round(w / hold))
                self._half = hold * max(3, round(max(CENTRED_SPAN * w, CENTRED_MIN) / hold))
                self._history = AngleHistory(theta.size, int(np.ceil(
                    max(LINE_SPAN, 2.0 * self._half) / hold)) + 2)
        smooth = self._history is not None
        if smooth:  # the angles alone: the observer's state, lines and fits of the angles
            self._history.push(t, theta)
            if self._observer is None:
                self._observer = Observer(theta, dtheta)
            else:
                self._observer.correct(theta, hold)
            theta, dtheta = self._smoothed(t, self._observer.theta.copy(),
                                           self._observer.dtheta.copy(), hold)
        elif self.fit is not None and self._prev is not None:
            tp, qp, dqp, taup = self._prev
            self.fit.add_interval(qp, dqp, theta, dtheta, taup, t - tp)
        self._maybe_ahead(t, theta, dtheta)
        before = self.inner.phase
        self._waiting = t < self.t0
        tau = self.inner.command(t - self.t0, theta, dtheta, hold)
        swapped = False
        if before == Phase.SWING_A and self.inner.phase == Phase.FREE:
            if smooth:  # decided on a line through the free rotation's first window, before
                # a plan made ahead would start (latency after the swing's end)
                self._decide_at = t + min(self._window,
                                          max(0.0, self.settings.latency - hold))
            else:
                swapped = self._after_swing(t, theta, dtheta)
        elif self._decide_at is not None and t >= self._decide_at - 1e-9:
            self._decide_at = None
            if self.inner.phase == Phase.FREE:
                swapped = self._after_swing(t, theta, dtheta)
            else:  # Swing B began meanwhile (its passage came within the window)
                self._ahead = None
        elif self.inner.finished and not self.done:
            swapped = self._after_b(t, theta, dtheta)
        if swapped:  # the new plan's own law from this very sample (it holds its start)
            self._waiting = t < self.t0
            tau = self.inner.command(t - self.t0, theta, dtheta, hold)
        recording = self.fit is not None and self.inner.phase == Phase.SWING_A
        if smooth:
            obs = self._observer
            obs.predict(self.robot.forward_dynamics(obs.theta, obs.dtheta, tau), hold)
            if recording and not self._waiting:  # (the swing's motion, not its wait)
                last = self._torques[-1] if self._torques else None
                since = last[2] if last is not None and last[0] >= t - 1.5 * hold else t
                self._torques.append((t, tau.copy(), since))
        else:
            self._prev = (t, theta.copy(), dtheta.copy(), tau.copy()) if recording else None
        return tau

    def _smoothed(self, t: float, theta: np.ndarray, dtheta: np.ndarray, hold: float
                  ) -> tuple[np.ndarray, np.ndarray]:
        """With a measurement resolution: the state the loop runs on at ``t`` (the passive
        joint's from a line through the phase's angles in the free rotation and a re-plan's
        wait; the rest the observer's), and the identification's rows from the centred fit
        of the samples ``_half`` back."""
        hist = self._history
        assert hist is not None
        phase = self.inner.phase
        if phase != self._phase_was:
            # A re-plan's wait goes on with the free rotation's line; after Swing B's rest,
            # with the last window's (the landed check's).
            waiting = t < self.t0
            if not (waiting and self._phase_was == Phase.FREE):
                self._phase_at = t - self._window if (
                    waiting and self._phase_was == Phase.REST) else t
            self._phase_was = phase
        if phase == Phase.FREE or t < self.t0:
            # The passive joint turns at a constant rate while the active joints hold (their
            # own servo keeps the measured rates: its transients are not lines).
            line = hist.line(max(self._phase_at, t - LINE_SPAN))
            if line is not None:
                p = self.robot.p
                theta, dtheta = theta.copy(), dtheta.copy()
                theta[p], dtheta[p] = line[0][p], line[1][p]
        # A row ``half`` back: the recorded sample nearest t - half, when its whole window
        # lies in one swing's motion (a fit across a swing's start or end, where the jerk
        # jumps, would be biased): this sample's predecessor was recorded, in the same run of
        # recorded samples (a wait between two runs may be shorter than the window), which
        # began at least ``half`` before the row.
        w, rows = self._half, self._torques
        if self.fit is not None and rows and rows[-1][0] >= t - 1.5 * hold:
            t_row = t - w
            while rows and (rows[0][0] < t_row - 0.5 * hold or rows[0][2] != rows[-1][2]):
                rows.popleft()
            if (rows and rows[0][0] <= t_row + 0.5 * hold
                    and rows[0][2] <= rows[0][0] - w + 0.5 * hold):
                t_r, tau, _ = rows.popleft()
                fit = hist.centred(w, shift=t_r - t_row + 0.5 * hold)
                if fit is not None:
                    q, dq, ddq = fit[1], fit[2], fit[3]
                    self.fit.add_interval(q, dq - 0.5 * hold * ddq, q,
                                          dq + 0.5 * hold * ddq, tau, hold)
        return theta, dtheta
