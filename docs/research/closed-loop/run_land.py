import sys, json, time, numpy as np, nonholo
from common import *
from sim import run
from land import LandController
arm = nonholo.load("planar_2r", passive="joint2")
min_free = float(sys.argv[1]) if len(sys.argv) > 1 else 0.0
allow_c = (sys.argv[2] != "noC") if len(sys.argv) > 2 else True
which = sys.argv[3] if len(sys.argv) > 3 else "small"
part = sys.argv[4] if len(sys.argv) > 4 and sys.argv[4] != "-" else None
variant = sys.argv[5] if len(sys.argv) > 5 else "robust"
ckw = {"robust": dict(track_c=False, robust=(0.003, 0.01)), "plain": dict(track_c=False, robust=None),
       "track": dict(track_c=True, robust=None),
       "plainB": dict(track_c=False, robust=None, b_profiles=True)}[variant]
replan0 = len(sys.argv) > 6 and sys.argv[6] == "replan0"
subset = len(sys.argv) > 7 and sys.argv[7] == "fails"
goals = small_goals() if which == "small" else grid_goals(8, 7)
if subset:
    goals = [g for g in grid_goals(8, 7) if abs(g[1] + 2.8) < 1e-9 and g[0] > 1.4] + [(1.842857142857143, -0.9333333333333333)]
if part is not None:
    i, k = map(int, part.split("/")); goals = goals[i::k]
opts = nonholo.SearchOptions(min_free=min_free)
rows = []; t0 = time.time()
for g in goals:
    plan = nonholo.plan(arm, [0, 0], list(g), search_options=opts)
    plan0 = plan if min_free == 0 else nonholo.plan(arm, [0, 0], list(g))
    for me, pe in CASES:
        if replan0:
            w0 = time.perf_counter()
            plan1 = nonholo.plan(arm, [0, pe], list(g), search_options=opts)
            t_re0 = time.perf_counter() - w0
            ctrl = LandController(plan1, allow_c=allow_c, **ckw)
            sim = run(plan1, ctrl, mass_error=me, passive_error=0.0)
        else:
            t_re0 = 0.0
            ctrl = LandController(plan, allow_c=allow_c, **ckw)
            sim = run(plan, ctrl, mass_error=me, passive_error=pe)
        m = metrics(plan, sim)
        m["t_replan0"] = t_re0
        m.update(goal=g, mass=me, pe=pe, T0=plan0.durations.total, free=plan.durations.free,
                 ok0=bool(m["ok"] and m["finish"] <= 1.5 * plan0.durations.total + 1),
                 kb_ratio=max(ctrl.kb_ratio) if ctrl.kb_ratio else np.nan,
                 replans=[{k: (v if not isinstance(v, float) else round(v, 4)) for k, v in r.items()} for r in ctrl.replans])
        rows.append(m)
        opt = ",".join(r["option"] for r in ctrl.replans)
        ts = max([r.get("t_search", 0) for r in ctrl.replans] + [0])
        print(f"{g[0]:.2f} {g[1]:+.2f} m{me:+.2f} p{pe:+.2f} T={m['T']:.2f} T0={m['T0']:.2f} free={plan.durations.free:.3f} "
              f"[{opt}] kB/max={m['kb_ratio']:.2f} err={m['err']:.2e} rate={m['rate_p']:.1e} late={m['late']:.2f} ok={m['ok']} ok0={m['ok0']} search={ts:.2f}s", flush=True)
summarize(rows, f"land min_free={min_free} allow_c={allow_c} {which} {part} {variant}")
pe = [(rec['pred_p1'], rec['pred_w1'], nxt['th_end'], nxt['w']) for r in rows for rec, nxt in zip(r['replans'], r['replans'][1:]) if rec['option'] == 'swing C']
if pe:
    pe = np.array(pe); d = pe[:, 2] - pe[:, 0]; q = pe[:, 3] / pe[:, 1] - 1
    print("Swing C prediction: n=%d |dtheta_p1| median %.2e max %.2e ; rate rel err median %.2e max %.2e" % (len(pe), np.median(abs(d)), abs(d).max(), np.median(abs(q)), abs(q).max()))
ts = [rec['t_search'] for r in rows for rec in r['replans'] if 't_search' in rec]
print("re-plan wall time: median %.3f max %.3f s (n=%d); Swing C used in %d runs" % (np.median(ts), max(ts), len(ts), sum(any(x['option']=='swing C' for x in r['replans']) for r in rows)))
print("landed vs default-plan deadline: %.1f%%" % (100 * np.mean([r["ok0"] for r in rows])))
json.dump(rows, open(f"land_{which}_{min_free}_{allow_c}_{(part or 'all').replace('/', 'of')}_{variant}_{int(replan0)}_{int(subset)}.json", "w"), default=float)
print("wall", time.time() - t0)
