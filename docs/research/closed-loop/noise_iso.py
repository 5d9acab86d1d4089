"""Sensor noise alone (no model error): today's controller vs the landing pipeline."""
import numpy as np, nonholo, time
from common import *
from sim import run
from land import LandController
arm = nonholo.load("planar_2r", passive="joint2")
tn, enc = 0.01, 2 * np.pi / 2**16
for label, kw in [("torque noise + 16-bit encoder", dict(torque_noise=tn, encoder_resolution=enc)),
                  ("16-bit encoder only", dict(encoder_resolution=enc)), ("torque noise only", dict(torque_noise=tn))]:
    A, B = [], []
    for g in small_goals()[::2]:
        plan = nonholo.plan(arm, [0, 0], list(g), search_options=nonholo.SearchOptions(min_free=0.1))
        s1 = nonholo.simulate.simulate(plan, "feedback", seed=3, **kw)
        A.append(metrics(plan, s1))
        c = LandController(plan, smooth=(81, 4) if "encoder" in label else None, allow_c=False)
        s2 = run(plan, c, seed=3, **kw)
        B.append(metrics(plan, s2))
    summarize(A, f"{label}: today's feedback, exact model")
    summarize(B, f"{label}: identification + wait")
