"""Every refusal of the library API: the typed exception (nonholo.errors) and a message that
names the problem.

Cheap by design: every case is refused before any planning, except the one NoPlanError case,
which runs the paper's one-joint grid search with a coarse RK4 (about 0.3 s).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nonholo
from nonholo.errors import (
    GravityOnPassiveError,
    InputError,
    IntegrableConstraintError,
    NonholoError,
    NoPlanError,
    NotRevoluteError,
    PassiveJointError,
    RobotLoadError,
    UnsupportedRobotError,
)
from nonholo.integrate import RK4
from nonholo.output import check_output_path, write_samples
from nonholo.constraints import make_constraints
from nonholo.robots import load, load_urdf, read_urdf
from helpers import _joint, _link, _robot, refused, two_link


def check_limits(arm, acc):
    """The active acceleration limits as the planner takes them."""
    return make_constraints(arm, acc).acceleration

SHIPPED_2R = Path(__file__).resolve().parents[1] / "urdf" / "planar_2r.urdf"

UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
              "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]


# ----------------------------------------------------------------------------- URDF builders
# Chains from helpers.py, written to files.

def _write(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / f"{name}.urdf"
    path.write_text(_robot(name, body))
    return path


@pytest.fixture(scope="module")
def arm() -> nonholo.UnderactuatedRobot:
    return load("planar_2r", passive="joint2")


# ----------------------------------------------------------------------------- the hierarchy

def test_error_hierarchy() -> None:
    for cls in (InputError, RobotLoadError, UnsupportedRobotError, PassiveJointError,
                NoPlanError):
        assert issubclass(cls, NonholoError)
    for cls in (NotRevoluteError, IntegrableConstraintError, GravityOnPassiveError):
        assert issubclass(cls, PassiveJointError)
    assert issubclass(NonholoError, ValueError)
    # the package exports the same classes
    assert nonholo.InputError is InputError and nonholo.NoPlanError is NoPlanError


# ----------------------------------------------------------------------------- loading

def test_unknown_robot_name() -> None:
    msg = refused(RobotLoadError, load, "nosuchrobot")
    assert "unknown robot 'nosuchrobot'" in msg
    assert "planar_2r" in msg and "ur5" in msg  # it says what exists


def test_neither_or_both_robot_and_urdf() -> None:
    assert "exactly one" in refused(RobotLoadError, load)
    assert "exactly one" in refused(RobotLoadError, load, "planar_2r", urdf=SHIPPED_2R)


def test_unknown_passive_joint_name() -> None:
    msg = refused(InputError, load, "planar_2r", passive="elbow")
    assert "no joint 'elbow'" in msg
    assert "joint1, joint2" in msg  # it lists the joints there are


def test_unknown_passive_joint_name_example_robot_data() -> None:
    msg = refused(InputError, load, "ur5", passive="joint2")
    assert "'joint2'" in msg and "shoulder_lift_joint" in msg


def test_missing_urdf_file(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere" / "arm.urdf"
    for call in (lambda: load_urdf(missing, passive="j2"), lambda: load(urdf=missing),
                 lambda: read_urdf(missing)):
        msg = refused(RobotLoadError, call)
        assert "not found" in msg and str(missing) in msg


def test_malformed_urdf_not_xml(tmp_path: Path) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="x"><link name="a"></robot')
    msg = refused(RobotLoadError, load_urdf, path, passive="j2")
    assert "broken.urdf" in msg and "not valid XML" in msg


def test_malformed_urdf_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.urdf"
    path.write_text("")
    msg = refused(RobotLoadError, load_urdf, path, passive="j2")
    assert "empty.urdf" in msg and "not valid XML" in msg


def test_malformed_urdf_root_not_robot(tmp_path: Path) -> None:
    path = tmp_path / "model.urdf"
    path.write_text('<?xml version="1.0"?>\n<sdf version="1.6"><model name="m"/></sdf>\n')
    msg = refused(RobotLoadError, load_urdf, path, passive="j2")
    assert "model.urdf" in msg and "not a URDF" in msg and "<sdf>" in msg


def test_malformed_urdf_bad_number(tmp_path: Path) -> None:
    path = _write(tmp_path, "badnum", two_link().replace('origin xyz="0.3 0 0"',
                                                          'origin xyz="0.3 zero 0"'))
    msg = refused(RobotLoadError, load_urdf, path)
    assert "badnum.urdf" in msg and "zero" in msg


def test_malformed_urdf_missing_parent_link_names_the_link(tmp_path: Path) -> None:
    body = (_joint("j1", "continuous", "nolink", "l1") + _link("l1")
            + _joint("j2", "continuous", "l1", "l2", origin="0.3 0 0", effort=0) + _link("l2"))
    path = _write(tmp_path, "orphan", body)
    msg = refused(RobotLoadError, load_urdf, path)
    assert "nolink" in msg


def test_floating_joint(tmp_path: Path) -> None:
    body = _joint("base_float", "floating", "base_link", "l0") + _link("l0") + two_link().replace(
        '<parent link="base_link"/>', '<parent link="l0"/>')
    path = _write(tmp_path, "floating", body)
    msg = refused(UnsupportedRobotError, load_urdf, path)
    assert "'base_float'" in msg and "floating" in msg


def test_planar_joint(tmp_path: Path) -> None:
    body = two_link() + _joint("slide", "planar", "l2", "l3", origin="0.3 0 0") + _link("l3")
    path = _write(tmp_path, "planar", body)
    msg = refused(UnsupportedRobotError, load_urdf, path)
    assert "'slide'" in msg and "planar joint" in msg
    # read_urdf alone refuses it too (before Pinocchio sees the file)
    assert type(pytest.raises(NonholoError, read_urdf, path).value) is UnsupportedRobotError


def test_prismatic_passive_joint(tmp_path: Path) -> None:
    path = _write(tmp_path, "rp", two_link("prismatic", axis2="1 0 0", effort2=0.0))
    msg = refused(NotRevoluteError, load_urdf, path, passive="j2")
    assert "'j2'" in msg and "prismatic" in msg and "revolute" in msg
    # the same joint found through <limit effort="0">
    assert "prismatic" in refused(NotRevoluteError, load_urdf, path)
    # and through load(urdf=...)
    assert "prismatic" in refused(NotRevoluteError, load, urdf=path, passive="j2")


def test_integrable_first_joint_of_ur5() -> None:
    msg = refused(IntegrableConstraintError, load, "ur5", passive="shoulder_pan_joint",
                  gravity=False)
    assert "'shoulder_pan_joint'" in msg and "integrable" in msg


def test_integrable_first_joint_of_planar_2r() -> None:
    msg = refused(IntegrableConstraintError, load, "planar_2r", passive="joint1")
    assert "'joint1'" in msg and "integrable" in msg


def test_integrable_centre_of_mass_on_passive_axis(tmp_path: Path) -> None:
    path = _write(tmp_path, "com_on_axis", two_link(com2="0 0 0"))
    msg = refused(IntegrableConstraintError, load_urdf, path)  # j2 has effort 0
    assert "'j2'" in msg and "integrable" in msg and "centre of mass" in msg
    # control: the same arm with the centre of mass off the axis loads
    ok = load_urdf(_write(tmp_path, "com_off_axis", two_link()))
    assert ok.passive_name == "j2"


@pytest.mark.parametrize("passive", ["shoulder_lift_joint", "elbow_joint"])
def test_gravity_on_passive_joint(passive: str) -> None:
    msg = refused(GravityOnPassiveError, load, "ur5", passive=passive)
    assert "gravity" in msg and f"'{passive}'" in msg and "N m" in msg
    assert "gravity=False" in msg and "--gravity off" in msg  # it names the way out
    arm = load("ur5", passive=passive, gravity=False)
    assert arm.passive_name == passive and arm.gravity is False
    assert arm.joint_names == UR5_JOINTS


def test_gravity_along_passive_axis_is_accepted() -> None:
    arm = load("planar_2r", passive="joint2")  # gravity along -z, axes along z
    assert arm.passive_name == "joint2"
    assert np.linalg.norm(arm.model.gravity.linear) > 9.0  # kept in the model, but it
    assert arm.gravity is False  # torques no joint of a horizontal arm


def test_mimic_joint_in_model(tmp_path: Path) -> None:
    body = two_link() + _joint("j3", "continuous", "l2", "l3", origin="0.3 0 0",
                               extra='<mimic joint="j1" multiplier="1" offset="0"/>') + _link("l3")
    path = _write(tmp_path, "mimic", body)
    msg = refused(UnsupportedRobotError, load_urdf, path)
    assert "'j3'" in msg and "mimic" in msg and "'j1'" in msg


def test_mimic_on_passive_joint(tmp_path: Path) -> None:
    path = _write(tmp_path, "mimic_p", two_link(extra2='<mimic joint="j1"/>'))
    msg = refused(UnsupportedRobotError, load_urdf, path, passive="j2")
    assert "'j2'" in msg and "mimic" in msg


def test_no_passive_declared(tmp_path: Path) -> None:
    path = _write(tmp_path, "all_active", two_link(effort2=100.0))
    msg = refused(InputError, load_urdf, path)
    assert "all_active.urdf" in msg and "passive" in msg and 'effort="0"' in msg
    assert "none" in msg
    assert load_urdf(path, passive="j2").passive_name == "j2"  # naming it is enough


def test_two_passive_joints_declared(tmp_path: Path) -> None:
    path = _write(tmp_path, "two_zero", two_link().replace('effort="100.0"', 'effort="0"'))
    msg = refused(InputError, load_urdf, path)
    assert "2 do" in msg and "j1" in msg and "j2" in msg


def test_ur5_needs_a_passive_joint() -> None:
    msg = refused(InputError, load, "ur5")
    assert "passive" in msg and "--passive" in msg


def test_planar_2r_needs_no_passive_argument() -> None:
    for arm in (load("planar_2r"), load_urdf(SHIPPED_2R), load(urdf=SHIPPED_2R)):
        assert arm.passive_name == "joint2" and arm.joint_names == ["joint1", "joint2"]


# ----------------------------------------------------------------------------- planning input

@pytest.mark.parametrize("start, goal, which, count", [
    ([0, 0, 0], [0, 1], "start", 3),
    ([0], [0, 1], "start", 1),
    ([0, 0], [1], "goal", 1),
    ([0, 0], [0, 1, 2], "goal", 3),
    ([], [0, 1], "start", 0),
])
def test_wrong_number_of_angles(arm, start, goal, which, count) -> None:
    msg = refused(InputError, nonholo.plan, arm, start, goal)
    assert msg.startswith(f"{which}:")
    assert "expected 2 angles" in msg and f"got {count}" in msg and "joint1, joint2" in msg


def test_angles_that_are_not_numbers(arm) -> None:
    msg = refused(InputError, nonholo.plan, arm, ["a", "b"], [0, 1])
    assert msg.startswith("start:") and "numbers" in msg


def test_wrong_shape_of_angles_names_the_shape(arm) -> None:
    msg = refused(InputError, nonholo.plan, arm, [[0.0, 0.0]], [0.0, 1.0])
    assert "(1, 2)" in msg or "shape" in msg


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("which", ["start", "goal"])
def test_non_finite_angles(arm, bad, which) -> None:
    start, goal = [0.0, 0.0], [0.524, 1.571]
    (start if which == "start" else goal)[1] = bad
    msg = refused(InputError, nonholo.plan, arm, start, goal)
    assert msg.startswith(f"{which}:") and "finite" in msg
    assert repr(bad) in msg  # e.g. 'nan', 'inf', '-inf'


@settings(max_examples=40, deadline=None)
@given(st.sampled_from([math.nan, math.inf, -math.inf]),
       st.floats(allow_nan=True, allow_infinity=True),
       st.booleans(), st.sampled_from(["start", "goal"]))
def test_non_finite_angles_property(arm, non_finite, other, first, which) -> None:
    bad = [non_finite, other] if first else [other, non_finite]
    start, goal = ([0.0, 0.0], bad) if which == "goal" else (bad, [0.0, 0.0])
    msg = refused(InputError, nonholo.plan, arm, start, goal)
    assert msg.startswith(f"{which}:") and "finite" in msg


@pytest.mark.parametrize("acc", [0.0, -1.0, -4 * math.pi, math.nan, math.inf, [0.0], [-2.0]])
def test_bad_acceleration_limit(arm, acc) -> None:
    msg = refused(InputError, nonholo.plan, arm, [0, 0], [0.524, 1.571], max_acc=acc)
    assert "acceleration limit" in msg and "positive and finite" in msg
    assert "acceleration limit" in refused(InputError, check_limits, arm, acc)


@settings(max_examples=30, deadline=None)
@given(st.floats(max_value=0.0, allow_nan=False) | st.just(math.nan))
def test_non_positive_acceleration_limit_property(arm, acc) -> None:
    msg = refused(InputError, nonholo.plan, arm, [0, 0], [0.524, 1.571], max_acc=acc)
    assert "positive and finite" in msg


def test_acceleration_limit_wrong_count(arm) -> None:
    msg = refused(InputError, nonholo.plan, arm, [0, 0], [0.524, 1.571], max_acc=[1.0, 2.0])
    assert "acceleration limit" in msg and "joint1" in msg and "got 2" in msg


def test_acceleration_limit_not_a_number(arm) -> None:
    msg = refused(InputError, nonholo.plan, arm, [0, 0], [0.524, 1.571], max_acc="fast")
    assert "acceleration limit" in msg and "'fast'" in msg


def test_acceleration_limits_per_joint_ur5() -> None:
    arm = load("ur5", passive="elbow_joint", gravity=False)
    assert check_limits(arm, 2.0).tolist() == [2.0] * 5
    msg = refused(InputError, check_limits, arm, [1.0, 1.0, 1.0, 1.0, 0.0])
    assert "positive and finite" in msg
    msg = refused(InputError, check_limits, arm, [1.0, 1.0])
    assert "5" in msg and "wrist_3_joint" in msg and "got 2" in msg


@pytest.mark.parametrize("pose", [[0.0, 0.0], [0.524, 1.571], [-3.0, 2.0]])
def test_start_equals_goal(arm, pose) -> None:
    msg = refused(InputError, nonholo.plan, arm, pose, list(pose))
    assert "start equals goal" in msg


def test_start_checked_before_limits(arm) -> None:
    # several problems: the angles are reported first
    msg = refused(InputError, nonholo.plan, arm, [0, 0, 0], [0, 1], max_acc=0)
    assert msg.startswith("start:")


def test_no_plan_when_the_sign_condition_never_holds(arm) -> None:
    # Moving joint1 back by 0.01 rad and joint2 on by 0.01 rad (link 2 keeps its orientation):
    # on the grid of ±π at π/180 no intermediate posture meets the sign condition.
    msg = refused(NoPlanError, nonholo.plan, arm, [0.0, 0.0], [-0.01, 0.01],
                  integrator=RK4(steps=64), verify=False,
                  search_options=nonholo.SearchOptions(mode="grid"))
    assert "sign condition" in msg and "360" in msg


def test_plan_failing_its_own_check_is_refused(arm) -> None:
    """A plan whose independent simulation misses the goal (here: RK4 at 8 steps, far too
    coarse) is refused with NoPlanError naming the fix, never returned."""
    coarse = nonholo.SearchOptions(ranking_steps=8)
    p = nonholo.plan(arm, [0.0, 0.0], [0.524, 1.571], integrator=RK4(steps=8),
                     search_options=coarse, verify=False)
    assert nonholo.verify(p).final_error > 1e-4  # the check this refusal rests on
    msg = refused(NoPlanError, nonholo.plan, arm, [0.0, 0.0], [0.524, 1.571],
                  integrator=RK4(steps=8), search_options=coarse)
    assert "fails its own check" in msg and "--steps" in msg


def test_plan_in_the_thin_band_between_grid_postures_is_verified(arm) -> None:
    """Between the paper's grid postures the fast search finds the thin band where the sign
    condition holds for (0, 0) -> (-0.01, 0.01): a passive rate near zero and a free rotation
    of minutes. Such a plan is returned only when its own check passes."""
    try:
        p = nonholo.plan(arm, [0.0, 0.0], [-0.01, 0.01])
    except NoPlanError as exc:
        assert "fails its own check" in str(exc)
    else:
        assert p.durations.free > 100.0
        c = p.check
        assert c.defect <= 1e-6, c  # exact ...
        assert c.final_error <= 1e-4 or c.sensitive, c  # ... and a replay lands, or it says


# ----------------------------------------------------------------------------- output paths

def test_output_path_folder_missing(tmp_path: Path) -> None:
    target = tmp_path / "nonexistent" / "dir" / "x.npz"
    msg = refused(InputError, check_output_path, target)
    assert str(target) in msg and "does not exist" in msg and str(target.parent) in msg
    msg = refused(InputError, check_output_path, "/nonexistent/dir/x.npz")
    assert "/nonexistent/dir" in msg and "does not exist" in msg


@pytest.mark.parametrize("name", ["x.txt", "x", "x.npz.bak", "x.json"])
def test_output_path_wrong_suffix(tmp_path: Path, name: str) -> None:
    msg = refused(InputError, check_output_path, tmp_path / name)
    assert name in msg and ".npz or .csv" in msg


def test_output_path_is_a_folder(tmp_path: Path) -> None:
    folder = tmp_path / "out.npz"
    folder.mkdir()
    msg = refused(InputError, check_output_path, folder)
    assert "folder" in msg and "out.npz" in msg


def test_write_samples_refuses_and_writes_nothing(tmp_path: Path) -> None:
    arrays = {"t": np.zeros(3), "q": np.zeros((3, 2))}
    target = tmp_path / "x.txt"
    msg = refused(InputError, write_samples, target, ["joint1", "joint2"], arrays)
    assert ".npz or .csv" in msg
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_output_path_accepted(tmp_path: Path) -> None:
    for name in ("x.npz", "x.csv", "X.NPZ"):
        assert check_output_path(tmp_path / name) == tmp_path / name
