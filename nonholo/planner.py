"""The planner's entry point: :func:`plan`, a rest-to-rest positioning (Sec. 3).

Swing A moves the active joints from θ_a0 to an intermediate posture θ_am; Swing B from θ_am to
θ_ad; the passive joint turns freely between them, and time-scaling joins the three (Eq. 9–11,
:mod:`nonholo.connection`). :func:`plan` validates the request, composes the constraints
(:mod:`nonholo.constraints`), searches θ_am (:mod:`nonholo.search`) and returns the plan checked
against an independent simulation (:mod:`nonholo.check`).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import Any

import numpy as np

from .check import finished, verified
from .constants import DEFAULT_STEPS, PAPER_MAX_ACC
from .constraints import Constraint, make_constraints
from .errors import InputError
from .integrate import RK4, Integrator
from .model import UnderactuatedRobot
from .problem import Problem, SwingACache
from .profiles import CYCLOID, BangBang, Cycloid, Profile, Trapezoid
from .results import Plan, build_plan
from .search import SearchOptions, profile_pair, ranking_integrator, search

log = logging.getLogger(__name__)

ProfileArg = Profile | str | tuple[Profile | str, Profile | str]


def _profiles(profile: ProfileArg, optimize: bool, jerk: bool
              ) -> tuple[tuple[Profile, Profile], type | None]:
    """The swings' profiles and, when optimised, the family searched."""
    profiles = profile_pair(profile)
    if jerk and not optimize:
        for pr in profiles:
            if not np.isfinite(pr.peak_dddf):
                raise InputError(f"the {pr.name} profile's jerk is unbounded, so no plan meets "
                                 "a jerk limit: use the trapezoid profile (--profile trapezoid)")
    if not optimize:
        return profiles, None
    family = type(profiles[0])
    if family is Cycloid:
        family = Trapezoid if jerk else BangBang
        log.info("optimising the %s family's parameters (the cycloid has none)",
                 family.__name__)
        return (family(), family()), family
    if type(profiles[1]) is not family:
        raise InputError("optimize_profiles needs one family for both swings, got "
                         f"{profiles[0].name} and {profiles[1].name}")
    return profiles, family


def plan(
    robot: UnderactuatedRobot,
    start: Any,
    goal: Any,
    *,
    max_acc: Any = PAPER_MAX_ACC,
    torque_limits: Any = "urdf",
    velocity_limits: Any = "urdf",
    max_jerk: Any = None,
    constraints: Iterable[Constraint] = (),
    profile: ProfileArg = CYCLOID,
    optimize_profiles: bool = False,
    integrator: Integrator | None = None,
    search_options: SearchOptions | None = None,
    cache: SwingACache | None = None,
    verify: bool = True,
    replay_rate: float = 1000.0,
) -> Plan:
    """Plan a rest-to-rest positioning from ``start`` to ``goal`` (Sec. 3).

    Args:
        robot: The manipulator with its passive joint.
        start, goal: Joint angles (n,), rad, model order, passive joint included.
        max_acc: Peak |θ̈_a| per active joint (scalar or (n-1,)), rad/s². Default 4π (Sec. 5);
            URDFs carry no acceleration limits.
        torque_limits: ``"urdf"`` (default: the URDF efforts of the active joints; none where
            the URDF gives none or 0), None (unlimited), or N m per active joint (scalar or
            (n-1,)). Checked along both swings and the free rotation.
        velocity_limits: ``"urdf"`` (default: the URDF velocities; none where it gives none
            or 0), None, or rad/s per joint ((n,) or scalar), passive joint included.
        max_jerk: Peak jerk of the active joints, rad/s³ (scalar or (n-1,)); default none.
        constraints: More :class:`~nonholo.constraints.Constraint` objects (your own).
        profile: The swings' timing (:mod:`nonholo.profiles`): a profile or a family name
            (``"cycloid"``, the paper's, default; ``"bangbang"``; ``"trapezoid"``) for both
            swings, or a pair (Swing A, Swing B).
        optimize_profiles: Optimise the total time over θ_am and each swing's profile
            parameters (end of Sec. 3.2), within the family of ``profile``; for the cycloid,
            which has none, the bang-bang family (the trapezoidal one under ``max_jerk``).
        integrator: :class:`~nonholo.integrate.RK4` (default, :data:`DEFAULT_STEPS` steps; it
            carries its kernel and threads) or :class:`~nonholo.integrate.Adaptive`.
        search_options: How θ_am is searched (:class:`~nonholo.search.SearchOptions`: fast or
            grid, span, step, candidates, seed, ...); default ``SearchOptions()``.
        cache: A :class:`~nonholo.problem.SwingACache` shared by several plans from one start
            (a map's goals); default: one for this plan.
        verify: Check the plan by forward dynamics (:mod:`nonholo.check`): exactness (refused
            when not exact) and open-loop sensitivity, in ``plan.check``.
        replay_rate: The rate (Hz) at which the plan's torques will be sampled (a file's,
            a controller's): the check says where a replay of them at that rate ends.

    Raises:
        InputError: bad angles, limits or options. NoPlanError: no posture meets the sign
        condition within the constraints, or no plan passes its check.
    """
    if not (isinstance(replay_rate, (int, float, np.floating)) and np.isfinite(replay_rate)
            and replay_rate > 0):
        raise InputError(f"replay_rate must be a positive rate in Hz, got {replay_rate!r}")
    options = search_options if search_options is not None else SearchOptions()
    if not isinstance(options, SearchOptions):
        raise InputError(f"search_options must be a nonholo.SearchOptions, got {options!r}")
    start = robot.check_angles(start, "start")
    goal = robot.check_angles(goal, "goal")
    if np.array_equal(start, goal):
        raise InputError("start equals goal: the arm is already there, nothing to plan")
    if isinstance(constraints, Constraint):
        constraints = (constraints,)
    try:
        extra = tuple(constraints)
    except TypeError:
        raise InputError(f"constraints must be a list of nonholo.Constraint objects, got "
                         f"{constraints!r}") from None
    cons = make_constraints(robot, max_acc, torque_limits=torque_limits,
                            velocity_limits=velocity_limits, jerk_limits=max_jerk, extra=extra)
    profiles, family = _profiles(profile, optimize_profiles, max_jerk is not None)
    if family is not None and options.mode != "fast":
        raise InputError("optimize_profiles needs the fast search: drop mode='grid' "
                         "(--search grid)")
    cons.check_point(start, "start")
    cons.check_point(goal, "goal")
    integrator = integrator if integrator is not None else RK4(DEFAULT_STEPS)
    cache = cache if cache is not None else SwingACache()

    def problem_with(profs: tuple[Profile, Profile]) -> Problem:
        p = Problem(robot, start, goal, cons, integrator, profiles=profs,
                    min_free=float(options.min_free), cache=cache)
        p.ranking = ranking_integrator(p, options)
        return p

    problem = problem_with(profiles)
    cycloid = problem_with((CYCLOID, CYCLOID)) if family is not None else None
    found = search(problem, options, family, cycloid)
    result = build_plan(problem, found.mid, found.conn, found.path_a, found.path_b,
                        found.report, found.profiles)
    result = finished(result, problem)
    if result.durations.total > SLOW:
        log.warning("the plan takes %.4g s: %s", result.durations.total, slow_reason(result))
    return verified(result, problem, found, float(replay_rate)) if verify else result


#: A plan longer than this (s) is said to be slow, with what slows it.
SLOW = 60.0


def slow_reason(plan: Plan) -> str:
    """Which phase takes the time, and what sets its speed."""
    d, b = plan.durations, plan.binding or {}
    phase = max((("swing_a", d.swing_a), ("free", d.free), ("swing_b", d.swing_b)),
                key=lambda kv: kv[1])[0]
    label = {"swing_a": "Swing A", "free": "the free rotation", "swing_b": "Swing B"}[phase]
    why = b.get(phase, "")
    if phase == "free":
        why = (f"the passive joint turns at {abs(plan.passive_rate):.3g} rad/s; Swing A is set "
               f"by {b.get('swing_a', '?')}")
    return f"{label} takes {getattr(d, phase):.4g} s, set by {why}"
