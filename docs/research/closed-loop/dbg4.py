import numpy as np, nonholo
from sim import run
from nonholo.feedback import Controller
arm = nonholo.load("planar_2r", passive="joint2")
plan = nonholo.plan(arm, [0, 0], [1.2, -0.1])
for period in (1e-3, 2.5e-4):
    ctrl = Controller(plan, "feedback")
    sim = run(plan, ctrl, period=period)
    smp = sim.samples
    t = smp.t[smp.t <= 1 / plan.kappa_a]
    ref = plan.sample(t)
    qa, xd, dxd = smp.q[:len(t), 0], ref.q[:, 0], ref.dq[:, 0]
    s = plan.kappa_a * t; mid = (s > 0.2) & (s < 0.8)
    print("period", period, "Swing A: max|qa-xd| %.2e" % np.abs(qa - xd).max(), "lag median %.2e s" % np.median(-(qa - xd)[mid] / dxd[mid]),
          "passive dev end %.2e" % (smp.q[len(t) - 1, 1] - ref.q[-1, 1]))
