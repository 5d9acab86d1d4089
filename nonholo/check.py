"""Every plan checks itself: physics against physics.

- The passive torque residual: max |τ_p| by Pinocchio's RNEA on the planned θ, θ̇, θ̈ along a
  dense sampling (zero up to the integrator's error, since τ_p = 0 is what Eq. 8 enforces).
- An independent forward simulation (:func:`~nonholo.replay.simulate_open_loop`: ABA, τ_p = 0,
  the plan's τ_a, DOP853): where it ends against the goal, and how fast it still turns.

A plan whose simulation misses the goal (an open-loop unstable or sensitive motion, or too
coarse an integrator) is not returned: the search's other postures are tried, best first, and
if none passes the plan is refused (:class:`~nonholo.errors.NoPlanError`).
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from .connection import take
from .errors import NoPlanError
from .problem import Problem
from .replay import simulate_open_loop
from .results import Check, Plan, build_plan
from .search import Found

log = logging.getLogger(__name__)

#: A plan whose independent simulation ends farther than this from the goal (rad), or turning
#: faster than CHECK_RATE (rad/s), is refused rather than returned.
CHECK_ERROR = 1e-4
CHECK_RATE = 1e-3
#: Other postures tried, best first, when the plan found fails its own check.
CHECK_RETRIES = 6
#: How far (rad) another posture must be from one whose plan failed its check to be tried.
RETRY_APART = 0.05


def verify(plan: Plan) -> Check:
    """The plan's :class:`~nonholo.results.Check`: residual and independent simulation."""
    def end(**kw: float) -> tuple[float, float]:
        sim = simulate_open_loop(plan, **kw)
        return (float(np.abs(sim.q[-1] - plan.goal_unwrapped).max()),
                float(np.abs(sim.dq[-1]).max()))

    err, rate = end()
    if err > 0.1 * CHECK_ERROR or rate > 0.1 * CHECK_RATE:
        # Near the thresholds, the simulation's own error must not decide the verdict
        # (a sensitive arm amplifies it): redo it 100 times tighter, torques at 16 kHz.
        err, rate = end(rtol=1e-13, atol=1e-13, torque_rate=16000.0)
    return Check(residual_max=plan.passive_residual(), final_error=err, final_rate=rate)


def passes(check: Check) -> bool:
    """The check's simulation lands on the goal, at rest, within the thresholds."""
    return check.final_error <= CHECK_ERROR and check.final_rate <= CHECK_RATE


def verified(plan: Plan, problem: Problem, found: Found) -> Plan:
    """``plan`` with its check when it passes; otherwise the first of the search's other
    candidate postures (integrated in full, best first, away from those that failed) whose
    plan passes. If none does, refuse: never a silently wrong plan."""
    first = verify(plan)
    if passes(first):
        return plan.with_check(first)
    log.info("the plan at θ_am = %s fails its check (ends %.2g rad from the goal); trying "
             "the search's other postures", np.round(plan.intermediate, 4).tolist(),
             first.final_error)
    failed = [plan.intermediate]
    cands = np.atleast_2d(found.candidates)
    if cands.size:
        conn, path_a, path_b = problem.evaluate(cands, table=True)
        for i in np.argsort(conn.total)[: 8 * CHECK_RETRIES]:
            if len(failed) > CHECK_RETRIES or not np.isfinite(conn.total[i]):
                break
            if min(np.linalg.norm(cands[i] - f) for f in failed) < RETRY_APART:
                continue
            report = dataclasses.replace(
                plan.search, method=plan.search.method + "; the best plans failed their "
                "check, the next passed", refined_total=float(conn.total[i]))
            alt = build_plan(problem, cands[i], take(conn, int(i)),
                             path_a.rows(slice(i, i + 1)), path_b.rows(slice(i, i + 1)), report)
            check = verify(alt)
            if passes(check):
                log.info("the posture %s passes its check (%.4g s instead of %.4g s)",
                         np.round(cands[i], 4).tolist(), alt.durations.total,
                         plan.durations.total)
                return alt.with_check(check)
            failed.append(cands[i])
    d = plan.durations
    raise NoPlanError(
        f"the plan found fails its own check: the independent simulation ends "
        f"{first.final_error:.2g} rad from the goal and turning at {first.final_rate:.2g} rad/s "
        f"(allowed {CHECK_ERROR:g} rad, {CHECK_RATE:g} rad/s) after {d.total:.4g} s, "
        f"{d.free:.4g} s of it free rotation, and {len(failed) - 1} other postures failed too: "
        "the motion is open-loop unstable or too sensitive, or the integrator too coarse; try "
        "more integrator steps (--steps), a free-rotation margin (--min-free), or another goal"
    )
