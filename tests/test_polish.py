"""The polish (:mod:`nonholo.polish`): a near-time-optimal motion from the exact plan, checked
like every plan — physics against physics — and left out when it fails.

- The paper's example: at most 1.80 s, its torques replayed by an independent DOP853
  simulation (Pinocchio ABA) landing within 1e-4 rad; the passive torque residual along it.
- Limits held on the sampled motion (acceleration, jerk, torque), shorter than the exact plan.
- The derivatives handed to IPOPT against finite differences (several arms, the passive joint
  in the middle of the chain).
- A polish that fails (an iteration cap of 1) leaves the exact plan, with the reason.
- The polished plan like any other: plan file, closed loop, the CLI.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import nonholo
from nonholo.check import reference
from nonholo.simulate import simulate
from nonholo.polish import (LANDING_TOL, PolishedPlan, PolishOptions, _callbacks, _Dynamics,
                            _Shooting, polish_plan)

pytest.importorskip("casadi")


@pytest.fixture(scope="module")
def arm() -> nonholo.UnderactuatedRobot:
    return nonholo.load("planar_2r")


@pytest.fixture(scope="module")
def exact(arm: nonholo.UnderactuatedRobot) -> nonholo.Plan:
    return nonholo.plan(arm, nonholo.PAPER_START, nonholo.PAPER_GOAL, optimize_profiles=True)


@pytest.fixture(scope="module")
def polished(exact: nonholo.Plan) -> nonholo.Plan:
    return polish_plan(exact)


def test_paper_example_is_shorter_and_lands(exact: nonholo.Plan, polished: nonholo.Plan) -> None:
    assert isinstance(polished, PolishedPlan) and polished.kind == "polished"
    assert polished.durations.total <= 1.80 < exact.durations.total
    rep = polished.polish
    assert rep is not None and rep.accepted and rep.reason == ""
    assert rep.exact_total == pytest.approx(exact.durations.total)
    chk = polished.check
    assert chk is not None and chk.defect <= 1e-6 and chk.final_error <= LANDING_TOL
    # The tight independent replay: one DOP853 run of the torques from the start.
    err, rate = reference(polished)
    assert err <= LANDING_TOL and rate <= 1e-3


def test_polished_motion_obeys_the_passive_joint(polished: nonholo.Plan) -> None:
    """RNEA's passive torque along a dense sampling: zero up to the integration error, while
    the active torques are of order 1 N m and more."""
    smp, residual = polished.sample_with_residual(np.linspace(0.0, polished.durations.total,
                                                              4001))
    assert np.abs(residual).max() <= 1e-3 * np.abs(smp.tau).max()
    assert np.abs(residual).max() <= 1e-4


def test_polished_motion_holds_its_limits_and_rests(exact: nonholo.Plan,
                                                     polished: nonholo.Plan) -> None:
    r = polished.robot
    T = polished.durations.total
    smp = polished.sample(np.linspace(0.0, T, 20001))
    assert np.abs(smp.ddq[:, r.a]).max() <= nonholo.PAPER_MAX_ACC * (1 + 1e-9)
    np.testing.assert_allclose(smp.q[0], exact.start, atol=1e-12)
    np.testing.assert_allclose(smp.q[-1], polished.goal_unwrapped, atol=1e-9)
    np.testing.assert_allclose(smp.dq[[0, -1]], 0.0, atol=1e-8)
    after = polished.sample([T + 0.5])
    np.testing.assert_allclose(after.q[0], smp.q[-1], atol=1e-12)
    assert after.phase[0] == nonholo.Phase.REST and smp.phase[1] == nonholo.Phase.MOTION
    # The samples are one motion: finite differences of θ give θ̇, of θ̇ give θ̈ (but at the
    # nodes, where the jerk jumps, to within jerk · h).
    h = smp.t[1] - smp.t[0]
    np.testing.assert_allclose(np.gradient(smp.q, h, axis=0)[1:-1], smp.dq[1:-1], atol=1e-4)
    np.testing.assert_allclose(np.gradient(smp.dq, h, axis=0)[1:-1], smp.ddq[1:-1], atol=0.1)


def test_sampled_torques_replay_the_motion(polished: nonholo.Plan) -> None:
    """The accelerations are continuous (piecewise linear), so the torques sampled at 1 kHz,
    linear between samples, replay the motion (the check's first-order replay)."""
    assert polished.check is not None and polished.check.replay_error <= 1e-3


@pytest.mark.parametrize("name", ["planar_2r", "planar_3r", "ur5"])
def test_jacobians_match_finite_differences(name: str) -> None:
    r = (nonholo.load("ur5", passive="elbow_joint", gravity=False) if name == "ur5"
         else nonholo.load(name))
    dyn = _Dynamics(r)
    N, M = 5, 2
    xs = np.concatenate([np.ones(r.n), np.full(r.n, 10.0)])
    us = np.full(r.a.size, 12.0)
    sh = _Shooting(dyn, N, M, xs, us)
    rng = np.random.default_rng(1)
    w = np.concatenate([rng.uniform(-1, 1, (N + 1, r.n)), rng.uniform(-0.2, 0.2, (N + 1, r.n)),
                        ], axis=1).ravel()
    w = np.concatenate([w, rng.uniform(-0.8, 0.8, (N + 1) * r.a.size), [1.3]])
    _, vals = sh.evaluate(w)
    J = np.zeros((sh.ng, sh.nw))
    J[sh.rows[sh.perm], sh.cols[sh.perm]] = vals
    eps = 1e-6
    fd = np.empty_like(J)
    for i in range(sh.nw):
        d = np.zeros(sh.nw)
        d[i] = eps
        fd[:, i] = (sh.evaluate(w + d)[0] - sh.evaluate(w - d)[0]) / (2 * eps)
    np.testing.assert_allclose(J, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    # The torque constraint's Jacobian (gravity on for the UR5's torques would be off here).
    _, torque = _callbacks(sh, dyn, True)
    import casadi as ca

    jac = torque.jacobian()
    Jt = np.array(jac(w, torque(w)))
    fdt = np.empty_like(Jt)
    for i in range(sh.nw):
        d = np.zeros(sh.nw)
        d[i] = eps
        fdt[:, i] = (np.array(torque(w + d)) - np.array(torque(w - d))).ravel() / (2 * eps)
    np.testing.assert_allclose(Jt, fdt, atol=1e-6 * max(1.0, np.abs(fdt).max()))
    assert isinstance(ca.DM(Jt), ca.DM)


def test_failed_polish_leaves_the_exact_plan(exact: nonholo.Plan) -> None:
    out = polish_plan(exact, PolishOptions(max_iter=1))
    assert out.kind == "exact" and not isinstance(out, PolishedPlan)
    assert out.durations == exact.durations and out.check == exact.check
    rep = out.polish
    assert rep is not None and not rep.accepted and "IPOPT" in rep.reason
    assert "polish" in out.summary() and out.summary()["polish"]["accepted"] is False


def test_jerk_and_torque_limits_hold(arm: nonholo.UnderactuatedRobot) -> None:
    jerk, torque = 200.0, 40.0
    p = nonholo.plan(arm, [0.0, 0.0], [1.0, -2.0], optimize_profiles=True, max_jerk=jerk,
                     torque_limits=torque, polish=True)
    assert p.kind == "polished", p.polish
    assert p.durations.total < p.polish.exact_total  # type: ignore[union-attr]
    T = p.durations.total
    smp = p.sample(np.linspace(0.0, T, 40001))
    r = p.robot
    h = smp.t[1] - smp.t[0]
    j = np.diff(smp.ddq[:, r.a], axis=0) / h
    assert np.abs(j).max() <= jerk * (1 + 1e-3)
    assert np.abs(smp.tau[:, r.a]).max() <= torque * (1 + 1e-6)


def test_polish_with_two_active_joints_is_shorter() -> None:
    r = nonholo.load("planar_3r")
    p = nonholo.plan(r, [0.0, 0.0, 0.0], [0.785, -0.829, -1.994], optimize_profiles=True,
                     polish=True)
    assert p.kind == "polished" and p.check is not None
    assert p.durations.total < 0.9 * p.polish.exact_total  # type: ignore[union-attr]
    assert p.check.final_error <= LANDING_TOL


def test_posture_seeds_reach_a_shorter_motion(arm: nonholo.UnderactuatedRobot) -> None:
    """Goal (1.0714, 0): the exact plan swings the other way first (θ_am ≈ −1.57 rad, below
    the start), and its polish alone keeps that shape. From the best exact plan with θ_am between the
    start and the goal the solve reaches a far shorter motion, which lands like any other."""
    exact = nonholo.plan(arm, [0.0, 0.0], [1.0714, 0.0], optimize_profiles=True)
    alone = polish_plan(exact, PolishOptions(postures=0))
    seeded = polish_plan(exact)  # one active joint: two posture seeds by default
    assert alone.kind == seeded.kind == "polished"
    assert seeded.durations.total < 0.8 * alone.durations.total
    # plan(..., polish=True) takes the seeds from its own search: the same motion.
    planned = nonholo.plan(arm, [0.0, 0.0], [1.0714, 0.0], optimize_profiles=True, polish=True)
    assert planned.durations.total == pytest.approx(seeded.durations.total, rel=1e-9)
    rep = seeded.polish
    assert rep is not None and rep.exact_total == pytest.approx(exact.durations.total)
    labels = [label for label, _, _ in rep.tries]
    assert "exact plan" in labels and labels[0].startswith("joint1 between")  # checked first
    assert min(t for _, t, _ in rep.tries) == pytest.approx(seeded.durations.total)
    assert any("not checked" in st for _, _, st in rep.tries)  # the longer ones
    chk = seeded.check
    assert chk is not None and chk.defect <= 1e-6 and chk.final_error <= LANDING_TOL
    err, _ = reference(seeded)
    assert err <= LANDING_TOL
    # The same request: from the start to the goal (the passive joint may end a turn apart
    # from the exact plan's end: the seed's own turns).
    end = seeded.sample(seeded.durations.total).q[0]
    assert np.allclose(seeded.sample(0.0).q, exact.start)
    assert np.allclose(end, seeded.goal_unwrapped, atol=LANDING_TOL)
    turns = (end[arm.p] - exact.goal[arm.p]) / (2 * np.pi)
    assert end[0] == pytest.approx(exact.goal[0], abs=LANDING_TOL)
    assert abs(turns - round(turns)) <= LANDING_TOL


def test_the_polish_leaves_the_exact_plan_as_it_was(arm: nonholo.UnderactuatedRobot) -> None:
    """Planning with the polish (its search also returns each side's best) gives the same
    exact plan: a polish capped at one iteration leaves it, identical to one planned alone."""
    goal = [1.0714, 0.0]
    alone = nonholo.plan(arm, [0.0, 0.0], goal, optimize_profiles=True)
    kept = nonholo.plan(arm, [0.0, 0.0], goal, optimize_profiles=True,
                        polish=PolishOptions(max_iter=1))
    assert kept.kind == "exact" and kept.polish is not None and not kept.polish.accepted
    assert len(kept.polish.tries) == 3  # the exact plan and two sides
    assert np.array_equal(kept.intermediate, alone.intermediate)
    assert kept.durations == alone.durations
    assert (kept.swing_a.profile, kept.swing_b.profile) == (alone.swing_a.profile,
                                                            alone.swing_b.profile)


def test_polish_refusals(arm: nonholo.UnderactuatedRobot, polished: nonholo.Plan) -> None:
    with pytest.raises(nonholo.InputError, match="polish"):
        nonholo.plan(arm, [0.0, 0.0], [1.0, 1.0], polish="yes")
    with pytest.raises(nonholo.InputError, match="start_rate"):
        nonholo.plan(arm, [0.0, 0.0], [1.0, 1.0], start_rate=0.3, polish=True)
    with pytest.raises(nonholo.InputError, match="nodes"):
        PolishOptions(nodes=2)
    for bad in (-1, 1.5, True):
        with pytest.raises(nonholo.InputError, match="postures"):
            PolishOptions(postures=bad)  # type: ignore[arg-type]
    with pytest.raises(nonholo.InputError, match="already"):
        polish_plan(polished)
    with pytest.raises(nonholo.InputError, match="Sec. 4"):
        simulate(polished, "feedback")


def test_plan_file_and_closed_loop(polished: nonholo.Plan, tmp_path) -> None:
    from nonholo.planfile import PlanFile

    path = PlanFile.from_plan(polished, 500.0).save(tmp_path / "p.npz")
    back = PlanFile.load(path)
    assert back.kind == "polished" and back.durations[0] == pytest.approx(
        polished.durations.total)
    np.testing.assert_allclose(back.samples.q[-1], polished.goal_unwrapped, atol=1e-9)
    # The closed loop runs the polished motion and lands on a heavier arm.
    sim = simulate(polished, mass_error=0.05)
    assert sim.final_error <= 5e-3 and sim.final_rate <= 5e-3


def test_cli_polish(tmp_path) -> None:
    cmd = [sys.executable, "-m", "nonholo.cli", "plan", "--robot", "planar_2r", "--start", "0",
           "0", "--goal", "0.524", "1.571", "--optimize-profiles", "--polish", "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, check=True)
    summary = json.loads(out.stdout)
    assert summary["kind"] == "polished" and summary["durations"]["total"] <= 1.80
    assert summary["polish"]["accepted"] is True
    bad = subprocess.run(cmd[:-2] + ["--polish-nodes", "1"], capture_output=True, text=True,
                         cwd=tmp_path)
    assert bad.returncode == 2 and "nodes" in bad.stderr and "Traceback" not in bad.stderr
    for extra, word in ((["--polish-postures", "-1"], "postures"),
                        (["--polish-postures", "2"], "add --polish")):
        args = cmd[:-2] + extra if word == "postures" else \
            [c for c in cmd if c not in ("--polish", "--json")] + extra
        bad = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path)
        assert bad.returncode == 2 and word in bad.stderr and "Traceback" not in bad.stderr


def test_a_constraint_of_ones_own_keeps_the_exact_plan(arm: nonholo.UnderactuatedRobot) -> None:
    """The solve holds the planner's limits; a constraint it does not know is not dropped
    silently: the exact plan stays, and says why."""

    class Workspace(nonholo.Constraint):
        name = "workspace"

    p = nonholo.plan(arm, [0.0, 0.0], [1.0, -2.0], constraints=[Workspace()], polish=True)
    assert p.kind == "exact" and p.polish is not None and not p.polish.accepted
    assert "Workspace" in p.polish.reason


def test_mujoco_replays_the_polished_motion(polished: nonholo.Plan) -> None:
    """A second engine, reading the URDF itself: the polished torques of a 1 kHz file replayed
    in MuJoCo (each held over its 0.1 ms step, as MuJoCo does) end where Pinocchio's replay
    does; with the active joints servoed along the file, on the goal. (Open loop, the hold's
    lag, amplified by this sensitive motion, leaves a few mrad.)"""
    pytest.importorskip("mujoco", reason="MuJoCo is the optional extra nonholo[mujoco]")
    from nonholo.mjcf import replay
    from nonholo.planfile import PlanFile

    file = PlanFile.from_plan(polished, 1000.0)
    a = replay(polished.robot, file, engine="mujoco")
    b = replay(polished.robot, file, engine="pinocchio")
    assert abs(a.final_passive_error - b.final_passive_error) <= 1e-6, (a, b)
    c = replay(polished.robot, file, engine="mujoco", closed_loop=True)
    assert c.final_error <= 1e-4 and c.final_rate <= 5e-3, c


def test_a_polished_motion_through_an_obstacle_is_refused() -> None:
    """The clearance is checked on the polished motion like on any plan: a ball where the
    polished motion passes, clear of the exact plan, leaves the exact plan in place."""
    from pathlib import Path

    from nonholo.collision import CollisionWorld, Scene, sphere

    import pinocchio as pin

    arm = nonholo.load(urdf=Path(__file__).parent / "data" / "planar_2r_collision.urdf")
    goal = [2.5, 3.0]
    exact = nonholo.plan(arm, [0.0, 0.0], goal, optimize_profiles=True)
    fast = polish_plan(exact)
    assert fast.kind == "polished"
    data = arm.model.createData()

    def tip(theta: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(arm.model, data, arm.configuration(theta[None])[:, 0])
        return data.oMi[2].act(np.array([0.3, 0.0, 0.0]))

    def closest(plan: nonholo.Plan, world: CollisionWorld) -> float:
        t = np.linspace(0.0, plan.durations.total, 2001)
        d = world.distances(plan.sample(t).q)
        return float(d[:, [i for i, p in enumerate(world.pairs) if "ball" in p]].min())

    for t in np.linspace(0.05, 0.95, 37) * fast.durations.total:
        at = tip(fast.sample(np.array([t])).q[0])
        if np.linalg.norm(at[:2]) < 0.36:  # within link 1's sweep: the exact plan's too
            continue
        ball = sphere(0.008, at, name="ball")
        world = CollisionWorld(arm, Scene(obstacles=(ball,)))
        if closest(exact, world) > 0.012:
            break
    else:
        pytest.skip("the polished motion stays near the exact plan's path everywhere")
    assert closest(fast, world) < 0.0
    p = nonholo.plan(arm, [0.0, 0.0], goal, optimize_profiles=True,
                     scene=Scene(obstacles=(ball,)), polish=True)
    # The solve does not see the ball (the clearance is checked after it): refused.
    assert p.kind == "exact" and p.polish is not None and not p.polish.accepted
    assert "ball" in p.polish.reason and "clearance" in p.polish.reason
    assert p.check is not None and p.check.clearance >= 0.01


def test_a_map_refuses_the_polish() -> None:
    """A map's cells are exact plans: polish is not one of its keywords (never dropped)."""
    spec = nonholo.RobotSpec("planar_2r")
    with pytest.raises(nonholo.InputError, match="polish"):
        nonholo.feasibility_map(spec, [0.0, 0.0], {"joint1": np.array([0.5, 1.0]),
                                                    "joint2": np.array([0.5, 1.0])}, polish=True)
