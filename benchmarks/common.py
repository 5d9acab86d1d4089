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
