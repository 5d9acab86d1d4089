"""The robust search (nonholo.robust): the plan with the least worst-case time over a set of
models, and its search near a seed posture from rest (a closed loop's measured start)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import nonholo
from nonholo.planner import replan
from nonholo.robust import Uncertainty
from nonholo.search import NEAR_SPAN, SearchOptions


@pytest.mark.parametrize("goal", [(0.3, 2.8), (1.46, 0.93), (2.23, -1.87)])
@pytest.mark.parametrize("off", [0.05, -0.05])
def test_a_robust_search_near_a_seed_finds_the_windows_worst_case_optimum(planar_2r, goal,
                                                                          off):
    """The robust plan from the plan's start seeds the one from a start ``off`` rad away:
    its worst time over the models (its other models at the ranking's accuracy) is the whole
    robust search's (0.2 %) where that one's posture lies in the window; exact; fewer
    integrations."""
    u, opt = Uncertainty(), SearchOptions(min_free=0.1)
    plan = nonholo.plan(planar_2r, [0, 0], goal, scene=None)
    seed = replan(plan, plan.start, uncertainty=u, search_options=opt, sensitivity=False)
    start = np.array([0.0, off])
    local = replan(plan, start, uncertainty=u, search_options=opt, near=seed,
                   sensitivity=False)
    whole = replan(plan, start, uncertainty=u, search_options=opt, sensitivity=False)
    assert "near a seed" in local.search.method and "robust over 3" in local.search.method
    assert nonholo.check.passes(local.check)
    assert np.isfinite(local.search.worst_total)
    assert local.search.worst_total >= local.durations.total - 1e-9
    if abs(whole.intermediate[0] - seed.intermediate[0]) <= NEAR_SPAN - 0.01:
        assert local.search.worst_total <= 1.002 * whole.search.worst_total
    assert local.search.evaluations < 0.5 * whole.search.evaluations


def test_the_models_of_an_uncertainty_are_made_once_per_robot(planar_2r):
    u = Uncertainty(mass=(-0.1, 0.1), inertia=(0.2,))
    first, again = u.models(planar_2r), u.models(planar_2r)
    assert len(first) == 3 and all(a is b for a, b in zip(first, again))
    masses = [sum(i.mass for i in m.model.inertias[1:]) for m in first[:2]]
    nominal = sum(i.mass for i in planar_2r.model.inertias[1:])
    assert masses == pytest.approx([0.9 * nominal, 1.1 * nominal])
    other = nonholo.load("planar_3r")
    assert u.models(other)[0].n == 3 and Uncertainty().models(planar_2r)[0] is not first[0]


def test_a_robust_search_near_an_optimised_seed_keeps_its_profiles(planar_2r):
    """Re-planned near itself with optimised profiles (what the closed loop does from a
    measured start), a plan keeps its profiles (not searched again), and it is exact; its
    own robust search ranked the profiles' pairings."""
    u, opt = Uncertainty(), SearchOptions(min_free=0.1)
    plan = nonholo.plan(planar_2r, [0, 0], (1.46, 0.93), optimize_profiles=True, scene=None)
    seed = replan(plan, plan.start, uncertainty=u, search_options=opt, sensitivity=False)
    assert "profile pairings" in seed.search.method
    local = replan(seed, [0.0, 0.05], uncertainty=u, search_options=opt, near=seed,
                   sensitivity=False)
    assert "near a seed" in local.search.method and "pairings" not in local.search.method
    assert (local.swing_a.profile, local.swing_b.profile) == (seed.swing_a.profile,
                                                              seed.swing_b.profile)
    assert nonholo.check.passes(local.check)


@pytest.mark.parametrize("off", [0.05, -0.05])
def test_a_robust_search_near_an_optimised_seed_can_rank_its_profiles_again(planar_2r, off):
    """reprofile=True: near the seed, the family's profile pairs are ranked again. From a
    start 0.05 rad off (goal (1.46, 0.93): the profiles kept are 17-30 % longer in worst time
    there), the worst time is the whole robust search's (0.2 %), for under a quarter of its
    integrations, and never worse than keeping the profiles; the plan is exact."""
    u, opt = Uncertainty(), SearchOptions(min_free=0.1)
    plan = nonholo.plan(planar_2r, [0, 0], (1.46, 0.93), optimize_profiles=True, scene=None)
    seed = replan(plan, plan.start, uncertainty=u, search_options=opt, sensitivity=False)
    start = [0.0, off]
    kept = replan(seed, start, uncertainty=u, search_options=opt, near=seed,
                  sensitivity=False)
    again = replan(seed, start, uncertainty=u, search_options=opt, near=seed,
                   sensitivity=False, reprofile=True)
    whole = replan(seed, start, uncertainty=u, search_options=opt, sensitivity=False)
    assert "near a seed" in again.search.method and "profile pairings" in again.search.method
    assert nonholo.check.passes(again.check)
    assert kept.search.worst_total > 1.1 * whole.search.worst_total  # the case is a real one
    assert again.search.worst_total <= 1.002 * whole.search.worst_total
    assert again.search.worst_total <= kept.search.worst_total * (1 + 1e-12)
    assert again.search.evaluations < 0.25 * whole.search.evaluations


@pytest.mark.parametrize("goal", [(0.3, -2.8), (1.46, 0.93), (2.61, 1.87)])
def test_ranking_the_profiles_again_near_a_seed_is_never_worse_than_keeping_them(planar_2r,
                                                                                  goal):
    """The seed's own profile pair is always among the finalists of the ranking again (not
    only the best-ranked pairings, whose full integration may come out worse): from a start
    0.01 rad off, where the kept profiles are near their optimum, the worst time ranked
    again is at most the kept one's."""
    u, opt = Uncertainty(), SearchOptions(min_free=0.1)
    plan = nonholo.plan(planar_2r, [0, 0], goal, optimize_profiles=True, scene=None)
    seed = replan(plan, plan.start, uncertainty=u, search_options=opt, sensitivity=False)
    for off in (0.01, -0.01):
        kw = dict(uncertainty=u, search_options=opt, near=seed, sensitivity=False)
        kept = replan(seed, [0.0, off], **kw)
        again = replan(seed, [0.0, off], reprofile=True, **kw)
        assert again.search.near and kept.search.near
        assert again.search.worst_total <= kept.search.worst_total * (1 + 1e-12), (goal, off)


def test_a_robust_search_near_a_seed_with_several_active_joints():
    """planar_3r from a start 0.05 rad off on the passive joint, seeded with the robust plan
    from the plan's start: the worst time's pattern search within NEAR_SPAN of the seed; its
    reported worst time is the models' own (integrated in full on each) and no longer than
    the whole robust search's (2 %); exact."""
    from nonholo.robust import worst_case
    from nonholo.search import Found

    arm3 = nonholo.load("planar_3r")
    u, opt = Uncertainty(), SearchOptions(min_free=0.1)
    plan = nonholo.plan(arm3, [0, 0, 0], [0.6, -0.4, 1.2], scene=None)
    seed = replan(plan, plan.start, uncertainty=u, search_options=opt, sensitivity=False)
    start = np.zeros(3)
    start[arm3.p] = 0.05
    local = replan(seed, start, uncertainty=u, search_options=opt, near=seed,
                   sensitivity=False)
    whole = replan(plan, start, uncertainty=u, search_options=opt, sensitivity=False)
    assert "near a seed" in local.search.method and "robust over 3" in local.search.method
    assert nonholo.check.passes(local.check)
    assert np.abs(local.intermediate - seed.intermediate).max() <= NEAR_SPAN + 1e-12
    assert local.search.worst_total <= 1.02 * whole.search.worst_total
    # Each model's time at the plan's posture and κ_A, integrated again here.
    from nonholo.planner import _request

    problem = _request(seed, start, None, None, opt, local.constraints)
    e = problem.ends(local.intermediate[None])
    conn = problem.connect(e)
    found = Found(local.intermediate, dataclasses.replace(conn, kappa_a=np.array(
        [local.kappa_a])), e.path_a, e.path_b, problem.profiles, local.search,
        local.intermediate[None])
    assert worst_case(problem, found, u) == pytest.approx(local.search.worst_total, rel=1e-6)
