import numpy as np, nonholo
from common import *
from sim import run
from land import LandController
from nonholo.results import Phase
arm = nonholo.load("planar_2r", passive="joint2")
plan = nonholo.plan(arm, [0, 0], [1.2, -0.1])
for period in (1e-3, 2.5e-4):
    ctrl = LandController(plan, margin=-1e9, max_c=1, track_c=False, robust=None)
    # remember the Swing C run when it starts
    orig = ctrl._start_c
    info = {}
    def spy(t, t_end, mp, orig=orig, info=info):
        info["mp"], info["t0"], info["t"] = mp, t_end, t
        orig(t, t_end, mp)
    ctrl._start_c = spy
    sim = run(plan, ctrl, period=period)
    mp, t0 = info["mp"], info["t0"]
    smp = sim.samples
    sel = (smp.t >= t0 - 0.01) & (smp.t <= t0 + 1 / mp.kappa_c + 0.02)
    t = smp.t[sel]; qa = smp.q[sel, 0]; qp = smp.q[sel, 1]; dqp = smp.dq[sel, 1]
    s = np.clip(mp.kappa_c * (t - t0), 0, 1)
    xd = mp.swing_c.start[0] + (mp.swing_c.end[0] - mp.swing_c.start[0]) * mp.swing_c.profile.f(s)
    spl = mp.path_c.spline()
    pd = spl(s)
    # time offset estimate: (qa - xd) / dxd
    dxd = mp.kappa_c * (mp.swing_c.end[0] - mp.swing_c.start[0]) * mp.swing_c.profile.df(s)
    mid = (s > 0.2) & (s < 0.8)
    print("period", period, "t0-t_sample", t0 - info["t"], "active lag (s) median", np.median(-(qa - xd)[mid] / dxd[mid]),
          "max |qa-xd|", np.abs(qa - xd).max(), "passive dev at s=0 %.2e, s=.5 %.2e, end %.2e" % (
              np.interp(0, s, qp - pd), np.interp(0.5, s, qp - pd), (qp - pd)[s >= 1][0]))
