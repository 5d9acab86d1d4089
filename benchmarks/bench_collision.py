"""Collision-aware planning on the UR5 and the Panda (passive joints mid-chain, gravity off):
how many random goals are planned with the floor and one box, whether any returned plan comes
within the clearance (a separate distance pass at 2 kHz: coal distances of every pair at every
sample), and the planning time with collisions against without, in the same run.

Run: python benchmarks/bench_collision.py [--goals N] [--seed S]

Starts and goals are drawn uniformly in ±1.5 rad (within the joints' limits) with every joint
origin at least 5 cm above the floor and every pair at least 2 cm apart.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import nonholo
from nonholo.collision import CollisionWorld, Scene, box

ROBOTS = {
    "ur5": dict(robot="ur5", passive="elbow_joint", gravity=False),
    "panda": dict(robot="panda", passive="panda_joint4", gravity=False,
                  lock={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}),
}
BOX = {"ur5": box([0.2, 0.2, 0.3], [0.45, 0.25, 0.15], name="box"),
       "panda": box([0.2, 0.2, 0.3], [0.45, 0.25, 0.15], name="box")}
CLEAR = 0.01


def draw(w: CollisionWorld, arm: nonholo.UnderactuatedRobot, rng: np.random.Generator
         ) -> np.ndarray:
    lo = np.maximum(arm.lower, -1.5)
    hi = np.minimum(arm.upper, 1.5)
    while True:
        q = rng.uniform(lo, hi)
        if not w.below_floor(q[None], 0.05)[0] and w.distances(q[None]).min() > 0.02:
            return q


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=8, help="random start/goal pairs per robot")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(f"{'robot':<7}{'pairs':>6}{'planned with':>14}{'without':>9}{'min clearance (2 kHz)':>23}"
          f"{'within clearance':>18}{'through floor/box without':>27}"
          f"{'time with / without, median (s)':>33}{'ratio':>7}")
    for name, kw in ROBOTS.items():
        arm = nonholo.load(**kw)
        scene = Scene(obstacles=(BOX[name],))
        world = CollisionWorld(arm, scene)
        rng = np.random.default_rng(args.seed)
        with_t, without_t, ratios, clear = [], [], [], []
        planned = planned_free = inside = through = 0
        for _ in range(args.goals):
            start, goal = draw(world, arm, rng), draw(world, arm, rng)
            t0 = time.perf_counter()
            try:
                free = nonholo.plan(arm, start, goal, scene=None)
                planned_free += 1
                t_free = time.perf_counter() - t0
                without_t.append(t_free)
                smp = free.sample(np.linspace(0, free.durations.total,
                                              int(free.durations.total * 2000) + 1))
                through += int(world.distances(smp.q).min() < CLEAR)
            except nonholo.NoPlanError:
                t_free = np.nan
            t0 = time.perf_counter()
            try:
                p = nonholo.plan(arm, start, goal, scene=scene, clearance=CLEAR)
            except nonholo.NoPlanError as err:
                print(f"  {name}: refused: {str(err)[-160:]}")
                continue
            t_with = time.perf_counter() - t0
            with_t.append(t_with)
            planned += 1
            smp = p.sample(np.linspace(0, p.durations.total, int(p.durations.total * 2000) + 1))
            d = float(world.distances(smp.q).min())
            clear.append(d)
            inside += int(d < CLEAR)
            if np.isfinite(t_free):
                ratios.append(t_with / t_free)
        print(f"{name:<7}{len(world.pairs):>6}{planned:>10}/{args.goals:<3}{planned_free:>6}/"
              f"{args.goals:<3}{min(clear) if clear else np.nan:>20.4f} m"
              f"{inside:>18}{through:>27}"
              f"{statistics.median(with_t) if with_t else np.nan:>17.2f} / "
              f"{statistics.median(without_t) if without_t else np.nan:.2f}"
              f"{statistics.median(ratios) if ratios else np.nan:>14.2f}")


if __name__ == "__main__":
    main()
