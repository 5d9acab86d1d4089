"""Independent forward simulation (Pinocchio ABA) of a plan's torques, open loop.

This is the check that the plan is physics and not only algebra: the arm is integrated from
rest at the start with the planned active torques τ_a(t) (RNEA on the plan) and τ_p = 0, by
Pinocchio's articulated-body algorithm and scipy's DOP853 at a tight tolerance, split at the
plan's breaks (phases and profile kinks). Nothing of Eq. 8 or of the planner's integrator is
reused.

Within each piece the planned τ_a(t) is smooth; it is sampled at ``torque_rate`` Hz and
interpolated by a cubic spline (error of order 1e-10 N m at 4 kHz), which keeps each right-hand
side evaluation to one ABA call.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .results import MAX_CHECK_SAMPLES, Plan, Samples

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

#: The most knots of a torque spline per piece of a plan.
TORQUE_KNOTS = 100_000


def torque_splines(plan: Plan, torque_rate: float = 4000.0) -> list[CubicSpline]:
    """The plan's applied torques (τ_p = 0) as one cubic spline per piece between the plan's
    breaks (:meth:`~nonholo.results.Plan.breaks`: phases, and the profiles' kinks, where the
    torque may jump), in time (s -> N m)."""
    from scipy.interpolate import CubicSpline

    bounds = plan.breaks()
    out = []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        # At most TORQUE_KNOTS knots a piece: the torques of a motion of hours vary slowly.
        m = min(max(int(np.ceil((hi - lo) * torque_rate)), 4), TORQUE_KNOTS) + 1
        t = np.linspace(lo, hi, m)
        smp = plan.sample(t)
        # At a break, sample the side of the piece itself (the right limit at its start, the
        # left limit at its end): the torque may jump there.
        if hi > lo:
            inner = plan.sample(np.array([lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo)]))
            smp.tau[0], smp.tau[-1] = inner.tau[0], inner.tau[1]
        tau = smp.tau
        tau[:, plan.robot.p] = 0.0
        out.append(CubicSpline(t, tau, axis=0) if hi > lo else None)
    return out


def simulate_open_loop(
    plan: Plan, *, rtol: float = 1e-11, atol: float = 1e-11, rate: float = 1000.0,
    torque_rate: float = 4000.0,
) -> Samples:
    """Simulate ``plan`` open loop; return samples at ``rate`` Hz (and at the final time).

    The returned ``tau`` is the applied torque (τ_p = 0), ``ddq`` the simulated acceleration.
    """
    from scipy.integrate import solve_ivp

    robot = plan.robot
    n = robot.n

    splines = torque_splines(plan, torque_rate)
    d = plan.durations
    bounds = plan.breaks()

    def applied(t: float) -> np.ndarray:
        k = min(max(int(np.searchsorted(bounds, t, side="right")) - 1, 0), len(splines) - 1)
        while splines[k] is None:
            k -= 1 if k > 0 else -1
        return splines[k](t)

    current: list[CubicSpline] = []

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, dq = y[:n], y[n:]
        return np.concatenate([dq, robot.forward_dynamics(q, dq, current[0](t))])

    T = d.total
    rate = min(rate, MAX_CHECK_SAMPLES / max(T, 1e-12))  # a motion of hours: fewer outputs
    m = int(np.floor(T * rate + 1e-9)) + 1
    t_out = np.arange(m) / rate
    if t_out[-1] < T:
        t_out = np.append(t_out, T)
    y = np.concatenate([plan.start, plan.start_velocity])
    ys = np.empty((t_out.size, 2 * n))
    for k, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):
        sel = (t_out >= lo) & ((t_out < hi) | ((hi == T) & (t_out <= hi)))
        if hi <= lo:
            continue
        current[:] = [splines[k]]
        sol = solve_ivp(rhs, (lo, hi), y, method="DOP853", rtol=rtol, atol=atol,
                        dense_output=True)
        if not sol.success:  # pragma: no cover
            raise RuntimeError(f"forward simulation failed: {sol.message}")
        if sel.any():
            ys[sel] = sol.sol(t_out[sel]).T
        y = sol.y[:, -1]
    ys[-1] = y
    q, dq = ys[:, :n], ys[:, n:]
    tau = np.array([applied(t) for t in t_out])
    ddq = np.array([robot.forward_dynamics(q[k], dq[k], tau[k]) for k in range(t_out.size)])
    phase = plan.sample(t_out).phase
    return Samples(t=t_out, q=q, dq=dq, ddq=ddq, tau=tau, phase=phase)
