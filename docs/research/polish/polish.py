"""Prototype for issue 17: polish nonholo's exact plan into a near-time-optimal motion.

Free-final-time OCP, direct multiple shooting (N intervals, RK4 with M substeps each),
piecewise-constant active accelerations as controls, states (theta, dtheta) at the nodes, and
T (uniform grid) or one step length per interval (free_steps). The passive joint's
acceleration comes from Pinocchio (RNEA on the loaded URDF, tau_p = 0), its Jacobian from
pinocchio.computeRNEADerivatives (implicit function theorem on tau_p = 0). IPOPT with a
limited-memory Hessian (no second derivatives from Pinocchio).

Two ways to give casadi the derivatives:
  mode="numpy" (default): the defects g(w) and their exact sparse Jacobian are assembled in
      numpy (RK4 sensitivities propagated stage by stage, batched over the intervals) and
      handed to IPOPT through one casadi.Callback with a Jacobian callback.
  mode="graph": RK4 written in casadi MX, the passive acceleration a batched casadi.Callback
      with a Jacobian callback; casadi's AD does the chain rule (slower: many AD sweeps, each
      calling back into Python; memoized).

Verification: (1) the optimal controls re-integrated by DOP853 on the reduced dynamics;
(2) the torques of that motion (RNEA with tau_p = 0) replayed by DOP853 on
arm.forward_dynamics (Pinocchio ABA) from the start with tau_p = 0: (2a) per-interval cubic
splines (integration restarted at the control breaks), (2b) 1 kHz uniform samples, linear.

Usage: python polish.py [numpy|graph]
"""

import sys
import time

import casadi as ca
import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

import nonholo


# --------------------------------------------------------------------------- Pinocchio bits

class PassiveDyn:
    """theta_pdd(theta, dtheta, theta_add) with tau_p = 0 and its Jacobian, on the loaded model."""

    def __init__(self, arm):
        self.arm = arm
        self.n = arm.n
        self.p = arm.p
        self.a = arm.a
        self.model = arm.model            # with the model's gravity: tau_p = 0 means unactuated
        self.data = self.model.createData()
        self.ncalls = 0
        self.njac = 0
        self.nhit = 0
        self._vcache = {}
        self._jcache = {}

    def _cached(self, cache, Z, fun):
        """casadi asks for the same point in every AD sweep: memoize on the bytes of Z."""
        key = Z.tobytes()
        out = cache.get(key)
        if out is None:
            if len(cache) > 64:
                cache.clear()
            out = cache[key] = fun()
        else:
            self.nhit += 1
        return out

    def value(self, Z):
        """Z: (2n+na, B) stacked [theta; dtheta; ddtheta_a] -> (B,) passive accelerations."""
        n, p, a = self.n, self.p, self.a
        th, dth, dda = Z[:n].T, Z[n:2 * n].T, Z[2 * n:].T
        B = th.shape[0]
        # batched RNEA (rneaInParallel): tau_p(a_p = 0) and the column M e_p
        th2 = np.concatenate([th, th])
        v2 = np.zeros((2 * B, n)); v2[:B] = dth
        a2 = np.zeros((2 * B, n)); a2[:B, a] = dda; a2[B:, p] = 1.0
        tau = self.arm.rnea(th2, v2, a2, gravity=True)
        # second half: M e_p + b + g at v = 0 ... subtract the a=0, v=0 part (gravity) once more
        g = self.arm.rnea(th, np.zeros((B, n)), np.zeros((B, n)), gravity=True)[:, p] \
            if self.arm.gravity else 0.0
        mpp = tau[B:, p] - g
        self.ncalls += 1
        return -tau[:B, p] / mpp

    def jacobian(self, Z, app):
        """(B, 2n+na) d app / d[theta, dtheta, ddtheta_a] by computeRNEADerivatives.

        Implicit function theorem on tau_p(theta, dtheta, [ddtheta_a, app]) = 0:
        d app = -(dtau_p/dtheta dtheta + dtau_p/ddtheta ddtheta + M_pa dddtheta_a) / M_pp.
        Pinocchio's derivatives are w.r.t. the tangent (v) space: for a continuous joint
        (q = cos, sin) that is the angle itself.
        """
        n, p, a = self.n, self.p, self.a
        B = Z.shape[1]
        J = np.empty((B, Z.shape[0]))
        Q = self.arm.configuration(Z[:n].T)            # (nq, B), once for the batch
        V = np.ascontiguousarray(Z[n:2 * n].T)
        A = np.zeros((B, n)); A[:, a] = Z[2 * n:].T; A[:, p] = app
        lo = np.minimum(a, p); hi = np.maximum(a, p)   # data.M: upper triangle only
        model, data, rd = self.model, self.data, pin.computeRNEADerivatives
        for b in range(B):
            dq, dv, M = rd(model, data, Q[:, b], V[b], A[b])
            s = -1.0 / M[p, p]
            J[b, :n] = dq[p] * s
            J[b, n:2 * n] = dv[p] * s
            J[b, 2 * n:] = M[lo, hi] * s
        self.njac += 1
        return J


class JacCB(ca.Callback):
    def __init__(self, name, dyn, nz, B, opts=None):
        ca.Callback.__init__(self)
        self.dyn, self.nz, self.B = dyn, nz, B
        rows = np.repeat(np.arange(B), nz)
        cols = np.arange(B * nz)                       # column-major vec(Z): col = b*nz + i
        self.sp = ca.Sparsity.triplet(B, nz * B, rows.tolist(), cols.tolist())
        self.construct(name, opts or {})

    def get_n_in(self): return 2
    def get_n_out(self): return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.nz, self.B) if i == 0 else ca.Sparsity.dense(1, self.B)

    def get_sparsity_out(self, i): return self.sp

    def eval(self, arg):
        Z = np.array(arg[0]).reshape(self.nz, self.B, order="F")
        app = np.array(arg[1]).ravel()
        J = self.dyn._cached(self.dyn._jcache, Z, lambda: self.dyn.jacobian(Z, app))                  # (B, nz): CCS order = b major, i minor
        return [ca.DM(self.sp, J.ravel())]


class PassiveCB(ca.Callback):
    """Batched: Z (2n+na, B) -> passive accelerations (1, B)."""

    def __init__(self, name, dyn, B, opts=None):
        ca.Callback.__init__(self)
        self.dyn, self.B = dyn, B
        self.nz = 2 * dyn.n + len(dyn.a)
        self.construct(name, opts or {})

    def get_n_in(self): return 1
    def get_n_out(self): return 1
    def get_sparsity_in(self, i): return ca.Sparsity.dense(self.nz, self.B)
    def get_sparsity_out(self, i): return ca.Sparsity.dense(1, self.B)

    def eval(self, arg):
        Z = np.array(arg[0]).reshape(self.nz, self.B, order="F")
        return [ca.DM(self.dyn._cached(self.dyn._vcache, Z, lambda: self.dyn.value(Z))).T]

    def has_jacobian(self): return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jac = JacCB(name, self.dyn, self.nz, self.B, opts)   # keep a reference
        return self._jac


class Shooting:
    """Multiple-shooting defects and their exact Jacobian in numpy, batched over intervals.

    w = [vec(Xs) (2n, N+1), vec(Us) (na, N), time] (scaled: X = xs*Xs, U = us*Us), where
    time is T (uniform grid, h_k = T/N) or, with free_steps, H (N,) with h_k = hs*H_k.
    g_k = (X_{k+1} - RK4^M(X_k, U_k, h_k)) / xs. Sensitivities of RK4 are propagated
    stage by stage (chain rule), with the passive acceleration's Jacobian from Pinocchio.
    """

    def __init__(self, dyn, N, M, xs, us, free_steps=False, hs=1.0):
        self.dyn, self.N, self.M = dyn, N, M
        self.free, self.hs = free_steps, hs
        self.n, self.p, self.a = dyn.n, dyn.p, np.asarray(dyn.a)
        self.nx, self.na = 2 * dyn.n, len(dyn.a)
        self.xs, self.us = np.asarray(xs, float), np.asarray(us, float)
        nx, na = self.nx, self.na
        self.nt = N if free_steps else 1
        self.it = nx * (N + 1) + na * N                 # index of the first time variable
        self.nw = self.it + self.nt
        self.ng = nx * N
        rows, cols = [], []
        for k in range(N):
            r = k * nx + np.arange(nx)
            rows.append(np.repeat(r, nx)); cols.append(np.tile(k * nx + np.arange(nx), nx))
            rows.append(r); cols.append((k + 1) * nx + np.arange(nx))
            rows.append(np.repeat(r, na)); cols.append(np.tile(nx * (N + 1) + k * na + np.arange(na), nx))
            rows.append(r); cols.append(np.full(nx, self.it + (k if free_steps else 0)))
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        self.sp = ca.Sparsity.triplet(self.ng, self.nw, rows.tolist(), cols.tolist())
        self.perm = np.lexsort((rows, cols))           # triplet order -> CCS order
        self._key = None
        self.t_eval = 0.0

    def _f(self, y, u):
        """y (N, nx), u (N, na) -> dy (N, nx), F (N, nx, nx+na): d dy / d[y, u]."""
        n, p, a, N = self.n, self.p, self.a, self.N
        Z = np.vstack([y.T, u.T])
        app = self.dyn.value(Z)
        J = self.dyn.jacobian(Z, app)
        dy = np.empty_like(y)
        dy[:, :n] = y[:, n:]
        dy[:, n + a] = u
        dy[:, n + p] = app
        F = np.zeros((N, self.nx, self.nx + self.na))
        F[:, np.arange(n), n + np.arange(n)] = 1.0
        F[:, n + a, self.nx + np.arange(self.na)] = 1.0
        F[:, n + p, :] = J
        return dy, F

    def evaluate(self, w):
        key = w.tobytes()
        if key == self._key:
            return self._g, self._J
        t0 = time.perf_counter()
        N, M, nx, na = self.N, self.M, self.nx, self.na
        X = w[:nx * (N + 1)].reshape(N + 1, nx) * self.xs
        U = w[nx * (N + 1):self.it].reshape(N, na) * self.us
        if self.free:
            c = self.hs / M                              # d(substep)/dH_k
            h = (c * w[self.it:])[:, None]
        else:
            c = 1.0 / (N * M)                            # d(substep)/dT
            h = c * w[-1]
        nd = nx + na + 1                                # sensitivity columns [x0 | u | T]
        x = X[:-1].copy()
        D = np.zeros((N, nx, nd)); D[:, :, :nx] = np.eye(nx)

        def stage(y, Dy):
            dy, F = self._f(y, U)
            Dk = np.einsum("bij,bjk->bik", F[:, :, :nx], Dy)
            Dk[:, :, nx:nx + na] += F[:, :, nx:]
            return dy, Dk

        hD = h[:, :, None] if self.free else h          # broadcast over (N, nx, nd)
        for _ in range(M):
            k1, D1 = stage(x, D)
            y = x + h / 2 * k1; Dy = D + hD / 2 * D1; Dy[:, :, -1] += c / 2 * k1
            k2, D2 = stage(y, Dy)
            y = x + h / 2 * k2; Dy = D + hD / 2 * D2; Dy[:, :, -1] += c / 2 * k2
            k3, D3 = stage(y, Dy)
            y = x + h * k3; Dy = D + hD * D3; Dy[:, :, -1] += c * k3
            k4, D4 = stage(y, Dy)
            ks = k1 + 2 * k2 + 2 * k3 + k4
            D = D + hD / 6 * (D1 + 2 * D2 + 2 * D3 + D4); D[:, :, -1] += c / 6 * ks
            x = x + h / 6 * ks
        g = ((X[1:] - x) / self.xs).ravel()
        # Jacobian blocks in the triplet order of __init__ (per interval)
        inv = (1.0 / self.xs)[None, :, None]
        Bx = -(D[:, :, :nx] * inv) * self.xs[None, None, :]
        Bu = -(D[:, :, nx:nx + na] * inv) * self.us[None, None, :]
        BT = -(D[:, :, -1] / self.xs)
        vals = np.concatenate([Bx.reshape(N, -1), np.ones((N, nx)), Bu.reshape(N, -1), BT],
                              axis=1).ravel()
        self._key, self._g, self._J = key, g, vals[self.perm]
        self.t_eval += time.perf_counter() - t0
        return g, self._J


class ShootJacCB(ca.Callback):
    def __init__(self, name, sh, opts=None):
        ca.Callback.__init__(self); self.sh = sh; self.construct(name, opts or {})
    def get_n_in(self): return 2
    def get_n_out(self): return 1
    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.sh.nw, 1) if i == 0 else ca.Sparsity.dense(self.sh.ng, 1)
    def get_sparsity_out(self, i): return self.sh.sp
    def eval(self, arg):
        return [ca.DM(self.sh.sp, self.sh.evaluate(np.array(arg[0]).ravel())[1])]


class ShootCB(ca.Callback):
    def __init__(self, name, sh, opts=None):
        ca.Callback.__init__(self); self.sh = sh; self.construct(name, opts or {})
    def get_n_in(self): return 1
    def get_n_out(self): return 1
    def get_sparsity_in(self, i): return ca.Sparsity.dense(self.sh.nw, 1)
    def get_sparsity_out(self, i): return ca.Sparsity.dense(self.sh.ng, 1)
    def eval(self, arg):
        return [ca.DM(self.sh.evaluate(np.array(arg[0]).ravel())[0])]
    def has_jacobian(self): return True
    def get_jacobian(self, name, inames, onames, opts):
        self._jac = ShootJacCB(name, self.sh, opts)
        return self._jac


# --------------------------------------------------------------------------- the OCP

def polish(arm, plan, N=60, M=2, reg=1e-4, acc_limit=None, verbose=False, mode="numpy",
           free_steps=False, step_range=(0.5, 1.5), step_reg=1e-3):
    n, p, a = arm.n, arm.p, list(arm.a)
    na = len(a)
    T0 = plan.durations.total
    if acc_limit is None:
        acc_limit = next(c.limit for c in plan.constraints.items
                         if type(c).__name__ == "AccelerationLimit")
    acc_limit = np.broadcast_to(np.asarray(acc_limit, float), (na,))
    vlim = np.asarray(arm.velocity_limit, float)
    start = plan.sample(0.0).q[0]
    goal = plan.sample(T0).q[0]                      # the plan's unwrapped goal (its homotopy)

    dyn = PassiveDyn(arm)
    f_pass = PassiveCB("passive_acc", dyn, N)

    def f(X, U):                                     # X (2n, N), U (na, N) -> dX (2n, N)
        app = f_pass(ca.vertcat(X, U))               # (1, N)
        rows = [None] * n
        for j, i in enumerate(a):
            rows[i] = U[j, :]
        rows[p] = app
        return ca.vertcat(X[n:, :], *rows)

    # scaling: angles ~1, rates ~10, accelerations ~ acc_limit
    xs = np.concatenate([np.ones(n), 10.0 * np.ones(n)])
    us = acc_limit.copy()
    hs = T0 / N
    if mode == "graph":       # casadi builds RK4 and its derivatives through the callback
        Xs = ca.MX.sym("X", 2 * n, N + 1)               # scaled
        Us = ca.MX.sym("U", na, N)                      # scaled (in [-1, 1])
        T = ca.MX.sym("T")
        X = ca.diag(ca.DM(xs)) @ Xs
        U = ca.diag(ca.DM(us)) @ Us
        h = T / (N * M)
        x = X[:, :N]
        for _ in range(M):                               # RK4, batched over the N intervals
            k1 = f(x, U)
            k2 = f(x + h / 2 * k1, U)
            k3 = f(x + h / 2 * k2, U)
            k4 = f(x + h * k3, U)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        defect = (X[:, 1:] - x) / ca.DM(xs)             # scaled defects
        g = ca.vec(defect)
        w = ca.vertcat(ca.vec(Xs), ca.vec(Us), T)
        sh = None
        free_steps = False
        Tsum = T
    else:                     # numpy: defects and exact Jacobian assembled by hand, one call
        sh = Shooting(dyn, N, M, xs, us, free_steps, hs)
        shoot = ShootCB("shoot", sh)
        w = ca.MX.sym("w", sh.nw)
        Xs = ca.reshape(w[:2 * n * (N + 1)], 2 * n, N + 1)
        Us = ca.reshape(w[2 * n * (N + 1):sh.it], na, N)
        Tsum = hs * ca.sum1(w[sh.it:]) if free_steps else w[-1]
        g = shoot(w)
    dU = Us[:, 1:] - Us[:, :-1]
    J = Tsum + reg * T0 * ca.sumsqr(dU)              # time + a small smoothing of the controls
    if free_steps:                                   # steps unique on singular arcs
        J = J + step_reg * T0 * ca.sumsqr(w[sh.it:] - 1.0)

    # bounds
    lbX = np.tile(np.concatenate([-np.inf * np.ones(n), -vlim / xs[n:]])[:, None], (1, N + 1))
    ubX = -lbX
    x0 = np.concatenate([start, np.zeros(n)]) / xs
    xg = np.concatenate([goal, np.zeros(n)]) / xs
    lbX[:, 0] = ubX[:, 0] = x0
    lbX[:, -1] = ubX[:, -1] = xg
    if free_steps:            # each interval between step_range x T0/N (RK4 accuracy)
        lbt, ubt, wt = np.full(N, step_range[0]), np.full(N, step_range[1]), np.ones(N)
    else:
        lbt, ubt, wt = [0.3 * T0], [1.5 * T0], [T0]
    lbw = np.concatenate([lbX.ravel(order="F"), -np.ones(na * N), lbt])
    ubw = np.concatenate([ubX.ravel(order="F"), np.ones(na * N), ubt])

    # warm start from the exact plan
    tk = np.linspace(0.0, T0, N + 1)
    S = plan.sample(tk)
    Xw = np.vstack([S.q.T, S.dq.T]) / xs[:, None]
    tm = np.linspace(0.0, T0, N * 8 + 1)           # interval means of the plan's ddtheta_a
    Sm = plan.sample(tm)
    Uw = np.empty((na, N))
    for k in range(N):
        sl = slice(8 * k, 8 * k + 9)
        Uw[:, k] = np.trapezoid(Sm.ddq[sl][:, a], tm[sl], axis=0) / (T0 / N)
    Uw = np.clip(Uw / us[:, None], -1, 1)
    w0 = np.concatenate([Xw.ravel(order="F"), Uw.ravel(order="F"), wt])

    ipopt = {
        "hessian_approximation": "limited-memory",
        "limited_memory_max_history": 6,
        "tol": 1e-8, "constr_viol_tol": 1e-10, "acceptable_tol": 1e-6,
        "acceptable_constr_viol_tol": 1e-9, "acceptable_iter": 5,
        "max_iter": 500, "print_level": 5 if verbose else 0,
        "mu_strategy": "adaptive", "nlp_scaling_method": "gradient-based",
        "bound_push": 1e-6, "bound_frac": 1e-6,     # keep the warm start where it is
        "mu_init": 1e-3, "warm_start_init_point": "yes",
        "linear_solver": "mumps", **(IPOPT_EXTRA if "IPOPT_EXTRA" in globals() else {}),
    }
    t_build = time.perf_counter()
    solver = ca.nlpsol("polish", "ipopt", {"x": w, "f": J, "g": g},
                       {"ipopt": ipopt, "print_time": False})
    t_build = time.perf_counter() - t_build
    t0 = time.perf_counter()
    sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0)
    wall = time.perf_counter() - t0
    st = solver.stats()
    wopt = np.array(sol["x"]).ravel()
    Xo = wopt[:2 * n * (N + 1)].reshape(2 * n, N + 1, order="F") * xs[:, None]
    it = 2 * n * (N + 1) + na * N
    Uo = wopt[2 * n * (N + 1):it].reshape(na, N, order="F") * us[:, None]
    steps = hs * wopt[it:] if free_steps else np.full(N, wopt[-1] / N)
    tgrid = np.concatenate([[0.0], np.cumsum(steps)])
    To = float(tgrid[-1])
    return dict(T=To, X=Xo, U=Uo, tgrid=tgrid, free_steps=free_steps, wall=wall, build=t_build, iters=st["iter_count"],
                status=st["return_status"], success=st["success"], start=start, goal=goal,
                T0=T0, N=N, M=M, ncalls=dyn.ncalls, njac=dyn.njac, nhit=dyn.nhit,
                t_fun=st["t_wall_nlp_g"] + st["t_wall_nlp_jac_g"], stats=st,
                t_numpy=sh.t_eval if sh else float("nan"), mode=mode, solver=solver,
                defect=float(np.max(np.abs(np.array(sol["g"])))), acc_limit=acc_limit)


# --------------------------------------------------------------------------- verification

def reduced_rhs(arm, u):
    n, p, a = arm.n, arm.p, arm.a

    def rhs(t, x):
        th, dth = x[:n], x[n:]
        app = arm.passive_acceleration(th[None], dth[None], u[None])[0] if not arm.gravity \
            else _passive_with_gravity(arm, th, dth, u)
        dd = np.empty(n); dd[a] = u; dd[p] = app
        return np.concatenate([dth, dd])
    return rhs


def _passive_with_gravity(arm, th, dth, u):
    n, p, a = arm.n, arm.p, arm.a
    acc = np.zeros(n); acc[a] = u
    tau0 = arm.rnea(th, dth, acc)[p]
    mpp = arm.mass_matrix(th)[p, p]
    return -tau0 / mpp


def verify(arm, res, m=16, tol=1e-12, rate=1000.0):
    """(1) re-integrate the controls on the reduced dynamics; (2) replay the torques on ABA,
    (2a) per-interval cubic splines of tau (16 samples each, integration restarted at the
    control breaks), (2b) tau sampled at `rate` Hz on a uniform clock, linear interpolation,
    one integration over [0, T] (what a plain sampled trajectory gives)."""
    n, p, a = arm.n, arm.p, arm.a
    N, T, U, tg = res["N"], res["T"], res["U"], res["tgrid"]
    x = np.concatenate([res["start"], np.zeros(n)])
    splines, dense = [], []
    tau_p_max = 0.0
    tau_a_max = 0.0
    for k in range(N):
        tk = np.linspace(tg[k], tg[k + 1], m)
        sol = solve_ivp(reduced_rhs(arm, U[:, k]), (tg[k], tg[k + 1]), x, method="DOP853",
                        rtol=tol, atol=tol, t_eval=tk, dense_output=True)
        dense.append(sol.sol)
        Y = sol.y.T
        th, dth = Y[:, :n], Y[:, n:]
        dd = np.empty((m, n)); dd[:, a] = U[:, k]
        dd[:, p] = [reduced_rhs(arm, U[:, k])(0, y)[n + p] for y in Y]
        tau = arm.rnea(th, dth, dd)                  # polished torques, tau_p ~ 0
        tau_p_max = max(tau_p_max, np.abs(tau[:, p]).max())
        tau_a_max = max(tau_a_max, np.abs(tau[:, a]).max())
        splines.append(CubicSpline(tk, tau[:, a], axis=0))
        x = Y[-1]
    xg = np.concatenate([res["goal"], np.zeros(n)])
    err_reduced = np.abs(x - xg)

    # (2) independent replay: forward dynamics (ABA) with the interpolated torques, tau_p = 0
    x = np.concatenate([res["start"], np.zeros(n)])
    for k in range(N):
        spl = splines[k]

        def rhs(t, y, spl=spl):
            tau = np.zeros(n); tau[a] = spl(t)
            return np.concatenate([y[n:], arm.forward_dynamics(y[:n], y[n:], tau)])
        sol = solve_ivp(rhs, (tg[k], tg[k + 1]), x, method="DOP853", rtol=tol, atol=tol)
        x = sol.y[:, -1]
    err_replay = np.abs(x - xg)

    # (2b) uniform-clock samples, linear interpolation, no knowledge of the breaks
    ts = np.append(np.arange(0.0, T, 1.0 / rate), T)
    ks = np.clip(np.searchsorted(tg, ts, side="right") - 1, 0, N - 1)
    taus = np.empty((ts.size, len(a)))
    for k in np.unique(ks):
        sel = ks == k
        Y = dense[k](ts[sel]).T
        dd = np.empty((Y.shape[0], n)); dd[:, a] = U[:, k]
        dd[:, p] = [reduced_rhs(arm, U[:, k])(0, y)[n + p] for y in Y]
        taus[sel] = arm.rnea(Y[:, :n], Y[:, n:], dd)[:, a]

    def rhs_b(t, y):
        tau = np.zeros(n); tau[a] = [np.interp(t, ts, taus[:, j]) for j in range(len(a))]
        return np.concatenate([y[n:], arm.forward_dynamics(y[:n], y[n:], tau)])
    sol = solve_ivp(rhs_b, (0.0, T), np.concatenate([res["start"], np.zeros(n)]),
                    method="DOP853", rtol=1e-10, atol=1e-10, max_step=1.0 / rate)
    err_b = np.abs(sol.y[:, -1] - xg)
    return dict(err_sampled_pos=err_b[:n].max(), err_sampled_vel=err_b[n:].max(),err_reduced_pos=err_reduced[:n].max(), err_reduced_vel=err_reduced[n:].max(),
                err_replay_pos=err_replay[:n].max(), err_replay_vel=err_replay[n:].max(),
                tau_p_max=tau_p_max, tau_a_max=tau_a_max)


def report(arm, res, v, label):
    print(f"  [{label}] polished T = {res['T']:.4f} s  ({100 * (1 - res['T'] / res['T0']):.1f}% "
          f"shorter than the exact plan)")
    print(f"    IPOPT {res['status']} in {res['iters']} iterations, solve {res['wall']:.3f} s wall "
          f"(nlpsol build {res['build']:.3f} s); {res['t_fun']:.3f} s of it in g/jac_g "
          f"({res['t_numpy']:.3f} s numpy+Pinocchio; {res['ncalls']} batched passive-acc evals, "
          f"{res['njac']} batched Jacobians, {res['nhit']} cache hits); max defect {res['defect']:.1e}")
    steps = np.diff(res['tgrid'])
    print(f"    steps {steps.min():.4f}..{steps.max():.4f} s; max|u| = {np.abs(res['U']).max():.4f} "
          f"(limit {res['acc_limit'].max():.4f}); max|tau_a| = {v['tau_a_max']:.3f} N m; "
          f"max|tau_p| (RNEA on polished) {v['tau_p_max']:.1e} N m")
    print(f"    reduced re-integration (DOP853 1e-12):         |theta-goal| {v['err_reduced_pos']:.2e} rad, "
          f"|dtheta| {v['err_reduced_vel']:.2e} rad/s")
    print(f"    torque replay on ABA, per-interval splines:    |theta-goal| {v['err_replay_pos']:.2e} rad, "
          f"|dtheta| {v['err_replay_vel']:.2e} rad/s")
    print(f"    torque replay on ABA, 1 kHz samples, linear:   |theta-goal| {v['err_sampled_pos']:.2e} rad, "
          f"|dtheta| {v['err_sampled_vel']:.2e} rad/s")
    print("    u/limit per interval: "
          + "".join("+" if u > 0.98 else "-" if u < -0.98 else "." for u in res['U'][0] / res['acc_limit'][0]))


def main():
    arm = nonholo.load("planar_2r")
    goals = [(0.524, 1.571), (1.0, -2.0), (2.5, 3.0)]
    mode = sys.argv[1] if len(sys.argv) > 1 else "numpy"
    configs = [("uniform N=60 RK4x2", dict(N=60, M=2, mode=mode))]
    if mode == "numpy":
        configs.append(("free steps N=40 RK4x3", dict(N=40, M=3, free_steps=True)))
    print(f"arm {arm.name}: passive joint {arm.p}, active {list(arm.a)}, nq={arm.model.nq}, "
          f"nv={arm.model.nv}; derivatives: {mode}")
    for goal in goals:
        t0 = time.perf_counter()
        plan = nonholo.plan(arm, [0.0, 0.0], list(goal), optimize_profiles=True)
        tplan = time.perf_counter() - t0
        print(f"\ngoal {goal}: exact plan (optimize_profiles=True) {plan.durations.total:.4f} s, "
              f"planned in {tplan:.2f} s; target (unwrapped) {np.round(plan.sample(plan.durations.total).q[0], 4).tolist()}")
        for label, kw in configs:
            res = polish(arm, plan, **kw)
            v = verify(arm, res)
            report(arm, res, v, label)


if __name__ == "__main__":
    main()
