"""Re-plans from a turning passive joint (Swing C), timed side by side in one process.

Run: python benchmarks/bench_replan.py [--goals N]

The states come from the landing controller itself: closed-loop runs on the paper's arm over
an N × N grid of Fig. 4 goals (two model errors each: masses +5 % with a +0.05 rad start
error, −10 % with −0.05 rad) record every Swing C it plans ahead from a predicted state. Each
is then re-planned here from a measured state off that prediction (the passive joint 0.03 rad
further, turning 4 % faster: beyond the loop's 0.02 tolerance, so the loop plans again):

- *whole, full check*: the whole turning search and the full check (exactness and open-loop
  sensitivity);
- *whole, exactness*: the same search, the check of exactness alone (the closed loop's);
- *near*: the search about the plan made ahead (``near=``), the check of exactness alone;
- the same two from a state off the other way (0.03 rad behind, 4 % slower): *near*, and
  *re-timed*: the plan made ahead scaled to the measured rate (``check.Retiming``, prepared
  with the plan made ahead; no search, its check scaled alike), what the loop does at the
  swing's end when the passive joint is behind.

Printed: the median and worst wall time of each, their ratios to the first, and how the near
plans' totals compare with the whole search's (a local search finds the nearby optimum).
One process, one thread; the control period is 1 ms and the loop's latency 50 ms.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import nonholo
import nonholo.planner as planner
from nonholo.check import Retiming
from nonholo.simulate import simulate

CASES = [(0.05, 0.05), (-0.10, -0.05)]
REPEATS = 3


def _ahead_calls(goals: int) -> list[tuple]:
    """(plan, start, keywords) of every Swing C planned ahead in the closed-loop runs."""
    arm = nonholo.load("planar_2r")
    calls: list[tuple] = []
    replan = planner.replan

    def spy(plan, start, **kw):  # noqa: ANN001, ANN202 - records, then plans
        out = replan(plan, start, **kw)
        if kw.get("start_rate") and kw.get("near") is None:
            calls.append((plan, np.array(start, dtype=float), dict(kw), out))
        return out

    planner.replan = spy
    try:
        for a in np.linspace(0.3, 3.0, goals):
            for p in np.linspace(-2.8, 2.8, goals):
                plan = nonholo.plan(arm, (0.0, 0.0), (float(a), float(p)), scene=None)
                for mass, err in CASES:
                    simulate(plan, "landing", mass_error=mass, passive_error=err)
    finally:
        planner.replan = replan
    return calls


def _timed(fn) -> tuple[float, object]:  # noqa: ANN001
    walls, out = [], None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        try:
            out = fn()
        except nonholo.NoPlanError:
            out = None
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), out


def _retimed(ready, rate: float):  # noqa: ANN001, ANN202 - a check.Retiming; a Plan or None
    """The loop's re-time at the swing's end of a plan made ahead (its Retiming prepared
    then): scaled to ``rate``, its check scaled alike."""
    from nonholo.check import passes

    new = ready.at(rate)
    return new if passes(new.check) else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=5, help="grid of N x N goals (default 5)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    calls = _ahead_calls(args.goals)
    print(f"{len(calls)} Swing C planned ahead in {2 * args.goals ** 2} closed-loop runs "
          f"({time.perf_counter() - t0:.0f} s)")
    arm = nonholo.load("planar_2r")
    rows = []
    for k, (plan, start, kw, ahead) in enumerate(calls, 1):
        measured = start.copy()
        measured[arm.p] += 0.03 * np.sign(kw["start_rate"])
        rate = 1.04 * kw["start_rate"]
        base = {**kw, "start_rate": rate, "near": None}
        full = _timed(lambda: planner.replan(plan, measured, **{**base, "sensitivity": True}))
        exact = _timed(lambda: planner.replan(plan, measured, **base))
        near = _timed(lambda: planner.replan(plan, measured, **{**base, "near": ahead}))
        behind = start.copy()
        behind[arm.p] -= 0.03 * np.sign(kw["start_rate"])
        slow = {**kw, "start_rate": 0.96 * kw["start_rate"], "near": ahead}
        near_b = _timed(lambda: planner.replan(plan, behind, **slow))
        ready = Retiming(ahead)  # during the swing, with the plan made ahead
        again = _timed(lambda: _retimed(ready, slow["start_rate"]))
        rows.append((full, exact, near, near_b, again))
        print(f"\r{k}/{len(calls)} re-planned", end="", flush=True)
    print("\n")
    walls = np.array([[r[j][0] for j in range(5)] for r in rows]) * 1e3
    print(f"{'re-plan from the measured state':<34}{'median (ms)':>13}{'worst (ms)':>12}"
          f"{'ratio (median)':>16}{'within 50 ms':>14}")
    for j, name in enumerate(("whole, full check", "whole, exactness", "near, exactness",
                              "behind: near, exactness", "behind: re-timed, exactness")):
        ratio = statistics.median(walls[:, j] / walls[:, 0])
        within = 100.0 * float((walls[:, j] <= 50.0).mean())
        print(f"{name:<34}{np.median(walls[:, j]):>13.1f}{walls[:, j].max():>12.1f}"
              f"{ratio:>16.2f}{within:>12.1f} %")
    ok = sum(1 for r in rows if r[4][1] is not None)
    pair = [(r[4][1].durations.total, r[3][1].durations.total) for r in rows
            if r[4][1] is not None and r[3][1] is not None]
    print(f"\nbehind: re-timed in {ok} of {len(rows)} (the rest pass a limit when slower, "
          "or fail their check)" + (f"; re-timed / near total: median "
                                   f"{np.median([a / b for a, b in pair]):.4f}" if pair else ""))
    both = [(r[2][1].durations.total, r[1][1].durations.total) for r in rows
            if r[1][1] is not None and r[2][1] is not None]
    local = sum(1 for r in rows if r[2][1] is not None and "near a seed" in r[2][1].search.method)
    if both:
        q = np.array([a / b for a, b in both])
        print(f"\nnear / whole total: median {np.median(q):.4f}, best {q.min():.4f}, worst "
              f"{q.max():.4f}; longer by over 1 % in {int((q > 1.01).sum())} of {q.size}; "
              f"found near the seed in {local} of {len(rows)} (the rest by the whole search)")


if __name__ == "__main__":
    main()
