"""Property tests on random planar arms (the hardening issue): physics against physics.

Random arms: 2 to 4 revolute joints about parallel z axes (a horizontal arm), random link
lengths, masses, centres of mass and inertias, the passive joint at a random place other than
the first (the first is integrable, Sec. 2), gravity off or along the axes (then it exerts no
torque on any joint), continuous joints or revolute joints with wide limits (±2π). Random start
and goal postures.

1. ``nonholo.plan`` either refuses with a typed error (``NoPlanError``; ``InputError`` only for
   start == goal) or returns a plan that is finite everywhere, respects its limits, is
   continuous in θ and θ̇ across the phases, satisfies the passive joint's equation of motion
   (Eq. 2) to integrator precision (small, and shrinking with the integrator's step), and
   that is exact: re-simulated by forward dynamics segment by segment from its own states, it
   lands on itself (the check's defects, and a tight DOP853 reference's, <= 1e-6 rad). The
   planner refuses a plan that is not exact; the check's verdict is tested against the tight
   reference where it refuses. A returned plan whose open-loop replay would miss the goal
   (an unstable motion) must say it is sensitive.
2. Sec. 3.1: the path θ_p(s) does not change with κ. Eq. 4 is integrated in *time* (scipy
   DOP853, Pinocchio CRBA and nonLinearEffects, nothing of nonholo's Eq. 8) for two different
   κ, and both runs lie on the κ = 1 s-table of ``integrate_swing``, with θ̇_p / κ on
   dθ_p/ds (Eq. 9–10), to the table's own precision; on random swings, and (inside property
   1) on both swings of every returned plan at twice its κ.
3. Eq. 27: along a planned swing, ẋ_a²(x_a) = ẋ_a0² exp(∫ 2 a(z) dz), with a(x_a) of Eq. 23–24
   built from Pinocchio's m_a, m_p, b (Eq. 14–15) and the desired path's x_a-derivatives
   (errata formula, cross-checked against the controller's ``DesiredPath`` lookup), and ẋ_a
   taken from ``Plan.sample``. The same check with the misprinted formula of the paper
   fails, which shows that it can.

Cost: the planner's default settings (its default search and integrator, RK4 at 128 steps);
a dozen examples per planning property. Examples hypothesis found failing are kept as
explicit regression tests at the end of the file.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, Phase, assume, event, example, given, note, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument
from scipy.integrate import solve_ivp

import nonholo
from nonholo.check import DEFECT_RATE_TOL, DEFECT_TOL, reference_defects
from nonholo.errors import InputError, NoPlanError
from nonholo.feedback import DesiredPath
from nonholo.integrate import RK4, integrate_swing
from nonholo.simulate import simulate_open_loop
from nonholo.swing import Swing, reduced_constraint

TWO_PI = 2.0 * math.pi

#: ``plan.check.final_error`` bound (rad), the planner's own (it refuses plans beyond it).
FINAL_ERROR = 1e-4
#: Bound on the passive torque residual relative to the size of the terms that cancel in it.
#: τ_p = m_pa θ̈_a + m_pp θ̈_p + b_p is a sum of terms of size T = |m_pa||θ̈_a| + m_pp|θ̈_p|
#: + |b_p| (N m) that cancel to zero on an exact solution. The plan's θ̈_p comes from a
#: quintic Hermite interpolant of RK4 nodes h = 1/steps apart: its error, hence the residual,
#: is O(h³) (measured on 25 random arms: it shrinks by 8.0 ± 0.1 per doubling of the steps;
#: at the default RK4 128, 5e-7 .. 4.3e-4 of T, the largest on fast 4-joint swings).
#: 5e-3 is ten times the largest; a modelling error (a wrong inertia, b, or κ) gives
#: residuals of order T itself. That it *is* integrator error is checked directly: the same
#: plan with twice the steps has at most a quarter of the residual.
RESIDUAL_REL = 5e-3
#: ``plan.check.final_rate`` bound (rad/s), the planner's own.
FINAL_RATE = 1e-3
#: Eq. 27 holds on ln ẋ_a² to this times (1 + the size of ∫2a dz): the s-table's second
#: derivative between RK4 nodes is accurate to O(h³) (measured: 1e-6 per unit at 256 steps,
#: up to 3e-5 at 128); the paper's misprinted d²θ_pd/dx_a² is off by 0.2 to 10 per unit.
EQ27_TOL = 2e-4
#: Planning examples cost about a second each: a failure is reported as found, not shrunk
#: (shrinking took more than five minutes).
NO_SHRINK = (Phase.explicit, Phase.reuse, Phase.generate)


# ----------------------------------------------------------------------------- random arms

@dataclass(frozen=True)
class ArmSpec:
    """A planar arm: per link its length (m, to the next joint), mass (kg), centre of mass
    (m along the link), inertia about the centre of mass (kg m², about z); per joint its kind;
    the passive joint's index (> 0) and whether gravity (along the axes) is on."""

    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    coms: tuple[float, ...]
    inertias: tuple[float, ...]
    kinds: tuple[str, ...]
    passive: int
    gravity: bool

    @property
    def n(self) -> int:
        return len(self.lengths)

    def urdf(self) -> str:
        parts = [('<?xml version="1.0"?>\n<robot name="random_planar">\n'
                  '  <link name="base_link"/>\n')]
        parent, offset = "base_link", 0.0
        for i in range(self.n):
            name, child = f"j{i + 1}", f"l{i + 1}"
            if self.kinds[i] == "continuous":
                limit = '<limit effort="1000" velocity="100"/>'
            else:
                limit = (f'<limit effort="1000" velocity="100" lower="{-TWO_PI!r}" '
                         f'upper="{TWO_PI!r}"/>')
            izz = self.inertias[i]
            parts.append(
                f'  <joint name="{name}" type="{self.kinds[i]}">\n'
                f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
                f'    <origin xyz="{offset!r} 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>\n'
                f'    {limit}\n  </joint>\n'
                f'  <link name="{child}">\n    <inertial>\n'
                f'      <origin xyz="{self.coms[i]!r} 0 0" rpy="0 0 0"/>\n'
                f'      <mass value="{self.masses[i]!r}"/>\n'
                f'      <inertia ixx="{izz!r}" ixy="0" ixz="0" iyy="{izz!r}" iyz="0" '
                f'izz="{izz!r}"/>\n    </inertial>\n  </link>\n')
            parent, offset = child, self.lengths[i]
        parts.append("</robot>\n")
        return "".join(parts)

    def load(self) -> nonholo.UnderactuatedRobot:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "random_planar.urdf"
            path.write_text(self.urdf())
            return nonholo.load(urdf=path, passive=f"j{self.passive + 1}",
                                gravity=self.gravity)


@st.composite
def arm_specs(draw, min_joints: int = 2, max_joints: int = 4) -> ArmSpec:
    n = draw(st.integers(min_joints, max_joints))
    floats = lambda lo, hi: st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    lengths = draw(st.tuples(*[floats(0.1, 0.5)] * n))
    masses = draw(st.tuples(*[floats(0.2, 3.0)] * n))
    com_frac = draw(st.tuples(*[floats(0.2, 0.8)] * n))
    inertia_factor = draw(st.tuples(*[floats(0.2, 2.0)] * n))
    kinds = draw(st.tuples(*[st.sampled_from(["continuous", "revolute"])] * n))
    return ArmSpec(
        lengths=lengths, masses=masses,
        coms=tuple(f * L for f, L in zip(com_frac, lengths)),
        inertias=tuple(k * m * L * L / 12.0 for k, m, L in zip(inertia_factor, masses, lengths)),
        kinds=kinds, passive=draw(st.integers(1, n - 1)), gravity=draw(st.booleans()))


def postures(n: int) -> st.SearchStrategy[tuple[float, ...]]:
    return st.tuples(*[st.floats(-math.pi, math.pi, allow_nan=False)] * n)


@st.composite
def problems(draw, min_joints: int = 2, max_joints: int = 4
             ) -> tuple[ArmSpec, tuple[float, ...], tuple[float, ...]]:
    spec = draw(arm_specs(min_joints, max_joints))
    return spec, draw(postures(spec.n)), draw(postures(spec.n))


def plan_settings(n: int) -> dict:
    """The planner's defaults: its search is cheap for any number of joints (about 0.05 s for
    two, 0.3 s for four)."""
    return {}


# ----------------------------------------------------------------------------- physics helpers

def say(text: str) -> None:
    """hypothesis.note inside a property (shown with a failing example), nothing outside."""
    try:
        note(text)
    except InvalidArgument:
        pass


def passive_torque(robot: nonholo.UnderactuatedRobot, smp: nonholo.Samples
                   ) -> tuple[np.ndarray, np.ndarray]:
    """At each sample: τ_p by Pinocchio's RNEA on the sampled θ, θ̇, θ̈ (the passive joint's
    equation of motion, Eq. 2; gravity-free model: gravity along the axes does nothing), and
    the size of what cancels in it, |m_pa||θ̈_a| + m_pp|θ̈_p| + |b_p| (CRBA, nonLinearEffects),
    N m. The test's own Pinocchio calls, not the plan's."""
    model = robot.model0
    data = model.createData()
    p = robot.p
    tau_p, terms = np.empty(smp.t.size), np.empty(smp.t.size)
    for k in range(smp.t.size):
        q = robot.configuration(smp.q[k])
        tau_p[k] = pin.rnea(model, data, q, smp.dq[k], smp.ddq[k])[p]
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(model, data, q, smp.dq[k])
        terms[k] = float(np.abs(M[p]) @ np.abs(smp.ddq[k]) + abs(b[p]))
    return tau_p, terms


def relative_residual(robot: nonholo.UnderactuatedRobot, plan: nonholo.Plan,
                      points: int = 3000) -> float:
    """max |τ_p| / max(terms) over ``points`` samples spread over the whole plan."""
    smp = plan.sample(np.linspace(0.0, plan.durations.total, points))
    tau_p, terms = passive_torque(robot, smp)
    return float(np.abs(tau_p).max() / terms.max())


def passive_in_time(robot: nonholo.UnderactuatedRobot, swing: Swing, kappa: float,
                    theta_rest: float, backward: bool, s_out: np.ndarray, tol: float = 1e-12
                    ) -> tuple[np.ndarray, np.ndarray]:
    """θ_p and θ̇_p at t = s/κ along one swing scaled by κ, from rest at s = 0 (or at s = 1
    when ``backward``), by Eq. 4 in time: θ̈_p = −(m_pa θ̈_a + b_p)/m_pp with M from CRBA and
    b from nonLinearEffects, integrated by DOP853."""
    model = robot.model0
    data = model.createData()
    a, p = robot.a, robot.p
    prof = swing.profile

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        s = kappa * t
        th = robot.join(swing.start + swing.delta * prof.f(s), y[0])
        dth = robot.join(kappa * swing.delta * prof.df(s), y[1])
        dda = kappa**2 * swing.delta * prof.ddf(s)
        q = robot.configuration(th)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(model, data, q, dth)
        return np.array([y[1], -(M[p, a] @ dda + b[p]) / M[p, p]])

    T = 1.0 / kappa
    span = (T, 0.0) if backward else (0.0, T)
    sol = solve_ivp(rhs, span, [theta_rest, 0.0], method="DOP853", rtol=tol, atol=tol,
                    dense_output=True)
    assert sol.success, sol.message
    y = sol.sol(s_out / kappa)
    return y[0], y[1]


def cumulative_integral(y: np.ndarray, h: float) -> np.ndarray:
    """∫ y from the first node to every node of a uniform grid (step h): each interval by the
    three-point rule through it and a neighbour (error O(h⁴) per interval)."""
    inc = np.empty(y.size - 1)
    inc[:-1] = h * (5.0 * y[:-2] + 8.0 * y[1:-1] - y[2:]) / 12.0
    inc[-1] = h * (-y[-3] + 8.0 * y[-2] + 5.0 * y[-1]) / 12.0
    return np.concatenate([[0.0], np.cumsum(inc)])


def eq27_check(robot: nonholo.UnderactuatedRobot, plan: nonholo.Plan, which: str,
               misprint: bool = False, points: int = 801) -> tuple[float, float] | None:
    """Eq. 27 along one planned swing: max |ln(ẋ_a²(x)/ẋ_a²(x0)) − ∫_{x0}^{x} 2a(z) dz| over
    the longest stretch of s ∈ [0.05, 0.95] where Eq. 23's coefficient m_p⁻¹m_a + dθ_pd/dx_a
    stays away from zero (a(x) is a removable 0/0 where it vanishes, Sec. 4.3), and the
    largest |∫ 2a dz| there. None if there is no such stretch of at least 0.2 in s.

    a(x_a) = −(m_p⁻¹ b̄ + d²θ_pd/dx_a²) / (m_p⁻¹ m_a + dθ_pd/dx_a) (Eq. 23–24), with m_a, m_p
    and b̄ = b at ẋ_a = 1, θ̇_p = dθ_pd/dx_a from :func:`nonholo.swing.reduced_constraint`
    (b is quadratic in the rates: Eq. 3, 13, 15), and the x_a-derivatives of the desired path
    by the errata's chain rule on the plan's s-table (``misprint``: the paper's printed
    formula); they are compared with the controller's table lookup
    (:class:`nonholo.feedback.DesiredPath`). ẋ_a comes from ``Plan.sample``.
    """
    swing, table, kappa = ((plan.swing_a, plan.path_a, plan.kappa_a) if which == "a"
                           else (plan.swing_b, plan.path_b, plan.kappa_b))
    t0 = 0.0 if which == "a" else plan.durations.swing_a + plan.durations.free
    path = DesiredPath(swing, table)
    spl, prof, L = path.spline, swing.profile, float(swing.length)
    s = np.linspace(0.05, 0.95, points)
    x, xs, xss = L * prof.f(s), L * prof.df(s), L * prof.ddf(s)
    th, th1, th2 = spl(s), spl(s, 1), spl(s, 2)
    d1 = th1 / xs
    d2 = ((th2 - th1 * xss) if misprint else (th2 - th1 * xss / xs)) / xs**2
    if not misprint:  # the controller's lookup by x_a gives the same numbers
        for k in range(0, points, points // 16):
            got = path.at(float(x[k]))
            np.testing.assert_allclose(got[:3], (th[k], d1[k], d2[k]), rtol=1e-7, atol=1e-9)
    rcs = [reduced_constraint(robot, swing, float(x[k]), float(th[k]), 1.0, float(d1[k]))
           for k in range(points)]
    m_a, m_p, b = np.array([(rc.m_a, rc.m_p, rc.b) for rc in rcs]).T
    coef = m_a / m_p + d1
    a_of_x = -(b / m_p + d2) / coef
    good = np.abs(coef) > 0.02 * np.abs(m_a / m_p).max()
    runs, k = [], 0
    while k < points:  # the longest run of good points
        if good[k]:
            j = k
            while j < points and good[j]:
                j += 1
            runs.append((j - k, k, j))
            k = j
        else:
            k += 1
    if not runs:
        return None
    _, i0, i1 = max(runs)
    if s[i1 - 1] - s[i0] < 0.2:
        return None
    s_run = s[i0:i1]
    integral = cumulative_integral(2.0 * a_of_x[i0:i1] * xs[i0:i1], s[1] - s[0])  # dz = x' ds
    smp = plan.sample(t0 + s_run / kappa)
    xdot = smp.dq[:, robot.a] @ swing.direction
    measured = np.log(xdot**2 / xdot[0] ** 2)
    return float(np.abs(measured - integral).max()), float(np.abs(integral).max())


def check_plan_is_sound(robot: nonholo.UnderactuatedRobot, plan: nonholo.Plan,
                        start: np.ndarray, goal: np.ndarray, max_acc: float,
                        refine_check=None) -> None:
    """Everything property 1 requires of a plan except reaching the goal. ``refine_check``
    returns the same plan planned with twice the integrator's steps (or None)."""
    d = plan.durations
    scalars = [plan.kappa_a, plan.kappa_b, plan.passive_rate, d.swing_a, d.free, d.swing_b]
    assert all(math.isfinite(v) for v in scalars), scalars
    assert np.all(np.isfinite(plan.intermediate)) and plan.intermediate.shape == (robot.n - 1,)
    assert plan.kappa_a > 0 and plan.kappa_b > 0 and d.free >= 0
    assert d.swing_a == pytest.approx(1 / plan.kappa_a, rel=1e-12)
    assert d.swing_b == pytest.approx(1 / plan.kappa_b, rel=1e-12)
    assert plan.passive_rate != 0.0
    for path in (plan.path_a, plan.path_b):
        for arr in (path.theta, path.dtheta, path.ddtheta):
            assert np.all(np.isfinite(arr))
    # Eq. 11: the passive rates meet, and the free rotation joins θ_pA to θ_pB (mod 2π).
    assert plan.kappa_a * plan.path_a.dtheta[0, -1] == pytest.approx(
        plan.kappa_b * plan.path_b.dtheta[0, 0], rel=1e-9)
    gap = plan.theta_pA + plan.passive_rate * d.free - plan.theta_pB
    assert abs(math.remainder(gap, TWO_PI)) < 1e-9

    c = plan.check
    if c is not None:
        assert all(math.isfinite(v) and v >= 0 for v in (c.residual_max, c.final_error,
                                                          c.final_rate)), c

    smp = plan.sample(np.append(np.linspace(0.0, d.total, 4000), d.total))
    for arr in (smp.q, smp.dq, smp.ddq, smp.tau):
        assert np.all(np.isfinite(arr))
    np.testing.assert_allclose(smp.q[0], start, atol=1e-12)
    np.testing.assert_allclose(smp.q[-1], plan.goal_unwrapped, atol=1e-7)
    assert plan.goal_unwrapped[robot.a] == pytest.approx(goal[robot.a], abs=0)
    assert abs(math.remainder(plan.goal_unwrapped[robot.p] - goal[robot.p], TWO_PI)) < 1e-9
    assert np.abs(smp.dq[0]).max() < 1e-12 and np.abs(smp.dq[-1]).max() < 1e-9

    # Limits: acceleration (the planner's), velocity and effort (the URDF's), position.
    lim = plan.constraints
    assert np.all(np.abs(smp.ddq[:, robot.a]) <= max_acc * (1 + 1e-9))
    assert np.all(np.abs(smp.dq) <= lim.velocity * (1 + 1e-6))
    assert np.all(np.abs(smp.tau[:, robot.a]) <= lim.torque * (1 + 1e-6))
    assert np.all(smp.q >= lim.lower - 1e-9) and np.all(smp.q <= lim.upper + 1e-9)

    # Continuity across the phases: no jump of θ or θ̇ (a jump of θ̇ needs an impulse).
    for tb in (d.swing_a, d.swing_a + d.free):
        pair = plan.sample(np.array([max(tb - 1e-9, 0.0), tb + 1e-9]))
        np.testing.assert_allclose(pair.q[0], pair.q[1], atol=1e-7)
        np.testing.assert_allclose(pair.dq[0], pair.dq[1], atol=1e-6)

    # Eq. 2 along the plan, by the test's own Pinocchio calls: small, and integrator error,
    # i.e. shrinking with the integrator's step (the same plan with twice the steps).
    rel = relative_residual(robot, plan)
    say(f"relative passive torque residual {rel:.2e}; check {c}")
    assert rel <= RESIDUAL_REL
    if c is not None:
        smp = plan.sample(np.linspace(0.0, d.total, 3000))
        assert c.residual_max <= RESIDUAL_REL * passive_torque(robot, smp)[1].max()
    if refine_check is not None:
        finer = refine_check()
        if np.array_equal(finer.intermediate, plan.intermediate):
            rel2 = relative_residual(robot, finer)
            say(f"with twice the RK4 steps: {rel2:.2e}")
            assert rel2 <= rel / 4 + 1e-12, (rel, rel2)
            check_swings_in_time(robot, plan, finer)


def check_swings_in_time(robot: nonholo.UnderactuatedRobot, plan: nonholo.Plan,
                         finer: nonholo.Plan) -> None:
    """Sec. 3.1 on the plan itself: each swing's passive motion integrated in time (Eq. 4,
    :func:`passive_in_time`) at twice the plan's κ lies on the plan's κ = 1 s-table, to the
    table's precision (estimated from the plan with twice the steps). (At the plan's own κ
    the check's simulation covers it.)"""
    for swing, path, fine, kappa, rest, backward in (
            (plan.swing_a, plan.path_a, finer.path_a, plan.kappa_a, plan.start[robot.p], False),
            (plan.swing_b, plan.path_b, finer.path_b, plan.kappa_b, plan.goal[robot.p], True)):
        s = path.s
        if not (fine.s.size == 2 * s.size - 1 and np.array_equal(fine.s[::2], s)):
            continue
        err = np.abs(path.theta[0] - fine.theta[0, ::2])
        derr = np.abs(path.dtheta[0] - fine.dtheta[0, ::2])
        floor = 1e-8 * (1.0 + np.abs(path.theta).max() + np.abs(path.dtheta).max())
        k = 2.0 * kappa
        th, dth = passive_in_time(robot, swing, k, rest, backward, s, tol=1e-10)
        assert np.all(np.abs(th - path.theta[0]) <= 2 * err + floor)
        assert np.all(np.abs(dth / k - path.dtheta[0]) <= 2 * derr + floor)


def accurate_end(plan: nonholo.Plan) -> tuple[float, float]:
    """The check's simulation (Pinocchio ABA, τ_p = 0, the plan's τ_a) redone 100 times
    tighter (DOP853 at 1e-13) with the torques splined at 16 kHz: its final error (rad) and
    final rate (rad/s), a reference for the check's verdict."""
    sim = simulate_open_loop(plan, rtol=1e-13, atol=1e-13, torque_rate=16000.0)
    return (float(np.abs(sim.q[-1] - plan.goal_unwrapped).max()),
            float(np.abs(sim.dq[-1]).max()))


# ----------------------------------------------------------------------------- property 1

@settings(max_examples=12, deadline=None, phases=NO_SHRINK,
          suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_random_arm_plan_is_refused_or_exact(problem) -> None:
    spec, start, goal = problem
    start, goal = np.array(start), np.array(goal)
    assume(not np.array_equal(start, goal))
    robot = spec.load()
    max_acc = 4 * math.pi
    kw = dict(max_acc=max_acc, **plan_settings(spec.n))

    def finer(plan: nonholo.Plan):
        steps = 2 * plan.integrator.steps
        return lambda: nonholo.plan(robot, start, goal, verify=False, integrator=RK4(steps),
                                    **kw)

    try:
        plan = nonholo.plan(robot, start, goal, **kw)
    except NoPlanError as exc:
        msg = str(exc)
        assert "\n" not in msg, msg
        if "its own check" not in msg:
            assert "sign condition" in msg or "limits" in msg, msg
            event("NoPlanError: sign condition or limits")
            return
        event("NoPlanError: the plan fails its own check")
        # Refused because the plan is not exact: a tight reference must find it inexact too
        # (within a factor 2 of the bar: the refusal is the check's judgement, not noise).
        plan = nonholo.plan(robot, start, goal, verify=False, **kw)
        ref_q, ref_v = reference_defects(plan)
        note(f"refused: {msg}; tight reference defects {ref_q:.3e} rad, {ref_v:.3e} rad/s")
        assert ref_q > 0.5 * DEFECT_TOL or ref_v > 0.5 * DEFECT_RATE_TOL, (
            f"refused although a tight reference finds defects of {ref_q:.2e} rad, "
            f"{ref_v:.2e} rad/s: {msg}")
        return
    check_plan_is_sound(robot, plan, start, goal, max_acc, finer(plan))
    event(f"plan returned ({spec.n} joints)")
    c = plan.check
    # Returned means exact: the check's defects, and a tight reference's, within the bar.
    assert c.defect <= DEFECT_TOL and c.defect_rate <= DEFECT_RATE_TOL, c
    ref_q, ref_v = reference_defects(plan)
    note(f"tight reference defects {ref_q:.2e} rad, {ref_v:.2e} rad/s; check {c}")
    assert ref_q <= DEFECT_TOL, (ref_q, c)
    if c.final_error > FINAL_ERROR or c.final_rate > FINAL_RATE:
        # an open-loop replay would miss the goal: the plan must say it is sensitive
        event("plan returned, sensitive")
        assert c.sensitive, c


@settings(max_examples=25, deadline=None)
@given(arm_specs(), st.data())
def test_random_arm_start_equal_goal_is_an_input_error(spec, data) -> None:
    robot = spec.load()
    pose = np.array(data.draw(postures(spec.n)))
    with pytest.raises(InputError, match="start equals goal"):
        nonholo.plan(robot, pose, pose.copy())


# ----------------------------------------------------------------------------- property 2

@st.composite
def swings_and_kappas(draw):
    """A random arm, a random swing of its active joints (at least 0.05 rad), the passive
    angle at rest, forward or backward, and two time-scaling factors κ1 < 1 < κ2."""
    spec = draw(arm_specs())
    na = spec.n - 1
    start_a = draw(st.tuples(*[st.floats(-math.pi, math.pi)] * na))
    end_a = draw(st.tuples(*[st.floats(-math.pi, math.pi)] * na))
    return (spec, start_a, end_a, draw(st.floats(-math.pi, math.pi)), draw(st.booleans()),
            draw(st.floats(0.2, 1.0)), draw(st.floats(1.5, 5.0)))


#: Found by hypothesis against a fixed tolerance (1e-6 (1 + max|dθ_p/ds|)): a light, short
#: last link spins the passive joint fast (13 rad in one swing), and RK4 at 256 steps is then
#: off by 3e-5 rad; the tolerance is now the table's own precision.
FAST_PASSIVE = (
    ArmSpec(lengths=(0.5, 0.5, 0.5, 0.125), masses=(1.0, 1.0, 1.0, 1.0),
            coms=(0.25, 0.25, 0.25, 0.03125),
            inertias=(0.020833333333333332, 0.020833333333333332, 0.020833333333333332,
                      0.0003255208333333333),
            kinds=("continuous",) * 4, passive=3, gravity=False),
    (0.0, 0.0, -2.0), (0.0, 1.0, 0.0), 0.0, False, 1.0, 2.0)


@settings(max_examples=20, deadline=None, phases=NO_SHRINK)
@given(swings_and_kappas())
@example(FAST_PASSIVE)
def test_passive_path_does_not_depend_on_kappa(case) -> None:
    """Sec. 3.1 and Eq. 9–10 on random swings, forward (Swing A) and backward (Swing B).

    The two runs in time (κ1 < 1 < κ2) must agree with each other to the precision of
    DOP853 at 1e-12, and with the planner's s-table (RK4 at 256 steps) to the table's own
    precision, estimated from the same table at 512 steps (RK4's error shrinks 16-fold per
    doubling, so |T256 − T512| is within 7 % of the 256-step table's error)."""
    spec, start_a, end_a, theta_rest, backward, k1, k2 = case
    start_a, end_a = np.array(start_a), np.array(end_a)
    assume(np.abs(end_a - start_a).max() > 0.05)
    robot = spec.load()
    swing = Swing(start_a, end_a)
    table = integrate_swing(robot, swing, theta_rest, backward=backward, integrator=RK4(256))
    fine = integrate_swing(robot, swing, theta_rest, backward=backward, integrator=RK4(512))
    s = table.s
    np.testing.assert_array_equal(fine.s[::2], s)
    err_th = np.abs(table.theta[0] - fine.theta[0, ::2])
    err_dth = np.abs(table.dtheta[0] - fine.dtheta[0, ::2])
    floor = 1e-9 * (1.0 + np.abs(table.theta).max() + np.abs(table.dtheta).max())
    runs = []
    for kappa in (k1, k2):
        th, dth = passive_in_time(robot, swing, kappa, theta_rest, backward, s)
        runs.append((th, dth / kappa))
        # the same path as the κ = 1 table (Sec. 3.1), and θ̇_p = κ dθ_p/ds (Eq. 9–10)
        assert np.all(np.abs(th - table.theta[0]) <= 2 * err_th + floor)
        assert np.all(np.abs(dth / kappa - table.dtheta[0]) <= 2 * err_dth + floor)
    np.testing.assert_allclose(runs[0][0], runs[1][0], rtol=0, atol=10 * floor)
    np.testing.assert_allclose(runs[0][1], runs[1][1], rtol=0, atol=10 * floor)
    # not trivially so: the passive joint moves along the swing
    assert np.abs(table.theta[0] - theta_rest).max() > 1e-6


# ----------------------------------------------------------------------------- property 3

#: Found by hypothesis against a tolerance of 2e-5 per unit (right for RK4 256, not for the
#: default RK4 128): Eq. 27 off by 4.7e-5 on Swing A.
EQ27_CASE = (
    ArmSpec(lengths=(0.5, 0.5, 0.25), masses=(1.0, 1.0, 1.0), coms=(0.25, 0.25, 0.125),
            inertias=(0.020833333333333332, 0.020833333333333332, 0.005208333333333333),
            kinds=("continuous", "continuous", "revolute"), passive=2, gravity=False),
    (3.0, 0.0, 1.0), (0.0, -1.0, 1.0))


@settings(max_examples=10, deadline=None, phases=NO_SHRINK)
@given(problems(2, 3))
@example(EQ27_CASE)
def test_eq27_along_planned_swings(problem) -> None:
    spec, start, goal = problem
    start, goal = np.array(start), np.array(goal)
    assume(not np.array_equal(start, goal))
    robot = spec.load()
    try:
        plan = nonholo.plan(robot, start, goal, verify=False, **plan_settings(spec.n))
    except NoPlanError:
        return
    checked = 0
    for which in ("a", "b"):
        got = eq27_check(robot, plan, which)
        if got is None:
            continue
        err, size = got
        note(f"swing {which}: Eq. 27 off by {err:.2e} on ln ẋ² (|∫2a| up to {size:.2f})")
        assert err <= EQ27_TOL * (1.0 + size)
        checked += 1
    assume(checked > 0)


def test_eq27_fails_with_the_misprinted_formula(paper_plan) -> None:
    """The check of property 3 can fail: on the paper's plan (Fig. 5) Eq. 27 holds with the
    errata's d²θ_pd/dx_a² and is far off with the formula as printed."""
    robot = paper_plan.robot
    for which in ("a", "b"):
        good = eq27_check(robot, paper_plan, which)
        bad = eq27_check(robot, paper_plan, which, misprint=True)
        assert good is not None and bad is not None
        assert good[0] <= EQ27_TOL * (1.0 + good[1])
        assert bad[0] > 100 * EQ27_TOL * (1.0 + bad[1]), (which, good, bad)


# ----------------------------------------------------------------------------- regressions

#: Found by property 1 on its first run (before the planner checked its plans, f673aac): a
#: three-joint arm with the passive joint in the middle and a short, light last link. Its
#: time-optimal plan (3.8 s) is open-loop unstable: along Swing B the linearised dynamics of
#: the torque replay have eigenvalues up to +39 /s (∫ ≈ 22, a factor e²² on any error), and
#: the independent simulation ends 140 rad from the goal. The planner returned that plan.
UNSTABLE_ARM = ArmSpec(
    lengths=(0.49183869217932696, 0.4766365211423671, 0.19226687292044098),
    masses=(2.91574120603008, 0.781889467945531, 1.618132845326766),
    coms=(0.24514766423095527, 0.3569881433165423, 0.043128788877087806),
    inertias=(0.045119666303331, 0.01894668637830389, 0.0015927057283710508),
    kinds=("continuous",) * 3, passive=1, gravity=False)
UNSTABLE_START = (-1.6553015475106152, -0.21951279189793915, 2.392995275360833)
UNSTABLE_GOAL = (1.6396570322488255, 2.0670452526993746, 1.6403497589048923)
#: An intermediate posture for the same problem whose plan (8.39 s) passes the check.
UNSTABLE_GOOD_MID = (1.026808429319436, 1.8725927538862006)


def test_regression_unstable_plan_is_returned_as_sensitive() -> None:
    """An exact plan that an open-loop replay would miss is returned, and says so: the check
    tells exactness (defects) apart from sensitivity (amplification)."""
    robot = UNSTABLE_ARM.load()
    plan = nonholo.plan(robot, UNSTABLE_START, UNSTABLE_GOAL)
    c = plan.check
    assert c.defect <= DEFECT_TOL and c.defect_rate <= DEFECT_RATE_TOL, c
    err, rate = accurate_end(plan)
    if err > FINAL_ERROR or rate > FINAL_RATE:  # a replay misses: flagged
        assert c.sensitive and c.final_error > FINAL_ERROR, (c, err, rate)


def test_regression_unstable_problem_has_a_verified_plan() -> None:
    """The same problem is solvable: the posture UNSTABLE_GOOD_MID (one of the 400 random
    postures tried, feasible by the sign condition) gives a sound plan that passes the check
    and an accurate re-simulation. (Built from the planner's internals, Problem.evaluate and
    Plan._build, since the search cannot be told where to look.)"""
    from nonholo.constraints import make_constraints
    from nonholo.problem import Problem
    from nonholo.results import build_plan
    from nonholo.search import SearchReport

    robot = UNSTABLE_ARM.load()
    start, goal = np.array(UNSTABLE_START), np.array(UNSTABLE_GOAL)
    problem = Problem(robot, start, goal, make_constraints(robot, 4 * math.pi), RK4(128))
    mid = np.array(UNSTABLE_GOOD_MID)
    conn, path_a, path_b = problem.evaluate(mid[None], table=True)
    assert conn.ok[0]
    report = SearchReport(method="given", candidates=1, feasible=1,
                          best_grid_total=float(conn.total[0]),
                          refined_total=float(conn.total[0]), evaluations=0)
    plan = build_plan(problem, mid, conn, path_a, path_b, report)
    check_plan_is_sound(robot, plan, start, goal, 4 * math.pi)
    c = nonholo.verify(plan)
    assert c.final_error <= FINAL_ERROR and c.final_rate <= FINAL_RATE, c
    err, rate = accurate_end(plan)
    assert err <= FINAL_ERROR and rate <= FINAL_RATE, (err, rate)


def test_regression_solvable_goal_is_not_refused() -> None:
    robot = UNSTABLE_ARM.load()
    plan = nonholo.plan(robot, UNSTABLE_START, UNSTABLE_GOAL)
    assert plan.check.defect <= DEFECT_TOL
    assert reference_defects(plan)[0] <= DEFECT_TOL


#: A three-joint arm (passive joint in the middle) whose plan is sensitive to the torques'
#: replay (a start error grows about 5e4-fold): with refine=False, 64 candidates and RK4 at
#: 1024 steps the planner's plan is accurate (an accurate re-simulation ends 1.4e-6 rad from
#: the goal) but the check's own simulation (DOP853 at rtol = atol = 1e-11) is off by about
#: 5e-5 rad, of the order of the 1e-4 rad it judges by; which side of the threshold it lands on
#: changes with round-off (measured at f673aac: 5.1e-4 at 1024 steps, 1.1e-4 at 2048; at
#: e4e149e: 5.4e-5 at 1024, 1.1e-4 at 2048, the plan then refused though accurate to 6e-7).
SENSITIVE_ARM = ArmSpec(
    lengths=(0.30861004885296706, 0.22358727963023647, 0.25822256842097147),
    masses=(2.834615725453325, 0.7633689620290605, 2.9670129234165943),
    coms=(0.20213449524168725, 0.09298372401065126, 0.1510364857396505),
    inertias=(0.019927483421528433, 0.0028197974501271714, 0.01824792613560894),
    kinds=("continuous",) * 3, passive=1, gravity=False)
SENSITIVE_START = (-0.040391080111737754, 2.9631402222586907, -1.3479617223735876)
SENSITIVE_GOAL = (1.5595994334482732, -0.3594680053165016, -1.8266410815424987)
SENSITIVE_SETTINGS = {"search_options": nonholo.SearchOptions(mode="grid", candidates=64),
                      "integrator": RK4(1024)}


@pytest.fixture(scope="module")
def sensitive_plan() -> nonholo.Plan:
    robot = SENSITIVE_ARM.load()
    return nonholo.plan(robot, SENSITIVE_START, SENSITIVE_GOAL, verify=False,
                        **SENSITIVE_SETTINGS)


def test_regression_sensitive_plan_is_accurate(sensitive_plan) -> None:
    plan = sensitive_plan
    check_plan_is_sound(plan.robot, plan, np.array(SENSITIVE_START), np.array(SENSITIVE_GOAL),
                        4 * math.pi)
    err, rate = accurate_end(plan)
    assert err <= 0.2 * FINAL_ERROR and rate <= 0.2 * FINAL_RATE, (err, rate)


def test_regression_check_is_accurate_well_below_its_threshold(sensitive_plan) -> None:
    """The check decides whether plan() returns a plan: its simulation must be accurate to a
    tenth of the thresholds, so that its own error cannot flip the verdict."""
    c = nonholo.verify(sensitive_plan)
    err, rate = accurate_end(sensitive_plan)
    assert abs(c.final_error - err) <= 0.1 * FINAL_ERROR, (c, err)
    assert abs(c.final_rate - rate) <= 0.1 * FINAL_RATE, (c, rate)
