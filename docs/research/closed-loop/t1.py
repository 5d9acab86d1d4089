import time, numpy as np, nonholo
from common import *
from sim import run
from ident import *
from nonholo.simulate import perturbed
arm = nonholo.load("planar_2r", passive="joint2")
plan = nonholo.plan(arm, [0,0], [1.2, -0.1])
for me, pe in CASES:
    ctrl = IdController(plan)
    t=time.time(); sim = run(plan, ctrl, mass_error=me, passive_error=pe); w=time.time()-t
    true = perturbed(arm, mass_error=me)
    pit = params_of(true); pi = ctrl.info["pi"]
    m = metrics(plan, sim)
    print(me, pe, "lam true %.5f id %.5f nom %.5f" % (lam_of(true), lam_of(ctrl.plan.robot), lam_of(arm)),
          "pB nom %.4f id %.4f" % (ctrl.info["theta_pB_nom"], ctrl.info["theta_pB_id"]),
          "gap %.3f" % ctrl.info["gap"], {k: round(v,4) for k,v in m.items() if isinstance(v,float)}, m["ok"],
          "times fit %.3f rob %.3f int %.3f" % (ctrl.info["t_fit"], ctrl.info["t_robot"], ctrl.info["t_integrate"]), "wall %.1f"%w)
    print("  param rel err (link2 m, mcx, Izz):", (pi[[10,11,19]]-pit[[10,11,19]])/pit[[10,11,19]], " link1 Izz", (pi[9]-pit[9])/pit[9])
