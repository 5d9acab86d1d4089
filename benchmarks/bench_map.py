"""The paper's Fig. 4 map on planar_2r, and batched against plain Eq. 8 evaluation.

Run: python benchmarks/bench_map.py [--repeat N] [--skip-map]

Prints, measured side by side in one run:
- the paper's exhaustive search (θ_a0 ± π at π/180, RK4 256) for the Fig. 5 goal, batched
  (one Pinocchio call per integrator stage for all 360 candidates) and as a plain loop (one
  candidate at a time through scalar pin.rnea), their ratio, and that both give the same plan;
- the whole Fig. 4 map (324 goals) on a process pool of 2 (and in one process: --serial).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import median_time

import nonholo
from nonholo.cli import PAPER_GOAL, PAPER_START
from nonholo.maps import RobotSpec, feasibility_map, parse_axis


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-map", action="store_true")
    ap.add_argument("--serial", action="store_true", help="also time the map in one process")
    args = ap.parse_args()
    arm = nonholo.load("planar_2r", passive="joint2")
    kw = dict(refine=False, verify=False)
    t_b, p_b = median_time(lambda: nonholo.plan(arm, PAPER_START, PAPER_GOAL, **kw), args.repeat)
    t_p, p_p = median_time(lambda: nonholo.plan(arm, PAPER_START, PAPER_GOAL, batched=False, **kw),
                       1)
    same = (np.array_equal(p_b.intermediate, p_p.intermediate)
            and abs(p_b.durations.total - p_p.durations.total) < 1e-9)
    print("Fig. 5 goal, the paper's exhaustive search (360 candidates, RK4 256):")
    print(f"  batched   {t_b:8.3f} s (median of {args.repeat}), "
          f"{p_b.search.evaluations} Eq. 8 evaluations")
    print(f"  plain     {t_p:8.3f} s (one run)")
    print(f"  ratio     {t_p / t_b:8.1f}x; same plan: {same} "
          f"(θ_am {p_b.intermediate[0]:.6f} rad, total {p_b.durations.total:.6f} s)")
    if args.skip_map:
        return
    spec = RobotSpec(robot="planar_2r", passive="joint2")
    axes = dict([parse_axis("joint1=0:pi:pi/12"), parse_axis("joint2=-pi:pi:pi/12")])
    for workers in (2, 1) if args.serial else (2,):
        t0 = time.perf_counter()
        fmap = feasibility_map(spec, [0, 0], axes, workers=workers, refine=False)
        dt = time.perf_counter() - t0
        found = [p for p in fmap.points if p.found]
        print(f"Fig. 4 map, {len(fmap.points)} goals, {workers} process(es): {dt:7.1f} s; "
              f"{len(found)} planned, {sum(p.total <= 10 for p in found)} within 10 s")


if __name__ == "__main__":
    main()
