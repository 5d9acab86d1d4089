"""Closed loops under model error: the landing controller against the paper's Sec. 4 law and
feed-forward, on the same cases in one run.

Run: python benchmarks/bench_closed_loop.py [--quick] [--workers N] [--plot FIG.png]

Cases: every goal of a grid over the paper's Fig. 4 (θ_a from 0.3 to 3.0 rad in 8 steps, θ_p
from −2.8 to 2.8 rad in 7 steps: 56 goals, start (0, 0)) with four model errors each: every
link's mass +5 % / −5 % / +10 % / −10 % with a passive start error of +0.05 / −0.05 / −0.05 /
+0.05 rad; the same on plans with optimised (bang-bang) profiles; optimised trapezoid
(jerk-limited, 200 rad/s³) plans on 20 goals of a 5 × 4 grid; planar_3r on 10 random goals
(seed 0); the UR5 with its elbow passive (gravity off) on 3 random goals. 1 kHz control,
zero-order hold, RK4 truth.

A run **lands** when it ends within 0.005 rad of the goal (the passive joint modulo a full
turn), every joint slower than 0.005 rad/s, and the controller finished no later than 1.5 × the
plan's total + 1 s. The landing controller's re-plans are simulated with a 50 ms latency (a
Swing C planned ahead has the rest of its swing too: its budget). The column "landed, wall in
motion" adds to the finish every re-plan's wall time beyond its budget that the arm, moving,
would have waited for (Swing C, corrections); "landed, wall" also the plan from the measured
start, which the arm waits for at rest before the motion. The robust plan the controller
makes when it is made, from the plan's own start ("before"), is no re-plan in the loop:
nothing waits for it (its budget is infinite), and its wall time is listed apart.
"""

from __future__ import annotations

# Plans here use scene=None (no collision checking), as these figures were measured; the
# UR5 zero posture lies on the table. bench_collision.py measures collision-aware planning.
import statistics
import time
from dataclasses import dataclass

import numpy as np

from common import JERK, fig4_grid, pool_parser, pooled, print_walls

CASES = [(0.05, 0.05), (-0.05, -0.05), (0.10, -0.05), (-0.10, 0.05)]
LAWS = ("landing", "feedback", "feedforward")
TOL = 5e-3


@dataclass
class Run:
    group: str
    law: str
    goal: tuple[float, ...]
    total: float
    error: float
    rate: float
    finished: float | None
    wall_delay: float  # re-plans in motion: their wall time beyond their budget, s
    start_delay: float  # ... and the plan before the motion
    replans: list[tuple[str, float, bool, float]]  # kind, wall, used, budget
    seconds: float

    def deadline(self) -> float:
        return 1.5 * self.total + 1.0

    def within(self) -> bool:
        return self.error <= TOL

    def landed(self, wall: bool = False, start: bool = False) -> bool:
        end = self.finished
        if end is None:
            return False
        if wall:
            end += self.wall_delay
        if start:
            end += self.start_delay
        return self.within() and self.rate <= TOL and end <= self.deadline()

    @classmethod
    def of(cls, group: str, law: str, goal, plan, sim, seconds: float,  # noqa: ANN001
           wall_delay: float = 0.0, start_delay: float = 0.0) -> Run:
        """A simulation's run (``plan``: a nonholo.Plan, ``sim``: its nonholo.Simulation)."""
        return cls(group, law, tuple(goal), plan.durations.total, sim.final_error,
                   sim.final_rate, sim.finished_at, wall_delay, start_delay,
                   [(r.kind, r.wall, r.used, r.budget) for r in sim.replans], seconds)

    def lateness(self) -> float:
        return np.inf if self.finished is None else self.finished - self.total


_ROBOTS: dict[str, object] = {}


def _robot(name: str):  # noqa: ANN202 - a worker's cache
    import nonholo

    if name not in _ROBOTS:
        _ROBOTS[name] = (nonholo.load("ur5", passive="elbow_joint", gravity=False)
                         if name == "ur5" else nonholo.load(name))
    return _ROBOTS[name]


def _job(args: tuple) -> list[Run]:
    import nonholo
    from nonholo.simulate import simulate

    group, robot, start, goal, optimise = args
    arm = _robot(robot)
    try:
        jerk = {"max_jerk": JERK} if optimise == "trapezoid" else {}
        plan = nonholo.plan(arm, start, goal, optimize_profiles=bool(optimise), scene=None,
                            **jerk)
    except nonholo.NoPlanError:
        return []
    out = []
    for mass, err in CASES:
        for law in LAWS:
            t0 = time.perf_counter()
            sim = simulate(plan, law, mass_error=mass, passive_error=err)
            late = [(r.kind, max(0.0, r.wall - r.budget)) for r in sim.replans if r.used]
            out.append(Run.of(group, law, goal, plan, sim, time.perf_counter() - t0,
                              sum(d for k, d in late if k != "start"),
                              sum(d for k, d in late if k == "start")))
    return out


def _jobs(quick: bool) -> list[tuple]:
    grid = fig4_grid(4, 3) if quick else fig4_grid(8, 7)
    jobs = [("planar_2r cycloid", "planar_2r", (0.0, 0.0), g, False) for g in grid]
    jobs += [("planar_2r optimised", "planar_2r", (0.0, 0.0), g, True) for g in grid]
    coarse = fig4_grid(3, 2) if quick else fig4_grid(5, 4)
    jobs += [("planar_2r trapezoid", "planar_2r", (0.0, 0.0), g, "trapezoid") for g in coarse]
    rng = np.random.default_rng(0)
    for _ in range(3 if quick else 10):
        jobs.append(("planar_3r", "planar_3r", (0.0, 0.0, 0.0),
                     tuple(float(x) for x in rng.uniform(-2.5, 2.5, 3)), False))
    rng = np.random.default_rng(0)
    for _ in range(1 if quick else 3):
        jobs.append(("ur5 (elbow passive)", "ur5", (0.0,) * 6,
                     tuple(float(x) for x in rng.uniform(-1.5, 1.5, 6)), False))
    return jobs


def _pct(k: int, n: int) -> str:
    return f"{100.0 * k / n:5.1f} %" if n else "   -  "


def _table(runs: list[Run], laws: tuple[str, ...] = LAWS) -> None:
    groups = list(dict.fromkeys(r.group for r in runs))
    head = (f"{'cases':<22}{'controller':<13}{'runs':>5}{'landed':>9}"
            f"{'landed, wall in motion':>24}{'landed, wall':>14}"
            f"{'within 5 mrad':>15}{'error median / p90 / max (rad)':>34}"
            f"{'final rate max':>16}{'late':>6}{'lateness median / max (s)':>28}")
    print(head)
    print("-" * len(head))
    for g in groups:
        for law in laws:
            rs = [r for r in runs if r.group == g and r.law == law]
            if not rs:
                continue
            n = len(rs)
            err = np.array([r.error for r in rs])
            late = [r.lateness() for r in rs]
            fin = [x for x in late if np.isfinite(x)]
            past = sum(1 for r in rs if r.finished is None or r.finished > r.deadline())
            lateness = (f"{statistics.median(fin):+.2f} / {max(fin):+.2f}" if fin else "-")
            if len(fin) < n:
                lateness += f" ({n - len(fin)} never)"
            print(f"{g:<22}{law:<13}{n:>5}{_pct(sum(r.landed() for r in rs), n):>9}"
                  f"{_pct(sum(r.landed(True) for r in rs), n):>24}"
                  f"{_pct(sum(r.landed(True, True) for r in rs), n):>14}"
                  f"{_pct(sum(r.within() for r in rs), n):>15}"
                  f"{np.median(err):>12.2e} / {np.percentile(err, 90):.2e} / {err.max():.2e}"
                  f"{max(r.rate for r in rs):>16.2e}{past:>6}{lateness:>28}")
        print()


def _replan_table(runs: list[Run]) -> None:
    from nonholo.feedback import REPLAN_KINDS

    print("Re-plans of the landing controller (wall time on this machine; control period "
          "1 ms, latency simulated 50 ms; budget: the time the loop gave it):")
    print(f"{'cases':<22}{'kind':<15}{'count':>6}{'used':>6}{'median (ms)':>13}"
          f"{'worst (ms)':>12}{'within 50 ms':>14}{'budget min (ms)':>17}"
          f"{'within budget':>15}")
    for g in dict.fromkeys(r.group for r in runs):
        rs = [r for r in runs if r.group == g and r.law == "landing"]
        for kind in REPLAN_KINDS:
            got = [(wall, used, budget) for r in rs for k, wall, used, budget in r.replans
                   if k == kind]
            if not got:
                continue
            w_ms = np.array([x[0] for x in got]) * 1e3
            b_ms = np.array([x[2] for x in got]) * 1e3
            u = sum(1 for x in got if x[1])
            print(f"{g:<22}{kind:<15}{len(got):>6}{u:>6}{np.median(w_ms):>13.1f}"
                  f"{w_ms.max():>12.1f}{_pct(int((w_ms <= 50).sum()), len(got)):>14}"
                  f"{b_ms.min():>17.0f}{_pct(int((w_ms <= b_ms).sum()), len(got)):>15}")
    print()


def _plot(path: str) -> None:
    import nonholo
    from nonholo.plots import figure_tracking_error, save
    from nonholo.simulate import simulate

    arm = nonholo.load("planar_2r")
    goal = (float(np.linspace(0.3, 3.0, 8)[3]), -2.8)
    plan = nonholo.plan(arm, [0, 0], goal)
    curves, marks = {}, []
    for law in ("landing", "feedback"):  # feed-forward's error (radians) would hide both
        sim = simulate(plan, law, mass_error=0.1, passive_error=-0.05)
        curves[law] = (sim.samples.t, sim.e_p)
        if law == "landing":
            marks = [(r.t, r.kind) for r in sim.replans if r.used]
    fig = figure_tracking_error(curves, marks=marks,
                                title=f"e_p, goal ({goal[0]:.2f}, {goal[1]:.2f}), mass +10 %, "
                                      "start -0.05 rad")
    print(f"wrote {save(fig, path)} (e_p against time, re-plans marked)")


def main() -> None:
    ap = pool_parser(__doc__)
    ap.add_argument("--plot", default="closed_loop_ep.png", metavar="FIG",
                    help="the e_p figure (default closed_loop_ep.png)")
    ap.add_argument("--plot-only", action="store_true", help="only write the figure")
    args = ap.parse_args()
    if args.plot_only:
        _plot(args.plot)
        return
    runs: list[Run] = pooled(_job, _jobs(args.quick), args.workers)
    _table(runs)
    _replan_table(runs)
    print_walls(runs, LAWS)
    if args.plot:
        _plot(args.plot)


if __name__ == "__main__":
    main()
