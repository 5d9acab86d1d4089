"""Plans leave nonholo: replayed in MuJoCo (a second engine reading the URDF itself), exported
as an MJCF that MuJoCo simulates, and as a ROS 2 JointTrajectory that reads back."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli, two_link, write_urdf

import nonholo
from nonholo.constants import PAPER_GOAL, PAPER_START
from nonholo.planfile import PlanFile

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is the optional extra nonholo[mujoco]")

from nonholo.mjcf import export_mjcf, mujoco_model, replay, simulate_mjcf  # noqa: E402
from nonholo.trajectory import joint_trajectory, read_trajectory, write_trajectory  # noqa: E402

#: name -> robot, start, goal, the file's rate (Hz): fast enough that the linear torques land.
CASES = {
    "fig5": (dict(robot="planar_2r", passive="joint2"), list(PAPER_START), list(PAPER_GOAL),
             10000.0),
    "planar_3r": (dict(robot="planar_3r"), [0.0, 0.0, 0.0], [0.6, -0.4, 1.2], 10000.0),
    "ur5": (dict(robot="ur5", passive="elbow_joint", gravity=False), [0.0] * 6,
            [0.4, -0.3, 1.0, 0.2, -0.2, 0.1], 1000.0),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    kw, start, goal, rate = CASES[request.param]
    arm = nonholo.load(**kw)
    p = nonholo.plan(arm, start, goal, replay_rate=rate, scene=None)  # UR5's zeros: on the table
    return arm, p, PlanFile.from_plan(p, rate)


def test_mujoco_replay_lands_within_1e_4(case) -> None:
    arm, p, file = case
    r = replay(arm, file, engine="mujoco")
    assert r.final_error <= 1e-4 and r.final_rate <= 1e-3, r
    assert r.passive_damping == 0.0 and not r.damping


def test_mujoco_and_pinocchio_agree(case) -> None:
    """Two engines, one reading the URDF itself: the same replay ends at the same place."""
    arm, p, file = case
    a = replay(arm, file, engine="mujoco")
    b = replay(arm, file, engine="pinocchio")
    assert abs(a.final_passive_error - b.final_passive_error) <= 1e-6, (a, b)


def test_a_wrong_plan_misses_in_mujoco(case) -> None:
    """The replay has teeth: the torques 1 % off miss by far more than a plan's error."""
    import dataclasses

    arm, p, file = case
    smp = dataclasses.replace(file.samples, tau=file.samples.tau * 1.01)
    r = replay(arm, dataclasses.replace(file, samples=smp))
    assert r.final_error > 1e-3, r


def test_mujocos_model_has_our_inertia_and_armature() -> None:
    arm = nonholo.load("talos_arm", passive="arm_left_4_joint", gravity=False,
                       lock={"gripper_left_joint": 0.0})
    eng = mujoco_model(arm)
    data = mujoco.MjData(eng.model)
    th = arm.sample_angles(1, seed=3)[0]
    data.qpos[eng.qpos] = th
    mujoco.mj_forward(eng.model, data)
    M = np.zeros((eng.model.nv, eng.model.nv))
    mujoco.mj_fullM(eng.model, data, M)
    np.testing.assert_allclose(M[np.ix_(eng.dof, eng.dof)], arm.mass_matrix(th), atol=1e-9)
    assert eng.model.njnt == arm.n  # the locked gripper is a fixed joint in MuJoCo


def test_damping_on_the_passive_joint_is_flagged(tmp_path: Path, capfd) -> None:
    body = two_link(extra2='<dynamics damping="0.05" friction="0.01"/>')
    path = write_urdf(tmp_path, "damped", body)
    arm = nonholo.load(urdf=path, passive="j2")
    p = nonholo.plan(arm, [0.0, 0.0], [0.5, 1.5])
    out = tmp_path / "p.npz"
    file = PlanFile.from_plan(p, 1000.0)
    file.save(out)
    r = replay(arm, file)
    assert r.passive_damping == pytest.approx(0.05) and r.passive_friction == pytest.approx(0.01)
    assert r.final_error > 1e-3  # the damping the method assumes away: the plan misses
    code, text, _ = run_cli(["verify", str(out), "--urdf", str(path), "--passive", "j2"], capfd)
    assert code == 0 and "warning: the passive joint 'j2' has damping 0.05" in text


def test_exported_mjcf_loads_and_lands(case, tmp_path: Path) -> None:
    arm, p, file = case
    path, _ = export_mjcf(arm, tmp_path / "arm.xml", file, key_rate=20.0)
    model = mujoco.MjModel.from_xml_path(str(path))
    motors = [model.actuator(i).name for i in range(model.nu)]
    assert motors == [f"motor_{arm.joint_names[i]}" for i in arm.a]  # none on the passive joint
    assert model.nkey == int(np.floor(p.durations.total * 20.0 - 1e-9)) + 2
    smp = file.samples
    end = simulate_mjcf(path, smp.tau[:, arm.a], smp.t, arm.joint_names, smp.q[0], smp.dq[0])
    assert np.abs(end - smp.q[-1]).max() <= 1e-4


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_joint_trajectory_round_trips(paper_plan, tmp_path: Path, suffix: str) -> None:
    file = PlanFile.from_plan(paper_plan, 200.0)
    arm = paper_plan.robot
    path = write_trajectory(joint_trajectory(file, arm.passive_name), tmp_path / f"t{suffix}")
    back = read_trajectory(path)
    assert back["joint_names"] == arm.active_names and arm.passive_name not in back["joint_names"]
    t = np.array([pt["time_from_start"]["sec"] + 1e-9 * pt["time_from_start"]["nanosec"]
                  for pt in back["points"]])
    np.testing.assert_allclose(t, file.samples.t, atol=1e-9)
    smp = file.samples  # the message carries the plan's samples ...
    for key, arr in (("positions", smp.q), ("velocities", smp.dq), ("accelerations", smp.ddq),
                     ("effort", smp.tau)):
        got = np.array([pt[key] for pt in back["points"]])
        np.testing.assert_allclose(got, arr[:, arm.a], rtol=1e-15, atol=0, err_msg=key)
    # ... which are the plan's positions at each time_from_start
    np.testing.assert_allclose([pt["positions"] for pt in back["points"]],
                               paper_plan.sample(t).q[:, arm.a], atol=1e-9)


def test_export_cli_writes_all_three(tmp_path: Path, capfd) -> None:
    plan_file = tmp_path / "p.npz"
    code, _, _ = run_cli(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
                          "1.571", "--out", str(plan_file)], capfd)
    assert code == 0
    code, out, _ = run_cli(["export", str(plan_file), "--robot", "planar_2r", "--mjcf",
                            str(tmp_path / "a.xml"), "--controls", str(tmp_path / "c.csv"),
                            "--trajectory", str(tmp_path / "t.json"), "--rate", "50"], capfd)
    assert code == 0 and out.count("wrote") == 3
    msg = json.loads((tmp_path / "t.json").read_text())
    assert msg["joint_names"] == ["joint1"] and len(msg["points"]) > 100
    ctrl = np.loadtxt(tmp_path / "c.csv", delimiter=",", skiprows=1)
    assert ctrl.shape[1] == 2
    code, _, err = run_cli(["export", str(plan_file), "--robot", "planar_3r", "--mjcf",
                            str(tmp_path / "b.xml")], capfd)
    assert code == 2 and "joints" in err  # another robot's file is refused by name


def test_a_file_of_another_passive_joint_is_refused(tmp_path: Path, capfd) -> None:
    plan_file = tmp_path / "p3.npz"
    code, _, _ = run_cli(["plan", "--robot", "planar_3r", "--start", "0", "0", "0", "--goal",
                          "0.6", "-0.4", "1.2", "--out", str(plan_file)], capfd)
    assert code == 0
    for cmd in (["verify", str(plan_file)], ["export", str(plan_file), "--trajectory",
                                              str(tmp_path / "t.json")]):
        code, _, err = run_cli([*cmd, "--robot", "planar_3r", "--passive", "joint2"], capfd)
        assert code == 2 and "passive joint is 'joint3'" in err, err


def test_geometry_for_display_adds_no_mass(tmp_path: Path) -> None:
    """A link with collision geometry and no <inertial>: MuJoCo must not give it the mass of
    its geometry (the URDF's inertias only), or the exported arm is another arm."""
    body = two_link() + (
        '  <joint name="tip_fix" type="fixed">\n    <parent link="l2"/>\n    <child link="tip"/>\n'
        '    <origin xyz="0.3 0 0" rpy="0 0 0"/>\n  </joint>\n'
        '  <link name="tip">\n    <collision>\n      <geometry><box size="0.1 0.1 0.1"/></geometry>'
        '\n    </collision>\n  </link>\n')
    arm = nonholo.load(urdf=write_urdf(tmp_path, "tipped", body), passive="j2")
    eng = mujoco_model(arm, geometry=True)
    assert float(eng.model.body_mass.sum()) == pytest.approx(2.0)
