import sys, json, time, numpy as np, nonholo
from common import *
arm = nonholo.load("planar_2r", passive="joint2")
which = sys.argv[1]; part = sys.argv[2] if len(sys.argv) > 2 else None
law = sys.argv[3] if len(sys.argv) > 3 else "feedback"
goals = small_goals() if which == "small" else grid_goals(8, 7)
if part and part != "-":
    i, k = map(int, part.split("/")); goals = goals[i::k]
rows = []; t0 = time.time()
for g in goals:
    plan = nonholo.plan(arm, [0, 0], list(g))
    for me, pe in CASES:
        sim = nonholo.simulate(plan, law, mass_error=me, passive_error=pe)
        m = metrics(plan, sim); m.update(goal=g, mass=me, pe=pe, free=plan.durations.free)
        rows.append(m)
summarize(rows, f"baseline {law} {which} {part}")
json.dump(rows, open(f"base_{law}_{which}_{(part or 'all').replace('/', 'of')}.json", "w"))
print("wall", time.time() - t0)
