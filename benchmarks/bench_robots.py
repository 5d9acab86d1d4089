"""A sweep over the example-robot-data arms, as a user would load them.

Run: python benchmarks/bench_robots.py [--pairs N] [--seed S] [--arms NAME ..]

For every arm `nonholo robots` lists (its usual locks applied, gravity off), every passive
choice the method accepts (a revolute joint past the first whose constraint is not integrable),
and ``--pairs`` random start/goal pairs within the joint limits (fixed seed), it plans and
prints: planned, refused by reason, median and worst planning times. Every returned plan is
checked on the model example-robot-data's own loader builds (its SRDF's armature included):
the passive joint's torque by that model's RNEA on the plan at 1 kHz (bar: 1e-3 N m), and the
velocity, acceleration and torque limits on the plan sampled at 2 kHz. Every refusal is tried
again with two other seeds and 1024 candidates: a refusal that one of them plans counts as
"solvable" (bar: none).
"""

from __future__ import annotations

# Plans here use scene=None (no collision checking), as these figures were measured; the
# UR5 zero posture lies on the table. bench_collision.py measures collision-aware planning.
import argparse
import statistics
import time
from collections import Counter

import numpy as np
import pinocchio as pin

import nonholo
from nonholo.check import limit_excess
from nonholo.robots import plannable_arms


def loader_model(name: str, lock: tuple[str, ...]) -> pin.Model:
    """example-robot-data's own model of the arm, locked at 0 like ours, gravity off."""
    import example_robot_data

    model = example_robot_data.load(name).model
    if lock:
        model = nonholo.robots.lock_joints(model, {j: 0.0 for j in lock})
    model.gravity = pin.Motion.Zero()
    return model


def passive_choices(info: nonholo.robots.ArmInfo) -> list[nonholo.UnderactuatedRobot]:
    """The arm with each passive joint the method accepts (gravity off)."""
    lock = {j: 0.0 for j in info.lock}
    first = nonholo.load(info.name, passive=info.passive, gravity=False, lock=lock)
    arms = []
    for j, kind in zip(first.joint_names[1:], first.kinds[1:]):
        if kind != "revolute":
            continue
        try:
            arms.append(nonholo.load(info.name, passive=j, gravity=False, lock=lock))
        except nonholo.NonholoError:
            pass  # integrable, or no inertia beyond it
    return arms


def reason(exc: Exception) -> str:
    msg = str(exc)
    for key in ("sign condition", "its own check", "position limits", "through its limits",
                "time-scaling", "however it is slowed", "start equals goal"):
        if key in msg:
            return key
    return type(exc).__name__ + ": " + msg[:60]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--arms", nargs="*", default=None)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    outcomes: Counter[str] = Counter()
    times, worst_tau, worst_limit, solvable, rows = [], 0.0, 0.0, [], 0
    t_all = time.perf_counter()
    for info in ARMS:
        if args.arms and info.name not in args.arms:
            continue
        ref = loader_model(info.name, info.lock)
        data = ref.createData()
        arms = passive_choices(info)
        line = Counter()
        for arm in arms:
            lo = np.where(np.isfinite(arm.lower), arm.lower, -np.pi)
            hi = np.where(np.isfinite(arm.upper), arm.upper, np.pi)
            for _ in range(args.pairs):
                start, goal = rng.uniform(lo, hi), rng.uniform(lo, hi)
                rows += 1
                t0 = time.perf_counter()
                try:
                    p = nonholo.plan(arm, start, goal, scene=None)
                except nonholo.NonholoError as exc:
                    why = reason(exc)
                    outcomes[why] += 1
                    line[why] += 1
                    for options in (nonholo.SearchOptions(seed=1), nonholo.SearchOptions(seed=2),
                                    nonholo.SearchOptions(candidates=1024)):
                        try:
                            nonholo.plan(arm, start, goal, search_options=options, scene=None)
                        except nonholo.NonholoError:
                            continue
                        solvable.append((info.name, arm.passive_name, options))
                        break
                    continue
                times.append(time.perf_counter() - t0)
                outcomes["planned"] += 1
                line["planned"] += 1
                smp = p.sample_rate(1000.0)
                # A loader that adds a free flyer: the base held still (zero base motion).
                fq, fv = ref.nq - arm.model.nq, ref.nv - arm.n
                base_q = pin.neutral(ref)[:fq]
                tau = max(abs(pin.rnea(ref, data, np.concatenate([base_q, arm.configuration(q)]),
                                       np.concatenate([np.zeros(fv), dq]),
                                       np.concatenate([np.zeros(fv), ddq]))[fv + arm.p])
                          for q, dq, ddq in zip(smp.q, smp.dq, smp.ddq))
                worst_tau = max(worst_tau, float(tau))
                worst_limit = max(worst_limit, limit_excess(p)[0])
        print(f"  {info.name:<26} {len(arms)} passive choices: "
              + ", ".join(f"{k} {v}" for k, v in sorted(line.items())), flush=True)
    print(f"{rows} start/goal pairs on {len(ARMS) if not args.arms else len(args.arms)} arms "
          f"in {time.perf_counter() - t_all:.0f} s:")
    print("  " + ", ".join(f"{k}: {v}" for k, v in outcomes.most_common()))
    if times:
        print(f"  planning with its check: median {statistics.median(times):.2f} s, "
              f"worst {max(times):.2f} s")
    print(f"  on the loader's own model: passive torque at most {worst_tau:.2e} N m (bar 1e-3: "
          f"{'met' if worst_tau <= 1e-3 else 'MISSED'}); limits at most "
          f"{100 * (worst_limit - 1):+.2e} % beyond ({'held' if worst_limit <= 1 + 1e-9 else 'PASSED'})")
    print(f"  refusals another seed or 1024 candidates plan: {len(solvable)} {solvable[:5]}")


ARMS = plannable_arms()

if __name__ == "__main__":
    main()
