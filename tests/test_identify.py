"""Online identification of the inertial parameters (nonholo.identify).

The data come from a "true" robot (the nominal one with every mass +10 %, simulate.perturbed):
its active joints swing under computed torque, the torque held over each 1 ms interval and the
state integrated by RK4 (two steps per interval). The identified robot must reproduce the true
passive dynamics (Eq. 4), which the nominal one misses by about a percent.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import nonholo
from nonholo.errors import InputError
from nonholo.identify import (
    FitReport,
    InertialFit,
    nominal_parameters,
    parameter_scales,
    robot_with_parameters,
)
from nonholo.model import UnderactuatedRobot
from nonholo.simulate import perturbed

H = 1e-3  # s, the control period (zero-order hold)


@dataclass
class Swing:
    """Measured states at the interval ends, (K + 1, n), and the held torques, (K, n)."""

    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray

    def centres(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, dq averaged and ddq = Δdq / h over each interval, (K, n) each."""
        return (0.5 * (self.q[1:] + self.q[:-1]), 0.5 * (self.dq[1:] + self.dq[:-1]),
                np.diff(self.dq, axis=0) / H)


def swing(true: UnderactuatedRobot, *, duration: float = 0.6, amp: float = 0.3,
          seed: int = 0) -> Swing:
    """The active joints follow a sum of two sines (0.7–2 Hz, ``amp`` rad or m) by computed
    torque on ``true`` (θ̈_a = reference + PD, θ̈_p by Eq. 4, τ = M θ̈ + b + g with τ_p = 0)."""
    rng = np.random.default_rng(seed)
    n, a, p = true.n, true.a, true.p
    w = 2 * np.pi * rng.uniform(0.7, 2.0, size=(a.size, 2))
    phase = rng.uniform(0, 2 * np.pi, size=(a.size, 2))
    amps = amp * rng.uniform(0.5, 1.0, size=(a.size, 2))

    def ref(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, c = np.sin(w * t + phase), np.cos(w * t + phase)
        return (amps * s).sum(1), (amps * w * c).sum(1), (-amps * w * w * s).sum(1)

    model, data = true.model, true.model.createData()

    def fd(x: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        return pin.aba(model, data, true.configuration(x), v, u)

    K = round(duration / H)
    q, dq, tau = np.zeros((K + 1, n)), np.zeros((K + 1, n)), np.zeros((K, n))
    r0, dr0, _ = ref(0.0)
    q[0, a], dq[0, a] = r0, dr0
    for k in range(K):
        x, v = q[k], dq[k]
        r, dr, ddr = ref((k + 0.5) * H)
        acc = np.zeros(n)
        acc[a] = ddr + 400.0 * (r - x[a]) + 40.0 * (dr - v[a])
        M = true.mass_matrix(x)
        nle = pin.nonLinearEffects(model, data, true.configuration(x), v)
        acc[p] = -(M[p, a] @ acc[a] + nle[p]) / M[p, p]
        u = M @ acc + nle
        u[p] = 0.0
        tau[k] = u
        hs = H / 2
        for _ in range(2):
            k1 = fd(x, v, u)
            k2 = fd(x + 0.5 * hs * v, v + 0.5 * hs * k1, u)
            k3 = fd(x + 0.5 * hs * (v + 0.5 * hs * k1), v + 0.5 * hs * k2, u)
            k4 = fd(x + hs * (v + 0.5 * hs * k2), v + hs * k3, u)
            x, v = (x + hs * v + hs * hs / 6 * (k1 + k2 + k3),
                    v + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        q[k + 1], dq[k + 1] = x, v
    return Swing(q, dq, tau)


def fit_on(robot: UnderactuatedRobot, data: Swing, tau: np.ndarray | None = None,
           **kw: float) -> InertialFit:
    fit = InertialFit(robot, **kw)
    tau = data.tau if tau is None else tau
    for k in range(tau.shape[0]):
        fit.add_interval(data.q[k], data.dq[k], data.q[k + 1], data.dq[k + 1], tau[k], H)
    return fit


def passive_error(robot: UnderactuatedRobot, true: UnderactuatedRobot, data: Swing) -> float:
    """max |θ̈_p(robot) − θ̈_p(true)| / max |θ̈_p(true)| along the swing, by Eq. 4."""
    q, dq, ddq = data.centres()
    want = true.passive_acceleration(q, dq, ddq[:, true.a])
    got = robot.passive_acceleration(q, dq, ddq[:, true.a])
    return float(np.abs(got - want).max() / np.abs(want).max())


def coupling_error(robot: UnderactuatedRobot, true: UnderactuatedRobot, data: Swing) -> float:
    """max error of the ratios m_pa / m_pp (the Eq. 4 coefficients) along the swing, relative
    to their largest magnitude (they cross zero)."""
    p, a = true.p, true.a
    want, got = [], []
    for theta in data.q[::20]:
        Mt, Mr = true.mass_matrix(theta), robot.mass_matrix(theta)
        want.append(Mt[p, a] / Mt[p, p])
        got.append(Mr[p, a] / Mr[p, p])
    return float(np.abs(np.subtract(got, want)).max() / np.abs(want).max())


def lam_of(robot: UnderactuatedRobot) -> float:
    """λ = I_o,zz / (m c) of planar_2r's passive link (Eq. 29), m: its passive dynamics."""
    pi = robot.model.inertias[robot.p + 1].toDynamicParameters()
    return float(pi[9] / np.hypot(pi[1], pi[2]))


def assert_positive_definite_everywhere(robot: UnderactuatedRobot) -> None:
    for theta in robot.sample_angles(64, seed=7):
        M = robot.mass_matrix(theta)
        assert np.linalg.eigvalsh(M).min() > 0.0, (theta, M)
        np.linalg.cholesky(M)


def assert_consistent_bodies(robot: UnderactuatedRobot) -> None:
    for i in range(1, robot.model.njoints):
        inertia = robot.model.inertias[i]
        assert inertia.mass > 0.0, (i, inertia)
        assert np.linalg.eigvalsh(np.asarray(inertia.inertia)).min() > 0.0, (i, inertia)


# --------------------------------------------------------------------------------------------
# planar_2r: exact data, noise, the passive weight


@pytest.fixture(scope="module")
def arm2() -> UnderactuatedRobot:
    return nonholo.load("planar_2r", passive="joint2")


@pytest.fixture(scope="module")
def true2(arm2: UnderactuatedRobot) -> UnderactuatedRobot:
    return perturbed(arm2, mass_error=0.1)


@pytest.fixture(scope="module")
def data2(true2: UnderactuatedRobot) -> Swing:
    return swing(true2)


def test_exact_data_give_the_true_passive_dynamics(
    arm2: UnderactuatedRobot, true2: UnderactuatedRobot, data2: Swing,
) -> None:
    fit = fit_on(arm2, data2)
    robot = fit.robot()
    assert fit.rows == data2.tau.shape[0]
    # The nominal model is a percent off; the identified one matches to 1e-4.
    assert passive_error(arm2, true2, data2) > 5e-3
    assert coupling_error(arm2, true2, data2) > 5e-3
    assert passive_error(robot, true2, data2) < 1e-4
    assert coupling_error(robot, true2, data2) < 1e-4
    assert abs(lam_of(arm2) / lam_of(true2) - 1) > 1e-2
    assert abs(lam_of(robot) / lam_of(true2) - 1) < 1e-4
    # The active torques are reproduced too (the identifiable combinations are right).
    q, dq, ddq = data2.centres()
    tau_hat = robot.rnea(q, dq, ddq)
    a = arm2.a
    assert (np.abs(tau_hat[:, a] - data2.tau[:, a]).max()
            < 1e-3 * np.abs(data2.tau[:, a]).max())


def test_the_identified_robot_is_the_nominal_one_with_new_inertias(
    arm2: UnderactuatedRobot, data2: Swing,
) -> None:
    fit = fit_on(arm2, data2)
    robot = fit.robot()
    assert robot.name == f"{arm2.name} (identified)"
    assert robot.passive_name == arm2.passive_name and robot.p == arm2.p
    assert robot.joint_names == arm2.joint_names
    assert robot.gravity == arm2.gravity and robot.locked == arm2.locked
    assert robot.urdf_path == arm2.urdf_path and robot.package_dirs == arm2.package_dirs
    np.testing.assert_array_equal(robot.model.armature, arm2.model.armature)
    np.testing.assert_allclose(nominal_parameters(robot), fit.parameters(), rtol=1e-12,
                               atol=1e-15)
    assert robot is fit.robot()  # cached until the next interval
    assert nominal_parameters(arm2).shape == (20,) and fit.parameters().shape == (20,)


def test_report(arm2: UnderactuatedRobot, data2: Swing) -> None:
    fit = fit_on(arm2, data2)
    rep = fit.report()
    assert isinstance(rep, FitReport)
    assert rep.rows == fit.rows == data2.tau.shape[0]
    # planar_2r has 4 base parameters (ZZ1R, ZZ2, MX2, MY2); the other 16 stay nominal.
    assert rep.identifiable == 4
    assert rep.condition > 1e3 and np.isfinite(rep.condition)
    assert 0.0 <= rep.residual_rms < 1e-2 * np.abs(data2.tau).max()
    assert rep.relative_change.shape == (20,)
    assert 0.02 < rep.max_relative_change < 0.5  # masses were 10 % off
    assert rep.adjusted == ()
    with pytest.raises(AttributeError):
        rep.rows = 0  # type: ignore[misc]


def test_normal_equations_equal_the_stacked_least_squares(
    arm2: UnderactuatedRobot, data2: Swing,
) -> None:
    """The accumulated normal equations (batched) give the ridge least squares of the stacked
    rows, after a partial batch and after many; a new interval invalidates the cached solution."""
    ridge, wp = 1e-6, 100.0
    pi0 = nominal_parameters(arm2)
    sc = parameter_scales(pi0)
    q, dq, ddq = data2.centres()
    rows = np.array([pin.computeJointTorqueRegressor(arm2.model, arm2.model.createData(),
                                                     arm2.configuration(t), v, a)
                     for t, v, a in zip(q, dq, ddq)])  # (K, n, P)
    w = np.ones(arm2.n)
    w[arm2.p] = wp
    b = data2.tau.copy()
    b[:, arm2.p] = 0.0

    def direct(k: int) -> np.ndarray:
        A = (rows[:k] * w[None, :, None]).reshape(-1, pi0.size) * sc
        r = (b[:k] * w).ravel() - (rows[:k] * w[None, :, None]).reshape(-1, pi0.size) @ pi0
        # the ridge is relative to the active rows' scale alone
        Aa = rows[:k][:, np.arange(arm2.n) != arm2.p].reshape(-1, pi0.size) * sc
        lam = ridge * np.trace(Aa.T @ Aa) / pi0.size
        z = np.linalg.solve(A.T @ A + lam * np.eye(pi0.size), A.T @ r)
        return pi0 + sc * z

    fit = InertialFit(arm2, ridge=ridge, passive_weight=wp)
    for k in range(100):
        fit.add_interval(data2.q[k], data2.dq[k], data2.q[k + 1], data2.dq[k + 1],
                         data2.tau[k], H)
    first = fit.parameters()
    robot_first = fit.robot()
    np.testing.assert_allclose(first, direct(100), rtol=1e-7, atol=1e-10)
    for k in range(100, data2.tau.shape[0]):
        fit.add_interval(data2.q[k], data2.dq[k], data2.q[k + 1], data2.dq[k + 1],
                         data2.tau[k], H)
    np.testing.assert_allclose(fit.parameters(), direct(data2.tau.shape[0]), rtol=1e-7,
                               atol=1e-10)
    assert not np.allclose(fit.parameters(), first, rtol=1e-9, atol=0)
    assert fit.robot() is not robot_first


def test_torque_noise_is_absorbed_by_the_passive_weight(
    arm2: UnderactuatedRobot, true2: UnderactuatedRobot, data2: Swing,
) -> None:
    """0.01 N m of noise on the active torques: the passive row (τ_p = 0 exactly), weighted
    100, keeps the passive dynamics at the exact-data level; weighted 1, it does not."""
    rng = np.random.default_rng(3)
    noisy = data2.tau + 0.01 * rng.standard_normal(data2.tau.shape)
    noisy[:, arm2.p] = 0.0
    heavy = passive_error(fit_on(arm2, data2, noisy, passive_weight=100.0).robot(), true2, data2)
    light = passive_error(fit_on(arm2, data2, noisy, passive_weight=1.0).robot(), true2, data2)
    assert heavy < 1e-4
    assert light > 10 * heavy
    assert light > 3e-5


def test_the_passive_torque_entry_is_ignored(arm2: UnderactuatedRobot, data2: Swing) -> None:
    junk = data2.tau.copy()
    junk[:, arm2.p] = 5.0
    np.testing.assert_allclose(fit_on(arm2, data2, junk).parameters(),
                               fit_on(arm2, data2).parameters(), rtol=1e-12, atol=0)


# --------------------------------------------------------------------------------------------
# Three joints, gravity, armature


@pytest.mark.parametrize("name", ["planar_3r", "planar_3r_middle"])
def test_planar_3r(name: str) -> None:
    """Passive last joint (planar_3r) and passive middle joint (planar_3r_middle)."""
    arm = nonholo.load(name)
    true = perturbed(arm, mass_error=0.1)
    data = swing(true, duration=0.8, seed=1)
    robot = fit_on(arm, data).robot()
    nominal = passive_error(arm, true, data)  # 1.6 % (planar_3r), 0.17 % (planar_3r_middle)
    assert nominal > 1e-3
    assert passive_error(robot, true, data) < min(1e-4, 0.05 * nominal)
    assert coupling_error(robot, true, data) < 1e-4


def test_armature_is_kept_and_subtracted(arm2: UnderactuatedRobot) -> None:
    """model.armature enters M(θ) but not the regressor: the rows subtract armature × θ̈ (the
    passive row too), and the identified robot keeps the nominal armature."""
    armature = {"joint1": 0.05, "joint2": 0.01}
    nominal = nonholo.load("planar_2r", passive="joint2", armature=armature)
    true = perturbed(nominal, mass_error=0.1)
    np.testing.assert_array_equal(true.model.armature, [0.05, 0.01])
    data = swing(true, seed=2)
    robot = fit_on(nominal, data).robot()
    np.testing.assert_array_equal(robot.model.armature, [0.05, 0.01])
    assert passive_error(nominal, true, data) > 5e-3
    assert passive_error(robot, true, data) < 1e-4
    # The active torques (RNEA adds armature × θ̈) are reproduced: joint 1's armature is not
    # absorbed into link 1's I_zz (where the passive dynamics would not see it).
    q, dq, ddq = data.centres()
    tau1 = data.tau[:, 0]
    assert np.abs(robot.rnea(q, dq, ddq)[:, 0] - tau1).max() < 1e-3 * np.abs(tau1).max()
    # What a fit that forgot the armature would give: the rotors' inertia absorbed into the
    # links' parameters, then counted a second time by the robot's armature.
    forgot = fit_on(arm2, data).parameters()
    assert passive_error(robot_with_parameters(nominal, forgot), true, data) > 1e-3


_GRAVITY_URDF = """<?xml version="1.0"?>
<robot name="lift_2r">
  <link name="base_link"/>
  <joint name="lift" type="prismatic">
    <parent link="base_link"/><child link="carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="200" velocity="10" lower="-1" upper="1"/>
  </joint>
  <link name="carriage">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="shoulder" type="{kind}">
    <parent link="carriage"/><child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="100" velocity="10" lower="-3" upper="3"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/></inertial>
  </link>
  <joint name="elbow" type="continuous">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.3 0 0.025" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="0" velocity="100"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.15 0.02 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/></inertial>
  </link>
</robot>
"""


@pytest.mark.parametrize("kind", ["revolute", "continuous"])
def test_gravity_enters_the_rows(kind: str, tmp_path: Path) -> None:
    """A vertical lift carries a horizontal 2R arm with a passive elbow: gravity acts on the
    lift's motor (about 40 N of its torque), so the rows must include it. ``kind`` gives a
    plain θ -> q layout (revolute) and a mixed one (continuous shoulder)."""
    path = tmp_path / "lift_2r.urdf"
    path.write_text(_GRAVITY_URDF.replace("{kind}", kind))
    arm = nonholo.load_urdf(path)
    assert arm.gravity and arm.passive_name == "elbow"
    true = perturbed(arm, mass_error=0.1)
    data = swing(true, duration=0.5, amp=0.2, seed=4)
    robot = fit_on(arm, data).robot()
    assert robot.gravity
    q, dq, ddq = data.centres()
    a = arm.a
    scale = np.abs(data.tau[:, a]).max(axis=0)
    assert (np.abs(arm.rnea(q, dq, ddq)[:, a] - data.tau[:, a]).max(axis=0) > 1e-2 * scale).all()
    # (to the O(h²) of the interval-centre rows; without gravity the lift would miss ~43 N)
    assert (np.abs(robot.rnea(q, dq, ddq)[:, a] - data.tau[:, a]).max(axis=0)
            < 1e-3 * scale).all()
    assert passive_error(robot, true, data) < 1e-4


# --------------------------------------------------------------------------------------------
# Physical consistency


def test_garbage_data_still_give_a_positive_definite_robot(arm2: UnderactuatedRobot) -> None:
    rng = np.random.default_rng(11)
    for weight in (100.0, 1.0):
        fit = InertialFit(arm2, passive_weight=weight)
        for _ in range(300):
            q0, dq0 = rng.uniform(-3, 3, 2), rng.normal(0, 5, 2)
            fit.add_interval(q0, dq0, q0 + H * dq0, dq0 + rng.normal(0, 1, 2),
                             rng.normal(0, 50, 2), H)
        robot = fit.robot()
        assert fit.report().adjusted  # the raw estimate was not consistent
        assert_consistent_bodies(robot)
        assert_positive_definite_everywhere(robot)


def test_robot_with_parameters_repairs_inconsistent_bodies(arm2: UnderactuatedRobot) -> None:
    pi0 = nominal_parameters(arm2)
    # Link 2 of negative mass: back to its nominal inertia; link 1 as given.
    pi = pi0.copy()
    pi[0] *= 1.2
    pi[10] = -0.5
    robot = robot_with_parameters(arm2, pi)
    np.testing.assert_allclose(nominal_parameters(robot)[10:], pi0[10:], rtol=1e-12)
    np.testing.assert_allclose(nominal_parameters(robot)[:10], pi[:10], rtol=1e-12)
    assert_consistent_bodies(robot)
    assert_positive_definite_everywhere(robot)
    # Link 1 with a negative I_zz about its origin (so about its centre of mass): projected,
    # mass and centre of mass kept.
    pi = pi0.copy()
    pi[9] = -0.05
    robot = robot_with_parameters(arm2, pi)
    body = robot.model.inertias[1]
    assert body.mass == pytest.approx(pi0[0])
    np.testing.assert_allclose(body.lever, pi0[1:4] / pi0[0])
    assert 0.0 < np.linalg.eigvalsh(np.asarray(body.inertia)).min() < 1e-6
    assert_consistent_bodies(robot)
    assert_positive_definite_everywhere(robot)
    assert robot.name == f"{arm2.name} (identified)"


def test_parameters_outside_the_method_fall_back_to_nominal(
    arm2: UnderactuatedRobot, caplog: pytest.LogCaptureFixture,
) -> None:
    """The passive link's centre of mass on its axis makes the constraint integrable: the robot
    keeps the nominal inertias, with a warning."""
    pi = nominal_parameters(arm2)
    pi[11:13] = 0.0
    with caplog.at_level(logging.WARNING, logger="nonholo.identify"):
        robot = robot_with_parameters(arm2, pi)
    np.testing.assert_allclose(nominal_parameters(robot), nominal_parameters(arm2))
    assert any("nominal" in r.getMessage() for r in caplog.records)


# --------------------------------------------------------------------------------------------
# Refusals


def test_bad_input_is_refused(arm2: UnderactuatedRobot) -> None:
    fit = InertialFit(arm2)
    z, nan = np.zeros(2), np.array([0.0, np.nan])
    for args, match in [
        ((nan, z, z, z, z, H), "finite.*q0"),
        ((z, z, z, [np.inf, 0.0], z, H), "finite.*dq1"),
        ((z, z, z, z, [1.0, np.nan], H), "finite.*tau"),
        ((np.zeros(3), z, z, z, z, H), "q0.*2 numbers.*shape"),
        ((z, z, z, z, 1.0, H), "tau.*2 numbers"),
        ((z, z, z, z, np.zeros((2, 1)), H), "tau.*shape"),
        ((z, ["a", "b"], z, z, z, H), "dq0"),
        ((z, z, z, z, z, 0.0), "h must be"),
        ((z, z, z, z, z, np.nan), "h must be"),
        ((z, z, z, z, z, "1ms"), "h must be"),
    ]:
        with pytest.raises(InputError, match=match):
            fit.add_interval(*args)
    assert fit.rows == 0


@pytest.mark.parametrize("method", ["robot", "parameters", "report"])
def test_no_rows_no_fit(arm2: UnderactuatedRobot, method: str) -> None:
    with pytest.raises(InputError, match="no intervals"):
        getattr(InertialFit(arm2), method)()


def test_bad_settings_and_parameters_are_refused(arm2: UnderactuatedRobot) -> None:
    for kw in ({"ridge": 0.0}, {"ridge": -1.0}, {"passive_weight": np.nan},
               {"passive_weight": 0.0}):
        with pytest.raises(InputError, match="> 0"):
            InertialFit(arm2, **kw)
    with pytest.raises(InputError, match="20 numbers"):
        robot_with_parameters(arm2, np.zeros(19))
    pi = nominal_parameters(arm2)
    pi[3] = np.nan
    with pytest.raises(InputError, match="finite"):
        robot_with_parameters(arm2, pi)


def test_public_names() -> None:
    assert nonholo.InertialFit is InertialFit
    assert nonholo.FitReport is FitReport
    assert nonholo.robot_with_parameters is robot_with_parameters
    assert nonholo.identify.InertialFit is InertialFit
