"""Accuracy per cost of the Eq. 8 integrators on the paper's example (Fig. 5).

Run: python benchmarks/bench_accuracy.py [--repeat N]

For RK4 at 64/128/256/512 steps and the adaptive DOP853 at a few tolerances, prints the
median planning time (the paper's exhaustive search, so that every integrator does the same
work), the plan's total time, and the final error of its independent simulation (Pinocchio ABA,
DOP853 at 1e-11): what each integrator's error costs the arm at the goal.
"""

from __future__ import annotations

import argparse
import statistics
import time

import nonholo
from nonholo.constants import PAPER_GOAL, PAPER_START


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    arm = nonholo.load("planar_2r", passive="joint2")
    cases = [(f"RK4 {n}", nonholo.RK4(n)) for n in (32, 64, 128, 256, 512)]
    cases += [(f"DOP853 rtol {t:g}", nonholo.Adaptive(rtol=t, atol=t * 1e-2))
              for t in (1e-6, 1e-8, 1e-10)]
    print(f"paper's example, exhaustive search, median of {args.repeat}:")
    print(f"  {'integrator':<20}{'plan s':>9}{'total s':>12}{'final error rad':>17}"
          f"{'Eq.8 evals':>12}")
    for name, integ in cases:
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            p = nonholo.plan(arm, PAPER_START, PAPER_GOAL, integrator=integ, verify=False,
                             search_options=nonholo.SearchOptions(mode="grid"))
            times.append(time.perf_counter() - t0)
        c = nonholo.verify(p)
        print(f"  {name:<20}{statistics.median(times):>9.3f}{p.durations.total:>12.6f}"
              f"{c.final_error:>17.2e}{p.search.evaluations:>12d}")


if __name__ == "__main__":
    main()
