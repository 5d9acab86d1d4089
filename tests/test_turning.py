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
