"""Landing controller prototype (issue 13): identification in Swing A + re-plan at the end of
each swing before Swing B: wait for the identified θ_pB, or a Swing C from the rotating state."""
import dataclasses, time
import numpy as np
from nonholo.constants import TWO_PI
from nonholo.integrate import integrate_swing, RK4
from nonholo.results import Phase
from ident import IdController, robot_with
from moving import kappa_max
from moving2 import plan_moving


class LandController(IdController):
    def __init__(self, plan, gains=None, *, max_acc=4 * np.pi, min_free=0.1, max_c=2,
                 margin=0.2, allow_c=True, deadline=None, kb_tol=1.1, track_c=False, robust=None, b_profiles=False, **kw):
        super().__init__(plan, gains, **kw)
        self.max_acc, self.min_free, self.max_c = max_acc, min_free, max_c
        self.margin, self.allow_c, self.kb_tol = margin, allow_c, kb_tol
        self.track_c, self.robust, self.b_profiles = track_c, robust, b_profiles
        self.replans = []   # dicts: t, option, predicted remaining, wall times
        self.n_c = 0
        self._restarted = False
        self.kb_ratio = []  # κ_B used / κ_B,max of its swing

    def _end_swing(self, t, theta, dtheta, t_end):
        if self.run is None or self.run.name != "a":
            return super()._end_swing(t, theta, dtheta, t_end)
        if "pi" not in self.info:
            # identification and Swing B re-integrated on the identified model (IdController)
            super()._end_swing(t, theta, dtheta, t_end)
        else:
            Controller_end = super(IdController, self)._end_swing
            Controller_end(t, theta, dtheta, t_end)
        self._decide(t, theta, dtheta, t_end)

    def _b_options(self, th_end, w):
        """Swing B re-timed: the same path θ_am -> goal with another profile (bang-bang σ,
        trapezoid σ, ρ): each its own θ_pB and dθ_pB/ds, so its own wait and κ_B."""
        from nonholo.profiles import BangBang, Trapezoid
        from nonholo.integrate import integrate_swings, SwingJob
        from nonholo.swing import Swing
        r, p = self.robot, self.plan
        profs = [BangBang(s) for s in np.linspace(0.15, 0.85, 15)]
        profs += [Trapezoid(s, rho) for s in np.linspace(0.2, 0.8, 7) for rho in (0.4, 1.0)]
        goal_a = p.goal[r.a]
        jobs = [SwingJob(Swing(p.intermediate[None], goal_a[None], pr), np.array([p.goal[r.p]]), True)
                for pr in profs]
        tabs = integrate_swings(r, jobs, integrator=RK4(128))
        out = []
        L = np.abs(goal_a - p.intermediate)
        for pr, tab in zip(profs, tabs):
            rb = float(tab.dtheta[0, 0])
            if w * rb <= 0:
                continue
            kb = w / rb
            kbm = float(np.min(np.sqrt(self.max_acc / (L * pr.peak_ddf))))
            gap = np.mod(np.sign(w) * (float(tab.theta[0, 0]) - th_end), TWO_PI)
            out.append((gap / abs(w) + 1.0 / kb, kb / kbm, pr, tab))
        return out

    def _decide(self, t, theta, dtheta, t_end):
        r, p = self.robot, self.plan
        w = float(dtheta[r.p])
        th_end = float(theta[r.p] - w * (t - t_end))
        rate_b = float(p.path_b.dtheta[0, 0])
        kbm = float(kappa_max(p.goal[r.a] - p.intermediate, self.max_acc, p.swing_b.profile).min())
        wait = np.inf
        if w * rate_b > 0:
            gap = np.mod(np.sign(w) * (p.theta_pB - th_end), TWO_PI)
            wait = gap / abs(w) + 1.0 / (w / rate_b)
        rec = dict(th_end=th_end, w=w, t=t_end, wait=wait,
                   wait_kb_ratio=(w / rate_b) / kbm if w * rate_b > 0 else np.nan)
        wait_cost = wait if rec["wait_kb_ratio"] <= self.kb_tol else np.inf
        best_b = None
        if self.b_profiles:
            w0 = time.perf_counter()
            opts = [o for o in self._b_options(th_end, w) if o[1] <= self.kb_tol]
            rec["t_bprof"] = time.perf_counter() - w0
            if opts:
                best_b = min(opts, key=lambda o: o[0])
                rec["bprof"] = best_b[0]
        mp = None
        if self.allow_c and self.n_c < self.max_c:
            w0 = time.perf_counter()
            mp = plan_moving(r, p.intermediate, th_end, w, p.goal, max_acc=self.max_acc,
                             min_free=self.min_free, robust=self.robust)
            rec["t_search"] = time.perf_counter() - w0
            rec["c"] = None if mp is None else mp.total
            rec["robust"] = None if mp is None else mp.robust_total
        costs = {"wait": wait_cost,
                 "profile B": best_b[0] if best_b is not None else np.inf,
                 "swing C": mp.robust_total + self.margin if mp is not None else np.inf}
        option = min(costs, key=costs.get)
        if not np.isfinite(costs[option]):
            option = "wait"  # nothing within the limits: wait, κ_B over its limit
        rec["option"] = option
        if option == "swing C":
            self._start_c(t, t_end, mp)
            rec["mid"] = float(mp.mid[0])
            rec["pred_p1"], rec["pred_w1"], rec["kc"] = mp.theta_p1, mp.omega1, mp.kappa_c
        elif option == "profile B":
            _, ratio, pr, tab = best_b
            self.plan = dataclasses.replace(p, swing_b=dataclasses.replace(p.swing_b, profile=pr), path_b=tab)
            gap = np.mod(self._rate_sign * (self.plan.theta_pB - th_end), TWO_PI)
            self.passive_target = th_end + self._rate_sign * gap
            self.turn_offset = self.passive_target - self.plan.theta_pB
            rec["profile"] = f"{pr.name} {pr.params}"
        self.replans.append(rec)

    def _start_c(self, t, t_end, mp):
        """Replace the rest of the plan: Swing C (as a time-based Swing A) from now, then free
        rotation to the new θ_pB, then Swing B (re-scaled, Eq. 21) on the identified model."""
        self.n_c += 1
        p = self.plan
        new = dataclasses.replace(p, swing_a=mp.swing_c, path_a=mp.path_c, kappa_a=mp.kappa_c,
                                  swing_b=mp.swing_b, path_b=mp.path_b, intermediate=mp.mid.copy(),
                                  turns=0)
        self.plan = new
        self.passive_target = None
        # the swing starts at the sample time (the current sample, t): at rest until now
        self._begin("a", t_end, mp.kappa_c, 0.0)
        self.run.track = self.track_c
        self._restarted = True

    def _active_acc_feedback(self, t, theta, dtheta):
        out = super()._active_acc_feedback(t, theta, dtheta)
        if self._restarted:
            # a Swing C began inside this sample: its law, not the hold the base class fell to
            self._restarted = False
            return super()._active_acc_feedback(t, theta, dtheta)
        return out

    def _start_b(self, t, rate, at_target=False):
        super()._start_b(t, rate, at_target)
        r, p = self.robot, self.plan
        kbm = float(kappa_max(p.goal[r.a] - p.intermediate, self.max_acc, p.swing_b.profile).min())
        self.kb_ratio.append(self.kappa_b / kbm)
