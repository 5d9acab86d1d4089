"""Re-plan at t = 0 from the measured start (nominal model), then identification in Swing A."""
import sys, json, time, numpy as np, nonholo
from common import *
from sim import run
from ident import *
from nonholo.simulate import perturbed
arm = nonholo.load("planar_2r", passive="joint2")
min_free = float(sys.argv[1]) if len(sys.argv) > 1 else 0.0
opts = nonholo.SearchOptions(min_free=min_free)
rows = []; t0 = time.time()
for g in small_goals():
    plan0 = nonholo.plan(arm, [0, 0], list(g))
    for me, pe in CASES:
        w = time.perf_counter()
        plan = nonholo.plan(arm, [0, pe], list(g), search_options=opts)
        t_plan = time.perf_counter() - w
        ctrl = IdController(plan)
        sim = run(plan, ctrl, mass_error=me, passive_error=0.0)
        m = metrics(plan0, sim)
        true = perturbed(arm, mass_error=me)
        m.update(goal=g, mass=me, pe=pe, T1=plan.durations.total, free=plan.durations.free,
                 omega=plan.passive_rate, gap=ctrl.info["gap"], kappa_b=sim.kappa_b,
                 kappa_b_plan=plan.kappa_b, t_plan=t_plan, amp=plan.check.amplification)
        rows.append(m)
        print(f"{g[0]:.2f} {g[1]:+.2f} m{me:+.2f} p{pe:+.2f} T0={m['T']:.2f} T1={m['T1']:.2f} free={plan.durations.free:.3f} w={plan.passive_rate:+.2f} amp={m['amp']:.0f} "
              f"gap={m['gap']:.3f} kB={sim.kappa_b:.3f}/{plan.kappa_b:.3f} err={m['err']:.2e} rate={m['rate_p']:.1e} late={m['late']:.2f} ok={m['ok']} tplan={t_plan:.2f}", flush=True)
summarize(rows, f"replan@0 + ident, min_free={min_free}")
json.dump(rows, open(f"ident2_{min_free}.json", "w"))
print("wall", time.time() - t0)
