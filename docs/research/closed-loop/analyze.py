import json, glob, numpy as np
def load(pat):
    fs = sorted(glob.glob(pat)); return sum([json.load(open(f)) for f in fs], []) if fs else []
def row(name, rows, deadline_key="deadline"):
    if not rows: return f"| {name} | – |"
    err = np.array([r["err"] for r in rows]); ok = np.array([r["ok"] for r in rows])
    rate = np.array([r["rate_p"] for r in rows]); late = np.array([r["late"] for r in rows])
    past = np.array([r["finish"] > r["deadline"] for r in rows])
    kb = np.array([r.get("kb_ratio", np.nan) for r in rows], float)
    nC = sum(any(x.get("option") == "swing C" for x in r.get("replans", [])) for r in rows)
    lt = late[np.isfinite(late)]
    return (f"| {name} | {len(rows)} | **{100*ok.mean():.1f} %** | {100*np.mean(err<=0.005):.1f} % | {np.median(err):.2g} | {np.percentile(err,90):.2g} | {err.max():.2g} | "
            f"{rate.max():.2g} | {past.sum()} | {np.median(lt):+.2f} / {late.max():.2f} | "
            f"{np.nanmax(kb) if np.isfinite(kb).any() else float('nan'):.2f} | {nC} |")
hdr = ("| configuration | runs | landed | within 0.005 rad | err median | err p90 | err max | max passive rate at end (rad/s) | past deadline | lateness median / max (s) | max κ_B/κ_B,max | runs with Swing C |\n"
       "|---|---|---|---|---|---|---|---|---|---|---|---|")
print("SMALL GRID (12 goals x 4 cases)"); print(hdr)
for name, pat in [("today's Sec. 4 feedback", "baseline.json"), ("identification only", "ident_all_0.0.json"),
                  ("identification, plans with min_free = 0.1 s", "ident_all_0.1.json"),
                  ("re-plan at t = 0 + identification", "ident2_0.0.json"),
                  ("identification + Swing C (time-based)", "land_small_0.0_True_all_plain.json"),
                  ("identification + Swing C, min_free = 0.1 s", "land_small_0.1_True_all_plain.json")]:
    print(row(name, load(pat)))
print("\nBIG GRID (8 x 7 = 56 goals x 4 cases)"); print(hdr)
for name, pat in [("today's Sec. 4 feedback", "base_feedback_big_*of3.json"),
                  ("identification + Swing C, min_free = 0.1 s", "land_big_0.1_True_*of3_plain.json"),
                  ("  ... + re-timed Swing B profiles", "land_big_0.1_True_all_plainB_0_1.json"),
                  ("re-plan at t=0 (robust) + identification, no Swing C", "robust_big_*of4_0.json"),
                  ("re-plan at t=0 (robust) + identification + Swing C", "robust_big_*of4_1.json")]:
    print(row(name, load(pat)))
rows = load("robust_big_*of4_1.json")
if rows:
    t0 = np.array([r["t_replan0"] for r in rows]); fin = np.array([r["finish"] for r in rows]); dl = np.array([r["deadline"] for r in rows])
    T0 = np.array([r["T"] for r in rows]); T1 = np.array([r["T1"] for r in rows])
    print("\nrobust: t=0 re-plan wall time median %.2f max %.2f s; landed if that time is added to the finish: %.1f %%" % (np.median(t0), t0.max(), 100*np.mean([(r["ok"] and r["finish"] + r["t_replan0"] <= r["deadline"]) for r in rows])))
    print("robust plan total / default plan total: median %.3f, p90 %.3f, max %.3f; robust plans found %d / %d" % (np.median(T1/T0), np.percentile(T1/T0, 90), (T1/T0).max(), sum(r["robust"] for r in rows), len(rows)))
    print("finish / default total: median %.3f max %.3f" % (np.median(fin/T0), (fin/T0).max()))
    ts = [x["t_search"] for r in rows for x in r["replans"] if "t_search" in x]
    print("Swing C search wall time median %.3f max %.3f s (n=%d)" % (np.median(ts), max(ts), len(ts)))
    kb = np.array([r["kb_ratio"] for r in rows]); print("kappa_B / max: median %.3f p90 %.3f max %.3f; > 1: %d runs" % (np.median(kb), np.percentile(kb, 90), kb.max(), (kb > 1.0001).sum()))
    opts = [",".join(x["option"] for x in r["replans"]) for r in rows]
    from collections import Counter; print(Counter(opts))
