import numpy as np, nonholo
from common import *
from sim import run
from land import LandController
arm = nonholo.load("planar_2r", passive="joint2")
plan = nonholo.plan(arm, [0, 0], [2.1, -2.5])
ctrl = LandController(plan)
sim = run(plan, ctrl, mass_error=0.10, passive_error=-0.05)
for r in ctrl.replans: print(r)
print(ctrl.phase, ctrl.passive_target, ctrl.plan.theta_pB, ctrl.plan.intermediate)
smp = sim.samples
for t in np.arange(0, smp.t[-1], 0.25):
    i = np.searchsorted(smp.t, t)
    print(f"{smp.t[i]:.2f} ph={smp.phase[i]} law={sim.law[i]} q={smp.q[i]} dq={smp.dq[i]}")
