"""Robust choice of θ_am (and κ_A) for the identify-and-wait controller (prototype, issue 13).

For each candidate posture, both swings are integrated on the nominal model and on perturbed
ones (mass errors, optionally start errors); the controller identifies the model in Swing A
and waits for the identified θ_pB, so under model m the motion takes

    1/κ_A + gap_m/|ω_m| + 1/κ_B,m,   ω_m = κ_A dθ_pA,m/ds,  κ_B,m = ω_m / dθ_pB,m/ds,

with κ_B,m within ``kb_tol`` × its limit. κ_A is lowered where that bound requires it; all
models must take the same branch of the free rotation (no passage lost between them). The
posture with the least worst-case time wins.
"""
import time
import numpy as np
from nonholo.constants import PAPER_MAX_ACC, TWO_PI
from nonholo.constraints import make_constraints
from nonholo.integrate import RK4
from nonholo.problem import Problem, SwingACache
from nonholo.connection import connect
from nonholo.results import build_plan
from nonholo.search import SearchReport
from nonholo.check import finished
from nonholo.simulate import perturbed


def robust_plan(arm, start, goal, *, mass_errors=(-0.1, 0.1), start_errors=(), min_free=0.1,
                kb_tol=1.1, margin=0.05, step=np.pi / 180, steps=256, max_acc=PAPER_MAX_ACC,
                coarse=None, top=4):
    w0 = time.perf_counter()
    start = np.asarray(start, float); goal = np.asarray(goal, float)
    cons = make_constraints(arm, max_acc)
    integ = RK4(steps)
    p = arm.p
    def problems(integ):
        P0 = Problem(arm, start, goal, cons, integ, min_free=min_free, cache=SwingACache())
        probs = []
        for rob, se in models:
            st = start.copy(); st[p] += se
            probs.append(Problem(rob, st, goal, cons, integ, min_free=0.0, cache=SwingACache()))
        return P0, probs
    models = []
    for me in mass_errors:
        models.append((perturbed(arm, mass_error=me), 0.0))
    for se in start_errors:
        models.append((arm, se))
    for me in mass_errors:
        for se in start_errors:
            models.append((perturbed(arm, mass_error=me), se))
    fineP = problems(integ)
    coarseP = problems(RK4(coarse)) if coarse else fineP

    def evaluate(mids, PP):
        P0, probs = PP
        e0 = P0.ends(mids)
        es = [pm.ends(mids) for pm in probs]
        # κ_A: the nominal limit, and κ_B,m = κ_A r_A,m / r_B,m within kb_tol × κ_B,max
        ka_max = e0.kappa_a_max.copy()
        for e in es:
            with np.errstate(divide="ignore", invalid="ignore"):
                bound = np.abs(kb_tol * e0.kappa_b_max * e.rate_pB / e.rate_pA)
            ka_max = np.minimum(ka_max, np.where(np.isfinite(bound), bound, np.inf))
        conn = connect(e0.theta_pA, e0.rate_pA, e0.theta_pB, e0.rate_pB, ka_max,
                       e0.kappa_b_max, wrap=True, min_free=min_free)
        ok = conn.ok & e0.inside
        ka = conn.kappa_a
        worst = np.where(ok, conn.total, np.inf)
        branch0 = None
        with np.errstate(divide="ignore", invalid="ignore"):
            w_nom = ka * e0.rate_pA
            h0 = np.sign(w_nom) * (e0.theta_pB - e0.theta_pA) - margin
            n0 = np.floor(h0 / TWO_PI)
            for e in es:
                w = ka * e.rate_pA
                kb = w / e.rate_pB
                okm = (w * e.rate_pB > 0) & (np.sign(w) == np.sign(w_nom)) & (kb <= kb_tol * e0.kappa_b_max * (1 + 1e-9))
                h = np.sign(w) * (e.theta_pB - e.theta_pA)
                okm &= np.floor((h - margin) / TWO_PI) == n0  # same passage as nominal
                gap = np.mod(h, TWO_PI)
                tot = 1 / ka + gap / np.abs(w) + 1 / kb
                worst = np.where(okm, np.maximum(worst, tot), np.inf)
        return worst, conn

    x0 = start[arm.a]
    k = np.arange(-180, 181); k = k[k != 0]
    mids = x0[None] + (k * step)[:, None]
    worst, _ = evaluate(mids, coarseP)
    feasible = int(np.isfinite(worst).sum())
    if feasible == 0:
        return None
    # refine around the best few on a 16x finer grid
    best = np.argsort(worst)[:top]
    best = best[np.isfinite(worst[best])]
    fine = np.unique(np.concatenate([mids[b, 0] + np.linspace(-step, step, 33) for b in best]))[:, None]
    w2, _ = evaluate(fine, fineP)
    b = int(np.argmin(w2))
    mid = fine[b]
    w3, conn = evaluate(mid[None], fineP)
    P0 = fineP[0]
    if not np.isfinite(w3[0]):
        return None
    e0 = P0.ends(mid[None], table=True)
    ka_max = np.array([conn.kappa_a[0]])
    conn = connect(e0.theta_pA, e0.rate_pA, e0.theta_pB, e0.rate_pB, ka_max * (1 + 1e-12),
                   e0.kappa_b_max, wrap=True, min_free=min_free)
    rep = SearchReport("robust", len(mids) + len(fine), feasible, float(np.min(worst)), float(w3[0]), P0.evaluations)
    plan = build_plan(P0, mid, conn, e0.path_a, e0.path_b, rep)
    plan = finished(plan, P0)
    return plan, float(w3[0]), time.perf_counter() - w0
