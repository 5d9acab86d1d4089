"""(a) optimise-profiles plans (bang-bang) and (b) planar_3r, with identification + wait (no
Swing C, no robust planner: both are 1-D cycloid prototypes), re-plan at t=0, min_free=0.1."""
import sys, numpy as np, nonholo, time
from common import *
from sim import run
from land import LandController
which = sys.argv[1]
rows = []; t0 = time.time()
if which == "bangbang":
    arm = nonholo.load("planar_2r", passive="joint2")
    goals = small_goals()[::2]; kw = dict(optimize_profiles=True); start = np.zeros(2)
else:
    arm = nonholo.load("planar_3r")
    print("planar_3r passive:", arm.passive_name, arm.joint_names)
    rng = np.random.default_rng(1)
    goals = [tuple(x) for x in rng.uniform(-2.5, 2.5, size=(5, 3))]; kw = {}; start = np.zeros(3)
opts = nonholo.SearchOptions(min_free=0.1)
for g in goals:
    plan0 = nonholo.plan(arm, start, list(g), **kw)
    for me, pe in CASES:
        st = start.copy(); st[arm.p] += pe
        plan1 = nonholo.plan(arm, st, list(g), search_options=opts, **kw)
        ctrl = LandController(plan1, allow_c=(len(sys.argv) > 2 and sys.argv[2] == "C"))
        sim = run(plan1, ctrl, mass_error=me)
        m = metrics(plan0, sim); rows.append(m)
        print(f"{np.round(g, 2)} m{me:+.2f} p{pe:+.2f} T0={plan0.durations.total:.2f} T1={plan1.durations.total:.2f} err={m['err']:.2e} rate={m['rate_p']:.1e} late={m['late']:.2f} ok={m['ok']} kB/max={max(ctrl.kb_ratio) if ctrl.kb_ratio else np.nan:.2f}", flush=True)
summarize(rows, which)
print("wall", time.time() - t0)
