"""A verified plan as fast as the plan: start-up, the fast check against the reference.

Run: python benchmarks/bench_check.py [--repeat N] [--arms N]

Prints, measured side by side in one run (medians):

- start-up of whole processes (``nonholo --help``, ``import nonholo``, ``import nonholo`` with
  the planner loaded, and the Fig. 5 plan through the CLI, process start to exit with its
  check), beside Python with numpy and pinocchio alone;
- in the API: the Fig. 5 and UR5 plans without and with their check, the check alone, and the
  tight reference (one DOP853 simulation of the whole plan) beside it, with their agreement;
- on random 3- and 4-joint planar arms (the property tests' generator, fixed seed): how many
  are planned, refused by the sign condition, refused by the check; the largest defect of a
  returned plan re-simulated by a tight reference (each segment by DOP853); how many returned
  plans are sensitive.

Targets (2 cores): --help <= 0.25 s, import <= 0.3 s, CLI Fig. 5 <= 0.35 s, Fig. 5 plan with
its check <= 60 ms with the check no dearer than the plan, UR5 with its check <= 0.6 s, at
most 5 % of random arms refused by the check, none returned with a defect above 1e-6 rad.
"""

from __future__ import annotations

# Plans here use scene=None (no collision checking), as these figures were measured; the
# UR5 zero posture lies on the table. bench_collision.py measures collision-aware planning.
import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from common import median_time

import nonholo
from nonholo.check import reference, reference_defects, verify

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_properties import ArmSpec  # noqa: E402  (the property tests' random arms)

UR5 = dict(robot="ur5", passive="elbow_joint", gravity=False)
UR5_GOAL = [0.4, -0.3, 1.0, 0.2, -0.2, 0.1]
FIG5 = ["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524", "1.571",
        "--json"]


def process_time(argv: list[str], repeat: int) -> float:
    """Median wall time (s) of a whole process, after one warm-up run (bytecode written)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    subprocess.run(argv, env=env, capture_output=True, check=True)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(argv, env=env, capture_output=True, check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def startup(repeat: int) -> None:
    exe = str(Path(sys.executable).parent / "nonholo")
    rows = [
        ("python with numpy and pinocchio", [sys.executable, "-c", "import numpy, pinocchio"], None),
        ("nonholo --help", [exe, "--help"], 0.25),
        ("import nonholo", [sys.executable, "-c", "import nonholo"], 0.3),
        ("import nonholo; nonholo.plan (planner loaded)",
         [sys.executable, "-c", "import nonholo; nonholo.plan"], 0.3),
        ("nonholo plan, Fig. 5, with its check", [exe, *FIG5], 0.35),
    ]
    print(f"start-up, whole processes (median of {repeat}):")
    for name, argv, target in rows:
        t = process_time(argv, repeat)
        aim = f"   target <= {target:g} s: {'met' if t <= target else 'MISSED'}" if target else ""
        print(f"  {name:<48}{t:7.3f} s{aim}")


def api(name: str, arm: nonholo.UnderactuatedRobot, start: list[float], goal: list[float],
        repeat: int, target: float) -> None:
    t_plan, p = median_time(lambda: nonholo.plan(arm, start, goal, verify=False, scene=None), repeat)
    t_both, q = median_time(lambda: nonholo.plan(arm, start, goal, scene=None), repeat)
    t_check, c = median_time(lambda: verify(p), repeat)
    t_ref, (err, rate) = median_time(lambda: reference(p), max(1, repeat // 3))
    print(f"{name}")
    print(f"  plan {t_plan:.4f} s, with its check {t_both:.4f} s"
          f"   target <= {target:g} s: {'met' if t_both <= target else 'MISSED'}")
    print(f"  check {t_check:.4f} s ({t_check / t_plan:.2f} x the plan), tight reference "
          f"{t_ref:.3f} s ({t_ref / t_check:.0f} x the check)")
    print(f"  replay ends {c.final_error:.3e} rad from the goal (reference {err:.3e}: they agree "
          f"to {abs(c.final_error - err):.1e}); defects {c.defect:.1e} rad, {c.defect_rate:.1e} "
          f"rad/s; amplification {c.amplification:.3g}; at 1 kHz {c.replay_error:.1e} rad")


def random_arms(count: int, seed: int = 7) -> None:
    rng = np.random.default_rng(seed)
    out = {"planned": 0, "sign condition": 0, "check": 0, "other": 0}
    worst, sensitive, times = 0.0, 0, []
    for i in range(count):
        if i and i % 50 == 0:
            print(f"  ... {i} arms", flush=True)
        n = int(rng.integers(3, 5))
        lengths = rng.uniform(0.1, 0.5, n)
        masses = rng.uniform(0.2, 3.0, n)
        floats = lambda a: tuple(float(v) for v in a)  # noqa: E731 (plain reprs in the URDF)
        spec = ArmSpec(lengths=floats(lengths), masses=floats(masses),
                       coms=floats(rng.uniform(0.2, 0.8, n) * lengths),
                       inertias=floats(rng.uniform(0.2, 2.0, n) * masses * lengths**2 / 12.0),
                       kinds=tuple(str(k) for k in rng.choice(["continuous", "revolute"], n)),
                       passive=int(rng.integers(1, n)), gravity=bool(rng.integers(0, 2)))
        start, goal = rng.uniform(-np.pi, np.pi, (2, n))
        arm = spec.load()
        t0 = time.perf_counter()
        try:
            p = nonholo.plan(arm, start, goal, scene=None)
        except nonholo.NoPlanError as exc:
            key = ("check" if "its own check" in str(exc)
                   else "sign condition" if "sign condition" in str(exc) else "other")
            out[key] += 1
            continue
        times.append(time.perf_counter() - t0)
        out["planned"] += 1
        sensitive += p.check.sensitive
        worst = max(worst, reference_defects(p)[0])
    print(f"random planar arms, 3-4 joints ({count}, seed {seed}):")
    print(f"  planned {out['planned']}, refused by the sign condition {out['sign condition']}, "
          f"by the check {out['check']} ({100 * out['check'] / count:.1f} %), other "
          f"{out['other']}; {sensitive} returned plans sensitive (amplification > 1000)")
    print(f"  largest defect of a returned plan by the tight reference: {worst:.2e} rad "
          f"(bar 1e-6: {'met' if worst <= 1e-6 else 'MISSED'}); plan with check median "
          f"{statistics.median(times):.3f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--arms", type=int, default=200)
    args = ap.parse_args()
    startup(args.repeat)
    arm = nonholo.load("planar_2r", passive="joint2")
    nonholo.plan(arm, nonholo.PAPER_START, nonholo.PAPER_GOAL)  # warm-up
    api("Fig. 5 plan (API)", arm, list(nonholo.PAPER_START), list(nonholo.PAPER_GOAL),
        4 * args.repeat, 0.06)
    ur5 = nonholo.load(**UR5)
    api("UR5 plan, elbow passive (API)", ur5, [0.0] * 6, UR5_GOAL, args.repeat, 0.6)
    if args.arms:
        random_arms(args.arms)


if __name__ == "__main__":
    main()
