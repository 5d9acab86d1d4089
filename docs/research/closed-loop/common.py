"""Shared helpers for the issue-13 experiments (goals, error cases, landing metric)."""
import time, json, numpy as np, nonholo
from nonholo.results import Phase

TOL, RATE_TOL = 0.005, 0.005
CASES = [(+0.05, +0.05), (-0.05, -0.05), (+0.10, -0.05), (-0.10, +0.05)]  # (mass, passive start)

def grid_goals(na, npp, lo_a=0.3, hi_a=3.0, lo_p=-2.8, hi_p=2.8):
    A = np.linspace(lo_a, hi_a, na); P = np.linspace(lo_p, hi_p, npp)
    return [(float(a), float(p)) for a in A for p in P]

def small_goals():
    # 12 goals spread over the Fig. 4 grid (4 x 3), off the symmetric lines
    return grid_goals(4, 3, lo_p=-2.5, hi_p=2.3)

def finish_time(sim):
    ph = sim.samples.phase
    i = np.flatnonzero(ph == int(Phase.REST))
    return float(sim.samples.t[i[0]]) if i.size else float("inf")

def metrics(plan, sim, finish=None):
    T = plan.durations.total
    fin = finish_time(sim) if finish is None else finish
    p = plan.robot.p
    rate_p = abs(float(sim.samples.dq[-1, p]))
    deadline = 1.5 * T + 1.0
    ok = (sim.final_error <= TOL) and (rate_p <= RATE_TOL) and (fin <= deadline)
    return dict(T=T, err=sim.final_error, perr=sim.final_passive_error, rate_p=rate_p,
                finish=fin, late=fin - T, deadline=deadline, ok=bool(ok))

def summarize(rows, label=""):
    err = np.array([r["err"] for r in rows]); ok = np.array([r["ok"] for r in rows])
    late = np.array([r["late"] for r in rows]); rate = np.array([r["rate_p"] for r in rows])
    dl = np.array([r["finish"] > r["deadline"] for r in rows])
    print(f"{label}: n={len(rows)} landed={ok.mean()*100:.1f}% within_tol={np.mean(err<=TOL)*100:.1f}% "
          f"err median={np.median(err):.4g} p90={np.percentile(err,90):.4g} max={err.max():.4g} "
          f"rate_p median={np.median(rate):.3g} max={rate.max():.3g} past_deadline={dl.sum()} "
          f"late median={np.median(late):.3g} max={late.max():.3g}")
