import sys, json, time, numpy as np, nonholo
from common import *
arm = nonholo.load("planar_2r", passive="joint2")
rows = []
t0 = time.time()
for g in small_goals():
    plan = nonholo.plan(arm, [0, 0], list(g))
    for me, pe in CASES:
        sim = nonholo.simulate(plan, "feedback", mass_error=me, passive_error=pe)
        m = metrics(plan, sim); m.update(goal=g, mass=me, pe=pe, free=plan.durations.free,
                                        omega=plan.passive_rate)
        rows.append(m)
        print(f"{g[0]:.2f} {g[1]:+.2f} m{me:+.2f} p{pe:+.2f} T={m['T']:.2f} free={plan.durations.free:.3f} w={plan.passive_rate:+.2f} err={m['err']:.4f} rate={m['rate_p']:.4f} late={m['late']:.2f} ok={m['ok']}", flush=True)
summarize(rows, "baseline feedback")
json.dump(rows, open("baseline.json", "w"))
print("wall", time.time() - t0)
