"""The polish (``plan(..., polish=True)``, ``--polish``) against the exact plans it starts from.

For every case, side by side in one run: the cycloid plan (the paper's), the
``--optimize-profiles`` plan, and that plan polished (IPOPT through CasADi) as
``plan(..., polish=True)`` does it (the default: from the exact plan and, for one active joint,
from its search's best plans on the other sides of the start and goal), from the exact plan
alone (``PolishOptions(postures=0)``, the *alone* column) and, with ``--variants``, also from
the straight-line variants (``PolishOptions(variants=True)``); the time the polish adds to
planning (the same request planned with and without it) beside the exact plan's planning
time, and where each polished motion lands in two independent checks: the plan's own check
(multiple shooting by Pinocchio's ABA, its first-order replay) and one tight DOP853 simulation
of its torques from the start (:func:`nonholo.check.reference`). One polish runs first,
unreported (the first in a process imports SciPy's sparse solvers, about 0.4 s).

Cases: the paper's example; the other goals of issue 17's table; the Fig. 4 grid (θ_a from 0.3
to 3.0 rad, θ_p from −2.8 to 2.8 rad, 8 × 7 goals, start (0, 0)); planar_3r on 10 random goals;
the UR5 with its elbow passive (gravity off, no floor: the wrist starts under the table's
plane) on 5 random goals.

    python benchmarks/bench_polish.py [--quick] [--variants]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass

import numpy as np

import nonholo
from nonholo.check import reference
from nonholo.polish import PolishOptions

#: The goals of the issue's own table (the benchmark reports them apart from the grid).
LISTED = [(0.524, 1.571), (1.0, -2.0), (2.5, 3.0), (0.3, 0.2), (1.8, -0.7)]


@dataclass
class Polished:
    total: float  # s; NaN when the polish was refused
    wall: float  # s
    landing: float  # rad: the worst of the check's replay and the DOP853 replay
    reason: str


@dataclass
class Row:
    group: str
    goal: tuple[float, ...]
    cycloid: float
    optimised: float
    plan_wall: float  # the optimised exact plan's planning time, s
    default: Polished
    alone: Polished  # from the exact plan alone (postures=0)
    variants: Polished | None


def _polish(robot: nonholo.UnderactuatedRobot, start: list[float], goal: tuple[float, ...],
            kw: dict, options: PolishOptions, plan_wall: float) -> Polished:
    """The optimised plan with ``options``' polish, as ``plan(..., polish=options)`` gives
    it; its wall time is what the polish adds to that plan's planning time (``plan_wall``,
    the same request without the polish, measured just before)."""
    t0 = time.perf_counter()
    pol = nonholo.plan(robot, start, list(goal), optimize_profiles=True, polish=options, **kw)
    wall = time.perf_counter() - t0 - plan_wall
    if pol.kind != "polished":
        return Polished(np.nan, wall, np.nan, pol.polish.reason if pol.polish else "?")
    assert pol.check is not None
    ref, _ = reference(pol)
    return Polished(pol.durations.total, wall, max(pol.check.final_error, ref), "")


def _case(group: str, robot: nonholo.UnderactuatedRobot, start: list[float],
          goal: tuple[float, ...], variants: bool, scene: object = "default") -> Row:
    kw = {} if scene == "default" else {"scene": scene}
    cyc = nonholo.plan(robot, start, list(goal), **kw)
    t0 = time.perf_counter()
    opt = nonholo.plan(robot, start, list(goal), optimize_profiles=True, **kw)
    plan_wall = time.perf_counter() - t0

    def polished(options: PolishOptions) -> Polished:
        return _polish(robot, start, goal, kw, options, plan_wall)

    return Row(group, goal, cyc.durations.total, opt.durations.total, plan_wall,
               polished(PolishOptions()), polished(PolishOptions(postures=0)),
               polished(PolishOptions(variants=True)) if variants else None)


def _fmt_goal(g: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{x:.3g}" for x in g) + ")"


def _short(p: Polished, row: Row) -> float:
    return 100.0 * (1.0 - p.total / row.optimised)


def _print_rows(rows: list[Row]) -> None:
    print(f"{'group':<22}{'goal':<42}{'cycloid s':>10}{'optimised s':>12}{'polished s':>11}"
          f"{'vs opt.':>9}{'polish s':>9}{'landing rad':>12}"
          f"{'alone s':>11}{'vs opt.':>9}{'polish s':>9}{'landing rad':>12}"
          + (f"{'variants s':>11}{'vs opt.':>9}{'polish s':>9}{'landing rad':>12}"
             if rows[0].variants else ""))
    for r in rows:
        line = (f"{r.group:<22}{_fmt_goal(r.goal):<42}{r.cycloid:>10.4f}{r.optimised:>12.4f}")
        notes = []
        for p in (r.default, r.alone, r.variants):
            if p is None:
                continue
            line += (f"{p.total:>11.4f}{_short(p, r):>8.1f}%{p.wall:>9.2f}{p.landing:>12.1e}")
            if p.reason:
                notes.append(f"refused: {p.reason}")
        print(line + ("   " + "; ".join(notes) if notes else ""))


def _summary(rows: list[Row]) -> None:
    print("\nsummary per group (shorter: than the --optimize-profiles plan)")
    print(f"{'group':<22}{'polish':<10}{'cases':>6}{'polished':>9}{'median shorter':>15}"
          f"{'mean':>7}{'min':>7}{'max':>7}{'never longer':>13}{'polish s med / worst':>22}"
          f"{'plan s med':>11}{'ratio':>7}{'worst landing rad':>19}")
    for group in dict.fromkeys(r.group for r in rows):
        rs = [r for r in rows if r.group == group]
        for name in ("default", "alone", "variants"):
            ps = [(getattr(r, name), r) for r in rs]
            if ps[0][0] is None:
                continue
            ok = [(p, r) for p, r in ps if np.isfinite(p.total)]
            short = [_short(p, r) for p, r in ok]
            walls = [p.wall for p, _ in ps]
            med_w = statistics.median(walls)
            med_p = statistics.median(r.plan_wall for r in rs)
            never = all(p.total <= r.optimised for p, r in ok)
            land = max((p.landing for p, _ in ok), default=np.nan)
            med = statistics.median(short) if short else np.nan
            lo = min(short) if short else np.nan
            hi = max(short) if short else np.nan
            mean = float(np.mean(short)) if short else np.nan
            print(f"{group:<22}{name:<10}{len(rs):>6}{len(ok):>9}{med:>14.1f}%{mean:>6.1f}%"
                  f"{lo:>6.1f}%"
                  f"{hi:>6.1f}%{'yes' if never else 'NO':>13}{med_w:>12.2f} / {max(walls):<7.2f}"
                  f"{med_p:>11.2f}{med_w / med_p:>7.2f}{land:>19.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a few cases per group")
    ap.add_argument("--variants", action="store_true",
                    help="also polish with PolishOptions(variants=True), side by side")
    args = ap.parse_args()
    v = args.variants
    arm = nonholo.load("planar_2r")
    # One polish first, not reported: the first one in a process imports SciPy's sparse
    # solvers and builds CasADi's plugins (about 0.4 s).
    nonholo.plan(arm, [0.0, 0.0], [1.0, 1.0], optimize_profiles=True, polish=True)
    rows: list[Row] = []
    began = time.perf_counter()
    rows.append(_case("paper example", arm, [0.0, 0.0], nonholo.PAPER_GOAL, v))
    for g in LISTED[1:]:
        rows.append(_case("the issue's goals", arm, [0.0, 0.0], g, v))
    ta = np.linspace(0.3, 3.0, 4 if args.quick else 8)
    tp = np.linspace(-2.8, 2.8, 3 if args.quick else 7)
    for a in ta:
        for p in tp:
            rows.append(_case("Fig. 4 grid", arm, [0.0, 0.0], (float(a), float(p)), v))
    r3 = nonholo.load("planar_3r")
    rng = np.random.default_rng(0)
    for _ in range(3 if args.quick else 10):
        g = tuple(float(x) for x in rng.uniform(-2.5, 2.5, 3))
        rows.append(_case("planar_3r", r3, [0.0] * 3, g, v))
    ur5 = nonholo.load("ur5", passive="elbow_joint", gravity=False)
    rng = np.random.default_rng(0)
    for _ in range(2 if args.quick else 5):
        g = tuple(float(x) for x in rng.uniform(-1.5, 1.5, 6))
        rows.append(_case("ur5 (elbow passive)", ur5, [0.0] * 6, g, v, scene=None))
    _print_rows(rows)
    _summary(rows)
    print(f"\n{len(rows)} cases in {time.perf_counter() - began:.0f} s (one process)")


if __name__ == "__main__":
    main()
