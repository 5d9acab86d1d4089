"""Online identification of inertial parameters from Swing A (prototype for issue 13)."""
import dataclasses, time
import numpy as np, pinocchio as pin
from nonholo.model import UnderactuatedRobot
from nonholo.feedback import Controller, Gains
from nonholo.integrate import integrate_swing, RK4
from nonholo.constants import TWO_PI
from nonholo.results import Phase


def params_of(robot):
    m = robot.model
    return np.concatenate([m.inertias[i].toDynamicParameters() for i in range(1, m.njoints)])


def param_scales(pi0):
    """Per-parameter scales for the ridge: m, mc (3), I (6) of each link."""
    out = []
    for k in range(0, pi0.size, 10):
        blk = pi0[k:k + 10]
        m = max(abs(blk[0]), 1e-3)
        mc = max(np.abs(blk[1:4]).max(), 0.1 * m)
        I = max(np.abs(blk[4:10]).max(), 1e-3)
        out += [m] + [mc] * 3 + [I] * 6
    return np.array(out)


def robot_with(robot, pi):
    model = pin.Model(robot.model)
    for i in range(1, model.njoints):
        model.inertias[i] = pin.Inertia.FromDynamicParameters(pi[10 * (i - 1):10 * i])
    return UnderactuatedRobot(model, robot.passive_name, gravity=robot.gravity,
                              name=f"{robot.name} (identified)", urdf_path=robot.urdf_path,
                              package_dirs=robot.package_dirs, locked=robot.locked)


def regressor_rows(robot, q, dq, ddq):
    """Y (K, n, P) on the model with gravity (the torque the motors see)."""
    model, data = robot.model, robot.data
    Y = []
    for th, v, a in zip(q, dq, ddq):
        Y.append(pin.computeJointTorqueRegressor(model, data, robot.configuration(th), v, a).copy())
    return np.array(Y)


def identify(robot, q, dq, ddq, tau, *, ridge=1e-6, passive_weight=1.0, mode="all"):
    """Ridge least squares toward the nominal parameters.

    Rows: active rows = applied torques, passive row = 0 (weighted). ``mode``: "all" (every
    link), "passive" (only the links beyond the passive joint are free; the others nominal).
    Returns (pi_hat, pi0).
    """
    pi0 = params_of(robot)
    Y = regressor_rows(robot, q, dq, ddq)  # (K, n, P)
    K, n, P = Y.shape
    w = np.ones(n); w[robot.p] = passive_weight
    tau = np.array(tau, dtype=float).copy(); tau[:, robot.p] = 0.0
    A = (Y * w[None, :, None]).reshape(K * n, P)
    b = (tau * w[None, :]).reshape(K * n)
    sc = param_scales(pi0)
    free = np.ones(P, dtype=bool)
    if mode == "passive":
        pj = robot.p + 1
        links = [j for j in range(1, robot.model.njoints) if pj in robot.model.supports[j]]
        free[:] = False
        for j in links:
            free[10 * (j - 1):10 * j] = True
    # variables z = (pi - pi0) / sc on the free parameters
    As = A[:, free] * sc[free]
    r = b - A @ pi0
    # normalise the ridge by the data's scale
    lam = ridge * np.trace(As.T @ As) / max(As.shape[1], 1)
    z = np.linalg.solve(As.T @ As + lam * np.eye(As.shape[1]), As.T @ r)
    pi = pi0.copy(); pi[free] += z * sc[free]
    return pi, pi0


def lam_of(robot):
    """λ = (I_origin_zz) / (m c_x) of the passive link of planar_2r (Eq. 29), m."""
    ip = robot.model.inertias[robot.p + 1].toDynamicParameters()
    return ip[9] / np.hypot(ip[1], ip[2])


def fit_signals(q, dq, tau, h, smooth=None):
    """The rows the fit uses. ``smooth=None``: mid-interval values, q and dq averaged, ddq by
    differences of dq, the held torque (exact sensors). ``smooth=(window, order)``: a
    Savitzky-Golay fit of the measured angles gives q, dq, ddq, and the torques pass the same
    smoothing filter (noisy or quantised sensors); every ``stride``-th row is kept."""
    K = min(len(q), len(tau)) - 1
    if smooth is None:
        return (0.5 * (q[:K] + q[1:K + 1]), 0.5 * (dq[:K] + dq[1:K + 1]),
                (dq[1:K + 1] - dq[:K]) / h, tau[:K])
    from scipy.signal import savgol_filter
    win, order = smooth[:2]
    stride = smooth[2] if len(smooth) > 2 else 1
    q, tau = q[:K + 1], tau[:K + 1]
    win = min(win, (len(q) - 1) // 2 * 2 + 1)
    qs = savgol_filter(q, win, order, deriv=0, axis=0)
    dqs = savgol_filter(q, win, order, deriv=1, delta=h, axis=0)
    ddqs = savgol_filter(q, win, order, deriv=2, delta=h, axis=0)
    # the torque is held over [t_k, t_k + h): the rows are taken at the intervals' centres
    # (states averaged), with the held torque, as for exact sensors
    qs, dqs, ddqs = (0.5 * (x[:-1] + x[1:]) for x in (qs, dqs, ddqs))
    ts = tau[:-1]
    cut = win // 2
    sl = slice(cut, len(q) - 1 - cut, stride)
    return qs[sl], dqs[sl], ddqs[sl], ts[sl]


class IdController(Controller):
    """Sec. 4 controller that identifies the model from Swing A and re-plans Swing B on it.

    After Swing A: ridge LS on the recorded samples (mid-interval: q, dq averaged, ddq by
    finite differences of dq, the held torque), identified robot, Swing B re-integrated
    backward from the goal on it, the controller continues (free rotation to the identified
    θ_pB, κ_B from the measured rate, Eq. 21/28) on the identified robot.
    """

    def __init__(self, plan, gains=None, *, ridge=1e-6, mode="all", steps=256, replan=None,
                 min_gap=0.0, smooth=None, **kw):
        super().__init__(plan, "feedback", gains)
        self.log_t, self.log_q, self.log_dq, self.log_tau = [], [], [], []
        self.ridge, self.mode, self.steps = ridge, mode, steps
        self.smooth = smooth
        self.info = {}
        self.replan = replan  # optional hook (ctrl, t, theta, dtheta) -> None after ident
        self.min_gap = min_gap
        self.kw = kw

    def command(self, t, theta, dtheta, hold=0.0):
        if self.phase == Phase.SWING_A:
            self.log_t.append(t); self.log_q.append(np.array(theta, float))
            self.log_dq.append(np.array(dtheta, float))
        tau = super().command(t, theta, dtheta, hold)
        if len(self.log_tau) < len(self.log_t):
            self.log_tau.append(tau.copy())
        return tau

    def _identify(self):
        q, dq = np.array(self.log_q), np.array(self.log_dq)
        tau = np.array(self.log_tau)
        h = self.log_t[1] - self.log_t[0]
        qm, dqm, ddq, tm = fit_signals(q, dq, tau, h, self.smooth)
        return identify(self.plan.robot, qm, dqm, ddq, tm, ridge=self.ridge, mode=self.mode)

    def _end_swing(self, t, theta, dtheta, t_end):
        if self.run is not None and self.run.name == "a" and "pi" not in self.info:
            w0 = time.perf_counter()
            pi, pi0 = self._identify()
            w1 = time.perf_counter()
            rob = robot_with(self.plan.robot, pi)
            w2 = time.perf_counter()
            p = self.plan
            tab = integrate_swing(rob, p.swing_b, p.goal[rob.p], backward=True,
                                  integrator=RK4(self.steps))
            w3 = time.perf_counter()
            self.info.update(pi=pi, pi0=pi0, t_fit=w1 - w0, t_robot=w2 - w1, t_integrate=w3 - w2,
                             theta_pB_nom=p.theta_pB, theta_pB_id=float(tab.theta[0, 0]),
                             rate_b_nom=float(p.path_b.dtheta[0, 0]),
                             rate_b_id=float(tab.dtheta[0, 0]), samples=len(self.log_q))
            self.plan = dataclasses.replace(p, robot=rob, path_b=tab)
            self.robot = rob
            if self.replan is not None:
                self.replan(self, t, theta, dtheta)
        super()._end_swing(t, theta, dtheta, t_end)
        if "gap" not in self.info and self.passive_target is not None:
            self.info["gap"] = float(self._rate_sign * (self.passive_target - theta[self.robot.p]))
            self.info["rate_A_end"] = float(dtheta[self.robot.p])
