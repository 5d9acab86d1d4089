"""Closed loops on a true arm off the model link by link: the landing controller against the
paper's Sec. 4 law and feed-forward, on the same random cases in one run.

Run: python benchmarks/bench_model_errors.py [--quick] [--workers N]

bench_closed_loop.py scales every link's mass alike. Here each case draws its own true robot
(``nonholo.perturbed``, seeded): every link's mass and its rotational inertia about the centre
of mass each off by a uniform factor within ±F, and its centre of mass moved by up to ±D in x
and y (m, in its joint's frame; the planar arms' links are 0.3 m long, their centres of mass
0.15 m from the joint), with a passive start error of ±0.05 rad. Such errors change the
passive dynamics' own ratio (Eq. 4), not only a common scale. Goals are drawn uniformly over
the Fig. 4 grid (θ_a 0.3…3.0 rad, θ_p −2.8…2.8 rad; start (0, 0)); planar_3r's over
±2.5 rad; the UR5's (elbow passive, gravity off; centres of mass moved in x, y and z) over
±1.5 rad.
1 kHz control, zero-order hold, RK4 truth.

A run lands as in bench_closed_loop.py: within 0.005 rad of the goal (the passive joint modulo
a turn), every joint slower than 0.005 rad/s, finished no later than 1.5 × the plan's total
+ 1 s (the re-plans' wall times not added; bench_closed_loop.py measures them).
"""

from __future__ import annotations

import time

import numpy as np

from bench_closed_loop import LAWS, Run, _robot, _table
from common import pool_parser, pooled, print_walls

#: (group, robot, goals, F (relative), D (m)); seeds differ per group.
GROUPS = [("planar_2r ±10% ±1cm", "planar_2r", 40, 0.10, 0.01),
          ("planar_2r ±20% ±2cm", "planar_2r", 40, 0.20, 0.02),
          ("planar_3r ±10% ±1cm", "planar_3r", 10, 0.10, 0.01),
          ("ur5 ±10% ±1cm", "ur5", 10, 0.10, 0.01)]


def truth_of(arm, rng: np.random.Generator, f: float, d: float):  # noqa: ANN001, ANN201
    """A true robot: each link's mass and inertia within ±f, its centre of mass within ±d in x, y
    (a planar arm's plane) or x, y, z (a spatial arm)."""
    import nonholo

    links = arm.model.njoints - 1
    axes = 2 if arm.name.startswith("planar") else 3
    com = np.zeros((links, 3))
    com[:, :axes] = rng.uniform(-d, d, (links, axes))
    return nonholo.perturbed(arm, mass_error=rng.uniform(-f, f, links),
                             inertia_error=rng.uniform(-f, f, links), com_error=com)


def _job(args: tuple) -> list[Run]:
    import nonholo
    from nonholo.simulate import simulate

    group, robot, goal, seed, f, d = args
    arm = _robot(robot)
    rng = np.random.default_rng(seed)
    true = truth_of(arm, rng, f, d)
    err = float(rng.choice([-0.05, 0.05]))
    try:
        plan = nonholo.plan(arm, (0.0,) * arm.n, goal, scene=None)
    except nonholo.NoPlanError:
        return []
    out = []
    for law in LAWS:
        t0 = time.perf_counter()
        sim = simulate(plan, law, truth=true, passive_error=err)
        out.append(Run.of(group, law, goal, plan, sim, time.perf_counter() - t0))
    return out


def _jobs(quick: bool) -> list[tuple]:
    jobs = []
    for g, (group, robot, goals, f, d) in enumerate(GROUPS):
        rng = np.random.default_rng(100 + g)
        for k in range(3 if quick else goals):
            goal = ((float(rng.uniform(0.3, 3.0)), float(rng.uniform(-2.8, 2.8)))
                    if robot == "planar_2r" else
                    tuple(float(x) for x in rng.uniform(-2.5, 2.5, 3)) if robot == "planar_3r"
                    else tuple(float(x) for x in rng.uniform(-1.5, 1.5, 6)))
            jobs.append((group, robot, goal, 1000 * g + k, f, d))
    return jobs


def main() -> None:
    ap = pool_parser(__doc__)
    args = ap.parse_args()
    runs: list[Run] = pooled(_job, _jobs(args.quick), args.workers, "cases")
    _table(runs)
    misses = [r for r in runs if r.law == "landing" and not r.landed()]
    for r in misses:
        print(f"landing miss: {r.group}, goal {np.round(r.goal, 3).tolist()}: error "
              f"{r.error:.2e} rad, rate {r.rate:.2e} rad/s, finished "
              f"{'never' if r.finished is None else f'{r.finished:.2f} s'} (deadline "
              f"{r.deadline():.2f} s)")
    print_walls(runs, LAWS)


if __name__ == "__main__":
    main()
