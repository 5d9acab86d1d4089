"""Sec. 2: the model layer against the paper's closed-form 2-axis dynamics and against Pinocchio."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

import nonholo

L, LAM, M2, L2 = 0.3, 0.2, 1.0, 0.15  # planar_2r: link 1 length, λ, link-2 mass and CoM distance


def test_eq29_passive_dynamics_at_random_states(planar_2r):
    """Pinocchio's Eq. 4 on planar_2r equals Eq. 29: (L cos θp + λ) θ̈a + λ θ̈p + L sin θp θ̇a² = 0."""
    rng = np.random.default_rng(7)
    th = rng.uniform(-np.pi, np.pi, size=(50, 2))
    dth = rng.normal(scale=3.0, size=(50, 2))
    dda = rng.normal(scale=10.0, size=(50, 1))
    got = planar_2r.passive_acceleration(th, dth, dda)
    want = -((L * np.cos(th[:, 1]) + LAM) * dda[:, 0] + L * np.sin(th[:, 1]) * dth[:, 0] ** 2) / LAM
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_partition_blocks_match_eq29(planar_2r):
    """Eq. 29 is the passive row of Eq. 2 divided by m l."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        th, dth = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2)
        blk = planar_2r.partition(th, dth)
        ml = M2 * L2
        assert blk.m_pa[0] == pytest.approx(ml * (L * np.cos(th[1]) + LAM), abs=1e-12)
        assert blk.m_pp == pytest.approx(ml * LAM, abs=1e-12)
        assert blk.b_p == pytest.approx(ml * L * np.sin(th[1]) * dth[0] ** 2, abs=1e-12)
        M = planar_2r.mass_matrix(th)
        np.testing.assert_allclose(M, M.T)
        assert np.all(np.linalg.eigvalsh(M) > 0)


def test_continuous_joints_have_two_coordinates(planar_2r):
    assert planar_2r.model.nq == 4 and planar_2r.model.nv == 2
    th = np.array([[0.3, -2.0], [np.pi - 1e-9, 3 * np.pi / 2]])
    q = planar_2r.configuration(th)
    assert q.shape == (4, 2)
    np.testing.assert_allclose(q[:, 0], [np.cos(0.3), np.sin(0.3), np.cos(-2.0), np.sin(-2.0)])
    back = planar_2r.angles(q)
    np.testing.assert_allclose(np.angle(np.exp(1j * (back - th))), 0.0, atol=1e-12)
    np.testing.assert_allclose(planar_2r.angles(planar_2r.configuration(th[0])), th[0])


@pytest.fixture(scope="module")
def ur5_elbow() -> nonholo.UnderactuatedRobot:
    return nonholo.load("ur5", passive="elbow_joint", gravity=False)


def test_eq4_gives_zero_passive_torque_on_ur5(ur5_elbow):
    """n-DOF, passive joint in the middle: θ̈_p of Eq. 4 makes RNEA's passive torque vanish,
    and ABA with that torque gives back the same accelerations."""
    r = ur5_elbow
    assert r.p == 2 and list(r.a) == [0, 1, 3, 4, 5]
    rng = np.random.default_rng(11)
    th = rng.uniform(-np.pi, np.pi, size=(20, 6))
    dth = rng.normal(size=(20, 6))
    dda = rng.normal(size=(20, 5))
    ddp = r.passive_acceleration(th, dth, dda)
    dd = r.join(dda, ddp)
    tau = r.rnea(th, dth, dd)
    assert np.abs(tau[:, r.p]).max() < 1e-10
    for k in range(20):
        np.testing.assert_allclose(r.forward_dynamics(th[k], dth[k], tau[k]), dd[k], atol=1e-8)


def test_batched_rnea_equals_scalar_pinocchio(ur5_elbow):
    r = ur5_elbow
    rng = np.random.default_rng(5)
    th, dth, dd = (rng.normal(size=(7, 6)) for _ in range(3))
    got = r.rnea(th, dth, dd)
    data = r.model.createData()
    for k in range(7):
        want = pin.rnea(r.model, data, r.configuration(th[k]), dth[k], dd[k])
        np.testing.assert_allclose(got[k], want, atol=1e-12)


def test_gravity_on_active_joints_only_is_allowed():
    """double_pendulum: joint axes along x, gravity along -z acts on both joints; with joint1
    passive it is refused, and the refusal goes once gravity is switched off."""
    with pytest.raises(nonholo.GravityOnPassiveError, match="joint2"):
        nonholo.load("double_pendulum", passive="joint2")
    arm = nonholo.load("double_pendulum", passive="joint2", gravity=False)
    assert not arm.gravity


def test_horizontal_arm_is_known_to_be_free_of_gravity(planar_2r):
    """planar_2r is horizontal: the model's gravity (along -z) is on, but exerts no torque on
    any joint in any configuration, so the limits skip the gravity terms."""
    assert np.linalg.norm(planar_2r.model.gravity.linear) > 9.0
    assert not planar_2r.gravity
    rng = np.random.default_rng(0)
    for th in rng.uniform(-np.pi, np.pi, (20, 2)):
        np.testing.assert_allclose(planar_2r.gravity_torque(th), 0.0, atol=1e-12)


def test_arm_with_a_horizontal_active_axis_keeps_gravity(tmp_path):
    """The structural test has teeth: a third, active joint about a horizontal axis (gravity
    torques it; the vertical passive joint still feels none) keeps gravity on."""
    from helpers import _joint, _link, _robot

    body = (_joint("j1", "continuous", "base_link", "l1") + _link("l1")
            + _joint("j2", "continuous", "l1", "l2", origin="0.3 0 0", effort=0.0) + _link("l2")
            + _joint("j3", "continuous", "l2", "l3", origin="0.3 0 0", axis="1 0 0")
            + _link("l3", com="0 0.1 0"))
    path = tmp_path / "wrist.urdf"
    path.write_text(_robot("wrist", body))
    arm = nonholo.load(urdf=path, passive="j2", gravity=True)
    assert arm.gravity
    assert abs(arm.gravity_torque(np.zeros(3))[2]) > 0.1


def _planar_2r_mass_matrix(theta2: float, m1: float, l1: float, I1: float, m2: float,
                           l2: float, I2: float, L1: float = 0.3) -> np.ndarray:
    """The planar 2R's M(θ) in closed form (links' centres of mass on their axes at l1, l2)."""
    c = np.cos(theta2)
    m12 = I2 + m2 * (l2**2 + L1 * l2 * c)
    return np.array([[I1 + m1 * l1**2 + I2 + m2 * (L1**2 + l2**2 + 2 * L1 * l2 * c), m12],
                     [m12, I2 + m2 * l2**2]])


def test_perturbed_per_link_masses_inertias_and_centres_of_mass(planar_2r):
    """Each link its own error: link 1 20 % heavier, link 2 10 % lighter with its rotational
    inertia 30 % more and its centre of mass 2 cm further out: M(θ) as the closed form
    has it with those parameters (and differs from the nominal one)."""
    true = nonholo.perturbed(planar_2r, mass_error=[0.2, -0.1], inertia_error=[0.0, 0.3],
                             com_error=[[0, 0, 0], [0.02, 0, 0]])
    izz = [planar_2r.model.inertias[i].inertia[2, 2] for i in (1, 2)]
    for theta2 in (-2.0, 0.0, 0.7, 2.5):
        th = np.array([0.4, theta2])
        want = _planar_2r_mass_matrix(theta2, 1.2, 0.15, izz[0], 0.9, 0.17, 1.3 * izz[1])
        np.testing.assert_allclose(true.mass_matrix(th), want, rtol=1e-12, atol=1e-14)
        nominal = _planar_2r_mass_matrix(theta2, 1.0, 0.15, izz[0], 1.0, 0.15, izz[1])
        np.testing.assert_allclose(planar_2r.mass_matrix(th), nominal, rtol=1e-12, atol=1e-14)
    # One value is every link's: the same robot as the value repeated per link.
    a = nonholo.perturbed(planar_2r, mass_error=0.1, com_error=[0.01, 0, 0])
    b = nonholo.perturbed(planar_2r, mass_error=[0.1, 0.1], com_error=[[0.01, 0, 0]] * 2)
    th = np.array([0.3, -1.1])
    np.testing.assert_array_equal(a.mass_matrix(th), b.mass_matrix(th))
    assert planar_2r.model.inertias[2].mass == 1.0  # the model itself is left as it was


@pytest.mark.parametrize("kw, says", [
    (dict(mass_error=[0.1]), "one per link (2 links"),
    (dict(inertia_error=[0.1, 0.1, 0.1]), "got shape (3,)"),
    (dict(com_error=0.01), "3-vector"),
    (dict(mass_error=[0.1, float("nan")]), "finite"),
    (dict(mass_error="heavy"), "numbers"),
    (dict(mass_error=True), "numbers"),
    (dict(inertia_error=[0.0, -1.0]), "greater than -1"),
])
def test_perturbed_refuses_what_it_cannot_apply(planar_2r, kw, says):
    with pytest.raises(nonholo.InputError, match=re.escape(says)):
        nonholo.perturbed(planar_2r, **kw)


def test_perturbed_moves_a_centre_of_mass_in_its_joints_frame(ur5_elbow):
    """On the UR5 (joint frames turned against the world): the forearm's centre of mass moved
    by d in its joint's frame moves the arm's centre of mass by m_i R_i d / M at any posture,
    R_i the joint frame's orientation there (Pinocchio's forward kinematics)."""
    arm, i = ur5_elbow, 3  # joint 3 (elbow_joint) moves the forearm
    d = np.array([0.01, -0.02, 0.005])
    com = np.zeros((arm.n, 3))
    com[i - 1] = d
    true = nonholo.perturbed(arm, com_error=com)
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = arm.configuration(rng.uniform(-np.pi, np.pi, arm.n))
        data = arm.model.createData()
        c0 = pin.centerOfMass(arm.model, data, q).copy()
        R = data.oMi[i].rotation.copy()
        c1 = pin.centerOfMass(true.model, true.model.createData(), q)
        total = data.mass[0]  # the moving links' mass (the base's is the world's)
        np.testing.assert_allclose(c1 - c0, arm.model.inertias[i].mass * R @ d / total,
                                   atol=1e-12)
        assert np.linalg.norm(R @ d - d) > 1e-3  # the frame is turned against the world
