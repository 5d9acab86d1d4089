"""Optimised swing profiles (issue 7) against the paper's cycloid.

Run: python benchmarks/bench_profiles.py [--repeat N] [--skip-map]

Prints, measured in one run: the paper's example (Fig. 5) with the cycloid, each profile
family, and --optimize-profiles (total time, planning time median, profiles chosen, the final
error of the independent simulation); planar_3r and the UR5 with and without optimisation; and
over the Fig. 4 goals (324, 2 processes) the optimised total against the cycloid's: median and
worst ratio.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from common import median_time

import nonholo
from nonholo.constants import PAPER_GOAL, PAPER_START
from nonholo.maps import RobotSpec, feasibility_map, parse_axis


def describe(p: nonholo.Plan) -> str:
    def one(pr):
        ps = ",".join(f"{k}={v:.3f}" for k, v in pr.profile.params.items())
        return f"{pr.profile.name}({ps})" if ps else pr.profile.name
    return f"A {one(p.swing_a)} B {one(p.swing_b)}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skip-map", action="store_true")
    args = ap.parse_args()
    arm = nonholo.load("planar_2r", passive="joint2")
    cases = [("cycloid (the paper's)", {}), ("bang-bang, sigma 0.5", dict(profile="bangbang")),
             ("trapezoid, sigma 0.5, rho 0.5", dict(profile="trapezoid")),
             ("trapezoid, jerk <= 100 rad/s^3", dict(profile="trapezoid", max_jerk=100.0)),
             ("--optimize-profiles", dict(optimize_profiles=True)),
             ("--optimize-profiles, jerk <= 100", dict(optimize_profiles=True, max_jerk=100.0))]
    print(f"paper's example (Fig. 5), planning time median of {args.repeat}:")
    print(f"  {'':<34}{'total s':>9}{'plan s':>9}{'final err':>11}  profiles")
    for name, kw in cases:
        t, p = median_time(lambda: nonholo.plan(arm, PAPER_START, PAPER_GOAL, verify=False, **kw),
                           args.repeat)
        c = nonholo.verify(p)
        print(f"  {name:<34}{p.durations.total:>9.4f}{t:>9.3f}{c.final_error:>11.1e}  "
              f"{describe(p)}")
    print("n-DOF (planning, one run each):")
    for name, kw, s, g in (
            ("planar_3r", dict(robot="planar_3r"), [0, 0, 0], [0.6, -0.4, 1.2]),
            ("ur5", dict(robot="ur5", passive="elbow_joint", gravity=False), [0] * 6,
             [0.4, -0.3, 1.0, 0.2, -0.2, 0.1])):
        robot = nonholo.load(**kw)
        base = nonholo.plan(robot, s, g, verify=False)
        t0 = time.perf_counter()
        opt = nonholo.plan(robot, s, g, optimize_profiles=True, verify=False)
        dt = time.perf_counter() - t0
        c = nonholo.verify(opt)
        print(f"  {name:<10} cycloid {base.durations.total:.4f} s, optimised "
              f"{opt.durations.total:.4f} s (ratio {opt.durations.total / base.durations.total:.3f}"
              f"; planned in {dt:.2f} s; final error {c.final_error:.1e} rad)  {describe(opt)}")
    if args.skip_map:
        return
    spec = RobotSpec(robot="planar_2r", passive="joint2")
    axes = dict([parse_axis("joint1=0:pi:pi/12"), parse_axis("joint2=-pi:pi:pi/12")])
    t0 = time.perf_counter()
    cyc = feasibility_map(spec, [0, 0], axes, workers=2)
    t1 = time.perf_counter()
    opt = feasibility_map(spec, [0, 0], axes, workers=2, optimize_profiles=True)
    t2 = time.perf_counter()
    ratios = [o.total / c.total for c, o in zip(cyc.points, opt.points) if c.found and o.found]
    lost = sum(c.found and not o.found for c, o in zip(cyc.points, opt.points))
    print(f"Fig. 4 goals ({len(cyc.points)}), optimised / cycloid total: median "
          f"{statistics.median(ratios):.3f}, worst {max(ratios):.3f}, best {min(ratios):.3f} "
          f"over {len(ratios)} goals planned by both ({lost} planned by the cycloid only); "
          f"maps in {t1 - t0:.1f} s and {t2 - t1:.1f} s on 2 processes")
    print(f"  optimised within 10 s: {sum(o.found and o.total <= 10 for o in opt.points)}, "
          f"cycloid: {sum(c.found and c.total <= 10 for c in cyc.points)}; "
          f"mean total {np.mean([o.total for o in opt.points if o.found]):.3f} s vs "
          f"{np.mean([c.total for c in cyc.points if c.found]):.3f} s")


if __name__ == "__main__":
    main()
