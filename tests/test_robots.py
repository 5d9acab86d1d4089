"""Real robots as users load them: the loader's model, limits that hold on the sampled motion,
refusals that name their reasons, inputs never dropped, and what `nonholo robots` lists."""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import run_cli, two_link, write_urdf

import nonholo
from nonholo.check import held, limit_excess
from nonholo.cli import build_parser
from nonholo.constraints import ConstraintSet, VelocityLimit
from nonholo.robots import plannable_arms


def erd_model(name: str, lock: dict[str, float] | None = None) -> pin.Model:
    """The model example-robot-data's own loader builds, locked like ours."""
    import example_robot_data

    model = example_robot_data.load(name).model
    if lock:
        ids = [model.getJointId(j) for j in lock]
        q = pin.neutral(model)
        model = pin.buildReducedModel(model, ids, q)
    return model


@pytest.fixture(scope="module")
def talos() -> nonholo.UnderactuatedRobot:
    return nonholo.load("talos_arm", passive="arm_left_4_joint", gravity=False,
                        lock={"gripper_left_joint": 0.0})


def test_the_model_is_the_loaders_armature_included(talos) -> None:
    ref = erd_model("talos_arm", {"gripper_left_joint": 0.0})
    np.testing.assert_allclose(np.asarray(talos.model.armature), np.asarray(ref.armature))
    assert np.asarray(talos.model.armature).max() == pytest.approx(0.1)
    theta = talos.sample_angles(3, seed=4)
    for th in theta:  # M(θ) in every block, against the loader's model
        q = talos.configuration(th)
        M = pin.crba(ref, ref.createData(), q)
        np.testing.assert_allclose(talos.mass_matrix(th), np.triu(M) + np.triu(M, 1).T,
                                   atol=1e-12)


def test_a_plan_leaves_no_torque_on_the_passive_joint_of_the_loaders_model(talos) -> None:
    """The plan is physics on the robot's own model (RNEA of example-robot-data's model on the
    planned motion at 1 kHz): no torque on the passive joint, limits held."""
    start = np.zeros(6)
    goal = np.array([0.3, -0.2, -0.5, 0.3, -0.2, 0.1])
    p = nonholo.plan(talos, start, goal, scene=None)  # hanging from the torso: no floor
    ref = erd_model("talos_arm", {"gripper_left_joint": 0.0})
    ref.gravity = pin.Motion.Zero()  # as planned: gravity off
    data = ref.createData()
    smp = p.sample_rate(1000.0)
    tau_p = [pin.rnea(ref, data, talos.configuration(q), dq, ddq)[talos.p]
             for q, dq, ddq in zip(smp.q, smp.dq, smp.ddq)]
    assert np.abs(tau_p).max() <= 1e-3
    assert limit_excess(p)[0] <= 1.0 + 1e-9


def test_armature_of_a_urdf_file_enters_m(tmp_path: Path) -> None:
    path = write_urdf(tmp_path, "arm", two_link())
    bare = nonholo.load(urdf=path, passive="j2")
    geared = nonholo.load(urdf=path, passive="j2", armature={"j2": 0.02})
    th = np.array([0.3, 0.7])
    np.testing.assert_allclose(geared.mass_matrix(th) - bare.mass_matrix(th),
                               np.diag([0.0, 0.02]), atol=1e-12)
    every = nonholo.load(urdf=path, passive="j2", armature=0.01)
    np.testing.assert_allclose(np.asarray(every.model.armature), [0.01, 0.01])
    # the passive joint's rotor changes the passive dynamics, hence the plan
    a = nonholo.plan(bare, [0, 0], [0.5, 1.5], verify=False)
    b = nonholo.plan(geared, [0, 0], [0.5, 1.5], verify=False)
    assert abs(a.durations.total - b.durations.total) > 1e-3
    with pytest.raises(nonholo.InputError, match="no joint 'nope'"):
        nonholo.load(urdf=path, passive="j2", armature={"nope": 0.1})
    with pytest.raises(nonholo.InputError, match=">= 0"):
        nonholo.load(urdf=path, passive="j2", armature=-1.0)


def test_cli_armature_is_used_not_dropped(tmp_path: Path, capfd) -> None:
    path = write_urdf(tmp_path, "arm", two_link())
    base = ["plan", "--urdf", str(path), "--passive", "j2", "--start", "0", "0", "--goal",
            "0.5", "1.5", "--json"]
    import json

    code, out, _ = run_cli(base, capfd)
    plain = json.loads(out)["durations"]["total"]
    code2, out2, _ = run_cli(base + ["--armature", "j2=0.02"], capfd)
    assert code == code2 == 0 and json.loads(out2)["durations"]["total"] != plain
    code, _, err = run_cli(base + ["--armature", "j2=heavy"], capfd)
    assert code == 2 and "--armature" in err


def test_limits_hold_along_the_sampled_motion(paper_plan) -> None:
    """A plan whose sampled motion passes a limit between the points it was bounded at is
    slowed down until it holds: both factors alike, so Eq. 11 and exactness stay."""
    r = paper_plan.robot
    peak = np.abs(paper_plan.sample_rate(2000.0).dq).max(axis=0)
    cons = ConstraintSet(r, tuple(c if not isinstance(c, VelocityLimit)
                                  else VelocityLimit(0.97 * peak) for c in paper_plan.constraints))
    tight = dataclasses.replace(paper_plan, constraints=cons, check=None)
    factor, name = limit_excess(tight)
    assert factor == pytest.approx(1 / 0.97, rel=1e-3) and name.startswith("velocity")
    slowed = held(tight)
    assert np.all(np.abs(slowed.sample_rate(2000.0).dq) <= 0.97 * peak * (1 + 1e-8))
    assert slowed.kappa_a / slowed.kappa_b == pytest.approx(
        paper_plan.kappa_a / paper_plan.kappa_b, rel=1e-12)
    assert nonholo.check.passes(nonholo.verify(slowed))


def test_a_slow_plan_says_why(planar_2r, caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="nonholo"):
        p = nonholo.plan(planar_2r, [0, 0], [0.524, 1.571], velocity_limits=[10.0, 0.2])
    assert p.durations.total > 60.0
    assert p.binding["swing_a"] == "velocity of joint2 (passive)"
    assert any("velocity of joint2 (passive)" in r.getMessage() for r in caplog.records), [
        r.getMessage() for r in caplog.records]


def test_refusal_counts_its_reasons(tmp_path: Path) -> None:
    """A passive joint held to ±0.02 rad: the candidates are ruled out by its limits (or the
    sign condition), and the refusal says how many for each reason."""
    body = two_link("revolute", effort2=0.0).replace('lower="-1" upper="1"',
                                                     'lower="-0.02" upper="0.02"')
    arm = nonholo.load(urdf=write_urdf(tmp_path, "tight", body), passive="j2")
    assert arm.upper[1] == pytest.approx(0.02)
    with pytest.raises(nonholo.NoPlanError) as info:
        nonholo.plan(arm, [0.0, 0.0], [1.0, 0.01],
                     search_options=nonholo.SearchOptions(mode="grid"))
    msg = str(info.value)
    assert "position limits" in msg or "through its limits" in msg, msg
    counts = [int(part.strip().split()[0]) for part in msg.split(": ", 1)[1].split(";")[:-1]]
    assert sum(counts) == 360, msg


def test_repeated_options_keep_every_value() -> None:
    args = build_parser().parse_args(
        ["plan", "--robot", "panda", "--lock", "panda_finger_joint1=0", "--lock",
         "panda_finger_joint2=0", "--start", "0", "0", "0", "--start", "0", "--goal", "1",
         "--goal", "2", "--max-acc", "1", "--max-acc", "2"])
    assert args.lock == ["panda_finger_joint1=0", "panda_finger_joint2=0"]
    assert args.start == [0.0] * 4 and args.goal == [1.0, 2.0] and args.max_acc == [1.0, 2.0]
    default = build_parser().parse_args(["plan", "--robot", "x", "--start", "0", "--goal", "1"])
    assert default.max_acc == [4 * np.pi] and default.torque_limits == ["urdf"]


def test_map_says_the_start_was_left_out(tmp_path: Path, capfd) -> None:
    code, out, _ = run_cli(["map", "--robot", "planar_2r", "--start", "0", "0", "--grid",
                            "joint1=0:1:0.5", "joint2=-1:1:1", "--csv", str(tmp_path / "m.csv"),
                            "--workers", "1"], capfd)
    assert code == 0 and "8 goals (9 grid points, 1 of them the start, left out)" in out


def test_the_urdf_actually_loaded_is_named() -> None:
    assert nonholo.load("ur3", passive="elbow_joint", gravity=False).name == \
        "ur3 (ur5_robot.urdf)"
    assert nonholo.load("ur5", passive="elbow_joint", gravity=False).name == "ur5"


def test_a_path_is_accepted_where_a_name_is(tmp_path: Path) -> None:
    path = write_urdf(tmp_path, "arm", two_link())
    assert nonholo.load(str(path), passive="j2").joint_names == ["j1", "j2"]
    assert nonholo.load(path, passive="j2").n == 2


def test_a_fixed_base_arm_behind_a_free_flyer_loader_plans() -> None:
    arm = nonholo.load("so100", passive="elbow_flex", gravity=False,
                       lock={"gripper": 0.0})
    mid = np.where(np.isfinite(arm.lower), 0.5 * (arm.lower + arm.upper), 0.0)
    p = nonholo.plan(arm, mid, mid + [0.3, -0.3, 0.4, 0.2, 0.1])
    assert nonholo.check.passes(p.check)


def test_a_legged_robot_is_refused_by_name() -> None:
    with pytest.raises(nonholo.UnsupportedRobotError, match="floating base"):
        nonholo.load("solo12", passive="FL_KFE", gravity=False)


def test_robots_lists_the_arms_that_can_be_planned(capfd) -> None:
    arms = {a.name: a for a in plannable_arms()}
    assert {"ur5", "panda", "kinova", "talos_arm", "so100"} <= set(arms)
    assert not {"solo12", "talos", "anymal", "go1"} & set(arms)
    assert set(arms["panda"].lock) == {"panda_finger_joint1", "panda_finger_joint2"}
    for a in arms.values():  # each suggestion loads, with its locks, gravity off
        arm = nonholo.load(a.name, passive=a.passive, gravity=False,
                           lock={j: 0.0 for j in a.lock})
        assert arm.joint_names == list(a.joints)
    code, out, _ = run_cli(["robots"], capfd)
    assert code == 0 and "planar_2r" in out and "--passive elbow_joint" in out
    assert "--lock panda_finger_joint1=0 panda_finger_joint2=0" in out


def test_html_replays_do_not_advertise_a_server(tmp_path: Path, capfd) -> None:
    code, out, err = run_cli(["demo", "--html", str(tmp_path / "d.html")], capfd)
    assert code == 0 and "You can open the visualizer" not in out + err


def test_a_file_named_like_a_robot_does_not_hijack_it(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ur5").write_text("not a urdf")
    assert nonholo.load("ur5", passive="elbow_joint", gravity=False).name == "ur5"


def test_min_free_longer_than_a_turn_waits_as_many_turns(planar_2r) -> None:
    p = nonholo.plan(planar_2r, [0, 0], [0.524, 1.571], verify=False,
                     search_options=nonholo.SearchOptions(min_free=10.0))
    assert p.durations.free >= 10.0 - 1e-9


@pytest.mark.parametrize("argv, needle", [
    (["--seed", "-1"], "seed"),
    (["--rate", "1e14", "--out", "{tmp}/x.npz"], "--rate"),
])
def test_more_bad_plan_inputs_are_one_line_refusals(argv, needle, tmp_path, capfd) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, out, err = run_cli(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal",
                              "0.5", "1", *argv], capfd)
    assert code == 2 and needle in err and "Traceback" not in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("grid", ["joint1=0:1:1/0", "joint1=0:1e12:1e-9"])
def test_bad_map_axes_are_one_line_refusals(grid, tmp_path, capfd) -> None:
    code, _, err = run_cli(["map", "--robot", "planar_2r", "--start", "0", "0", "--grid", grid,
                            "joint2=-1:1:1", "--csv", str(tmp_path / "m.csv"), "--workers", "1"],
                           capfd)
    assert code == 2 and "--grid" in err and len(err.splitlines()) == 1
