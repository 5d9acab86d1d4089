import numpy as np, nonholo, time
from robust import robust_plan
from nonholo.check import verify
arm = nonholo.load("planar_2r", passive="joint2")
for g in [(1.4571428571428573, -2.8), (1.842857142857143, -2.8), (0.3, -0.1), (1.2, 2.3), (3.0, -2.8)]:
    p0 = nonholo.plan(arm, [0, 0], list(g))
    for se, kw in (((), {}), ((), dict(coarse=32, step=np.pi / 90, top=6))):
        out = robust_plan(arm, [0, 0], list(g), start_errors=se, **kw)
        if out is None:
            print(g, se, "no robust plan"); continue
        p, worst, wall = out
        c = verify(p)
        print(g, "coarse" if kw else "full  ", "T0 %.2f  robust T %.2f worst %.2f (deadline %.2f) free %.2f kA %.3f/%.3f mid %.3f  wall %.2f s  residual %.1e defect %.1e" % (
            p0.durations.total, p.durations.total, worst, 1.5 * p0.durations.total + 1, p.durations.free, p.kappa_a, p0.kappa_a, p.intermediate[0], wall, c.residual_max, c.defect))
