import sys, json, time, numpy as np, nonholo
from common import *
from sim import run
from ident import *
from nonholo.simulate import perturbed
arm = nonholo.load("planar_2r", passive="joint2")
mode = sys.argv[1] if len(sys.argv) > 1 else "all"
min_free = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
opts = nonholo.SearchOptions(min_free=min_free)
rows = []; t0 = time.time()
for g in small_goals():
    plan = nonholo.plan(arm, [0, 0], list(g), search_options=opts)
    for me, pe in CASES:
        ctrl = IdController(plan, mode=mode)
        sim = run(plan, ctrl, mass_error=me, passive_error=pe)
        m = metrics(plan, sim)
        true = perturbed(arm, mass_error=me)
        m.update(goal=g, mass=me, pe=pe, free=plan.durations.free, omega=plan.passive_rate,
                 lam_err=lam_of(ctrl.plan.robot) / lam_of(true) - 1, gap=ctrl.info["gap"],
                 kappa_b=sim.kappa_b, kappa_b_plan=plan.kappa_b,
                 t_fit=ctrl.info["t_fit"], t_int=ctrl.info["t_integrate"])
        rows.append(m)
        print(f"{g[0]:.2f} {g[1]:+.2f} m{me:+.2f} p{pe:+.2f} T={m['T']:.2f} free={plan.durations.free:.3f} w={plan.passive_rate:+.2f} "
              f"lam_err={m['lam_err']:.1e} gap={m['gap']:.3f} kB={sim.kappa_b:.3f}/{plan.kappa_b:.3f} err={m['err']:.2e} rate={m['rate_p']:.1e} late={m['late']:.2f} ok={m['ok']}", flush=True)
summarize(rows, f"ident mode={mode} min_free={min_free}")
json.dump(rows, open(f"ident_{mode}_{min_free}.json", "w"))
print("wall", time.time() - t0)
