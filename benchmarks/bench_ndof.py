"""Median planning time against the number of joints, and the Eq. 8 evaluations per plan.

Run: python benchmarks/bench_ndof.py [--repeat N]

Robots: planar_2r (the paper's example), planar_3r, ur5 (elbow passive, gravity off) and
panda (fingers locked, joint 4 passive, gravity off). Planning only (verify=False); the
self-check's time is printed apart.
"""

from __future__ import annotations

# Plans here use scene=None (no collision checking), as these figures were measured; the
# UR5 zero posture lies on the table. bench_collision.py measures collision-aware planning.
import argparse
import statistics
import time

from common import ARMS

import nonholo

CASES = ARMS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"median of {args.repeat} plans (s), RK4 {nonholo.constants.DEFAULT_STEPS}, default search:")
    print(f"  {'robot':<10}{'joints':>7}{'plan s':>9}{'check s':>9}{'total s':>9}"
          f"{'feasible':>10}{'Eq.8 evals':>12}")
    for name, kw, start, goal in CASES:
        arm = nonholo.load(**kw)
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            p = nonholo.plan(arm, start, goal, verify=False, scene=None)
            times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        nonholo.verify(p)
        t_check = time.perf_counter() - t0
        print(f"  {name:<10}{arm.n:>7}{statistics.median(times):>9.3f}{t_check:>9.3f}"
              f"{p.durations.total:>9.3f}{p.search.feasible:>6}/{p.search.candidates:<4}"
              f"{p.search.evaluations:>12d}")


if __name__ == "__main__":
    main()
