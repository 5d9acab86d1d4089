"""The planner's entry point: :func:`plan`, a rest-to-rest positioning (Sec. 3).

Swing A moves the active joints from θ_a0 to an intermediate posture θ_am; Swing B from θ_am to
θ_ad; the passive joint turns freely between them, and time-scaling joins the three (Eq. 9–11,
:mod:`nonholo.connection`). :func:`plan` validates the request, composes the constraints
(:mod:`nonholo.constraints`), searches θ_am (:mod:`nonholo.search`) and returns the plan checked
against an independent simulation (:mod:`nonholo.check`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np

from .check import finished, keeps_clearance, passes, replay_rate_of, verified
from .collision import CLEARANCE, Clearance, Scene, no_clear_posture, world_for
from .check import verify as check_plan
from .constants import DEFAULT_STEPS, PAPER_MAX_ACC
from .constraints import Constraint, ConstraintSet, VelocityLimit, make_constraints
from .errors import CollisionError, InputError, NoPlanError
from .integrate import RK4, Integrator
from .model import UnderactuatedRobot
from .problem import Problem, SwingACache
from .profiles import CYCLOID, BangBang, Cycloid, Profile, Trapezoid, family_of
from .polish import PolishOptions, polish_plan, require_casadi
from .results import Plan, build_plan
from .search import Found, SearchOptions, profile_pair, ranking_integrator, search
from .robust import Uncertainty, robust_search
from .turning import found as turning_found
from .turning import search_turning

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
    start_rate: float = 0.0,
    uncertainty: Uncertainty | None = None,
    scene: Scene | None = Scene(),
    clearance: float = CLEARANCE,
    polish: bool | PolishOptions = False,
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
        start_rate: The passive joint's rate at the start, rad/s (default 0, at rest): the
            active joints rest at ``start`` while the passive joint turns (a free rotation's
            state). The search then runs over θ_am and Swing A's factor together
            (:mod:`nonholo.turning`); the plan ends at rest at the goal as ever.
        uncertainty: Model errors to plan for (:class:`~nonholo.robust.Uncertainty`): the
            posture and κ_A are chosen by the worst time a closed loop that identifies the
            model in Swing A would take over them (:mod:`nonholo.robust`); default None, the
            least nominal time.
        scene: The floor and obstacles (:class:`~nonholo.collision.Scene`; default: the
            floor the base stands on, no obstacle). For a robot with collision geometry in its
            URDF the plan keeps ``clearance`` to them and between its own links (the SRDF's
            enabled pairs); None: no collision checking. A robot without collision geometry
            is planned without, as before.
        clearance: Smallest distance allowed along the motion, m (default 0.01).
        polish: Polish the exact plan into a near-time-optimal motion
            (:mod:`nonholo.polish`: a free-time optimal control solve by IPOPT, warm-started
            from it; needs ``pip install 'nonholo[polish]'``): True, or
            :class:`~nonholo.polish.PolishOptions`. The result is a
            :class:`~nonholo.polish.PolishedPlan` when that motion passes the same check and
            is shorter; otherwise the exact plan, with the reason in ``plan.polish``.

    Raises:
        InputError: bad angles, limits or options, or a start or goal within the clearance.
        NoPlanError: no posture meets the sign condition within the constraints (the
        collision pairs that ruled them out named), or no plan passes its check.
    """
    replay_rate = replay_rate_of(replay_rate)
    options = search_options if search_options is not None else SearchOptions()
    if not isinstance(options, SearchOptions):
        raise InputError(f"search_options must be a nonholo.SearchOptions, got {options!r}")
    start = robot.check_angles(start, "start")
    goal = robot.check_angles(goal, "goal")
    if not (isinstance(start_rate, (int, float, np.floating)) and not isinstance(start_rate, bool)
            and np.isfinite(start_rate)):
        raise InputError(f"start_rate must be a finite passive rate in rad/s, got {start_rate!r}")
    start_rate = float(start_rate)
    if np.array_equal(start, goal) and start_rate == 0.0:
        raise InputError("start equals goal: the arm is already there, nothing to plan")
    if isinstance(constraints, Constraint):
        constraints = (constraints,)
    try:
        extra = tuple(constraints)
    except TypeError:
        raise InputError(f"constraints must be a list of nonholo.Constraint objects, got "
                         f"{constraints!r}") from None
    if scene is not None and not isinstance(scene, Scene):
        raise InputError(f"scene must be a nonholo.Scene or None, got {scene!r}")
    if not (isinstance(clearance, (int, float, np.floating)) and not isinstance(clearance, bool)
            and np.isfinite(clearance) and clearance >= 0):
        raise InputError(f"the clearance must be a distance >= 0 in m, got {clearance!r}")
    world = world_for(robot, scene)
    if world is not None:
        extra += (Clearance(world, clearance),)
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

    polish_options = _polish_options(polish)
    if polish_options is not None and (start_rate or uncertainty is not None):
        raise InputError("polish works on plans from rest without uncertainty: drop "
                         "start_rate or uncertainty, or polish=False")
    if uncertainty is not None and not isinstance(uncertainty, Uncertainty):
        raise InputError(f"uncertainty must be a nonholo.Uncertainty, got {uncertainty!r}")
    if uncertainty is not None and (start_rate or options.mode != "fast"):
        raise InputError("a robust plan (uncertainty) starts from rest, with the fast search: "
                         "drop start_rate or mode='grid'")
    if start_rate:
        if family is not None:
            raise InputError("optimize_profiles is not available from a turning passive joint "
                             "(start_rate): give the profiles instead")
        return plan_turning(problem_with(profiles), options, start_rate, verify,
                            float(replay_rate))
    problem = problem_with(profiles)
    cycloid = problem_with((CYCLOID, CYCLOID)) if family is not None else None
    # The polish's posture seeds come from this search (the best of each side, one joint).
    sides = polish_options is not None and polish_options.seeds_for(robot) > 0
    with _collisions_named(cons):
        found = (robust_search(problem, options, uncertainty, _variants(family))
                 if uncertainty is not None else
                 search(problem, options, family, cycloid, alternatives=sides))
    result = _built(problem, found)
    if result.durations.total > SLOW:
        log.warning("the plan takes %.4g s: %s", result.durations.total, slow_reason(result))
    result = verified(result, problem, found, float(replay_rate)) if verify else result
    if polish_options is not None:
        result = polish_plan(result, polish_options, float(replay_rate),
                             (problem, found) if sides else None)
    return result


def _polish_options(polish: Any) -> PolishOptions | None:
    """``plan``'s ``polish`` argument as options (None: no polish)."""
    if polish is False or polish is None:
        return None
    if isinstance(polish, PolishOptions) or polish is True:
        require_casadi()
        return polish if isinstance(polish, PolishOptions) else PolishOptions()
    raise InputError(f"polish must be True, False or a nonholo.PolishOptions, got {polish!r}")


def _variants(family: type | None) -> list[tuple[Profile, Profile]] | None:
    """The profile pairs a robust search ranks for an optimised family (its coarse grid and
    the cycloid), or None."""
    from .search import _family_grid

    if family is None or family is Cycloid:
        return None
    return [(p, p) for p in _family_grid(family)]


@contextlib.contextmanager
def _collisions_named(cons: ConstraintSet) -> Iterator[None]:
    """A search's refusal, with the collision pairs that ruled postures out named."""
    try:
        yield
    except NoPlanError as err:
        clear = cons.of(Clearance)
        if clear is None or isinstance(err, CollisionError):
            raise
        raise no_clear_posture(clear, err) from None  # type: ignore[arg-type]


def _check_start_rate(cons: ConstraintSet, rate: float) -> None:
    vel = cons.of(VelocityLimit)
    if vel is not None:
        r = cons.robot
        limit = float(vel.limit[r.p]) if vel.limit.size == r.n else np.inf
        if abs(rate) > limit:
            raise InputError(f"the passive joint's start rate {rate:.4g} rad/s exceeds its "
                             f"velocity limit {limit:.4g} rad/s: no plan can start there")


def _built(problem: Problem, found: Found) -> Plan:
    """The plan of the search's answer, its limits held on the sampled motion."""
    return finished(build_plan(problem, found.mid, found.conn, found.path_a, found.path_b,
                               found.report, found.profiles), problem)


#: A turning search whose finalists fail their check by this many defects in a row goes on
#: with 4× the RK4 steps (the next finalists, integrated alike, mostly fail alike).
DEFECT_FAILURES = 2


def plan_turning(problem: Problem, options: SearchOptions, start_rate: float,
                 verify: bool = True, replay_rate: float = 1000.0,
                 near: Plan | None = None, sensitivity: bool = True) -> Plan:
    """The plan of a problem whose passive joint turns at the start at ``start_rate`` (rad/s,
    within its velocity limit): the search's finalists
    (:func:`~nonholo.turning.search_turning`), best first, until one holds its limits on the
    sampled motion and passes its check (with 4× the RK4 steps once
    :data:`DEFECT_FAILURES` fail by their defects, or none passes at the plan's). With
    ``near`` (a plan from a nearby turning state) the search looks about its (θ_am, κ_A)
    first, and over everything only if nothing there passes. ``sensitivity``: see
    :func:`~nonholo.check.verify`."""
    _check_start_rate(problem.constraints, float(start_rate))
    problem.start_rate = float(start_rate)
    reasons: list[str] = []
    tries: list[tuple[Problem, tuple[np.ndarray, float] | None]] = [(problem, None)]
    if near is not None:
        tries.insert(0, (problem, (np.asarray(near.intermediate, dtype=float),
                                   float(near.kappa_a))))
    if isinstance(problem.integrator, RK4):
        tries.append((dataclasses.replace(
            problem, integrator=problem.integrator.with_steps(4 * problem.integrator.steps)),
            None))
    for prob, seed in tries:
        try:
            with _collisions_named(prob.constraints):
                finalists, report = search_turning(prob, options, near=seed)
        except NoPlanError as err:
            if seed is None:
                raise
            reasons.append(f"near the seed: {err}")
            continue
        defects = 0
        for fin in finalists:
            try:
                result = _built(prob, turning_found(prob, fin, report))
            except NoPlanError as err:
                reasons.append(str(err))
                continue
            if not verify:
                return result
            chk = check_plan(result, replay_rate, sensitivity)
            if passes(chk) and keeps_clearance(result, chk):
                return result.with_check(chk)
            if passes(chk):  # exact, but too close to the scene
                reasons.append(f"its motion comes {chk.clearance:.3g} m close "
                               f"({chk.clearance_pair})")
                continue
            reasons.append(f"its check lands a segment {chk.defect:.2g} rad off")
            defects += 1
            if defects >= DEFECT_FAILURES and seed is None and prob is not tries[-1][0]:
                break
    raise NoPlanError("no plan from the turning passive joint passes: "
                      + "; ".join(dict.fromkeys(reasons)))


def _request(plan: Plan, start: Any, robot: UnderactuatedRobot | None, goal: Any,
             options: SearchOptions, constraints: ConstraintSet | None) -> Problem:
    """The problem of ``plan``'s request (its constraints unless ``constraints``, profiles
    and integrator) from ``start`` on ``robot`` (default the plan's) to ``goal`` (default the
    plan's)."""
    robot = robot if robot is not None else plan.robot
    start = robot.check_angles(start, "start")
    goal = robot.check_angles(plan.goal if goal is None else goal, "goal")
    cons = ConstraintSet(robot, tuple((constraints or plan.constraints).items))
    problem = Problem(robot, start, goal, cons, plan.integrator,
                      profiles=(plan.swing_a.profile, plan.swing_b.profile),
                      min_free=float(options.min_free))
    problem.ranking = ranking_integrator(problem, options)
    return problem


def replan(plan: Plan, start: Any, *, start_rate: float = 0.0,
           robot: UnderactuatedRobot | None = None, goal: Any = None,
           search_options: SearchOptions | None = None, verify: bool = True,
           replay_rate: float = 1000.0, uncertainty: Uncertainty | None = None,
           constraints: ConstraintSet | None = None, near: Plan | None = None,
           sensitivity: bool = True, reprofile: bool = False, fallback: bool = True) -> Plan:
    """The same request as ``plan`` (its constraints, profiles and integrator) from another
    start, possibly with the passive joint turning (``start_rate``, rad/s), on another model
    of the arm (``robot``, e.g. an identified one; default the plan's) or to another goal.
    What a closed loop calls when the arm is not where its plan said; ``uncertainty`` as for
    :func:`plan` (from rest only); ``constraints`` replace the plan's (e.g. tightened, see
    :meth:`~nonholo.constraints.ConstraintSet.tightened`). ``near``: a plan from a nearby
    state whose intermediate posture the search looks about first, a fraction of the whole
    search's time; the whole search runs when nothing there passes. From a turning start (e.g.
    a plan made ahead from a predicted state): its posture and Swing A factor
    (:mod:`nonholo.turning`); from rest (an exact plan): its posture, within
    :data:`~nonholo.search.NEAR_SPAN` (one active joint: :func:`~nonholo.search.near_window`;
    several: a pattern search from it, :func:`~nonholo.search.near_refined`), with ``plan``'s
    profiles (those of optimised ones are not searched again there). ``sensitivity``:
    False checks exactness alone (see :func:`~nonholo.check.verify`), for a plan run closed
    loop. ``reprofile``: with ``near``, from rest and with one active joint, the profile family
    of ``plan``'s swings (bang-bang or trapezoid, the cycloid among them) is ranked again
    within the window too, as :func:`plan` with ``optimize_profiles`` ranks it over the whole
    range: several times the window's cost, a fraction of the whole search's. Where nothing
    passes in the window, the whole search it falls back to ranks them too (the robust whole
    search ranks the family in any case). A plan with cycloids alone has no family: the same
    as without ``reprofile``. ``fallback=False``: with ``near`` from rest, where nothing
    passes in the window, its :class:`~nonholo.errors.NoPlanError` is raised instead of the
    whole search running (for a caller that bounds its own time)."""
    options = search_options if search_options is not None else SearchOptions()
    problem = _request(plan, start, robot, goal, options, constraints)
    cons = problem.constraints
    if near is not None and not isinstance(near, Plan):
        raise InputError(f"near must be a nonholo.Plan (its intermediate posture and Swing A "
                         f"factor seed the search), got {type(near).__name__}")
    if near is not None and np.shape(near.intermediate) != (problem.robot.a.size,):
        raise InputError(f"near's intermediate posture has shape "
                         f"{np.shape(near.intermediate)}, the arm {problem.robot.a.size} "
                         "active joints: give a plan of the same arm")
    if near is not None and not start_rate and (options.mode != "fast"
                                                or near.kind != "exact"):
        raise InputError("near seeds a search from rest with the fast search and an exact "
                         "plan's posture, or one from a turning start (give a start_rate); "
                         "leave it out")
    if not isinstance(fallback, bool):
        raise InputError(f"fallback must be True or False, got {fallback!r}")
    if reprofile and (near is None or start_rate or problem.robot.a.size != 1):
        raise InputError("reprofile ranks the profiles again near a seed from rest with one "
                         "active joint: give near= and no start_rate, or leave it out")
    if start_rate:
        return plan_turning(problem, options, start_rate, verify, replay_rate, near,
                            sensitivity)
    family = family_of((plan.swing_a.profile, plan.swing_b.profile))
    variants = None if family is None else [problem.profiles, *_variants(family)]

    def planned(seed: np.ndarray | None) -> Plan:
        again = seed is None or reprofile
        with _collisions_named(cons):
            found = (robust_search(problem, options, uncertainty,
                                   variants if again else None, near=seed)
                     if uncertainty is not None else search(
                         problem, options, family if reprofile else None,
                         near=seed))
        result = _built(problem, found)
        return verified(result, problem, found, replay_rate, sensitivity) if verify else result

    if near is not None:
        try:
            return planned(near.intermediate)
        except NoPlanError as err:
            if not fallback:
                raise
            log.info("no plan near the seed (%s): the whole search", err)
    return planned(None)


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
