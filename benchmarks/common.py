"""Helpers shared by the benchmark scripts."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any


def median_time(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Median wall time (s) of ``repeat`` calls of ``fn``, and the last call's result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def fig4_grid(n_a: int, n_p: int) -> list[tuple[float, float]]:
    """Goals (θ_a, θ_p) over the paper's Fig. 4: θ_a from 0.3 to 3.0 rad in ``n_a`` steps ×
    θ_p from −2.8 to 2.8 rad in ``n_p`` steps (start (0, 0))."""
    import numpy as np

    return [(float(a), float(p)) for a in np.linspace(0.3, 3.0, n_a)
            for p in np.linspace(-2.8, 2.8, n_p)]


#: Peak jerk of the benchmarks' optimised trapezoid plans, rad/s³.
JERK = 200.0

#: The arms the benchmarks plan on: name, how to load it, start and goal (rad).
ARMS = [
    ("planar_2r", dict(robot="planar_2r", passive="joint2"), [0, 0], [0.524, 1.571]),
    ("planar_3r", dict(robot="planar_3r"), [0, 0, 0], [0.6, -0.4, 1.2]),
    ("ur5", dict(robot="ur5", passive="elbow_joint", gravity=False), [0] * 6,
     [0.4, -0.3, 1.0, 0.2, -0.2, 0.1]),
    ("panda", dict(robot="panda", passive="panda_joint4", gravity=False,
                   lock={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}),
     [0, 0, 0, -1.5, 0, 1.5, 0], [0.3, 0.2, -0.2, -1.0, 0.2, 1.7, 0.3]),
]


def pooled(job: Callable[[Any], list], jobs: list, workers: int, what: str = "plans",
           done: str = "simulated", unit: str = "simulations") -> list:
    """Every job's results (``job`` returns a list) from ``workers`` spawned processes, with
    a progress line ("k/n {what} {done}") and, at the end, how many results ({unit}) in how
    long."""
    import multiprocessing

    t0 = time.perf_counter()
    out: list = []
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        for k, part in enumerate(pool.imap_unordered(job, jobs), 1):
            out += part
            print(f"\r{k}/{len(jobs)} {what} {done} ({time.perf_counter() - t0:.0f} s)",
                  end="", flush=True)
    print(f"\n{len(out)} {unit} in {time.perf_counter() - t0:.0f} s with {workers} "
          "processes\n")
    return out


def print_walls(runs: list, laws: tuple[str, ...]) -> None:
    """The median wall time of a simulation per controller (``run.law``, ``run.seconds``)."""
    print("simulation wall time per run, median: " + ", ".join(
        f"{law} {statistics.median(v):.2f} s" for law in laws
        if (v := [r.seconds for r in runs if r.law == law])))


def pool_parser(doc: str):  # noqa: ANN201 - an argparse.ArgumentParser
    """The arguments of a pooled benchmark: ``--quick`` (a few goals of each kind) and
    ``--workers`` (processes, default 2)."""
    import argparse

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a few goals of each kind")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    return ap
