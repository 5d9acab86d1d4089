"""Closed loops with a coarse encoder: the landing controller on the angles alone against the
same controller on the measured rates and the paper's Sec. 4 law, on the same cases in one run.

Run: python benchmarks/bench_encoder.py [--quick] [--workers N]

Cases: a 5 × 5 grid of the paper's Fig. 4 goals (θ_a 0.3…3.0 rad × θ_p −2.8…2.8 rad, start
(0, 0)) with the four model errors of bench_closed_loop.py (every link's mass +5 / −5 / +10 /
−10 % with a passive start error of +0.05 / −0.05 / −0.05 / +0.05 rad), and planar_3r on 5
random goals (seed 0) with the same errors. The angles are measured to an encoder's step
(2π / 2^bits rad); the rates the simulation hands the controllers are low-passed differences
of them (5 ms) or a nominal-model α-β observer's. 1 kHz control, zero-order hold, RK4 truth.

Controllers:

- *angles alone*: the landing controller told the resolution (the default of a simulation
  with an encoder, ``Landing.resolution``): its own observer on its identified model, lines
  and centred fits of the angles;
- *measured rate*: the same controller on the rates as they come (``Landing(resolution=0)``);
- *Sec. 4*: the paper's feedback law on the rates as they come.

A run lands as in bench_closed_loop.py: within 0.005 rad of the goal (the passive joint modulo
a turn), every joint slower than 0.005 rad/s, finished no later than 1.5 × the plan's total
+ 1 s (the re-plans' wall times not added).
"""

from __future__ import annotations

import time

import numpy as np

from bench_closed_loop import CASES, Run, _table
from common import fig4_grid, pool_parser, pooled, print_walls

TWO_PI = 2.0 * np.pi
LABELS = ("angles alone", "measured rate", "Sec. 4")


def _job(args: tuple) -> list[Run]:
    import nonholo
    from nonholo.simulate import simulate

    group, robot, goal, bits, velocity, labels = args
    arm = nonholo.load(robot)
    start = (0.0,) * arm.n
    try:
        plan = nonholo.plan(arm, start, goal, scene=None)
    except nonholo.NoPlanError:
        return []
    out = []
    for mass, err in CASES:
        for label in labels:
            law = "feedback" if label == "Sec. 4" else "landing"
            landing = nonholo.Landing(resolution=0.0) if label == "measured rate" else None
            t0 = time.perf_counter()
            sim = simulate(plan, law, landing=landing, mass_error=mass, passive_error=err,
                           encoder_resolution=TWO_PI / 2**bits, velocity=velocity)
            out.append(Run.of(group, label, goal, plan, sim, time.perf_counter() - t0))
    return out


def _jobs(quick: bool) -> list[tuple]:
    n = 2 if quick else 5
    grid = fig4_grid(n, n)
    jobs = []
    for bits, velocity, labels in ((16, "difference", LABELS), (16, "observer", LABELS),
                                   (14, "difference", LABELS[:1]),
                                   (18, "difference", LABELS[:1])):
        name = f"{bits}-bit, {'differences' if velocity == 'difference' else 'observer'}"
        jobs += [(name, "planar_2r", g, bits, velocity, labels) for g in grid]
    rng = np.random.default_rng(0)
    for _ in range(1 if quick else 5):
        goal = tuple(float(x) for x in rng.uniform(-2.5, 2.5, 3))
        jobs.append(("planar_3r, 16-bit, diff.", "planar_3r", goal, 16, "difference",
                     LABELS[:2]))
    return jobs


def main() -> None:
    ap = pool_parser(__doc__)
    args = ap.parse_args()
    runs: list[Run] = pooled(_job, _jobs(args.quick), args.workers)
    _table(runs, LABELS)
    print_walls(runs, LABELS)


if __name__ == "__main__":
    main()
