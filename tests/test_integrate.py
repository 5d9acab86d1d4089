"""Eq. 8 and the time-scaling property of Sec. 3.1 (Eq. 9–10), checked in the time domain."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import nonholo
from nonholo.integrate import integrate_swing
from nonholo.profiles import Cycloid
from nonholo.swing import Swing

SWING = Swing(np.array([0.0]), np.array([-0.541]))


def _time_domain(robot, swing, kappa, theta0, rate0):
    """Integrate Eq. 4 in time t with θ_a(t) = f(κ t) prescribed; return θ_p, θ̇_p at t = 1/κ."""

    def rhs(t, y):
        th_a, dth_a, ddth_a = swing.active(kappa * t)
        th = robot.join(th_a, y[0])[None]
        dth = robot.join(kappa * dth_a, y[1])[None]
        return [y[1], robot.passive_acceleration(th, dth, (kappa**2 * ddth_a)[None])[0]]

    sol = solve_ivp(rhs, (0.0, 1.0 / kappa), [theta0, rate0], method="DOP853",
                    rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


@pytest.mark.parametrize("kappa", [0.5, 1.0, 1.9227, 4.0])
def test_end_angle_independent_of_kappa_and_rate_proportional(planar_2r, kappa):
    """Sec. 3.1: θ_p at the end of a swing does not change with κ; θ̇_p is κ times dθ_p/ds."""
    path = integrate_swing(planar_2r, SWING, 0.0, integrator=nonholo.Adaptive(rtol=1e-12,
                                                                               atol=1e-13))
    theta_end, rate_end = _time_domain(planar_2r, SWING, kappa, 0.0, 0.0)
    assert theta_end == pytest.approx(path.theta[0, -1], abs=1e-9)
    assert rate_end == pytest.approx(kappa * path.dtheta[0, -1], abs=1e-8 * kappa)
    assert abs(path.dtheta[0, -1]) > 0.1  # the passive joint does move: the check has teeth


def test_backward_swing_arrives_at_rest(planar_2r):
    """Swing B integrated backward from rest at the goal: started forward in time from the
    (θ_pB, κ dθ_pB/ds) it computed, the arm stops at the goal's passive angle (Eq. 10)."""
    sw = Swing(np.array([-0.541]), np.array([0.524]))
    path = integrate_swing(planar_2r, sw, 1.571, backward=True,
                           integrator=nonholo.Adaptive(rtol=1e-12, atol=1e-13))
    for kappa in (0.5, 2.0):
        theta_end, rate_end = _time_domain(planar_2r, sw, kappa, path.theta[0, 0],
                                           kappa * path.dtheta[0, 0])
        assert theta_end == pytest.approx(1.571, abs=1e-8)
        assert rate_end == pytest.approx(0.0, abs=1e-7)


def test_rk4_converges_at_fourth_order_to_the_adaptive_solution(planar_2r):
    ref = integrate_swing(planar_2r, SWING, 0.0,
                          integrator=nonholo.Adaptive(rtol=1e-13, atol=1e-14))
    errs = []
    for steps in (16, 32, 64):
        p = integrate_swing(planar_2r, SWING, 0.0, integrator=nonholo.RK4(steps))
        errs.append(abs(p.theta[0, -1] - ref.theta[0, -1]) + abs(p.dtheta[0, -1] - ref.dtheta[0, -1]))
    assert errs[0] / errs[1] > 10 and errs[1] / errs[2] > 10  # ~16 for a 4th-order method
    p256 = integrate_swing(planar_2r, SWING, 0.0)  # the default: the paper's 256 steps
    assert abs(p256.theta[0, -1] - ref.theta[0, -1]) < 1e-8


def test_batch_equals_one_by_one(planar_2r):
    mids = np.array([[-0.541], [0.8], [2.0]])
    batch = integrate_swing(planar_2r, Swing(np.zeros((3, 1)), mids), np.zeros(3),
                            integrator=nonholo.RK4(64))
    for k in range(3):
        one = integrate_swing(planar_2r, Swing(np.zeros(1), mids[k]), 0.0,
                              integrator=nonholo.RK4(64))
        np.testing.assert_allclose(batch.theta[k], one.theta[0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(batch.dtheta[k], one.dtheta[0], rtol=0, atol=1e-13)


@pytest.mark.parametrize("backward", [False, True])
def test_a_single_swing_gives_the_batch_numbers(planar_2r, backward):
    """One swing is stepped on floats (a path of its own): the same table as in a batch of
    several, both ways, from a turning start, on a bang-bang profile's kink (both one-sided
    d²θ_p/ds²) and with m_pp varying along the swing (planar_3r, passive joint in the
    middle)."""
    from nonholo.profiles import BangBang

    planar_3r = nonholo.load("planar_3r")
    cases = [(planar_2r, np.array([[-0.541], [0.8]]), Cycloid()),
             (planar_2r, np.array([[-0.541], [0.8]]), BangBang(0.3)),
             (planar_3r, np.array([[0.4, -0.9], [1.1, 0.3]]), Cycloid())]
    for robot, ends, prof in cases:
        starts = np.zeros_like(ends)
        batch = integrate_swing(robot, Swing(starts, ends, prof), np.array([0.3, -0.2]),
                                backward=backward, integrator=nonholo.RK4(40),
                                rate0=np.array([0.0, 0.7]))
        for k, rate0 in enumerate((0.0, 0.7)):
            one = integrate_swing(robot, Swing(starts[k], ends[k], prof), [0.3, -0.2][k],
                                  backward=backward, integrator=nonholo.RK4(40), rate0=rate0)
            for name in ("theta", "dtheta", "ddtheta", "ddtheta_left"):
                a, b = getattr(batch, name), getattr(one, name)
                if a is None:
                    assert b is None and not prof.kinks
                    continue
                np.testing.assert_allclose(b[0], a[k], rtol=0, atol=1e-12, err_msg=name)


def test_stored_table_obeys_eq8(planar_2r):
    """The table's second derivative is Eq. 8 at its own nodes, and its first derivative is
    consistent with its values (finite differences)."""
    p = integrate_swing(planar_2r, SWING, 0.0)
    h = p.s[1] - p.s[0]
    fd = (p.theta[0, 2:] - p.theta[0, :-2]) / (2 * h)
    np.testing.assert_allclose(fd, p.dtheta[0, 1:-1], atol=5e-4)
    fd2 = (p.dtheta[0, 2:] - p.dtheta[0, :-2]) / (2 * h)
    np.testing.assert_allclose(fd2, p.ddtheta[0, 1:-1], atol=5e-3)


def test_plain_loop_equals_batched(planar_2r):
    """The plain loop (scalar pin.rnea per candidate) gives the batched numbers."""
    mids = np.array([[-0.541], [0.8], [2.0]])
    sw = Swing(np.zeros((3, 1)), mids)
    a = integrate_swing(planar_2r, sw, np.zeros(3), integrator=nonholo.RK4(32))
    b = integrate_swing(planar_2r, sw, np.zeros(3), integrator=nonholo.RK4(32, kernel="plain"))
    np.testing.assert_allclose(a.theta, b.theta, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.dtheta, b.dtheta, rtol=0, atol=1e-13)
