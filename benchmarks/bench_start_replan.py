"""The landing controller's plan from a measured start, three ways side by side.

Run: python benchmarks/bench_start_replan.py [--quick] [--workers N]

When the measured start is off the plan's, the landing controller (``nonholo.feedback``,
``LandingController``, with its default ``Landing``: masses ±10 %) plans again from there. Its
plan from the plan's start is the robust one it made when it was made; from the measured start
it tries, in this order:

- *kept*: the window of ±0.1 rad about that plan's posture, its profiles kept
  (``replan(..., near=plan, uncertainty=..., fallback=False)``: the window alone);
- *ranked again*: where a plan with optimised profiles costs more than ``Landing.near_factor``
  (1.05) × the plan's worst time there, the same window with the family's profiles ranked
  again (``reprofile=True``);
- *whole*: where nothing passes in the window or beyond ``Landing.robust_factor`` (1.5) ×,
  the whole search (robust, and the nominal one, whose plan it takes where the robust one
  costs more than 1.5 × its time), or the nominal one alone where the robust one does not
  fit in ``Landing.budget``.

Here each way runs on every case, whatever the controller would pick, so their wall times
and worst times compare (and the nominal whole search alone, timed for the pick). Cases: the
56 goals of the Fig. 4 grid (as bench_closed_loop.py), passive start errors of +0.05 and
−0.05 rad; cycloid and optimised bang-bang plans, and optimised trapezoid plans (peak jerk
200 rad/s³) on 20 goals.

Printed per family: the median and worst wall time of each way, their ratio to the whole
search's median, how many cases the kept profiles cost more than 1.05 × the plan's worst time,
how many of those each way ends within 1 % of the whole search's worst time, and the
controller's pick (its rule applied to the three) against the whole search: with its default
``Landing.budget`` (the 50 ms latency: beyond robust_factor, the whole robust search only
where its estimate, a multiple of the kept way's wall time, fits, else the nominal whole
search alone), and with no budget.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from common import JERK, fig4_grid, pool_parser, pooled

ERRORS = (0.05, -0.05)
#: Within this factor of the whole search's worst time, a way "found the whole search's".
CLOSE = 1.01


@dataclass
class Case:
    family: str
    goal: tuple[float, float]
    error: float
    plan: float  # the robust plan's worst time from the plan's start, s
    optimised: bool  # the robust plan keeps optimised profiles (not two cycloids)
    worst: dict[str, float]  # way -> worst time of its plan (inf: none), s
    wall: dict[str, float]  # way -> wall time, s
    nominal: float  # the time of the whole nominal search's plan (inf: none), s
    pairs: int  # the profile pairs ranked again (1: the cycloid alone)

    def far(self, near: float) -> bool:
        """The kept profiles (found in the window) cost more than ``near`` × the plan's
        worst time."""
        return (self.optimised and np.isfinite(self.worst["kept"])
                and not self.worst["kept"] <= near * self.plan)

    def picked(self, near: float, robust: float, budget: float = np.inf
               ) -> tuple[float, float, bool]:
        """(worst time, wall, whether the plan is the nominal one) of what the controller
        picks with the wall-time ``budget``, by its rule (``_from_rest``)."""
        from nonholo.feedback import WHOLE_BASE, WHOLE_COST

        unit = self.wall["kept"]
        got, wall = self.worst["kept"], unit
        if self.far(near):
            got, wall = min(got, self.worst["again"]), wall + self.wall["again"]
        if not got <= robust * self.plan:
            if wall + (WHOLE_BASE + WHOLE_COST * self.pairs) * unit <= budget:
                return self.worst["whole"], wall + self.wall["whole"], False
            wall += self.wall["nominal"]  # the whole nominal search against the window's
            if got <= robust * self.nominal:
                return got, wall, False
            return np.inf, wall, True
        return got, wall, False


def _job(args: tuple) -> list[Case]:
    import nonholo
    from nonholo.feedback import LandingController
    from nonholo.planner import _variants
    from nonholo.profiles import family_of

    family, goal = args
    arm = nonholo.load("planar_2r")
    opt = {"optimize_profiles": family != "cycloid"}
    if family == "trapezoid":
        opt["max_jerk"] = JERK
    try:
        plan = nonholo.plan(arm, (0.0, 0.0), goal, scene=None, **opt)
    except nonholo.NoPlanError:
        return []
    ctl = LandingController(plan)
    p = ctl.inner.plan
    if not np.isfinite(p.search.worst_total):
        return []  # the nominal plan was kept: no robust plan to be near
    u = ctl.settings.uncertainty
    fam = family_of((p.swing_a.profile, p.swing_b.profile))
    optimised = fam is not None
    pairs = 1 + len(_variants(fam) or ())
    out = []
    for err in ERRORS:
        theta = p.start.copy()
        theta[arm.p] += err
        ways = {"kept": lambda: ctl._replan(theta, 0.0, near=p, uncertainty=u, fallback=False)}
        if family != "cycloid":
            ways["again"] = lambda: ctl._replan(theta, 0.0, near=p, uncertainty=u,
                                                reprofile=True, fallback=False)
        ways["whole"] = lambda: ctl._robust(theta)
        ways["nominal"] = lambda: ctl._replan(theta, 0.0)
        worst, wall, nominal = {}, {}, np.inf
        for name, way in ways.items():
            t0 = time.perf_counter()
            new, _ = way()
            wall[name] = time.perf_counter() - t0
            if name == "nominal" and new is not None:
                nominal = new.durations.total
            if new is not None and not np.isfinite(new.search.worst_total):
                new = None  # the whole search's nominal plan: no worst time to compare
            worst[name] = np.inf if new is None else new.search.worst_total
        out.append(Case(family, tuple(goal), err, float(p.search.worst_total), optimised,
                        worst, wall, nominal, pairs))
    return out


def _jobs(quick: bool) -> list[tuple]:
    grid = fig4_grid(4, 3) if quick else fig4_grid(8, 7)  # as bench_closed_loop.py
    coarse = fig4_grid(3, 2) if quick else fig4_grid(5, 4)
    return ([("cycloid", g) for g in grid] + [("bang-bang", g) for g in grid]
            + [("trapezoid", g) for g in coarse])


def _row(name: str, wall: np.ndarray, got: np.ndarray, whole: np.ndarray, far: np.ndarray,
         base: float) -> None:
    """One way's line: wall times (ms); worst times against the whole search's (s), over the
    cases where the whole search has a robust plan."""
    ok = np.isfinite(whole)
    close = ok & (got <= CLOSE * whole)
    print(f"  {name:<8}{np.median(wall):>8.1f} ms{wall.max():>8.1f} ms"
          f"{np.median(wall) / base:>7.2f}{int(close.sum()):>9}/{int(ok.sum())}"
          f"{int(close[far].sum()):>9}/{int((far & ok).sum())}")


def _table(cases: list[Case]) -> None:
    from nonholo.feedback import Landing

    cfg = Landing()
    near, robust = cfg.near_factor, cfg.robust_factor
    budget_ms = 1e3 * (cfg.latency if cfg.budget is None else cfg.budget)
    for family in ("cycloid", "bang-bang", "trapezoid"):
        cs = [c for c in cases if c.family == family]
        if not cs:
            continue
        whole = np.array([c.worst["whole"] for c in cs])
        base = float(np.median([c.wall["whole"] for c in cs])) * 1e3
        far = np.array([c.far(near) for c in cs])
        print(f"{family}: {len(cs)} cases, {sum(c.optimised for c in cs)} with optimised "
              f"robust profiles; the profiles kept > {near} x the plan's worst time in "
              f"{int(far.sum())}; nothing passed in the window in "
              f"{sum(not np.isfinite(c.worst['kept']) for c in cs)}; the whole search's plan nominal in "
              f"{int((~np.isfinite(whole)).sum())}")
        print(f"  {'way':<8}{'median':>11}{'worst':>11}{'ratio':>7}{'within 1 % of whole':>21}"
              f"{f'of the >{near}x':>14}")
        for w in (w for w in ("kept", "again", "whole") if w in cs[0].wall):
            _row(w, np.array([c.wall[w] for c in cs]) * 1e3,
                 np.array([c.worst[w] for c in cs]), whole, far, base)
        for label, budget in ((f"budget {budget_ms:.0f}", budget_ms * 1e-3),
                              ("no budget", np.inf)):
            pick = np.array([c.picked(near, robust, budget) for c in cs])
            _row("picked", pick[:, 1] * 1e3, pick[:, 0], whole, far, base)
            ok = np.isfinite(whole) & np.isfinite(pick[:, 0])
            longer = pick[ok, 0] / whole[ok]
            print(f"  ({label} ms) picked / whole worst time: median {np.median(longer):.4f}, "
                  f"worst {longer.max():.4f}; the nominal plan in {int(pick[:, 2].sum())}; "
                  f"within 50 ms: {100 * np.mean(pick[:, 1] <= 0.05):.1f} %")
        print()


def main() -> None:
    args = pool_parser(__doc__).parse_args()
    cases = pooled(_job, _jobs(args.quick), args.workers, what="goals", done="planned",
                   unit="cases (each three ways)")
    _table(cases)


if __name__ == "__main__":
    main()
