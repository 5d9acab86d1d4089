"""Simulation of a plan on a "true" robot that may differ from the model (Sec. 4, Sec. 5).

:func:`simulate` runs a controller (:mod:`nonholo.feedback`) at a control period with a
zero-order hold, on a robot whose masses and inertias may be off, with torque noise and
encoder quantisation. The open-loop replay of a plan's torques is
:func:`~nonholo.replay.simulate_open_loop` (re-exported here).
"""

from __future__ import annotations

import dataclasses

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .constants import TWO_PI
from .errors import InputError
from .estimate import Observer
from .feedback import Controller, Gains, Landing, LandingController, Replan
from .model import UnderactuatedRobot, perturbed
from .replay import simulate_open_loop, torque_splines
from .results import Plan, Samples

__all__ = ["Simulation", "perturbed", "simulate", "simulate_open_loop", "torque_splines"]


# ------------------------------------------------------------------------- closed loop


@dataclass(frozen=True)
class Simulation:
    """A closed-loop (or feed-forward) simulation sampled at the control rate.

    Attributes:
        samples: t, q, dq, ddq (true), tau (applied), phase (:class:`~nonholo.results.Phase`)
            as for a plan.
        e_p, de_p: the controller's passive path error (rad) and its rate (rad/s).
        law: the law in force at each sample (codes of :data:`nonholo.feedback.LAW_NAMES`).
        goal: the goal the passive angle is compared with (unwrapped as the plan's).
        final_error: max over joints of |θ(T) − goal| (rad; passive angle modulo 2π for a
            limitless passive joint).
        final_passive_error: the passive joint's part of it (signed, rad).
        final_rate: max |θ̇(T)| (rad/s).
        rest_time: when the arm came to rest (all |θ̇| < ``rest_tol`` from then on), s;
            None if it is still moving at the end.
        kappa_b: the time-scaling factor Swing B actually ran with (the last Swing B's).
        replans: the landing controller's re-plans (:class:`~nonholo.feedback.Replan`: when,
            what, its wall time, the time to the goal it predicted), empty for the others.
        finished_at: when the controller finished (s): its motions done, the goal held from
            then on; None if it had not by the end.
        diverged: the true state stopped being finite (a controller gone unstable): the run
            ends at the last finite sample, and its final error and rate are infinite.
    """

    samples: Samples
    e_p: np.ndarray
    de_p: np.ndarray
    law: np.ndarray
    goal: np.ndarray
    final_error: float
    final_passive_error: float
    final_rate: float
    rest_time: float | None
    kappa_b: float
    replans: tuple[Replan, ...] = ()
    finished_at: float | None = None
    diverged: bool = False

    def arrays(self, rate: float) -> dict[str, np.ndarray]:
        """The run at ``rate`` Hz for a file: t, q, dq, ddq, e_p, de_p interpolated linearly,
        tau and law as the controller held them (zero-order hold)."""
        smp = self.samples
        T = float(smp.t[-1])
        t = np.arange(int(np.floor(T * rate + 1e-9)) + 1) / rate
        held = np.clip(np.searchsorted(smp.t, t, side="right") - 1, 0, smp.t.size - 1)

        def lin(a: np.ndarray) -> np.ndarray:
            a = np.asarray(a, dtype=float)
            if a.ndim == 1:
                return np.interp(t, smp.t, a)
            return np.stack([np.interp(t, smp.t, a[:, j]) for j in range(a.shape[1])], axis=1)

        return {"t": t, "q": lin(smp.q), "dq": lin(smp.dq), "ddq": lin(smp.ddq),
                "tau": smp.tau[held], "e_p": lin(self.e_p), "de_p": lin(self.de_p),
                "law": self.law[held].astype(float)}


#: The controllers :func:`simulate` runs.
CONTROLLERS = ("landing", "feedback", "feedforward")


#: The velocity estimates with an encoder.
VELOCITY_ESTIMATES = ("observer", "difference")


def _truth(model: UnderactuatedRobot, truth: UnderactuatedRobot | None,
           mass_error: float | ArrayLike, inertia_error: float | ArrayLike
           ) -> UnderactuatedRobot:
    """The simulation's true robot: ``truth``, or the model with the errors."""
    try:
        errors = bool(np.any(np.asarray(mass_error, dtype=float) != 0)
                      or np.any(np.asarray(inertia_error, dtype=float) != 0))
    except (TypeError, ValueError):
        raise InputError(f"mass_error and inertia_error must be numbers (one, or one per link), "
                         f"got {mass_error!r} and {inertia_error!r}") from None
    if truth is None:
        return (perturbed(model, mass_error=mass_error, inertia_error=inertia_error)
                if errors else model)
    if errors:
        raise InputError("give the true robot (truth) or the errors of the model's "
                         "(mass_error, inertia_error), not both: build the errors into truth, "
                         "e.g. nonholo.perturbed(plan.robot, mass_error=...)")
    if not isinstance(truth, UnderactuatedRobot):
        raise InputError(f"truth must be a nonholo.UnderactuatedRobot, got {type(truth).__name__}")
    if (truth.joint_names != model.joint_names or truth.passive_name != model.passive_name
            or truth.gravity != model.gravity):
        raise InputError(
            f"truth must be the plan's arm: joints {model.joint_names}, passive "
            f"'{model.passive_name}', gravity {'on' if model.gravity else 'off'}; got joints "
            f"{truth.joint_names}, passive '{truth.passive_name}', gravity "
            f"{'on' if truth.gravity else 'off'}")
    return truth


def simulate(
    plan: Plan,
    controller: str = "landing",
    *,
    gains: Gains | None = None,
    landing: Landing | None = None,
    start_phase: str = "a",
    passive_error: float = 0.0,
    mass_error: float | ArrayLike = 0.0,
    inertia_error: float | ArrayLike = 0.0,
    truth: UnderactuatedRobot | None = None,
    torque_noise: float = 0.0,
    encoder_resolution: float = 0.0,
    velocity: str = "difference",
    period: float = 1e-3,
    settle: float = 0.5,
    max_time: float | None = None,
    rest_tol: float = 1e-3,
    seed: int = 0,
) -> Simulation:
    """Simulate ``plan`` under ``controller`` on a true robot that may differ from the model.

    Args:
        controller: "landing" (default: :class:`~nonholo.feedback.LandingController`, re-plans
            from the measured state and identifies the model until the arm lands), "feedback"
            (Sec. 4 as the paper has it) or "feedforward" (the plan replayed in time).
        landing: The landing controller's settings (:class:`~nonholo.feedback.Landing`).
        start_phase: "a" (from the start) or "b" (from the start of Swing B, as in Fig. 7;
            the paper's controllers only).
        passive_error: Added to the passive angle of the initial state, rad.
        mass_error, inertia_error: The true robot's every link (one value) or each link (one
            per link) off the model's, see :func:`perturbed`.
        truth: The true robot itself, instead (e.g. ``perturbed(plan.robot, mass_error=...,
            com_error=...)``, or another load of the arm): the plan's joints, passive joint and
            gravity; the controller never sees it.
        torque_noise: Standard deviation of Gaussian noise on each active torque, N m.
        encoder_resolution: Angles are measured to this resolution (rad; 0: exact), and
            velocities estimated from them (``velocity``). The landing controller is told it
            (``Landing.resolution`` None): it then runs on the angles alone (its own fits
            and observer, :mod:`nonholo.estimate`), and the velocity estimate serves the
            paper's controllers.
        velocity: How, with an encoder: ``"difference"`` (default: low-passed differences of
            measured angles, 5 ms) or ``"observer"`` (a model-based α-β observer,
            :class:`~nonholo.estimate.Observer`: the angles and rates predicted over each
            period by the nominal model under the applied torques, corrected by the measured
            angles).
        period: Control period, s (zero-order hold), 1 kHz by default.
        settle: Time simulated after the controller finished, s.
        max_time: Stop here at the latest (default: 3× the plan's total + 5 s; with the
            landing controller, also at least as long after the start of each plan it goes
            on with, a corrective motion among them).
        seed: Seed of the noise.
    """
    if not period > 0:
        raise InputError(f"control period must be positive, got {period}")
    if velocity not in VELOCITY_ESTIMATES:
        raise InputError(f"unknown velocity estimate {velocity!r}: use "
                         f"{' or '.join(VELOCITY_ESTIMATES)}")
    model_robot = plan.robot
    true_robot = _truth(model_robot, truth, mass_error, inertia_error)
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller '{controller}': use {', '.join(CONTROLLERS)}")
    ctrl: Controller | LandingController
    if controller == "landing":
        if start_phase != "a":
            raise InputError("the landing controller starts from the plan's start: use "
                             "start_phase='a' (or the feedback controller for Fig. 7)")
        settings = landing if landing is not None else Landing()
        if isinstance(settings, Landing) and settings.resolution is None:
            # The controller knows its encoder: it fits the angles instead of trusting rates.
            settings = dataclasses.replace(settings, resolution=float(encoder_resolution))
        ctrl = LandingController(plan, gains, settings)
    else:
        ctrl = Controller(plan, controller, gains, start_phase)
    rng = np.random.default_rng(seed)
    p = model_robot.p
    if start_phase == "b":
        t_b = plan.durations.swing_a + plan.durations.free
        ref = plan.sample(t_b)
        theta, dtheta = ref.q[0].copy(), ref.dq[0].copy()
        horizon = plan.durations.swing_b
    else:
        theta, dtheta = plan.start.astype(float).copy(), plan.start_velocity.copy()
        horizon = plan.durations.total
    theta[p] += passive_error
    extend = max_time is None and isinstance(ctrl, LandingController)
    if max_time is None:
        max_time = 3.0 * horizon + 5.0

    def accel(th: np.ndarray, dth: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return true_robot.forward_dynamics(th, dth, tau)

    meas_prev = None
    vel_est = dtheta.copy()
    alpha = period / (0.005 + period)
    observer = Observer(theta, dtheta)
    rows_t, rows_q, rows_dq, rows_ddq, rows_tau = [], [], [], [], []
    rows_e, rows_de, rows_law, rows_phase = [], [], [], []
    t, finished_at = 0.0, None
    k = 0
    diverged = False
    while True:
        if not (np.isfinite(theta).all() and np.isfinite(dtheta).all()):
            if not rows_t:
                raise InputError(f"the simulation's start is not finite ({theta!r}): check "
                                 "passive_error and the plan")
            diverged, finished_at = True, None
            break
        if encoder_resolution > 0:
            meas = encoder_resolution * np.round(theta / encoder_resolution)
            if velocity == "observer":
                if k > 0:
                    observer.correct(meas, period)
                th_m, dth_m = observer.theta.copy(), observer.dtheta.copy()
            else:
                if meas_prev is not None:
                    vel_est = (1 - alpha) * vel_est + alpha * (meas - meas_prev) / period
                meas_prev = meas
                th_m, dth_m = meas, vel_est
        else:
            th_m, dth_m = theta, dtheta
        tau = ctrl.command(t, th_m, dth_m, hold=period)
        if encoder_resolution > 0 and velocity == "observer":  # predicted to the next sample
            observer.predict(model_robot.forward_dynamics(observer.theta, observer.dtheta, tau),
                             period)
        if torque_noise > 0:
            tau[model_robot.a] += rng.normal(scale=torque_noise, size=model_robot.a.size)
        dd = accel(theta, dtheta, tau)
        rows_t.append(t)
        rows_q.append(theta.copy())
        rows_dq.append(dtheta.copy())
        rows_ddq.append(dd)
        rows_tau.append(tau.copy())
        rows_e.append(ctrl.e_p)
        rows_de.append(ctrl.de_p)
        rows_law.append(ctrl.code)
        rows_phase.append(int(ctrl.phase))
        if ctrl.finished and finished_at is None:
            finished_at = t
        if extend:  # each plan the controller goes on with gets the plan's own allowance
            t0, now = ctrl.motion
            max_time = max(max_time, t0 + 3.0 * now.durations.total + 5.0)
        if (finished_at is not None and t >= finished_at + settle) or t >= max_time:
            break
        # RK4 over one control period with the torque held (zero-order hold), two substeps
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

    q = np.array(rows_q)
    dq = np.array(rows_dq)
    goal = plan.goal.astype(float).copy()
    err = q[-1] - goal
    if ctrl.wrap:
        err[p] = (err[p] + np.pi) % TWO_PI - np.pi
    goal[p] = q[-1, p] - err[p]
    speed = np.abs(dq).max(axis=1)
    moving = np.flatnonzero(speed >= rest_tol)
    if moving.size == 0:
        rest_time: float | None = 0.0
    elif moving[-1] == len(speed) - 1:
        rest_time = None
    else:
        rest_time = float(rows_t[moving[-1] + 1])
    samples = Samples(t=np.array(rows_t), q=q, dq=dq, ddq=np.array(rows_ddq),
                      tau=np.array(rows_tau), phase=np.array(rows_phase))
    return Simulation(
        samples=samples, e_p=np.array(rows_e), de_p=np.array(rows_de),
        law=np.array(rows_law), goal=goal,
        final_error=np.inf if diverged else float(np.abs(err).max()),
        final_passive_error=float(err[p]), final_rate=np.inf if diverged else float(speed[-1]),
        rest_time=None if diverged else rest_time, kappa_b=float(ctrl.kappa_b),
        replans=tuple(getattr(ctrl, "replans", ())), finished_at=finished_at,
        diverged=diverged,
    )
