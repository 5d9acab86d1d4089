"""Planning from a turning passive joint (the free rotation's state as a start): Swing A's
integration from dθ_p/ds = ω/κ_A, the search over (θ_am, κ_A), the plan's own check, and an
independent replay of its torques from the turning state."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import nonholo
from nonholo.cli import main
from nonholo.integrate import RK4, Adaptive, integrate_swing
from nonholo.profiles import CYCLOID
from nonholo.replay import simulate_open_loop
from nonholo.swing import Swing


def test_rk4_from_a_turning_start_matches_dop853(planar_2r):
    """RK4 with rate0 against DOP853 with the same initial rate, and not equal to rest."""
    sw = Swing(np.array([[0.0], [0.3]]), np.array([[1.2], [-0.8]]), CYCLOID)
    th0, rate0 = np.array([0.2, -1.0]), np.array([0.7, -0.4])
    a = integrate_swing(planar_2r, sw, th0, integrator=RK4(256), rate0=rate0)
    b = integrate_swing(planar_2r, sw, th0, integrator=Adaptive(), rate0=rate0)
    rest = integrate_swing(planar_2r, sw, th0, integrator=RK4(256))
    np.testing.assert_allclose(a.dtheta[:, 0], rate0)
    np.testing.assert_allclose(a.theta[:, -1], b.theta[:, -1], atol=1e-8)
    np.testing.assert_allclose(a.dtheta[:, -1], b.dtheta[:, -1], atol=1e-7)
    assert np.abs(a.theta[:, -1] - rest.theta[:, -1]).min() > 0.1


@pytest.mark.parametrize("start, goal, rate", [
    ([0.2, 0.3], [0.524, 1.571], 0.5),
    ([1.0, -1.0], [2.5, 3.0], -0.8),
    ([-0.5, 2.0], [0.3, -2.5], 1.5),
])
def test_plan_from_a_turning_start_lands_in_an_independent_replay(planar_2r, start, goal, rate):
    p = nonholo.plan(planar_2r, start, goal, start_rate=rate)
    assert p.start_rate == rate
    s0 = p.sample(0.0)
    np.testing.assert_allclose(s0.dq[0], [0.0, rate], atol=1e-12)
    np.testing.assert_allclose(s0.q[0], start, atol=1e-12)
    # κ_A is one of the search's: the Swing A table holds for it alone
    assert p.path_a.dtheta[0, 0] == pytest.approx(rate / p.kappa_a, rel=1e-12)
    assert p.check is not None and p.check.defect <= 1e-6
    assert p.passive_residual() < 1e-3
    end = p.sample(p.durations.total)
    assert np.abs(end.dq[0]).max() < 1e-9
    # DOP853 on forward dynamics from the turning state with the plan's torques
    sim = simulate_open_loop(p, rtol=1e-12, atol=1e-12, torque_rate=16000.0)
    assert np.abs(sim.q[-1] - p.goal_unwrapped).max() < 1e-4
    assert np.abs(sim.dq[-1]).max() < 1e-4
    # the search's edge: limits hold on the sampled motion
    smp = p.sample_rate(2000.0)
    acc = np.abs(smp.ddq[:, planar_2r.a]).max()
    assert acc <= 4 * np.pi * (1 + 1e-6)


def test_the_plan_depends_on_the_rate_it_starts_with(planar_2r):
    """The same start posture at rest and turning: other plans (a search that ignored the rate
    would give the same)."""
    rest = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571])
    turning = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5)
    assert abs(rest.durations.total - turning.durations.total) > 1e-3
    # replaying the turning plan's torques from rest misses the goal
    sim = simulate_open_loop(
        dataclasses.replace(turning, start_rate=0.0), rate=500.0)
    assert np.abs(sim.q[-1] - turning.goal_unwrapped).max() > 1e-2


def test_plan_from_a_turning_start_on_planar_3r():
    arm = nonholo.load("planar_3r")
    start = np.zeros(3)
    start[arm.a] = [0.3, -0.2]
    goal = np.array([1.0, 0.5, -0.6])
    p = nonholo.plan(arm, start, goal, start_rate=0.6)
    assert p.check is not None and p.check.defect <= 1e-6
    sim = simulate_open_loop(p, rtol=1e-12, atol=1e-12, torque_rate=16000.0)
    assert np.abs(sim.q[-1] - p.goal_unwrapped).max() < 1e-4


@pytest.mark.parametrize("kwargs, needle", [
    (dict(start_rate=float("nan")), "start_rate"),
    (dict(start_rate=True), "start_rate"),
    (dict(start_rate=0.5, optimize_profiles=True), "optimize_profiles"),
    (dict(start_rate=50.0, velocity_limits=[3.0, 3.0]), "velocity limit"),
])
def test_bad_turning_requests_are_refused(planar_2r, kwargs, needle):
    with pytest.raises(nonholo.InputError, match=needle):
        nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], **kwargs)


def test_start_at_the_goal_but_turning_is_a_plan(planar_2r):
    """At the goal posture with the passive joint turning: not 'nothing to plan'."""
    p = nonholo.plan(planar_2r, [0.524, 1.571], [0.524, 1.571], start_rate=0.3)
    assert p.durations.total > 0 and p.check.defect <= 1e-6


def test_cli_plans_from_a_start_rate(capsys):
    code = main(["plan", "--robot", "planar_2r", "--start", "0.2", "0.3", "--goal", "0.524",
                 "1.571", "--start-rate", "0.5", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["start_rate"] == 0.5 and out["check"]["defect"] <= 1e-6


def _turning_pair(arm, start, goal, rate, off):
    """A plan from a turning start and the same request from a nearby state (the passive
    joint ``off`` rad further, turning 4 % faster): what a closed loop re-plans from."""
    ahead = nonholo.plan(arm, start, goal, start_rate=rate, scene=None)
    near = np.array(start, dtype=float)
    near[arm.p] += off
    return ahead, near, 1.04 * rate


@pytest.mark.parametrize("robot, start, goal, rate", [
    ("planar_2r", [0.2, 0.3], [0.524, 1.571], 0.5),
    ("planar_2r", [1.0, -1.0], [2.5, 3.0], -0.8),
    ("planar_3r", [0.2, 0.3, -0.4], [1.0, -0.5, 1.2], 0.5),
])
def test_a_search_near_a_seed_finds_the_nearby_optimum_for_less(robot, start, goal, rate):
    """Re-planning near the plan from a nearby state: a local search (its report says so),
    exact like every plan, landing in an independent replay, as short as the whole search's
    plan (within 1 %) for a fraction of its integrations."""
    from nonholo.planner import replan

    arm = nonholo.load(robot)
    ahead, start2, rate2 = _turning_pair(arm, start, goal, rate, 0.03)
    local = replan(ahead, start2, start_rate=rate2, near=ahead)
    whole = replan(ahead, start2, start_rate=rate2)
    assert "near a seed" in local.search.method and "near a seed" not in whole.search.method
    assert local.check.defect <= 1e-6 and local.start_rate == rate2
    assert local.durations.total <= 1.01 * whole.durations.total
    assert local.search.evaluations < 0.5 * whole.search.evaluations
    sim = simulate_open_loop(local, rtol=1e-12, atol=1e-12, torque_rate=16000.0)
    assert np.abs(sim.q[-1] - local.goal_unwrapped).max() < 1e-4


def test_a_seed_with_nothing_near_it_falls_back_on_the_whole_search(planar_2r, monkeypatch):
    """When the window about the seed holds nothing that joins, the whole search runs and
    its plan is returned, not a refusal; a seed far off in κ_A is still searched within the
    whole search's range of factors (a plan, exact)."""
    import nonholo.planner as planner
    from nonholo.planner import replan

    ahead, start2, rate2 = _turning_pair(planar_2r, [0.2, 0.3], [0.524, 1.571], 0.5, 0.03)
    far = replan(ahead, start2, start_rate=rate2,
                 near=dataclasses.replace(ahead, kappa_a=1e-6 * ahead.kappa_a))
    assert far.check.defect <= 1e-6 and np.isfinite(far.durations.total)
    whole = replan(ahead, start2, start_rate=rate2)
    search = planner.search_turning

    def nothing_near(problem, options, near=None):
        if near is not None:
            raise nonholo.NoPlanError("nothing joins here")
        return search(problem, options)

    monkeypatch.setattr(planner, "search_turning", nothing_near)
    p = replan(ahead, start2, start_rate=rate2, near=ahead)
    assert "near a seed" not in p.search.method and p.check.defect <= 1e-6
    assert p.durations.total == pytest.approx(whole.durations.total, rel=1e-12)


def test_a_seed_must_be_a_plan(planar_2r):
    """A seed is a Plan (its posture and Swing A factor), e.g. the plan from rest: a tuple
    is refused by name, not read as something else."""
    from nonholo.planner import replan

    rest = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], scene=None)
    with pytest.raises(nonholo.InputError, match="near must be a nonholo.Plan"):
        replan(rest, [0.2, 0.35], start_rate=0.5, near=(0.3, 1.0))
    p = replan(rest, [0.2, 0.35], start_rate=0.5, near=rest)
    assert p.start_rate == 0.5 and p.check.defect <= 1e-6
    # From rest a seed's posture is searched about too (one active joint): not ignored.
    again = replan(rest, [0.2, 0.35], near=p)
    assert again.start_rate == 0.0 and "near a seed" in again.search.method


def test_a_seed_outside_the_joint_limits_falls_back_on_the_whole_search(planar_2r, monkeypatch):
    """A window about a seed beyond the active joint's limits holds no posture: the search
    near it refuses (NoPlanError, not a crash), and the whole search gives the plan."""
    from nonholo.planner import replan

    ahead = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5, scene=None)
    monkeypatch.setattr(planar_2r, "lower", np.full(2, -3.0))
    monkeypatch.setattr(planar_2r, "upper", np.full(2, 3.0))
    far = dataclasses.replace(ahead, intermediate=np.array([100.0]))
    p = replan(ahead, [0.2, 0.32], start_rate=0.52, near=far)
    assert "near a seed" not in p.search.method and p.check.defect <= 1e-6
    assert np.all(np.abs(p.intermediate) <= 3.0)


def test_finalists_in_rounds_give_the_plan_of_all_at_once(planar_2r, monkeypatch):
    """The finalists ranked far behind are integrated only when needed: the plan is the one
    integrating every finalist gives, with fewer integrations."""
    import nonholo.turning as turning

    starts = [([0.2, 0.3], [0.524, 1.571], 0.5), ([1.0, -1.0], [2.5, 3.0], -0.8),
              ([-0.5, 2.0], [0.3, -2.5], 1.5)]
    rounds = [nonholo.plan(planar_2r, s, g, start_rate=w, scene=None) for s, g, w in starts]
    monkeypatch.setattr(turning, "FIRST_ROUND", 10 ** 6)
    once = [nonholo.plan(planar_2r, s, g, start_rate=w, scene=None) for s, g, w in starts]
    for a, b in zip(rounds, once):
        assert a.durations.total == pytest.approx(b.durations.total, rel=1e-12)
        np.testing.assert_allclose(a.intermediate, b.intermediate, atol=1e-12)
        assert a.search.evaluations <= b.search.evaluations
    assert sum(a.search.evaluations for a in rounds) < sum(b.search.evaluations for b in once)


def test_lazy_finalists_are_integrated_when_iterated_to():
    from nonholo.turning import _Finalists

    calls = []
    fin = _Finalists([1, 2], lambda: calls.append(1) or [3, 4])
    assert list(fin)[:1] == [1] and calls == [1]  # iterating to the end runs the rest once
    assert list(fin) == [1, 2, 3, 4] and calls == [1]
    it = iter(_Finalists([1], lambda: calls.append(2) or [5]))
    assert next(it) == 1 and calls == [1]  # not before it is needed


def test_repeated_postures_share_one_swing_b(planar_2r):
    """ends_turning integrates Swing B once per distinct posture: the same ends as when
    every pair's posture is given apart."""
    from nonholo.constants import PAPER_MAX_ACC
    from nonholo.constraints import make_constraints
    from nonholo.problem import Problem

    cons = make_constraints(planar_2r, PAPER_MAX_ACC)
    prob = Problem(planar_2r, np.array([0.2, 0.3]), np.array([0.524, 1.571]), cons, RK4(64))
    prob.start_rate = 0.5
    mids = np.array([[0.9], [0.9], [1.3], [0.9]])
    kap = np.array([0.4, 0.5, 0.6, 0.7])
    together = prob.ends_turning(mids, kap[:, None], table=True)
    apart = [prob.ends_turning(mids[i:i + 1], kap[i:i + 1, None], table=True) for i in range(4)]
    for i, e in enumerate(apart):
        assert together.theta_pB[i] == pytest.approx(e.theta_pB[0], rel=1e-13)
        assert together.theta_pA[i] == pytest.approx(e.theta_pA[0], rel=1e-13)
        assert together.kappa_a_max[i] == pytest.approx(e.kappa_a_max[0], rel=1e-12)


def test_two_defect_failures_move_on_to_the_finer_integrator(planar_2r, monkeypatch):
    """When the first finalists fail their check by their defects, the search goes on with
    4× the RK4 steps after two of them, not after every finalist; the plan it returns is
    the finer one's, checked."""
    import nonholo.planner as planner

    real = planner.check_plan
    seen = []

    def coarse_fails(plan, rate, sensitivity=True):
        c = real(plan, rate, sensitivity)
        seen.append(plan.integrator.steps)
        if plan.integrator.steps == base:
            return dataclasses.replace(c, defect=1.0)  # as if the integration were too coarse
        return c

    base = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5).integrator.steps
    monkeypatch.setattr(planner, "check_plan", coarse_fails)
    p = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5)
    assert seen[:2] == [base, base] and seen[2] == 4 * base
    assert p.integrator.steps == 4 * base and p.check.defect <= 1e-6


def test_a_turning_plan_scaled_with_its_start_rate_stays_exact(planar_2r):
    """Plan.scaled: the same path in s, every time divided by the factor, every rate times
    it, the start rate too (Swing A starts from dθ_p/ds = ω/κ_A); replayed from the slower
    turning state by DOP853 on its own torques, it lands."""
    p = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5)
    q = p.scaled(0.8)
    assert q.start_rate == pytest.approx(0.4) and q.kappa_a == pytest.approx(0.8 * p.kappa_a)
    assert q.durations.total == pytest.approx(p.durations.total / 0.8)
    np.testing.assert_equal(dataclasses.asdict(q.check), dataclasses.asdict(p.check.scaled(0.8)))
    t = np.linspace(0.0, p.durations.total, 41)
    a, b = p.sample(t), q.sample(t / 0.8)
    np.testing.assert_allclose(b.q, a.q, atol=1e-12)
    np.testing.assert_allclose(b.dq, 0.8 * a.dq, atol=1e-12)
    np.testing.assert_allclose(b.tau, 0.64 * a.tau, atol=1e-9)  # gravity off: τ ∝ κ²
    sim = simulate_open_loop(q, rtol=1e-12, atol=1e-12, torque_rate=16000.0)
    np.testing.assert_allclose(sim.dq[0], [0.0, 0.4], atol=1e-12)
    assert np.abs(sim.q[-1] - q.goal_unwrapped).max() < 1e-4
    assert np.abs(sim.dq[-1]).max() < 1e-4
    assert nonholo.verify(q, sensitivity=False).defect <= 1e-6
    for bad in (0.0, -1.0, float("nan"), True, "2"):
        with pytest.raises(nonholo.InputError, match="time-scaling factor"):
            p.scaled(bad)


@pytest.mark.parametrize("factor", [0.6, 1.3])
def test_a_scaled_plans_check_is_its_own_simulation_in_scaled_time(planar_2r, monkeypatch,
                                                                   factor):
    """Check.scaled (what Plan.scaled carries): verify run afresh on the scaled plan, its
    segments scaled alike, gives the same defects (rates x f), residual (x f^2) and end of
    the exact torques' replay (its rate x f)."""
    import nonholo.check as check

    p = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5)
    base = check.verify(p)
    monkeypatch.setattr(check, "SEGMENT", check.SEGMENT / factor)
    monkeypatch.setattr(check, "SEGMENT_FREE", check.SEGMENT_FREE / factor)
    fresh = check.verify(p.scaled(factor))
    carried = base.scaled(factor)
    assert fresh.segments == carried.segments == base.segments
    for name in ("defect", "defect_rate", "residual_max"):
        assert getattr(carried, name) == pytest.approx(getattr(fresh, name), rel=1e-6,
                                                       abs=1e-13), name
    for name in ("final_error", "final_rate"):  # through finite-difference transitions
        assert getattr(carried, name) == pytest.approx(getattr(fresh, name), rel=1e-4), name
    assert carried.defect_rate == pytest.approx(factor * base.defect_rate)
    assert carried.final_rate == pytest.approx(factor * base.final_rate)
    assert np.isnan(carried.amplification) and carried.sensitive is None
    assert np.isnan(carried.replay_error) and np.isfinite(fresh.replay_error)
    assert check.passes(carried)


def test_a_retiming_made_ahead_answers_as_retimed_does(planar_2r, monkeypatch):
    """Retiming (the bounds and the samples for the limits computed once): the same plan and
    check as Plan.scaled, and the limits' excess of each re-timed plan as sampled afresh
    (velocity, acceleration and torque: here a torque limit binds a little beyond)."""
    from nonholo.check import Retiming, limit_excess

    free = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5)
    tau = float(np.abs(free.sample_rate(2000.0).tau[:, 0]).max())
    p = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5,
                     torque_limits=[1.05 * tau])
    ready = Retiming(p)
    assert 1.0 < ready.fastest < 1.5
    for rate in (0.3, 0.45, 0.5 * (1.0 + 0.5 * (ready.fastest - 1.0))):
        got = ready.at(rate)
        f = rate / 0.5
        np.testing.assert_equal(dataclasses.asdict(got.check),
                                dataclasses.asdict(p.check.scaled(f)))
        assert got.start_rate == pytest.approx(rate)
        assert got.kappa_a == pytest.approx(f * p.kappa_a)
    for f in (0.55, 1.0, 1.1, 1.3, 1.6):  # beyond the bounds too: the excess named alike
        fresh, name = limit_excess(p.scaled(f))
        mine, mine_name = ready._limits.excess(f)
        assert mine == pytest.approx(fresh, rel=1e-3) and mine_name == name, f
    # In the faster plan's time the prepared samples are as dense as a fresh sampling's from
    # 1 / RETIME_OVERSAMPLE of the rate up; a slower re-time is sampled afresh.
    import nonholo.check as check
    from nonholo.check import RETIME_OVERSAMPLE, _LimitSamples

    real = check.limit_excess
    fresh_n = len(_LimitSamples(p.scaled(0.55)).tau)
    assert len(ready._limits.tau) >= fresh_n and 0.55 * RETIME_OVERSAMPLE >= 1.0
    calls = []
    monkeypatch.setattr(check, "limit_excess", lambda plan: calls.append(plan) or real(plan))
    ready.at(0.5 * 0.55)
    assert not calls
    ready.at(0.5 * 0.4)
    assert len(calls) == 1 and calls[0].start_rate == pytest.approx(0.2)
    assert limit_excess(p.scaled(1.6))[1].startswith("torque")
    with pytest.raises(nonholo.NoPlanError, match="bound"):
        ready.at(0.5 * ready.fastest * 1.01)
    with pytest.raises(nonholo.NoPlanError, match="at rest"):
        Retiming(nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571]))


def test_retimed_holds_the_limits_or_says_which_it_passes(planar_2r):
    """check.retimed: slower is the scaled plan; faster within the bounds too; beyond them,
    or at the opposite rate, or from rest, a NoPlanError that says why."""
    from nonholo.check import kappa_bounds, retimed

    p = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5)
    ka, kb = kappa_bounds(p)
    assert ka >= p.kappa_a and kb >= p.kappa_b
    slow = retimed(p, 0.45)
    assert slow.kappa_a == pytest.approx(0.9 * p.kappa_a) and slow.start_rate == 0.45
    head = min(ka / p.kappa_a, kb / p.kappa_b)  # the headroom the search left
    assert 1.0 < head < 1.1
    fast = retimed(p, 0.5 * (1.0 + 0.5 * (head - 1.0)))
    assert fast.durations.total < p.durations.total
    with pytest.raises(nonholo.NoPlanError, match="bound"):
        retimed(p, 0.5 * head * 1.01)
    with pytest.raises(nonholo.NoPlanError, match="no time-scaling"):
        retimed(p, -0.5)
    rest = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571])
    with pytest.raises(nonholo.NoPlanError, match="at rest"):
        retimed(rest, 0.3)


def test_where_the_sobol_set_has_no_pair_the_turning_search_tries_wider_sets(monkeypatch):
    """Several active joints: a candidate set with no pair that can be joined is not the
    answer; the whole search runs again on wider sets (as from rest) before refusing."""
    import nonholo.turning as turning

    arm = nonholo.load("planar_3r")
    start = np.zeros(3)
    start[arm.a] = [0.3, -0.2]
    goal = np.array([1.0, 0.5, -0.6])
    inner, sizes = turning._search_turning, []

    def counted(problem, options, near=None):  # noqa: ANN001, ANN202
        sizes.append(options.candidates)
        if options.candidates < 1024:  # the default set: as if nothing could be joined
            raise nonholo.NoPlanError("nothing joins")
        return inner(problem, options, near)

    monkeypatch.setattr(turning, "_search_turning", counted)
    p = nonholo.plan(arm, start, goal, start_rate=0.6)
    assert sizes[0] < 1024 and sizes[1] == 1024
    assert "1024 postures" in p.search.method and nonholo.check.passes(p.check)
    sim = simulate_open_loop(p, rtol=1e-12, atol=1e-12, torque_rate=16000.0)
    assert np.abs(sim.q[-1] - p.goal_unwrapped).max() < 1e-4
    # Nothing anywhere: refused, saying which sets were tried.
    monkeypatch.setattr(turning, "_search_turning", lambda *a, **k: (_ for _ in ()).throw(
        nonholo.NoPlanError("nothing joins")))
    with pytest.raises(nonholo.NoPlanError, match="searched again with 1024 candidates"):
        nonholo.plan(arm, start, goal, start_rate=0.6)


def test_a_window_about_a_seed_keeps_to_the_search_span(planar_2r):
    """A turning search near a seed looks only at postures the whole search would
    (θ_a0 ± span): a seed beyond the span gives the whole search's plan, within it."""
    from nonholo.planner import replan

    ahead = nonholo.plan(planar_2r, [0.2, 0.3], [0.524, 1.571], start_rate=0.5, scene=None)
    span = 0.3
    assert abs(float(ahead.intermediate[0]) - 0.2) > span  # the seed lies beyond the span
    p = replan(ahead, [0.2, 0.32], start_rate=0.52, near=ahead,
               search_options=nonholo.SearchOptions(span=span))
    assert "near a seed" not in p.search.method and p.check.defect <= 1e-6
    assert abs(float(p.intermediate[0]) - 0.2) <= span + 1e-9
    # Within the span, the window is searched.
    q = replan(ahead, [0.2, 0.32], start_rate=0.52, near=ahead)
    assert "near a seed" in q.search.method
