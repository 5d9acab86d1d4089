"""n-DOF planning (issue 3): URDF limits, locked joints, passive joints anywhere, the search."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import nonholo
from nonholo.cli import main
from nonholo.constants import PAPER_GOAL, PAPER_START
from nonholo.constraints import make_constraints
from nonholo.problem import Problem

UR5_GOAL = [0.4, -0.3, 1.0, 0.2, -0.2, 0.1]
SHIPPED = Path(__file__).resolve().parents[1] / "urdf"


def assert_verified(p: nonholo.Plan) -> None:
    assert p.check is not None
    assert p.check.final_error < 1e-4, p.check
    assert p.check.final_rate < 1e-3, p.check
    assert p.check.residual_max < 1e-4, p.check
    assert p.durations.total <= p.search.best_grid_total + 1e-12


def assert_within_limits(p: nonholo.Plan, rate: float = 2000.0) -> nonholo.Samples:
    """Position, velocity, acceleration and torque limits hold at every sample."""
    r, lim = p.robot, p.constraints
    smp = p.sample_rate(rate)
    assert np.all(smp.q >= lim.lower - 1e-12) and np.all(smp.q <= lim.upper + 1e-12)
    assert np.all(np.abs(smp.dq) <= lim.velocity * (1 + 1e-9) + 1e-12)
    assert np.all(np.abs(smp.ddq[:, r.a]) <= lim.acceleration * (1 + 1e-9))
    assert np.all(np.abs(smp.tau[:, r.a]) <= lim.torque * (1 + 1e-6))
    return smp


@pytest.fixture(scope="module")
def ur5_plan() -> nonholo.Plan:
    arm = nonholo.load("ur5", passive="elbow_joint", gravity=False)
    return nonholo.plan(arm, np.zeros(6), UR5_GOAL, scene=None)  # zeros: on the table


def test_ur5_elbow_passive_plan_is_verified_and_within_limits(ur5_plan):
    assert_verified(ur5_plan)
    smp = assert_within_limits(ur5_plan)
    # the UR5's elbow has limits ±π: the passive joint may not wrap, so turns = 0
    assert np.isfinite(ur5_plan.constraints.upper[2]) and ur5_plan.turns == 0
    np.testing.assert_allclose(smp.q[-1], UR5_GOAL, atol=1e-7)
    assert ur5_plan.search.feasible >= 1 and ur5_plan.search.candidates == 256


def test_panda_with_locked_fingers():
    lock = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    arm = nonholo.load("panda", passive="panda_joint4", gravity=False, lock=lock)
    assert arm.n == 7 and "panda_finger_joint1" not in arm.joint_names
    p = nonholo.plan(arm, [0, 0, 0, -1.5, 0, 1.5, 0], [0.3, 0.2, -0.2, -1.0, 0.2, 1.7, 0.3])
    assert_verified(p)
    assert_within_limits(p)


def test_ur5_lock_through_the_cli(capsys):
    """--lock keeps three joints of the UR5; the plan is for the other three."""
    code = main(["plan", "--robot", "ur5", "--passive", "elbow_joint", "--gravity", "off",
                 "--floor", "none", "--lock", "wrist_1_joint=0", "wrist_2_joint=0", "wrist_3_joint=0",
                 "--start", "0", "0", "0", "--goal", "0.4", "-0.3", "1.0", "--json"])
    assert code == 0
    import json
    out = json.loads(capsys.readouterr().out)
    assert out["joints"] == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"]
    assert out["check"]["final_error"] < 1e-4


def test_passive_middle_joint_plan():
    arm = nonholo.load("planar_3r_middle")
    assert arm.passive_name == "joint2" and arm.p == 1
    p = nonholo.plan(arm, [0, 0, 0], [0.6, 1.2, -0.4])
    assert_verified(p)


def test_refined_matches_dense_grid_on_planar_2r(planar_2r, paper_plan):
    """The default search's θ_am is no worse than a grid 10x denser than the paper's over the
    whole ±π (full integrator), and within 2e-4 s of a 1e-5 rad grid around it: the optimum
    sits where the free rotation vanishes, an edge no coarse grid lands on, and the search
    stops just short of it (1e-4 rad at the closest)."""
    dense = nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, verify=False,
                         search_options=nonholo.SearchOptions(mode="grid", step=np.pi / 1800))
    assert dense.search.candidates == 3600
    assert paper_plan.durations.total <= dense.durations.total + 1e-9
    problem = Problem(planar_2r, np.array(PAPER_START), np.array(PAPER_GOAL),
                      make_constraints(planar_2r, 4 * np.pi), paper_plan.integrator)
    theta = paper_plan.intermediate[0] + np.arange(-500, 501) * 1e-5
    local = problem.total(theta[:, None])
    assert local.min() - 1e-9 <= paper_plan.durations.total <= local.min() + 2e-4


def test_velocity_limit_bounds_kappa(planar_2r):
    p = nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, velocity_limits=[0.5, 100.0])
    assert_verified(p)
    smp = assert_within_limits(p, 5000.0)
    assert np.abs(smp.dq[:, 0]).max() == pytest.approx(0.5, rel=1e-3)  # the limit binds
    assert p.durations.total > 2.6


def test_torque_limit_bounds_kappa(planar_2r):
    """τ = κ² T + G: the closed-form bound keeps |τ_a| within 0.05 N m and is reached."""
    free = nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, torque_limits=None, verify=False)
    peak_free = np.abs(free.sample_rate(2000.0).tau[:, 0]).max()
    limit = 0.5 * peak_free
    p = nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, torque_limits=limit)
    assert_verified(p)
    smp = assert_within_limits(p, 5000.0)
    assert np.abs(smp.tau[:, 0]).max() == pytest.approx(limit, rel=1e-3)
    assert p.durations.total > free.durations.total


def _bounded_2r(tmp_path: Path, lower: float, upper: float) -> Path:
    text = (SHIPPED / "planar_2r.urdf").read_text()
    head, sep, tail = text.partition('<joint name="joint2" type="continuous">')
    tail = tail.replace('<limit effort="0" velocity="100"/>',
                        f'<limit effort="0" velocity="100" lower="{lower}" upper="{upper}"/>', 1)
    path = tmp_path / "bounded_2r.urdf"
    path.write_text(head + '<joint name="joint2" type="revolute">' + tail)
    return path


def test_passive_position_limits_hold_along_the_plan(tmp_path):
    arm = nonholo.load(urdf=_bounded_2r(tmp_path, -0.3, 2.0))
    assert arm.upper[1] == 2.0
    p = nonholo.plan(arm, PAPER_START, PAPER_GOAL)
    assert_verified(p)
    smp = assert_within_limits(p, 5000.0)
    assert smp.q[:, 1].min() >= -0.3 and smp.q[:, 1].max() <= 2.0 and p.turns == 0


def test_passive_limits_that_no_posture_respects_give_no_plan(tmp_path):
    arm = nonholo.load(urdf=_bounded_2r(tmp_path, -0.01, 1.6))
    with pytest.raises(nonholo.NoPlanError, match="limits"):
        nonholo.plan(arm, PAPER_START, PAPER_GOAL)


def test_goal_outside_limits_is_refused(tmp_path):
    arm = nonholo.load(urdf=_bounded_2r(tmp_path, -0.3, 1.0))
    with pytest.raises(nonholo.InputError, match="outside its limits"):
        nonholo.plan(arm, PAPER_START, PAPER_GOAL)


def test_search_is_deterministic_for_a_seed():
    arm = nonholo.load("planar_3r")
    a = nonholo.plan(arm, [0, 0, 0], [0.6, -0.4, 1.2], verify=False,
                     search_options=nonholo.SearchOptions(seed=3))
    b = nonholo.plan(arm, [0, 0, 0], [0.6, -0.4, 1.2], verify=False,
                     search_options=nonholo.SearchOptions(seed=3))
    np.testing.assert_array_equal(a.intermediate, b.intermediate)
    assert a.search.candidates == 256 and 0 < a.search.feasible <= 256


@pytest.mark.parametrize("family", [None, nonholo.BangBang])
def test_search_alternatives_keep_the_answer(planar_2r, family):
    """``search(..., alternatives=True)`` (the polish's posture seeds) returns the same answer
    as without, and the best plan of each side of the start and goal: each on its own side,
    each exact when integrated again on its own."""
    from nonholo.search import SearchOptions, ranking_integrator, search

    goal = np.array([1.0714, 0.0])
    profiles = (nonholo.CYCLOID,) * 2 if family is None else (family(), family())

    def problem() -> Problem:
        p = Problem(planar_2r, np.array(PAPER_START), goal,
                    make_constraints(planar_2r, 4 * np.pi), nonholo.RK4(), profiles=profiles)
        p.ranking = ranking_integrator(p, SearchOptions())
        return p

    plain = search(problem(), SearchOptions(), family)
    p = problem()
    sided = search(p, SearchOptions(), family, alternatives=True)
    assert not plain.alternatives
    assert np.array_equal(plain.mid, sided.mid)
    assert sided.conn.total[0] == plain.conn.total[0]
    lo, hi = sorted((PAPER_START[0], goal[0]))
    sides = [0 if f.mid[0] < lo else 2 if f.mid[0] > hi else 1 for f in sided.alternatives]
    assert len(sides) >= 2 and len(set(sides)) == len(sides)
    for f in sided.alternatives:  # its own profiles (optimised with a family)
        (e,) = p.ends_many([(f.mid[None], *f.profiles)], table=True)
        assert p.connect(e).total[0] == pytest.approx(f.conn.total[0], rel=1e-9)
