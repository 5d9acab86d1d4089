"""Errors outside the robust planner's set (mass ±10 %): mass ±20 %, inertia +15 %."""
import numpy as np, nonholo, time, json
from common import *
from sim import run
from land import LandController
from robust import robust_plan
arm = nonholo.load("planar_2r", passive="joint2")
cases = [(0.2, 0.0, 0.05), (-0.2, 0.0, -0.05), (0.0, 0.15, 0.05)]
rows = []; t0 = time.time()
for g in small_goals():
    plan0 = nonholo.plan(arm, [0, 0], list(g))
    for me, ie, pe in cases:
        plan1, worst, _ = robust_plan(arm, [0, pe], list(g), coarse=32, step=np.pi / 90, top=6)
        ctrl = LandController(plan1)
        sim = run(plan1, ctrl, mass_error=me, inertia_error=ie)
        m = metrics(plan0, sim); m.update(case=(me, ie, pe)); rows.append(m)
        opt = ",".join(r["option"] for r in ctrl.replans)
        print(f"{g} m{me:+.2f} i{ie:+.2f} p{pe:+.2f} [{opt}] err={m['err']:.1e} late={m['late']:.2f} ok={m['ok']}", flush=True)
for c in cases:
    summarize([r for r in rows if tuple(r["case"]) == c], f"case mass={c[0]} inertia={c[1]} start={c[2]}")
summarize(rows, "all outside-set cases")
print("wall", time.time() - t0)
