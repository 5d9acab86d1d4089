"""Planning speed against its targets, each figure beside a plain loop.

Run: python benchmarks/bench_speed.py [--repeat N] [--skip-map] [--plain-map]

Prints, measured side by side in one run (medians; every plan from a cold Swing A cache):

- the paper's Fig. 5 plan with the default (fast) search, batched (one Pinocchio call per
  integrator stage for the whole batch) and as a plain loop (one candidate at a time through
  scalar ``pin.rnea``, same integrator), their ratio, whether both give the same plan (θ_am
  and times to 1e-9), the Eq. 8 evaluations, and the same with 2 threads per batched call;
- the paper's exhaustive search (``--search grid``) for the same goal, batched and plain;
- the UR5 plan (elbow passive, gravity off), batched and plain;
- the Fig. 4 map (324 goals): 2 processes (the default), 1 process with 2 threads per
  batched call, a pool of 2 threads, 1 process; with ``--plain-map``, the plain loop on
  2 processes too.

Targets (2 cores): Fig. 5 plan <= 50 ms, Fig. 4 map <= 10 s, UR5 plan <= 1 s. Planning only;
the self-check (an independent simulation) is timed apart.
"""

from __future__ import annotations

# Plans here use scene=None (no collision checking), as these figures were measured; the
# UR5 zero posture lies on the table. bench_collision.py measures collision-aware planning.
import argparse
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from common import median_time

import nonholo
from nonholo.constants import PAPER_GOAL, PAPER_START
from nonholo.cli import parse_axis
from nonholo.constants import DEFAULT_STEPS
from nonholo.maps import RobotSpec, feasibility_map

PLAIN_MAP = False
UR5 = dict(robot="ur5", passive="elbow_joint", gravity=False)
UR5_START, UR5_GOAL = [0.0] * 6, [0.4, -0.3, 1.0, 0.2, -0.2, 0.1]


def cold(arm: nonholo.UnderactuatedRobot, start: Any, goal: Any, **kw: Any):
    """A plan with an empty Swing A cache (a fresh goal from a fresh start: every plan() has
    its own cache unless one is passed)."""
    def run() -> nonholo.Plan:
        return nonholo.plan(arm, start, goal, verify=False, scene=None, **kw)
    return run


PLAIN = nonholo.RK4(DEFAULT_STEPS, kernel="plain")
GRID = nonholo.SearchOptions(mode="grid")


def same(a: nonholo.Plan, b: nonholo.Plan) -> bool:
    return bool(np.allclose(a.intermediate, b.intermediate, atol=1e-9, rtol=0)
                and all(abs(getattr(a.durations, k) - getattr(b.durations, k)) < 1e-9
                        for k in ("swing_a", "free", "swing_b")))


def side_by_side(name: str, arm: nonholo.UnderactuatedRobot, start: Any, goal: Any,
                 repeat: int, plain_repeat: int, target: float | None, **kw: Any) -> None:
    t_b, p_b = median_time(cold(arm, start, goal, **kw), repeat)
    t_p, p_p = median_time(cold(arm, start, goal, integrator=PLAIN, **kw), plain_repeat)
    aim = f"   target <= {target:g} s: {'met' if t_b <= target else 'MISSED'}" if target else ""
    print(f"{name}")
    print(f"  batched {t_b:9.4f} s  total {p_b.durations.total:.6f} s  "
          f"{p_b.search.evaluations:>9d} Eq. 8 evaluations{aim}")
    print(f"  plain   {t_p:9.4f} s  ratio {t_p / t_b:6.1f}x  same plan: {same(p_b, p_p)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--skip-map", action="store_true")
    ap.add_argument("--plain-map", action="store_true", help="also the map as a plain loop")
    args = ap.parse_args()
    global PLAIN_MAP
    PLAIN_MAP = args.plain_map
    R = args.repeat
    arm = nonholo.load("planar_2r", passive="joint2")
    nonholo.plan(arm, PAPER_START, PAPER_GOAL, verify=False)  # warm-up: pools, imports

    side_by_side("Fig. 5 plan, default (fast) search", arm, PAPER_START, PAPER_GOAL, R, 1,
                 0.05)
    t_1, p = median_time(cold(arm, PAPER_START, PAPER_GOAL), R)
    t_v, _ = median_time(lambda: nonholo.verify(p), 3)
    print(f"  self-check (independent simulation + residual) {t_v:.4f} s")
    side_by_side("Fig. 5 goal, the paper's exhaustive search (--search grid, 360 candidates)",
                 arm, PAPER_START, PAPER_GOAL, max(3, R // 3), 1, None, search_options=GRID)
    ur5 = nonholo.load(**UR5)
    nonholo.plan(ur5, UR5_START, UR5_GOAL, verify=False, scene=None)
    side_by_side("UR5 plan (elbow passive, gravity off), default search", ur5, UR5_START,
                 UR5_GOAL, max(3, R // 3), 1, 1.0)
    if not args.skip_map:
        maps()
    # Threads last: once OpenMP has run 2 threads, its waiting threads slow this process down.
    t_2, _ = median_time(cold(arm, PAPER_START, PAPER_GOAL,
                              integrator=nonholo.RK4(DEFAULT_STEPS, threads=2)), R)
    print(f"Fig. 5 plan, threads per batched call: 1 {t_1:.4f} s, 2 {t_2:.4f} s "
          f"(ratio {t_1 / t_2:.2f})")
    if not args.skip_map:
        maps(threads=True)


def maps(threads: bool = False) -> None:
    spec = RobotSpec(robot="planar_2r", passive="joint2")
    axes = dict([parse_axis("joint1=0:pi:pi/12"), parse_axis("joint2=-pi:pi:pi/12")])
    runs: list[tuple[str, dict[str, Any]]] = [
        ("2 processes (default)", dict(workers=2)),
        ("a pool of 2 threads", dict(executor="threads")),
        ("1 process", dict(workers=1)),
    ]
    if threads:
        runs = [("1 process, 2 threads per batched call",
                 dict(workers=1, integrator=nonholo.RK4(DEFAULT_STEPS, threads=2)))]
    elif PLAIN_MAP:
        runs.append(("2 processes, plain loop", dict(workers=2, integrator=PLAIN)))
    print("Fig. 4 map (324 goals), default search:")
    ref = None
    for name, kw in runs:
        pool = ThreadPoolExecutor(2) if kw.pop("executor", None) == "threads" else None
        t0 = time.perf_counter()
        fmap = feasibility_map(spec, [0, 0], axes, executor=pool, **kw)
        dt = time.perf_counter() - t0
        if pool is not None:
            pool.shutdown()
        found = [q for q in fmap.points if q.found]
        ref = ref if ref is not None else fmap.points
        agree = all(a.found == b.found and (not a.found or abs(a.total - b.total) < 1e-9)
                    for a, b in zip(ref, fmap.points, strict=True))
        aim = (f"   target <= 10 s: {'met' if dt <= 10.0 else 'MISSED'}"
               if name.endswith("(default)") else "")
        print(f"  {name:<40}{dt:7.2f} s  {len(found)} planned, "
              f"{sum(q.total <= 10 for q in found)} within 10 s, same map: {agree}{aim}")


if __name__ == "__main__":
    main()
