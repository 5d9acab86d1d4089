import time, numpy as np, nonholo
from moving2 import plan_moving
arm = nonholo.load("planar_2r", passive="joint2")
for g, d in [((0.3, -2.5), 0.05), ((0.3, -2.5), -0.05), ((0.3, -0.1), 0.0), ((1.2, 2.3), 0.0)]:
    plan = nonholo.plan(arm, [0, 0], list(g))
    for om in (plan.passive_rate, 0.3 * plan.passive_rate):
        mp = plan_moving(arm, plan.intermediate, plan.theta_pA + d, om, plan.goal)
        print(g, d, "omega %.3f" % om, "remaining %.3f" % mp.total, "mid", mp.mid, "kC %.3f kB %.3f free %.3f" % (mp.kappa_c, mp.kappa_b, mp.free),
              "search %.3f s, %d cand" % (mp.t_search, mp.candidates), " | plan: remaining %.3f, T %.3f, deadline-tA %.3f" % (plan.durations.free + plan.durations.swing_b, plan.durations.total, 1.5*plan.durations.total+1-plan.durations.swing_a))
