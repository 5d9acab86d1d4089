"""Sec. 3.2 on the paper's example (Fig. 5): its printed numbers, and physics checks of the plan."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import nonholo
from nonholo.constants import PAPER_FIG5, PAPER_GOAL, PAPER_START
from nonholo.connection import connect


def test_paper_search_reproduces_fig5(paper_plan_grid):
    """θ_am −0.541 rad; Swing A, free rotation, Swing B 0.520, 0.018, 2.077 s; total 2.615 s."""
    p = paper_plan_grid
    assert p.intermediate[0] == pytest.approx(PAPER_FIG5["intermediate"], abs=0.01)
    assert p.durations.swing_a == pytest.approx(PAPER_FIG5["swing_a"], abs=0.01)
    assert p.durations.free == pytest.approx(PAPER_FIG5["free"], abs=0.01)
    assert p.durations.swing_b == pytest.approx(PAPER_FIG5["swing_b"], abs=0.01)
    assert p.durations.total == pytest.approx(PAPER_FIG5["total"], abs=0.01)
    assert p.search.candidates == 360  # θ_a0 ± π at π/180, θ_a0 itself excluded


def test_refinement_never_loses_to_the_grid(paper_plan, paper_plan_grid):
    assert paper_plan.durations.total <= paper_plan_grid.durations.total + 1e-12
    # the cheap search predicts the paper's exhaustive grid (splined coarse integrations)
    assert paper_plan.search.best_grid_total == pytest.approx(paper_plan_grid.durations.total,
                                                              abs=1e-3)
    # the refined optimum stays in the paper's neighbourhood
    assert paper_plan.intermediate[0] == pytest.approx(PAPER_FIG5["intermediate"], abs=0.01)
    assert paper_plan.durations.swing_b == pytest.approx(PAPER_FIG5["swing_b"], abs=0.01)


@pytest.mark.parametrize("which", ["paper_plan", "paper_plan_grid"])
def test_independent_simulation_lands_on_goal(which, request):
    p = request.getfixturevalue(which)
    c = p.check
    assert c is not None
    assert c.final_error < 1e-4, c  # passive joint included
    assert c.final_rate < 1e-3, c  # and at rest
    assert c.residual_max < 1e-5, c  # passive torque zero up to integrator error (N m)


def test_independent_simulation_with_a_wrong_plan_misses():
    """The check has teeth: a plan whose Swing B is time-scaled wrongly ends far from the goal."""
    arm = nonholo.load("planar_2r", passive="joint2")
    p = nonholo.plan(arm, PAPER_START, PAPER_GOAL, verify=False,
                     search_options=nonholo.SearchOptions(mode="grid"))
    kappa_b = p.kappa_b * 1.05  # breaks Eq. 11
    p = dataclasses.replace(p, kappa_b=kappa_b, durations=nonholo.Durations(
        p.durations.swing_a, p.durations.free, 1.0 / kappa_b))
    c = nonholo.verify(p)
    assert c.final_error > 1e-3 or c.final_rate > 1e-2


def test_time_scaling_connection_eq11(paper_plan):
    """κ_A/κ_B = θ̇_pB/θ̇_pA at κ = 1 (Eq. 11); the passive rate is continuous across the pause."""
    p = paper_plan
    rate_a = p.path_a.dtheta[0, -1]
    rate_b = p.path_b.dtheta[0, 0]
    assert p.kappa_a / p.kappa_b == pytest.approx(rate_b / rate_a, rel=1e-12)
    assert p.passive_rate == pytest.approx(p.kappa_a * rate_a, rel=1e-12)
    assert p.passive_rate == pytest.approx(p.kappa_b * rate_b, rel=1e-12)
    eps = 1e-7
    t1, t2 = p.durations.swing_a, p.durations.swing_a + p.durations.free
    for t in (t1, t2):
        s = p.sample([t - eps, t + eps])
        np.testing.assert_allclose(s.q[0], s.q[1], atol=1e-5)
        np.testing.assert_allclose(s.dq[0], s.dq[1], atol=1e-5)


def test_acceleration_limit_reached_by_one_swing_only(paper_plan):
    p = paper_plan
    smp = p.sample_rate(20000.0)
    acc = np.abs(smp.ddq[:, p.robot.a[0]])
    limit = 4 * np.pi
    assert acc.max() <= limit * (1 + 1e-9)
    peak_a = acc[smp.phase == 0].max()
    peak_b = acc[smp.phase == 2].max()
    assert max(peak_a, peak_b) == pytest.approx(limit, rel=1e-4)
    assert min(peak_a, peak_b) < limit


def test_samples_start_and_end_at_rest(paper_plan):
    p = paper_plan
    smp = p.sample_rate(1000.0)
    np.testing.assert_allclose(smp.q[0], p.start, atol=1e-12)
    np.testing.assert_allclose(smp.q[-1], p.goal_unwrapped, atol=1e-7)
    assert np.abs(smp.dq[[0, -1]]).max() < 1e-6
    assert smp.t[-1] == pytest.approx(p.durations.total)
    assert np.allclose(np.diff(smp.t)[:-1], 1e-3)
    # torques: none on the passive joint, RNEA on the active one
    assert np.all(smp.tau[:, p.robot.p] == 0.0)
    want = p.robot.rnea(smp.q, smp.dq, smp.ddq)[:, p.robot.a]
    np.testing.assert_allclose(smp.tau[:, p.robot.a], want)


def test_adaptive_integrator_agrees_with_rk4(planar_2r, paper_plan):
    p = nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL,
                     integrator=nonholo.Adaptive(rtol=1e-9, atol=1e-11))
    assert p.intermediate[0] == pytest.approx(paper_plan.intermediate[0], abs=1e-4)
    assert p.durations.total == pytest.approx(paper_plan.durations.total, abs=1e-4)
    assert p.check is not None and p.check.final_error < 1e-4 and p.check.final_rate < 1e-3
    # The fast search ranks with RK4 whatever the plan's integrator: only the finalists are
    # integrated adaptively, so the search costs about what the RK4 plan's does (an adaptive
    # ranking would cost many times more).
    assert p.search.evaluations < 1.2 * paper_plan.search.evaluations


def test_connect_applies_sign_condition_and_pause():
    # candidate 0: same signs; 1: opposite signs; 2: zero rate after Swing A
    c = connect(
        theta_pA=np.array([0.0, 0.0, 0.0]), rate_pA=np.array([1.0, 1.0, 0.0]),
        theta_pB=np.array([-0.5, 1.0, 1.0]), rate_pB=np.array([2.0, -1.0, 1.0]),
        kappa_a_max=np.array([1.0, 1.0, 1.0]), kappa_b_max=np.array([1.0, 1.0, 1.0]),
    )
    assert c.ok.tolist() == [True, False, False]
    # κ_A/κ_B = 2 (Eq. 11); κ_A limited to 1, so κ_B = 0.5
    assert c.kappa_a[0] == pytest.approx(1.0) and c.kappa_b[0] == pytest.approx(0.5)
    # ω = 1 rad/s; θ_pB is behind θ_pA, so the joint turns 2π − 0.5 rad first
    assert c.free[0] == pytest.approx(2 * np.pi - 0.5)
    assert c.turns[0] == 1
    assert np.isinf(c.total[1]) and np.isinf(c.total[2])


def test_planar_3r_plan_lands_on_goal():
    """Two active joints: Sobol search and batched refinement; independent simulation lands."""
    arm = nonholo.load("planar_3r")  # joint3 passive, declared by effort="0" in the URDF
    assert arm.passive_name == "joint3"
    p = nonholo.plan(arm, [0.0, 0.0, 0.0], [0.6, -0.4, 1.2])
    assert p.durations.total <= p.search.best_grid_total
    assert p.check is not None
    assert p.check.final_error < 1e-4 and p.check.final_rate < 1e-3, p.check
    smp = p.sample_rate(5000.0)
    # passive torque zero up to the integrator's error: 1e-5 of the active torques' peak
    assert p.check.residual_max < 1e-5 * np.abs(smp.tau).max(), p.check
    assert np.abs(smp.ddq[:, arm.a]).max() <= 4 * np.pi * (1 + 1e-9)


NEAR_GOALS = [(0.3, -2.8), (1.07, 0.93), (1.84, -1.87), (2.61, 2.8), (3.0, 0.0)]


@pytest.mark.parametrize("goal", NEAR_GOALS)
@pytest.mark.parametrize("off", [0.05, -0.05])
def test_a_search_from_rest_near_a_seed_finds_the_windows_optimum(planar_2r, goal, off):
    """From a start near the plan's (the passive joint ``off`` rad away), the search about
    the plan's posture (``near=``): its report says so, it is exact, and where the whole
    search's optimum lies in the window it is as short (0.1 %), for a fraction of the
    integrations."""
    from nonholo.planner import replan
    from nonholo.search import NEAR_SPAN

    plan = nonholo.plan(planar_2r, [0, 0], goal, scene=None)
    start = np.array([0.0, off])
    local = replan(plan, start, near=plan, sensitivity=False)
    whole = replan(plan, start, sensitivity=False)
    assert "near a seed" in local.search.method and "near a seed" not in whole.search.method
    assert nonholo.check.passes(local.check) and local.start_rate == 0.0
    assert abs(local.intermediate[0] - plan.intermediate[0]) <= NEAR_SPAN + 1e-12
    if abs(whole.intermediate[0] - plan.intermediate[0]) <= NEAR_SPAN - 0.01:
        assert local.durations.total <= 1.001 * whole.durations.total
    assert local.search.evaluations < 0.5 * whole.search.evaluations


def test_reprofile_ranks_the_family_again_near_a_seed_and_is_refused_elsewhere(planar_2r):
    """Nominal, near a seed with optimised profiles: the family's profiles ranked again in
    the window are never worse than the seed's kept (its own compete), the plan is exact;
    reprofile without a seed, from a turning start or with several active joints is
    refused by name."""
    from nonholo.planner import replan

    plan = nonholo.plan(planar_2r, [0, 0], (1.46, 0.93), optimize_profiles=True, scene=None)
    start = [0.0, 0.05]
    kept = replan(plan, start, near=plan, sensitivity=False)
    again = replan(plan, start, near=plan, sensitivity=False, reprofile=True)
    assert "near a seed" in again.search.method and "family's profiles" in again.search.method
    assert again.search.near and kept.search.near
    assert again.durations.total <= kept.durations.total + 1e-9
    assert nonholo.check.passes(again.check)
    with pytest.raises(nonholo.InputError, match="reprofile"):
        replan(plan, start, reprofile=True)
    with pytest.raises(nonholo.InputError, match="reprofile"):
        replan(plan, start, near=plan, start_rate=0.5, reprofile=True)
    arm3 = nonholo.load("planar_3r")
    p3 = nonholo.plan(arm3, [0, 0, 0], [0.6, -0.4, 1.2], scene=None)
    with pytest.raises(nonholo.InputError, match="reprofile"):
        replan(p3, p3.start, near=p3, reprofile=True)


def test_the_family_is_the_first_optimised_profile_of_either_swing(planar_2r):
    """A plan whose Swing A keeps the cycloid and whose Swing B does not still has its
    family: the robust whole re-plan ranks its profiles (it would rank the cycloid's alone
    if the family were read from Swing A)."""
    import dataclasses

    from nonholo.planner import replan
    from nonholo.profiles import CYCLOID, Cycloid

    plan = nonholo.plan(planar_2r, [0, 0], (1.46, 0.93), optimize_profiles=True, scene=None)
    assert not isinstance(plan.swing_b.profile, Cycloid)
    mixed = dataclasses.replace(plan, swing_a=dataclasses.replace(plan.swing_a,
                                                                  profile=CYCLOID))
    again = replan(mixed, [0.0, 0.05], uncertainty=nonholo.Uncertainty(), sensitivity=False)
    assert "profile pairings" in again.search.method
    cyc = dataclasses.replace(mixed, swing_b=dataclasses.replace(plan.swing_b,
                                                                 profile=CYCLOID))
    alone = replan(cyc, [0.0, 0.05], uncertainty=nonholo.Uncertainty(), sensitivity=False)
    assert "profile pairings" not in alone.search.method


def test_a_search_from_rest_near_a_seed_lands_in_an_independent_replay(planar_2r):
    from nonholo.planner import replan
    from nonholo.replay import simulate_open_loop

    plan = nonholo.plan(planar_2r, [0, 0], (1.07, 0.93), scene=None)
    local = replan(plan, [0.02, -0.04], near=plan)
    sim = simulate_open_loop(local, rtol=1e-12, atol=1e-12, torque_rate=16000.0)
    assert np.abs(sim.q[-1] - local.goal_unwrapped).max() < 1e-4


def test_a_seed_from_rest_beyond_the_joint_limits_falls_back_on_the_whole_search(
        planar_2r, monkeypatch):
    from nonholo.planner import replan

    plan = nonholo.plan(planar_2r, [0, 0], (1.07, 0.93), scene=None)
    monkeypatch.setattr(planar_2r, "lower", np.full(2, -3.0))
    monkeypatch.setattr(planar_2r, "upper", np.full(2, 3.0))
    far = dataclasses.replace(plan, intermediate=np.array([100.0]))
    p = replan(plan, [0.0, 0.05], near=far)
    assert "near a seed" not in p.search.method and nonholo.check.passes(p.check)
    assert not p.search.near and not plan.search.near  # the whole search's, as the report says


def test_a_seed_from_rest_needs_the_fast_search_and_an_exact_plan(planar_2r):
    """The grid search near a seed, or a seed that is not an exact plan (a polished one's
    posture is no search's optimum): refused by name, not silently searched otherwise."""
    import copy

    from nonholo.planner import replan
    from nonholo.search import SearchOptions

    plan = nonholo.plan(planar_2r, [0, 0], (1.07, 0.93), scene=None)
    with pytest.raises(nonholo.InputError, match="fast search"):
        replan(plan, [0.0, 0.05], near=plan, search_options=SearchOptions(mode="grid"))

    class Polished(type(plan)):  # a polished plan's kind, without CasADi
        kind = "polished"

    seed = copy.copy(plan)
    object.__setattr__(seed, "__class__", Polished)  # a frozen dataclass
    with pytest.raises(nonholo.InputError, match="exact plan"):
        replan(plan, [0.0, 0.05], near=seed)


@pytest.mark.parametrize("off", [0.05, -0.05])
def test_a_search_from_rest_near_a_seed_with_several_active_joints(off):
    """planar_3r from a start ``off`` rad off on the passive joint, seeded with the plan from
    the plan's start: a pattern search within NEAR_SPAN of the seed on every joint, exact, as
    short as the whole Sobol search (2 %), for a fraction of its integrations; a seed beyond
    the joints' limits falls back on the whole search."""
    from nonholo.planner import replan
    from nonholo.search import NEAR_SPAN

    arm3 = nonholo.load("planar_3r")
    plan = nonholo.plan(arm3, [0, 0, 0], [0.6, -0.4, 1.2], scene=None)
    start = np.array([0.0, 0.0, 0.0])
    start[arm3.p] = off
    local = replan(plan, start, near=plan, sensitivity=False)
    whole = replan(plan, start, sensitivity=False)
    assert "near a seed" in local.search.method and "near a seed" not in whole.search.method
    assert nonholo.check.passes(local.check) and local.start_rate == 0.0
    assert np.abs(local.intermediate - plan.intermediate).max() <= NEAR_SPAN + 1e-12
    assert local.durations.total <= 1.02 * whole.durations.total
    assert local.search.evaluations < 0.5 * whole.search.evaluations



def test_a_seed_from_rest_with_several_active_joints_beyond_the_limits_or_of_another_arm(
        planar_2r, monkeypatch):
    """A seed beyond the joints' limits: the whole search; a seed of another arm: refused by
    name."""
    from nonholo.planner import replan
    from nonholo.search import near_box

    arm3 = nonholo.load("planar_3r")
    plan = nonholo.plan(arm3, [0, 0, 0], [0.6, -0.4, 1.2], scene=None)
    monkeypatch.setattr(arm3, "lower", np.full(3, -3.0))
    monkeypatch.setattr(arm3, "upper", np.full(3, 3.0))
    far = dataclasses.replace(plan, intermediate=np.array([3.5, 0.0]))
    problem = nonholo.planner._request(plan, plan.start, None, None,
                                       nonholo.SearchOptions(), None)
    with pytest.raises(nonholo.NoPlanError, match="beyond the joints' limits"):
        near_box(problem, far.intermediate)
    again = replan(plan, [0.0, 0.0, 0.05], near=far, sensitivity=False)
    assert "near a seed" not in again.search.method and nonholo.check.passes(again.check)
    other = nonholo.plan(planar_2r, [0, 0], (1.07, 0.93), scene=None)
    with pytest.raises(nonholo.InputError, match="same arm"):
        replan(plan, [0.0, 0.0, 0.05], near=other)
