"""Median planning time of the paper's example (Fig. 5) on planar_2r.

Run: python benchmarks/bench_plan.py [--repeat N]

Prints, measured side by side in one run: the search alone (the paper's grid, no
self-check), the default plan (grid + refinement), the self-check (independent simulation and
residual), and the Eq. 8 evaluations each took.
"""

from __future__ import annotations

import argparse

from common import median_time

import nonholo
from nonholo.cli import PAPER_GOAL, PAPER_START


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    arm = nonholo.load("planar_2r", passive="joint2")
    rows = []
    t_grid, p_grid = median_time(lambda: nonholo.plan(arm, PAPER_START, PAPER_GOAL, refine=False,
                                                  verify=False), args.repeat)
    rows.append(("paper's grid search (360 candidates, RK4 256)", t_grid, p_grid))
    t_ref, p_ref = median_time(lambda: nonholo.plan(arm, PAPER_START, PAPER_GOAL, verify=False),
                           args.repeat)
    rows.append(("grid + refinement (default)", t_ref, p_ref))
    t_ad, p_ad = median_time(lambda: nonholo.plan(arm, PAPER_START, PAPER_GOAL, verify=False,
                                              integrator=nonholo.Adaptive(rtol=1e-9,
                                                                          atol=1e-11)),
                         args.repeat)
    rows.append(("grid + refinement, adaptive DOP853 rtol 1e-9", t_ad, p_ad))
    t_ver, _ = median_time(lambda: p_ref.verify(), args.repeat)

    print(f"paper's example, planar_2r, median of {args.repeat} (s):")
    print(f"  {'':<48}{'median s':>10}{'total s':>10}{'Eq.8 evals':>12}")
    for name, t, p in rows:
        print(f"  {name:<48}{t:>10.3f}{p.durations.total:>10.4f}{p.search.evaluations:>12d}")
    print(f"  {'self-check (independent simulation + residual)':<48}{t_ver:>10.3f}")
    print(f"  ratio refinement/grid: {t_ref / t_grid:.2f}; paper (80486, 50 MHz): 8.8 s per plan")


if __name__ == "__main__":
    main()
