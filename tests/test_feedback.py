"""Sec. 4: the desired path in x_a, the tracking law with switching, κ_B re-scaling, and the
closed-loop simulator on a perturbed robot (issue 4)."""

from __future__ import annotations

import numpy as np
import pytest

import nonholo
from nonholo.cli import main
from nonholo.constants import PAPER_GOAL
from nonholo.feedback import LAW_BLEND, LAW_EQ28, LAW_HOLD, LAW_TIME, LAW_TRACK, DesiredPath
from nonholo.simulate import perturbed, simulate


def test_desired_path_derivatives_follow_the_corrected_formula(paper_plan):
    """dθ_pd/dx_a and d²θ_pd/dx_a² (errata) against finite differences of θ_pd(x_a)."""
    path = DesiredPath(paper_plan.swing_b, paper_plan.path_b)
    L = path.length
    h = 1e-5
    for x in np.linspace(0.15, 0.85, 8) * L:
        th, d1, d2, s = path.at(x)
        thp, _, _, _ = path.at(x + h)
        thm, _, _, _ = path.at(x - h)
        assert d1 == pytest.approx((thp - thm) / (2 * h), rel=1e-5, abs=1e-7)
        assert d2 == pytest.approx((thp - 2 * th + thm) / h**2, rel=2e-3, abs=1e-3)
        assert path.swing.x(s) == pytest.approx(x, abs=1e-12)


def test_mass_error_changes_lambda_as_eq29_says(planar_2r):
    """On the 2-axis arm only λ = l + I/(m l) matters (Eq. 29): 10 % more mass, same I."""
    true = perturbed(planar_2r, mass_error=0.1)
    lam = 0.15 + 0.0075 / (1.1 * 0.15)
    rng = np.random.default_rng(0)
    th, dth, dda = rng.normal(size=(5, 2)), rng.normal(size=(5, 2)), rng.normal(size=(5, 1))
    got = true.passive_acceleration(th, dth, dda)
    want = -((0.3 * np.cos(th[:, 1]) + lam) * dda[:, 0]
             + 0.3 * np.sin(th[:, 1]) * dth[:, 0] ** 2) / lam
    np.testing.assert_allclose(got, want, rtol=1e-12)
    # scaling mass and inertia together leaves the passive dynamics unchanged
    both = perturbed(planar_2r, mass_error=0.1, inertia_error=0.1)
    np.testing.assert_allclose(both.passive_acceleration(th, dth, dda),
                               planar_2r.passive_acceleration(th, dth, dda), rtol=1e-12)


@pytest.fixture(scope="module")
def fig7(paper_plan):
    """Swing B of the Fig. 5 plan with a 0.1 rad passive error at its start (Fig. 7)."""
    kw = dict(start_phase="b", passive_error=0.1)
    return simulate(paper_plan, "feedforward", **kw), simulate(paper_plan, "feedback", **kw)


def test_fig7_feedforward_does_not_stop_at_the_goal(fig7):
    ff, _ = fig7
    assert abs(ff.final_passive_error) > 0.05 or ff.rest_time is None
    assert ff.rest_time is None  # still rotating


def test_fig7_feedback_stops_at_the_goal(fig7):
    _, fb = fig7
    np.testing.assert_allclose(fb.samples.q[-1], PAPER_GOAL, atol=0.01)
    assert fb.final_error < 0.01
    assert abs(fb.samples.dq[-1, 1]) < 1e-3 and fb.rest_time is not None
    # |e_p| decays under Eq. 21 from its initial 0.1 rad
    e = np.abs(fb.e_p)
    assert e[0] == pytest.approx(0.1, abs=1e-3)
    tracking = np.flatnonzero(fb.law == LAW_TRACK)
    assert tracking.size > 100
    assert e[tracking[-1]] < 0.05 * e[0]
    assert np.all(np.diff(e[tracking]) < 1e-6)  # monotone decay while tracking


def test_fig7_laws_switch_in_the_order_of_sec_4_3(fig7):
    _, fb = fig7
    order = [fb.law[0]]
    for code in fb.law[1:]:
        if code != order[-1]:
            order.append(int(code))
    assert order == [LAW_TIME, LAW_BLEND, LAW_TRACK, LAW_EQ28, LAW_HOLD]


@pytest.fixture(scope="module")
def fig5_errors(paper_plan):
    kw = dict(mass_error=0.05, passive_error=0.05)
    return simulate(paper_plan, "feedforward", **kw), simulate(paper_plan, "feedback", **kw)


def test_fig5_with_model_and_start_errors(fig5_errors, paper_plan):
    ff, fb = fig5_errors
    assert fb.final_error < 0.02
    assert ff.final_error > 0.02
    # the passive rate after Swing A is off, and κ_B was re-scaled from the measured rate
    assert fb.kappa_b != pytest.approx(paper_plan.kappa_b, rel=1e-3)


def test_open_loop_errors_grow_as_the_issue_says(paper_plan):
    """Without feedback, a start error or a mass error leaves the arm off and still rotating."""
    for kw in (dict(passive_error=0.05), dict(mass_error=0.05)):
        ff = simulate(paper_plan, "feedforward", **kw)
        assert ff.final_error > 0.05 and ff.rest_time is None, kw


def test_planar_3r_feedback_under_the_same_errors():
    arm = nonholo.load("planar_3r")
    p = nonholo.plan(arm, [0, 0, 0], [0.6, -0.4, 1.2], verify=False)
    fb = simulate(p, "feedback", mass_error=0.05, passive_error=0.05)
    assert fb.final_error < 0.02
    ff = simulate(p, "feedforward", mass_error=0.05, passive_error=0.05)
    assert ff.final_error > 0.1


def test_perfect_model_feedback_and_feedforward_give_the_same_trajectory(paper_plan):
    """With no error both laws follow the plan. Sampled at 1 kHz (zero-order hold) they agree
    to 6.6e-5 rad, the hold's own error (feed-forward alone ends 4.5e-5 rad off the plan), and
    both converge to the plan as h²: at 2 kHz the angles' gaps are a quarter (4.03×), the
    rates' a third."""
    gaps = []
    for period in (1e-3, 5e-4):
        fb = simulate(paper_plan, "feedback", period=period, settle=0.05)
        ff = simulate(paper_plan, "feedforward", period=period, settle=0.05)
        assert fb.final_error < 1e-5 and ff.final_error < 1e-4
        m = min(len(fb.samples.t), len(ff.samples.t))
        ref = paper_plan.sample(fb.samples.t)
        gaps.append(np.array([np.abs(fb.samples.q[:m] - ff.samples.q[:m]).max(),
                              np.abs(fb.samples.dq[:m] - ff.samples.dq[:m]).max(),
                              np.abs(fb.samples.q - ref.q).max()]))
    assert gaps[0][0] < 1e-4 and gaps[0][1] < 1e-4 and gaps[0][2] < 5e-5
    ratio = gaps[0] / gaps[1]
    assert 3.5 < ratio[0] < 4.6 and 3.5 < ratio[2] < 4.6 and ratio[1] > 2.5, ratio


def test_noise_is_seeded(paper_plan):
    kw = dict(start_phase="b", torque_noise=0.01, encoder_resolution=1e-4)
    a = simulate(paper_plan, "feedback", seed=1, **kw)
    b = simulate(paper_plan, "feedback", seed=1, **kw)
    c = simulate(paper_plan, "feedback", seed=2, **kw)
    np.testing.assert_array_equal(a.samples.q, b.samples.q)
    assert np.abs(a.samples.q[-1] - c.samples.q[-1]).max() > 0
    assert a.final_error < 0.02  # still lands with noisy torque and a 1e-4 rad encoder


def test_simulate_cli_writes_errors_and_laws(tmp_path, capsys):
    out = tmp_path / "sim.npz"
    code = main(["simulate", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
                 "1.571", "--controller", "feedback", "--from", "b", "--passive-error", "0.1",
                 "--out", str(out), "--json"])
    assert code == 0
    import json
    summary = json.loads(capsys.readouterr().out)
    assert summary["final_error"] < 0.01 and summary["rest_time"] is not None
    with np.load(out) as z:
        assert set(z.files) >= {"t", "q", "dq", "ddq", "tau", "e_p", "de_p", "law"}
        assert z["q"].shape == (len(z["t"]), 2)
        assert z["e_p"][0] == pytest.approx(0.1, abs=1e-3)


@pytest.mark.parametrize("argv, needle", [
    (["--mass-error", "-1"], "--mass-error"),
    (["--period", "0"], "--period"),
    (["--torque-noise", "-0.1"], "--torque-noise"),
])
def test_simulate_cli_refuses_bad_errors(argv, needle, capsys):
    code = main(["simulate", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.5",
                 "1.5", *argv])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_min_free_margin_avoids_a_full_turn_wait(planar_2r, paper_plan):
    """The refined plan's free rotation is ~0: a passive joint arriving early passes θ_pB
    before Swing A ends and the controller waits a full turn. A 0.05 s margin avoids it."""
    late = simulate(paper_plan, "feedback", passive_error=0.05)
    assert late.samples.t[-1] > paper_plan.durations.total + 3.0  # waited about a turn
    p = nonholo.plan(planar_2r, [0, 0], PAPER_GOAL,
                     search_options=nonholo.SearchOptions(min_free=0.05))
    assert p.durations.free >= 0.05 - 1e-9 and p.check.final_error < 1e-4
    on_time = simulate(p, "feedback", passive_error=0.05)
    assert on_time.samples.t[-1] < p.durations.total + 1.0
    assert on_time.final_error < 0.01
    with pytest.raises(nonholo.InputError, match="min_free"):
        nonholo.SearchOptions(min_free=-1.0)


def test_a_diverging_simulation_stops_and_says_so(planar_2r):
    """A controller gone unstable (servo gains far beyond the 1 ms period) drives the true
    state past the finite numbers: the simulation stops at the last finite sample, reports it
    diverged with an infinite error, and never hands the controller a NaN; a start that is not
    finite is refused."""
    from nonholo.feedback import Gains

    plan = nonholo.plan(planar_2r, [0, 0], (1.0, 1.0), scene=None)
    with np.errstate(all="ignore"):
        sim = simulate(plan, "feedforward", gains=Gains(servo_kp=1e9, servo_kv=1e6))
    assert sim.diverged and sim.final_error == np.inf and sim.finished_at is None
    assert np.isfinite(sim.samples.q).all() and sim.samples.t[-1] < 0.1
    calm = simulate(plan, "feedforward", max_time=0.2)
    assert not calm.diverged and np.isfinite(calm.final_error)
    with pytest.raises(nonholo.InputError, match="start is not finite"):
        simulate(plan, passive_error=float("nan"))


def test_a_truth_given_is_the_one_simulated(paper_plan, planar_2r):
    """simulate(truth=perturbed(...)) runs the same true robot as the errors given to simulate
    (sample for sample), and a truth that is not the plan's arm, or given with errors, is
    refused."""
    a = simulate(paper_plan, "feedforward", start_phase="b", mass_error=[0.1, -0.05],
                 settle=0.05)
    b = simulate(paper_plan, "feedforward", start_phase="b", settle=0.05,
                 truth=perturbed(planar_2r, mass_error=[0.1, -0.05]))
    np.testing.assert_array_equal(a.samples.q, b.samples.q)
    c = simulate(paper_plan, "feedforward", start_phase="b", settle=0.05)
    assert np.abs(a.samples.q[-1] - c.samples.q[-1]).max() > 1e-3  # the error does act
    with pytest.raises(nonholo.InputError, match="not both"):
        simulate(paper_plan, truth=perturbed(planar_2r, mass_error=0.1), mass_error=0.1)
    with pytest.raises(nonholo.InputError, match="the plan's arm"):
        simulate(paper_plan, truth=nonholo.load("planar_3r"))
    with pytest.raises(nonholo.InputError, match="must be numbers"):
        simulate(paper_plan, mass_error="ten percent")
    with pytest.raises(nonholo.InputError, match="must be a nonholo.UnderactuatedRobot"):
        simulate(paper_plan, truth=planar_2r.model)
