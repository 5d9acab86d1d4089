"""A copy of nonholo.simulate.simulate's loop that takes a controller object (prototype)."""
import numpy as np
from nonholo.constants import TWO_PI
from nonholo.results import Samples
from nonholo.simulate import perturbed, Simulation


def run(plan, ctrl, *, passive_error=0.0, mass_error=0.0, inertia_error=0.0, torque_noise=0.0,
        encoder_resolution=0.0, period=1e-3, settle=0.5, max_time=None, rest_tol=1e-3, seed=0,
        true_robot=None):
    model_robot = plan.robot
    if true_robot is None:
        true_robot = (perturbed(model_robot, mass_error=mass_error, inertia_error=inertia_error)
                      if (mass_error or inertia_error) else model_robot)
    rng = np.random.default_rng(seed)
    n, p = model_robot.n, model_robot.p
    theta, dtheta = plan.start.astype(float).copy(), np.zeros(n)
    horizon = plan.durations.total
    theta[p] += passive_error
    if max_time is None:
        max_time = 3.0 * horizon + 5.0
    accel = true_robot.forward_dynamics
    meas_prev = None
    vel_est = dtheta.copy()
    alpha = period / (0.005 + period)
    rows_t, rows_q, rows_dq, rows_ddq, rows_tau = [], [], [], [], []
    rows_e, rows_de, rows_law, rows_phase = [], [], [], []
    t, finished_at, k = 0.0, None, 0
    while True:
        if encoder_resolution > 0:
            meas = encoder_resolution * np.round(theta / encoder_resolution)
            if meas_prev is not None:
                vel_est = (1 - alpha) * vel_est + alpha * (meas - meas_prev) / period
            meas_prev = meas
            th_m, dth_m = meas, vel_est
        else:
            th_m, dth_m = theta, dtheta
        tau = ctrl.command(t, th_m, dth_m, hold=period)
        if torque_noise > 0:
            tau[model_robot.a] += rng.normal(scale=torque_noise, size=model_robot.a.size)
        dd = accel(theta, dtheta, tau)
        rows_t.append(t); rows_q.append(theta.copy()); rows_dq.append(dtheta.copy())
        rows_ddq.append(dd); rows_tau.append(tau.copy()); rows_e.append(ctrl.e_p)
        rows_de.append(ctrl.de_p); rows_law.append(ctrl.code); rows_phase.append(int(ctrl.phase))
        if ctrl.finished and finished_at is None:
            finished_at = t
        if (finished_at is not None and t >= finished_at + settle) or t >= max_time:
            break
        h = period / 2.0
        for _ in range(2):
            k1v, k1a = dtheta, accel(theta, dtheta, tau)
            k2v = dtheta + 0.5 * h * k1a
            k2a = accel(theta + 0.5 * h * k1v, k2v, tau)
            k3v = dtheta + 0.5 * h * k2a
            k3a = accel(theta + 0.5 * h * k2v, k3v, tau)
            k4v = dtheta + h * k3a
            k4a = accel(theta + h * k3v, k4v, tau)
            theta = theta + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
            dtheta = dtheta + h / 6.0 * (k1a + 2 * k2a + 2 * k3a + k4a)
        k += 1
        t = k * period
    q = np.array(rows_q); dq = np.array(rows_dq)
    goal = plan.goal.astype(float).copy()
    err = q[-1] - goal
    if plan.wraps:
        err[p] = (err[p] + np.pi) % TWO_PI - np.pi
    goal[p] = q[-1, p] - err[p]
    speed = np.abs(dq).max(axis=1)
    moving = np.flatnonzero(speed >= rest_tol)
    if moving.size == 0:
        rest_time = 0.0
    elif moving[-1] == len(speed) - 1:
        rest_time = None
    else:
        rest_time = float(rows_t[moving[-1] + 1])
    samples = Samples(t=np.array(rows_t), q=q, dq=dq, ddq=np.array(rows_ddq),
                      tau=np.array(rows_tau), phase=np.array(rows_phase))
    return Simulation(samples=samples, e_p=np.array(rows_e), de_p=np.array(rows_de),
                      law=np.array(rows_law), goal=goal, final_error=float(np.abs(err).max()),
                      final_passive_error=float(err[p]), final_rate=float(speed[-1]),
                      rest_time=rest_time, kappa_b=float(ctrl.kappa_b))
