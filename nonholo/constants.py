"""Constants shared by every module, and the paper's reference data (Sec. 5).

The bottom of the package: it imports nothing of nonholo.
"""

from __future__ import annotations

import math

TWO_PI = 2.0 * math.pi

#: The paper's acceleration limit of the active joint (Sec. 5), rad/s².
PAPER_MAX_ACC = 4.0 * math.pi
#: The paper's example (Sec. 5, Fig. 5) on ``planar_2r``: start and goal (rad) ...
PAPER_START = (0.0, 0.0)
PAPER_GOAL = (0.524, 1.571)
#: ... and the results it prints: θ_am (rad) and the durations (s).
PAPER_FIG5 = {"intermediate": -0.541, "swing_a": 0.520, "free": 0.018, "swing_b": 2.077,
              "total": 2.615}

#: RK4 steps of a plan by default: the simulation of the paper's example then lands within
#: 1e-7 rad, planar_3r's within 6e-7 rad (benchmarks/bench_accuracy.py); the paper used 256.
DEFAULT_STEPS = 128
#: The longest positioning time (s) a candidate may have: beyond, rates are numerical zeros.
MAX_TOTAL = 1e9
#: A plan that amplifies a start error more than this is said to be sensitive (a start error
#: of 1e-7 rad, a replay's round-off, then ends 1e-4 rad off): run it closed loop.
SENSITIVE_AMPLIFICATION = 1000.0
