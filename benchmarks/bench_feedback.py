"""Final error of the paper's example (Fig. 5) against the mass error, for both laws, and
against the hand-over point s_off of Eq. 21 -> Eq. 28 (the errata: it decides the final error).

Run: python benchmarks/bench_feedback.py

Every run starts with a 0.05 rad passive error; 1 kHz control, zero-order hold. Prints the
final error (rad, max over joints, passive modulo 2π) and the final speed (rad/s).
"""

from __future__ import annotations

import time

import nonholo
from nonholo.constants import PAPER_GOAL, PAPER_START
from nonholo.feedback import Gains
from nonholo.simulate import simulate


def main() -> None:
    arm = nonholo.load("planar_2r", passive="joint2")
    plan = nonholo.plan(arm, PAPER_START, PAPER_GOAL, verify=False)
    print("final error (rad) / final speed (rad/s), 0.05 rad passive start error:")
    print(f"  {'mass error':>10}{'feedforward':>22}{'feedback':>22}")
    t0 = time.perf_counter()
    runs = 0
    for pct in (0, 2, 4, 5, 6, 8, 10):
        row = []
        for law in ("feedforward", "feedback"):
            s = simulate(plan, law, mass_error=pct / 100, passive_error=0.05)
            runs += 1
            row.append(f"{s.final_error:.4f} / {s.final_rate:.4f}")
        print(f"  {pct:>9}%{row[0]:>22}{row[1]:>22}")
    print("\nfeedback, 5 % mass error and 0.05 rad start error, against the hand-over s_off:")
    for s_off in (0.4, 0.5, 0.6, 0.7, 0.8, 0.9):
        s = simulate(plan, "feedback", gains=Gains(s_off=s_off), mass_error=0.05,
                     passive_error=0.05)
        runs += 1
        print(f"  s_off {s_off:.1f}: final error {s.final_error:.4f} rad, "
              f"speed {s.final_rate:.4f} rad/s")
    arm3 = nonholo.load("planar_3r")
    plan3 = nonholo.plan(arm3, [0, 0, 0], [0.6, -0.4, 1.2], verify=False)
    print("\nplanar_3r to (0.6, -0.4, 1.2), 5 % mass error and 0.05 rad start error:")
    s = simulate(plan3, "feedforward", mass_error=0.05, passive_error=0.05)
    runs += 1
    print(f"  feedforward: final error {s.final_error:.4f} rad, speed {s.final_rate:.4f} rad/s")
    for s_off in (0.5, 0.6, 0.7, 0.8):
        s = simulate(plan3, "feedback", gains=Gains(s_off=s_off), mass_error=0.05,
                     passive_error=0.05)
        runs += 1
        print(f"  feedback, s_off {s_off:.1f}: final error {s.final_error:.4f} rad, "
              f"speed {s.final_rate:.4f} rad/s")
    print(f"\n{runs} simulations, {(time.perf_counter() - t0) / runs:.2f} s each on average")


if __name__ == "__main__":
    main()
