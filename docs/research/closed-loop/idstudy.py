"""Identification accuracy from Swing A alone (feed-forward), by fit variant and sensor noise."""
import sys, json, time, numpy as np, nonholo
from common import *
from sim import run
from ident import IdController, identify, params_of, lam_of, robot_with, fit_signals
from nonholo.simulate import perturbed
arm = nonholo.load("planar_2r", passive="joint2")
noise = [(0.0, 0.0), (0.01, 0.0), (0.05, 0.0), (0.0, 2 * np.pi / 2**16), (0.01, 2 * np.pi / 2**16)]
t0 = time.time()
res = {}
goals = small_goals()[::2]
for g in goals:
    plan = nonholo.plan(arm, [0, 0], list(g))
    for me, pe in CASES:
        true = perturbed(arm, mass_error=me)
        # base parameters of planar 2R: ZZ1R = Izz1 + m2 L1^2, ZZ2, MX2, MY2 (link 2 about its joint)
        def base(r):
            p1 = r.model.inertias[1].toDynamicParameters(); p2 = r.model.inertias[2].toDynamicParameters()
            return np.array([p1[9] + p2[0] * 0.09, p2[9], p2[1], p2[2]])
        bt = base(true)
        for tn, enc in noise:
            ctrl = IdController(plan)
            ctrl.info["pi"] = None  # never identify inside; we fit offline below
            sim = run(plan, ctrl, mass_error=me, passive_error=pe, torque_noise=tn,
                      encoder_resolution=enc, max_time=1.0 / plan.kappa_a + 0.002, seed=1)
            q, dq, tau = map(np.array, (ctrl.log_q, ctrl.log_dq, ctrl.log_tau))
            h = 1e-3
            for mode, ridge, smooth, pw in (("all", 1e-6, None, 1.0), ("passive", 1e-6, None, 1.0), ("all", 1e-6, None, 100.0), ("all", 1e-6, (81, 4), 1.0), ("all", 1e-6, (81, 4), 100.0)):
                qm, dqm, ddq, tm = fit_signals(q, dq, tau, h, smooth)
                pi, pi0 = identify(arm, qm, dqm, ddq, tm, ridge=ridge, mode=mode, passive_weight=pw)
                key = (tn, round(enc, 6), mode, smooth, 'w_p=%g' % pw)
                try:
                    rob = robot_with(arm, pi)
                except Exception as exc:
                    res.setdefault(str(key), []).append([np.inf] * 5); continue
                lam_e = lam_of(rob) / lam_of(true) - 1
                be = base(rob) / np.where(np.abs(bt) > 1e-9, bt, 1) - 1
                be[3] = base(rob)[3] - bt[3]  # MY2 is 0: absolute
                res.setdefault(str(key), []).append([abs(lam_e), *np.abs(be)])
print("noise (torque N m, encoder rad) | fit | |lambda err| median max | ZZ1R rel | ZZ2 rel | MX2 rel | MY2 abs  (median over 24 runs)")
for k, v in res.items():
    v = np.array(v)
    print(k, "lam %.1e %.1e" % (np.median(v[:, 0]), v[:, 0].max()), " base med:", " ".join("%.1e" % x for x in np.median(v[:, 1:], 0)), " max:", " ".join("%.1e" % x for x in v[:, 1:].max(0)))
json.dump({k: np.array(v).tolist() for k, v in res.items()}, open("idstudy.json", "w"))
print("wall", time.time() - t0)
