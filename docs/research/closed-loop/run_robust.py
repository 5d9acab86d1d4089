"""Landing pipeline: re-plan at t = 0 from the measured start with the robust planner
(mass errors ±10 %), identification in Swing A, then wait / Swing C (LandController)."""
import sys, json, time, numpy as np, nonholo
from common import *
from sim import run
from land import LandController
from robust import robust_plan
arm = nonholo.load("planar_2r", passive="joint2")
which = sys.argv[1]; part = sys.argv[2] if len(sys.argv) > 2 and sys.argv[2] != "-" else None
allow_c = not (len(sys.argv) > 3 and sys.argv[3] == "noC")
tn = float(sys.argv[4]) if len(sys.argv) > 4 else 0.0
enc = float(sys.argv[5]) if len(sys.argv) > 5 else 0.0
smooth = (81, 4) if (tn or enc) else None
goals = small_goals() if which == "small" else grid_goals(8, 7)
if part:
    i, k = map(int, part.split("/")); goals = goals[i::k]
rows = []; t0 = time.time()
for g in goals:
    plan0 = nonholo.plan(arm, [0, 0], list(g))
    for me, pe in CASES:
        w0 = time.perf_counter()
        out = robust_plan(arm, [0, pe], list(g), coarse=32, step=np.pi / 90, top=6)
        t_re0 = time.perf_counter() - w0
        if out is None:
            plan1, worst = nonholo.plan(arm, [0, pe], list(g), search_options=nonholo.SearchOptions(min_free=0.1)), np.nan
        else:
            plan1, worst, _ = out
        ctrl = LandController(plan1, allow_c=allow_c, smooth=smooth)
        sim = run(plan1, ctrl, mass_error=me, passive_error=0.0, torque_noise=tn, encoder_resolution=enc, seed=3)
        m = metrics(plan0, sim)
        m.update(goal=g, mass=me, pe=pe, T1=plan1.durations.total, worst=worst, t_replan0=t_re0,
                 robust=out is not None, kb_ratio=max(ctrl.kb_ratio) if ctrl.kb_ratio else np.nan,
                 replans=[{k: (v if not isinstance(v, float) else round(v, 4)) for k, v in r.items()} for r in ctrl.replans])
        rows.append(m)
        opt = ",".join(r["option"] for r in ctrl.replans)
        print(f"{g[0]:.2f} {g[1]:+.2f} m{me:+.2f} p{pe:+.2f} T0={m['T']:.2f} T1={m['T1']:.2f} worst={worst:.2f} [{opt}] kB/max={m['kb_ratio']:.2f} "
              f"err={m['err']:.2e} rate={m['rate_p']:.1e} late={m['late']:.2f} ok={m['ok']} t0plan={t_re0:.2f}", flush=True)
summarize(rows, f"robust+ident+C {which} {part} allow_c={allow_c} noise={tn} enc={enc}")
json.dump(rows, open(f"robust_{which}_{(part or 'all').replace('/', 'of')}_{int(allow_c)}" + (f"_n{tn}_e{enc:.2g}" if (tn or enc) else "") + ".json", "w"), default=float)
print("wall", time.time() - t0)
