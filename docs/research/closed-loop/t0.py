import time, numpy as np, nonholo
arm = nonholo.load("planar_2r", passive="joint2")
t=time.time(); p = nonholo.plan(arm, [0,0], [1.0, 1.0]); print("plan", time.time()-t)
print(p.durations, p.kappa_a, p.kappa_b, p.intermediate, p.theta_pA, p.theta_pB, p.passive_rate, p.turns)
t=time.time(); s = nonholo.simulate(p, "feedback", mass_error=0.05, passive_error=0.05); print("sim", time.time()-t)
print(s.final_error, s.final_rate, s.rest_time, s.samples.t[-1], s.kappa_b)
print(arm.model.inertias[2].toDynamicParameters())
print(arm.model.inertias[1].toDynamicParameters())
