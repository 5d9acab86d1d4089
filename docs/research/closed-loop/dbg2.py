import numpy as np, nonholo, sys
from common import *
from sim import run
from land import LandController
arm = nonholo.load("planar_2r", passive="joint2")
for g in [(1.2, -0.1), (3.0, 2.3)]:
    plan = nonholo.plan(arm, [0, 0], list(g))
    for me in (0.0, 0.1):
        for period in (1e-3, 2.5e-4):
            for track in (False, True):
                ctrl = LandController(plan, margin=-1e9, max_c=1, track_c=track, robust=None)
                sim = run(plan, ctrl, mass_error=me, period=period)
                a, b = ctrl.replans[0], ctrl.replans[1]
                print(g, "mass", me, "period", period, "track", track, "kC %.3f" % a["kc"], "pred p1 %.5f w1 %.5f actual %.5f %.5f" % (a["pred_p1"], a["pred_w1"], b["th_end"], b["w"]), "err %.1e" % sim.final_error)
