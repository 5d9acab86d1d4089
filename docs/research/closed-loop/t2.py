import time, numpy as np, nonholo
from moving import *
from nonholo.integrate import integrate_swing
arm = nonholo.load("planar_2r", passive="joint2")
# sanity: a MovingJob with rate0=0 equals the package's integrate_swing
sw = Swing(np.array([0.0]), np.array([1.0]))
a = integrate_jobs(arm, [MovingJob(sw, np.array([0.3]), False, np.array([0.0]))], 64)[0]
b = integrate_swing(arm, sw, 0.3, integrator=RK4(64))
print("rate0=0 matches:", np.abs(a.theta - b.theta).max())
# with rate: compare to a direct time simulation of Eq. 4 (ABA, active on the cycloid, kappa)
kap, om = 1.3, 0.8
c = integrate_jobs(arm, [MovingJob(sw, np.array([0.3]), False, np.array([om / kap]))], 256)[0]
from scipy.integrate import solve_ivp
def f(t, y):
    s = kap * t
    th_a, dth_a, ddth_a = sw.active(min(s, 1.0))
    th = arm.join(th_a[0] if np.ndim(th_a) else th_a, y[0])
    th = arm.join(np.atleast_1d(th_a), y[0]); dth = arm.join(np.atleast_1d(kap * dth_a), y[1])
    return [y[1], arm.passive_acceleration(th[None], dth[None], np.atleast_2d(kap**2 * ddth_a))[0]]
sol = solve_ivp(f, (0, 1 / kap), [0.3, om], rtol=1e-11, atol=1e-12)
print("end theta", c.theta[0, -1], sol.y[0, -1], " end rate", kap * c.dtheta[0, -1], sol.y[1, -1])
# timing of a search
plan = nonholo.plan(arm, [0, 0], [0.3, -2.5])
for _ in range(2):
    mp = plan_moving(arm, plan.intermediate, plan.theta_pA + 0.05, plan.passive_rate, plan.goal)
    print(mp.total, mp.mid, mp.kappa_c, mp.kappa_b, mp.free, "search %.3f s, %d candidates" % (mp.t_search, mp.candidates))
print("plan: remaining after A", plan.durations.free + plan.durations.swing_b)
