"""Online identification of the inertial parameters from measured motion and applied torques.

The rigid-body dynamics are linear in the inertial parameters: for each body, Pinocchio's
``toDynamicParameters`` order

    π_body = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)

(kg, kg m, kg m²; c the centre of mass and I the rotational inertia *about the joint frame's
origin*, both in the body's joint frame), and τ = Y(θ, θ̇, θ̈) π with Y Pinocchio's joint torque
regressor (``pinocchio.computeJointTorqueRegressor``, gravity included). :class:`InertialFit`
turns each zero-order-hold interval of a controller into one such equation and solves a ridge
least-squares problem toward the nominal parameters:

* **Active rows**: the torques the motors applied, minus the rotors' part (armature × θ̈, which
  M(θ) contains but the regressor does not).
* **Passive row**: τ_p = 0 exactly (minus the passive rotor's armature × θ̈_p), whatever the torque
  noise. It is weighted by ``passive_weight``: the passive dynamics (Eq. 4, e.g. λ = I_o/(m l) of
  planar_2r's second link) are fixed by ratios of parameters that the passive row alone determines,
  and the weight makes them immune to noise on the active torques, which then only set the scale.
* **Ridge** toward the nominal parameters, each parameter measured in its own scale
  (:func:`parameter_scales`) and the ridge normalised by the data's scale: the parameters the
  motion does not excite (e.g. I_xx of a planar arm) stay nominal.

Only the normal equations are kept (a (P, P) matrix and a (P,) vector, P = 10 per body), so the
memory is constant, and the solve is one P × P linear system (0.06 ms for planar_2r's 20
parameters). The identified robot
(:meth:`InertialFit.robot`, :func:`robot_with_parameters`) keeps the nominal robot's joints,
passive joint, gravity, armature and locks, and its inertias are made physically consistent.

Example:
    >>> fit = InertialFit(robot)                       # doctest: +SKIP
    >>> fit.add_interval(q0, dq0, q1, dq1, tau, 1e-3)  # once per control sample  # doctest: +SKIP
    >>> robot_hat = fit.robot()                        # at the end of Swing A  # doctest: +SKIP
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .errors import InputError, PassiveJointError
from .model import UnderactuatedRobot

logger = logging.getLogger(__name__)

#: Parameters per body, in Pinocchio's ``toDynamicParameters`` order.
PARAMS_PER_BODY = 10
#: A body identified with a mass below this fraction of its nominal mass (or with a mass <= 0)
#: gets its nominal inertia back: its centre of mass, h/m, would be meaningless.
MASS_FLOOR = 1e-3
#: The rotational inertia about the centre of mass is projected so that its eigenvalues are at
#: least this fraction of the body's largest (nominal or identified) principal inertia.
INERTIA_FLOOR = 1e-6
#: The smallest principal inertia (kg m²) of a body that has mass, whatever its scale.
INERTIA_FLOOR_ABS = 1e-12
#: Intervals whose regressor rows are buffered before they enter the normal equations (one
#: matrix product per batch instead of one per interval; memory stays constant).
_BATCH = 64
_INPUTS = ("q0", "dq0", "q1", "dq1", "tau")


def nominal_parameters(robot: UnderactuatedRobot) -> np.ndarray:
    """The robot's inertial parameters, (10 n,): 10 per body (joint order), Pinocchio's
    ``toDynamicParameters`` order (kg, kg m, kg m²; inertia about the joint frame's origin)."""
    model = robot.model
    return np.concatenate([np.asarray(model.inertias[i].toDynamicParameters(), dtype=float)
                           for i in range(1, model.njoints)])


def parameter_scales(pi0: np.ndarray) -> np.ndarray:
    """Per-parameter scales of the ridge, (P,), from the nominal parameters ``pi0`` (P,).

    Per body: its mass m (kg), for the three first moments the largest |m c_i| but at least
    0.1 m (kg m), for the six inertia entries the largest of them (kg m²). Floors relative to
    the robot's largest mass and inertia keep massless bodies (e.g. a merged flange) from a zero
    scale.
    """
    blocks = np.asarray(pi0, dtype=float).reshape(-1, PARAMS_PER_BODY)
    m_floor = 1e-3 * (float(np.abs(blocks[:, 0]).max()) or 1.0)
    i_floor = 1e-3 * (float(np.abs(blocks[:, 4:]).max()) or 1.0)
    m = np.maximum(np.abs(blocks[:, 0]), m_floor)
    mc = np.maximum(np.abs(blocks[:, 1:4]).max(axis=1), 0.1 * m)
    inertia = np.maximum(np.abs(blocks[:, 4:]).max(axis=1), i_floor)
    return np.concatenate([m[:, None], np.repeat(mc[:, None], 3, axis=1),
                           np.repeat(inertia[:, None], 6, axis=1)], axis=1).ravel()


def _skew(c: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])


def _consistent_inertia(pi: np.ndarray, nominal: pin.Inertia,
                        reference_mass: float) -> tuple[pin.Inertia, str]:
    """One body's parameters (10,) as a physically consistent ``pinocchio.Inertia``, and what
    was done: ``""`` (used as identified), ``"projected"`` (rotational inertia about the centre
    of mass raised to the floor of :data:`INERTIA_FLOOR`), ``"nominal"`` (mass too small:
    below :data:`MASS_FLOOR` × ``reference_mass``, or not > 0)."""
    m = float(pi[0])
    if not (m > MASS_FLOOR * reference_mass and m > 0.0):
        return pin.Inertia(nominal), "nominal"
    c = pi[1:4] / m
    # I about the origin (Pinocchio's lower-triangle order xx, xy, yy, xz, yz, zz) to I about c.
    xx, xy, yy, xz, yz, zz = pi[4:10]
    i_origin = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    sc = _skew(c)
    i_com = i_origin + m * (sc @ sc)  # I_o = I_c + m S(c)ᵀS(c), S(c)ᵀ = −S(c)
    i_com = 0.5 * (i_com + i_com.T)
    eig, vec = np.linalg.eigh(i_com)
    nominal_eig = np.linalg.eigvalsh(np.asarray(nominal.inertia, dtype=float))
    floor = max(INERTIA_FLOOR * max(float(eig.max()), float(nominal_eig.max())),
                INERTIA_FLOOR_ABS)
    if eig.min() >= floor:
        return pin.Inertia.FromDynamicParameters(np.asarray(pi, dtype=float)), ""
    # The nearest symmetric matrix (Frobenius norm) with eigenvalues >= floor.
    i_com = (vec * np.maximum(eig, floor)) @ vec.T
    return pin.Inertia(m, c, 0.5 * (i_com + i_com.T)), "projected"


def _consistent_parameters(
    robot: UnderactuatedRobot, pi: np.ndarray
) -> tuple[list[pin.Inertia], tuple[tuple[str, str], ...]]:
    """Every body's consistent inertia, and the (joint name, action) of those changed."""
    model = robot.model
    heaviest = max(model.inertias[i].mass for i in range(1, model.njoints))
    inertias, changed = [], []
    for i in range(1, model.njoints):
        nominal = model.inertias[i]
        # A massless nominal body (a merged flange, say) is measured against the heaviest one.
        reference = nominal.mass if nominal.mass > 0 else heaviest
        inertia, action = _consistent_inertia(
            pi[PARAMS_PER_BODY * (i - 1):PARAMS_PER_BODY * i], nominal, reference)
        inertias.append(inertia)
        if action:
            changed.append((model.names[i], action))
    return inertias, tuple(changed)


def _check_parameters(robot: UnderactuatedRobot, pi: ArrayLike) -> np.ndarray:
    size = PARAMS_PER_BODY * (robot.model.njoints - 1)
    try:
        arr = np.asarray(pi, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"inertial parameters: expected {size} numbers, got {pi!r}") from exc
    if arr.shape != (size,):
        raise InputError(f"inertial parameters: expected {size} numbers ({PARAMS_PER_BODY} per "
                         f"body of robot '{robot.name}'), got an array of shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError("inertial parameters must be finite numbers")
    return arr


def _build(robot: UnderactuatedRobot, inertias: list[pin.Inertia],
           name: str) -> UnderactuatedRobot:
    model = pin.Model(robot.model)  # keeps joints, limits, armature, gravity
    for i, inertia in enumerate(inertias, start=1):
        model.inertias[i] = inertia
    return UnderactuatedRobot(model, robot.passive_name, gravity=robot.gravity, name=name,
                              urdf_path=robot.urdf_path, package_dirs=robot.package_dirs,
                              locked=robot.locked)


def _robot_and_changes(
    robot: UnderactuatedRobot, pi: np.ndarray, name: str
) -> tuple[UnderactuatedRobot, tuple[tuple[str, str], ...]]:
    inertias, changed = _consistent_parameters(robot, pi)
    try:
        return _build(robot, inertias, name), changed
    except PassiveJointError as exc:  # e.g. m_pp ≈ 0 or the COMs beyond it on its axis
        logger.warning("identified inertias of robot '%s' are outside the method (%s); "
                       "keeping the nominal inertias", robot.name, exc)
        nominal = [robot.model.inertias[i] for i in range(1, robot.model.njoints)]
        return (_build(robot, nominal, name),
                tuple((robot.model.names[i], "nominal") for i in range(1, robot.model.njoints)))


def robot_with_parameters(robot: UnderactuatedRobot, pi: ArrayLike) -> UnderactuatedRobot:
    """``robot`` with the inertial parameters ``pi`` (10 per body, see :func:`nominal_parameters`).

    The copy keeps the joints, limits, passive joint, gravity setting, armature and locks, and
    is named ``'<name> (identified)'``. Each body's parameters go through
    ``pinocchio.Inertia.FromDynamicParameters`` when they are physically consistent; otherwise:

    * mass <= 0, or below :data:`MASS_FLOOR` × the nominal mass (× the heaviest body's mass for
      a massless nominal body): the body gets its **nominal** inertia back (no centre of mass,
      h/m, can be trusted);
    * rotational inertia about the centre of mass not positive definite (an eigenvalue below
      :data:`INERTIA_FLOOR` × the body's largest principal inertia, nominal or identified): it
      is **projected** on the nearest (Frobenius norm) symmetric matrix with eigenvalues at that
      floor, the mass and the centre of mass kept (the triangle inequalities of the principal
      inertias are not enforced);
    * if the result puts the passive joint outside the method (m_pp ≈ 0, or M(θ) independent
      of θ_p), every body keeps its nominal inertia (a warning is logged).

    Every body then has a positive-definite spatial inertia (or its nominal one), so M(θ) is
    positive definite wherever the nominal robot's is (armature included).

    Raises:
        InputError: ``pi`` is not 10 n finite numbers.
    """
    arr = _check_parameters(robot, pi)
    return _robot_and_changes(robot, arr, f"{robot.name} (identified)")[0]


@dataclass(frozen=True)
class FitReport:
    """The state of an :class:`InertialFit`.

    Attributes:
        rows: Intervals accumulated (each gives n equations, one per joint).
        condition: Condition number of the (scaled, ridge-regularised) normal matrix solved;
            up to about P/ridge when the motion leaves some parameters unexcited (the ridge
            holds them: I_xx of a planar arm, say).
        identifiable: Directions of the scaled parameter space the data determine better than
            the ridge (eigenvalues of the scaled normal matrix above the ridge), out of P.
        residual_rms: Weighted residual RMS over all equations, N m (the passive row counts
            ``passive_weight`` times its residual); computed from the normal equations, so not
            resolved below about 1e-8 of the torques' RMS.
        relative_change: (P,) (π̂ − π₀) / scales: each parameter's change from nominal in its
            ridge scale (:func:`parameter_scales`; ≈ relative for masses and inertias).
        max_relative_change: max |relative_change|.
        adjusted: (joint name, "projected" | "nominal") of the bodies whose identified inertia
            :meth:`InertialFit.robot` had to make physically consistent.
    """

    rows: int
    condition: float
    identifiable: int
    residual_rms: float
    relative_change: np.ndarray
    max_relative_change: float
    adjusted: tuple[tuple[str, str], ...]


class InertialFit:
    """Accumulates regressor rows online, solves on demand.

    Args:
        robot: The nominal robot: its joints, gravity and armature define the rows, its
            inertias are the ridge's prior.
        ridge: Ridge weight (> 0), relative to the mean diagonal of the active rows' part of
            the scaled normal matrix: ``ridge × trace/P`` multiplies ‖(π − π₀)/scales‖² (so
            that the passive row's weight does not strengthen it).
        passive_weight: The passive row's residual is multiplied by this (> 0): its squared
            residual counts ``passive_weight²`` times an active one (N m each).

    Raises:
        InputError: a ridge or a weight that is not a finite positive number.
    """

    def __init__(self, robot: UnderactuatedRobot, *, ridge: float = 1e-6,
                 passive_weight: float = 100.0) -> None:
        for label, value in (("ridge", ridge), ("passive_weight", passive_weight)):
            if not (isinstance(value, (int, float, np.floating, np.integer))
                    and math.isfinite(value) and value > 0):
                raise InputError(f"InertialFit: {label} must be a finite number > 0, "
                                 f"got {value!r}")
        self._robot = robot
        self.ridge = float(ridge)
        self.passive_weight = float(passive_weight)
        self._model = robot.model
        self._data = robot.model.createData()  # the fit's own, so it shares nothing
        self._n = n = robot.n
        self._p = robot.p
        self._pi0 = nominal_parameters(robot)
        self._scales = parameter_scales(self._pi0)
        P = self._pi0.size
        self._armature = np.asarray(robot.model.armature, dtype=float).copy()
        self._w = np.ones(n)
        self._w[robot.p] = self.passive_weight
        # W = diag(1, ..., passive_weight², ..., 1): the squared row weights.
        self._G = np.zeros((P, P))  # Σ Yᵀ W Y
        self._g = np.zeros(P)  # Σ Yᵀ W τ
        self._s = 0.0  # Σ τᵀ W τ
        self._trace_active = 0.0  # trace of the scaled active rows' part of Σ Yᵀ W Y
        self._rows = 0
        # Work arrays: the batch of weighted rows not yet in G, the interval's inputs X (q0, dq0,
        # q1, dq1, tau), its centre Z = C X (q, dq, ddq) for the h of C, the target torque.
        self._Yb = np.empty((_BATCH * n, P))
        self._bb = np.empty(_BATCH * n)
        self._nb = 0
        self._X = np.empty((5, n))
        self._Z = np.empty((3, n))
        self._C = np.zeros((3, 5))
        self._h = math.nan
        self._target = np.empty(n)
        self._shape = (n,)
        # θ -> q: Pinocchio's configuration vector, written in place where the layout allows.
        idx_q = np.array([robot.model.joints[i].idx_q for i in range(1, robot.model.njoints)])
        self._cfg = np.empty(robot.model.nq)
        if not robot.continuous.any() and np.array_equal(idx_q, np.arange(n)):
            self._layout = "plain"  # q = θ
        elif robot.continuous.all() and np.array_equal(idx_q, 2 * np.arange(n)):
            self._layout = "circle"  # q = (cos θ_1, sin θ_1, cos θ_2, ...)
        else:
            self._layout = "mixed"  # robot.configuration
        self._pi: np.ndarray | None = None
        self._robot_hat: UnderactuatedRobot | None = None
        self._adjusted: tuple[tuple[str, str], ...] = ()

    # ---------------------------------------------------------------- accumulation

    def _vector(self, value: ArrayLike, what: str) -> np.ndarray:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"InertialFit.add_interval: {what} must be {self._n} numbers, "
                             f"got {value!r}") from exc
        if arr.shape != (self._n,):
            raise InputError(f"InertialFit.add_interval: {what} must be {self._n} numbers (one "
                             f"per joint of robot '{self._robot.name}'), got an array of shape "
                             f"{arr.shape}")
        return arr

    def _configuration(self, theta: np.ndarray) -> np.ndarray:
        """``robot.configuration(theta)`` into a reused array (the planar arms' layouts)."""
        if self._layout == "plain":
            return theta
        if self._layout == "circle":
            cfg = self._cfg
            np.cos(theta, out=cfg[0::2])
            np.sin(theta, out=cfg[1::2])
            return cfg
        return self._robot.configuration(theta)

    def _set_h(self, h: float) -> None:
        try:
            value = float(h)
        except (TypeError, ValueError) as exc:
            raise InputError(f"InertialFit.add_interval: h must be a number (s), "
                             f"got {h!r}") from exc
        if not (value > 0.0 and math.isfinite(value)):
            raise InputError(f"InertialFit.add_interval: h must be a finite time > 0 s, "
                             f"got {value}")
        C = self._C
        C[0, 0] = C[0, 2] = C[1, 1] = C[1, 3] = 0.5  # centre: q, dq averaged
        C[2, 1], C[2, 3] = -1.0 / value, 1.0 / value  # ddq = (dq1 - dq0) / h
        self._h = value

    def add_interval(self, q0: ArrayLike, dq0: ArrayLike, q1: ArrayLike, dq1: ArrayLike,
                     tau: ArrayLike, h: float) -> None:
        """One zero-order-hold interval of length h (s): measured angles/rates (rad, rad/s;
        nv-vectors, the robot's 'theta' convention) at its start and end, and the torque held
        over it (N m, n-vector; the passive entry is ignored and taken as 0, but must be finite).

        The row is taken at the interval's centre: q, dq averaged, ddq = (dq1 − dq0)/h (matches
        the hold to second order in h). The angles must be continuous over the interval (not
        wrapped between q0 and q1). The target torque is tau − armature × ddq (the rotors' part
        of M(θ) is not in the regressor), and −armature_p × ddq_p for the passive row.
        Accumulates the normal equations (Yᵀ W Y, Yᵀ W τ), not the rows, so memory is
        constant; the cost is one regressor evaluation (about 20 µs in all for planar_2r).

        Raises:
            InputError: a vector of the wrong size, a non-finite value, or h not > 0.
        """
        X = self._X
        try:
            for row, value, what in zip(range(5), (q0, dq0, q1, dq1, tau), _INPUTS):
                if not (type(value) is np.ndarray and value.shape == self._shape):
                    value = self._vector(value, what)
                X[row] = value
        except (TypeError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"InertialFit.add_interval: {what} must be {self._n} numbers, "
                             f"got {value!r}") from exc
        # One sum finds a NaN or an infinity anywhere (and refuses values near overflow).
        if not math.isfinite(float(X.sum())):
            bad = [w for w, x in zip(_INPUTS, X) if not np.isfinite(x).all()] or list(_INPUTS)
            raise InputError("InertialFit.add_interval: angles, rates and torques must be "
                             f"finite numbers; not so in {', '.join(bad)}")
        if h != self._h:
            self._set_h(h)
        Z = self._Z
        np.dot(self._C, X, out=Z)
        q, dq, ddq = Z
        target = self._target
        np.multiply(self._armature, ddq, out=target)
        np.subtract(X[4], target, out=target)
        target[self._p] = -self._armature[self._p] * ddq[self._p]
        Y = pin.computeJointTorqueRegressor(self._model, self._data, self._configuration(q),
                                            dq, ddq)
        n, k = self._n, self._nb * self._n
        np.multiply(Y, self._w[:, None], out=self._Yb[k:k + n])
        np.multiply(target, self._w, out=self._bb[k:k + n])
        self._nb += 1
        self._rows += 1
        if self._nb == _BATCH:
            self._flush()
        self._pi = None
        self._robot_hat = None

    def _flush(self) -> None:
        k = self._nb * self._n
        if k:
            Y, b = self._Yb[:k], self._bb[:k]
            self._G += Y.T @ Y
            self._g += Y.T @ b
            self._s += float(b @ b)
            active = np.ones(self._n, dtype=bool)
            active[self._p] = False
            Ya = Y.reshape(self._nb, self._n, -1)[:, active] * self._scales
            self._trace_active += float(np.einsum("ijk,ijk->", Ya, Ya))
            self._nb = 0

    @property
    def rows(self) -> int:
        """Intervals accumulated so far."""
        return self._rows

    # ---------------------------------------------------------------- solution

    def _require_rows(self, what: str) -> None:
        if self._rows == 0:
            raise InputError(f"InertialFit.{what}: no intervals yet; call add_interval first")

    def _system(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The scaled normal matrix, its right-hand side (toward π₀) and the ridge."""
        self._flush()
        S = self._scales
        A = self._G * S[:, None] * S[None, :]
        r = S * (self._g - self._G @ self._pi0)
        # The ridge is relative to the active rows' scale: the passive row's weight must not
        # make it stronger (it would pull the active parameters back to the prior).
        trace = self._trace_active if self._trace_active > 0 else float(np.trace(A))
        lam = self.ridge * (trace / A.shape[0] if trace > 0 else 1.0)
        return A, r, lam

    def parameters(self) -> np.ndarray:
        """Identified dynamic parameters (10 per body, Pinocchio's toDynamicParameters order).

        The ridge least-squares estimate as solved (it may be physically inconsistent where the
        data are poor; :meth:`robot` makes it consistent). A copy, (10 n,).

        Raises:
            InputError: no intervals yet.
        """
        self._require_rows("parameters")
        if self._pi is None:
            A, r, lam = self._system()
            A[np.diag_indices_from(A)] += lam
            try:
                z = np.linalg.solve(A, r)
            except np.linalg.LinAlgError:
                z = np.full_like(r, np.nan)
            if not np.all(np.isfinite(z)):  # only if the data overflowed: keep the prior
                logger.warning("InertialFit of robot '%s': the normal equations are not "
                               "finite (overflowing data); keeping the nominal parameters",
                               self._robot.name)
                z = np.zeros_like(r)
            self._pi = self._pi0 + self._scales * z
        return self._pi.copy()

    def robot(self) -> UnderactuatedRobot:
        """The identified robot (name '<name> (identified)'), same passive joint, gravity,
        locks, armature; its inertias made physically consistent as by
        :func:`robot_with_parameters` (so M(θ) is positive definite).

        Raises:
            InputError: no intervals yet.
        """
        self._require_rows("robot")
        if self._robot_hat is None:
            self._robot_hat, self._adjusted = _robot_and_changes(
                self._robot, self.parameters(), f"{self._robot.name} (identified)")
        return self._robot_hat

    def report(self) -> FitReport:
        """Rows, conditioning, residual and change from nominal of the current fit.

        Raises:
            InputError: no intervals yet.
        """
        self._require_rows("report")
        pi = self.parameters()
        A, _, lam = self._system()
        eig = np.clip(np.linalg.eigvalsh(A), 0.0, None)
        res2 = float(pi @ self._G @ pi - 2.0 * pi @ self._g + self._s)
        change = (pi - self._pi0) / self._scales
        self.robot()  # builds (once) and records the bodies it had to adjust
        return FitReport(
            rows=self._rows,
            condition=float((eig.max() + lam) / (eig.min() + lam)),
            identifiable=int(np.count_nonzero(eig > lam)),
            residual_rms=math.sqrt(max(res2, 0.0) / (self._rows * self._n)),
            relative_change=change,
            max_relative_change=float(np.abs(change).max()),
            adjusted=self._adjusted,
        )

    def __repr__(self) -> str:
        return (f"InertialFit({self._robot.name!r}, rows={self._rows}, ridge={self.ridge:g}, "
                f"passive_weight={self.passive_weight:g})")
