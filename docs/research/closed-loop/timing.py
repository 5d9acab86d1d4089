import time, numpy as np, nonholo
from moving2 import plan_moving
from ident import identify, regressor_rows, params_of
from sim import run
from ident import IdController
arm = nonholo.load("planar_2r", passive="joint2")
rng = np.random.default_rng(0)
goals = [(0.3, -2.5), (1.2, -0.1), (1.2, 2.3), (2.1, -2.5), (3.0, 2.3), (1.46, -2.8), (3.0, -2.8), (0.7, 1.0)]
configs = {"prototype (2°, 16 κ, RK4 32, 12 finalists)": dict(),
           "5°, 8 κ, RK4 16, 6 finalists": dict(step=np.pi / 36, F=8, coarse=16, finalists=6, fine=128),
           "3°, 12 κ, RK4 24, 8 finalists": dict(step=np.pi / 60, F=12, coarse=24, finalists=8, fine=128)}
res = {k: [] for k in configs}
for g in goals:
    plan = nonholo.plan(arm, [0, 0], list(g))
    for _ in range(3):
        th0 = plan.theta_pA + rng.normal(scale=0.05); om = plan.passive_rate * (1 + rng.normal(scale=0.1))
        for name, kw in configs.items():
            w = time.perf_counter()
            mp = plan_moving(arm, plan.intermediate, th0, om, plan.goal, **kw)
            res[name].append((time.perf_counter() - w, mp.total if mp else np.inf))
base = np.array([r[1] for r in res[list(configs)[0]]])
for name, v in res.items():
    v = np.array(v)
    print(f"Swing C search {name}: wall median {np.median(v[:,0])*1e3:.0f} ms max {v[:,0].max()*1e3:.0f} ms; remaining time vs prototype: median {np.median(v[:,1]/base):.3f} max {np.max(v[:,1]/base):.3f}")
# identification cost
plan = nonholo.plan(arm, [0, 0], [1.2, -0.1])
c = IdController(plan); c.info["pi"] = None
run(plan, c, mass_error=0.1, max_time=1 / plan.kappa_a + 0.002)
q, dq, tau = map(np.array, (c.log_q, c.log_dq, c.log_tau)); K = min(len(q), len(tau)) - 1
for stride in (1, 5, 20):
    sl = slice(0, K, stride)
    w = time.perf_counter()
    qm, dqm = 0.5 * (q[:K] + q[1:K + 1]), 0.5 * (dq[:K] + dq[1:K + 1]); ddq = (dq[1:K + 1] - dq[:K]) / 1e-3
    pi, pi0 = identify(arm, qm[sl], dqm[sl], ddq[sl], tau[:K][sl])
    wt = time.perf_counter() - w
    from nonholo.simulate import perturbed
    from ident import lam_of, robot_with
    print(f"identification, {len(qm[sl])} rows (every {stride}th of {K}): {wt*1e3:.0f} ms, lambda rel err {lam_of(robot_with(arm, pi))/lam_of(perturbed(arm, mass_error=0.1))-1:.1e}")
w = time.perf_counter(); Y = regressor_rows(arm, qm[:1], dqm[:1], ddq[:1]); print("one regressor row: %.3f ms" % ((time.perf_counter() - w) * 1e3))
from nonholo.integrate import integrate_swing, RK4
rob = robot_with(arm, pi)
for st in (128, 256):
    w = time.perf_counter(); integrate_swing(rob, plan.swing_b, plan.goal[1], backward=True, integrator=RK4(st)); print("Swing B re-integration RK4(%d): %.1f ms" % (st, (time.perf_counter() - w) * 1e3))
w = time.perf_counter(); robot_with(arm, pi); print("identified robot construction: %.1f ms" % ((time.perf_counter() - w) * 1e3))
# corrections at rest
print("rest-to-rest corrections (planar_2r, default plan):")
for a in (0.3, 1.5, 3.0):
    for p0 in (-2.0, 0.5, 2.5):
        for d in (0.005, 0.05):
            try:
                pl = nonholo.plan(arm, [a, p0], [a, p0 + d])
                print(f"  passive {p0:+.1f} by {d}: total {pl.durations.total:.1f} s (free {pl.durations.free:.1f} s, amplification {pl.check.amplification:.3g})")
            except Exception as e:
                print(f"  passive {p0:+.1f} by {d}: no plan ({type(e).__name__})")
