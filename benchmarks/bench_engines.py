"""Plans in a second engine: MuJoCo's replay of plan files beside Pinocchio's, side by side.

Run: python benchmarks/bench_engines.py

For the paper's example, planar_3r, the UR5 (elbow passive) and the Panda (joint 4 passive,
fingers locked), all gravity off but the planar arms' (horizontal): the plan's file at 1 kHz and
10 kHz replayed open loop in MuJoCo (the URDF read by MuJoCo, RK4 at 0.1 ms, torques linear
between samples) and in Pinocchio (the same stepping on ABA), where each ends, what the plan's
own check predicted for a replay at that rate, the exported MJCF's own simulation, and the
damping the URDF puts on the passive joint.
"""

from __future__ import annotations

# Plans here use scene=None (no collision checking), as these figures were measured; the
# UR5 zero posture lies on the table. bench_collision.py measures collision-aware planning.
import tempfile
import time
from pathlib import Path

from common import ARMS

import nonholo
from nonholo.mjcf import export_mjcf, replay, simulate_mjcf
from nonholo.planfile import PlanFile

def main() -> None:
    print(f"  {'arm':<24}{'file':>8}{'MuJoCo':>11}{'Pinocchio':>11}{'predicted':>11}"
          f"{'MJCF':>11}{'MuJoCo s':>10}  passive damping")
    for name, kw, start, goal in ARMS:
        arm = nonholo.load(**kw)
        for rate in (1000.0, 10000.0):
            p = nonholo.plan(arm, start, goal, replay_rate=rate, scene=None)
            file = PlanFile.from_plan(p, rate)
            t0 = time.perf_counter()
            mj = replay(arm, file, engine="mujoco")
            t_mj = time.perf_counter() - t0
            pn = replay(arm, file, engine="pinocchio")
            with tempfile.TemporaryDirectory() as tmp:
                path, _ = export_mjcf(arm, Path(tmp) / "arm.xml", file)
                smp = file.samples
                end = simulate_mjcf(path, smp.tau[:, arm.a], smp.t, arm.joint_names, smp.q[0],
                                    smp.dq[0])
            mjcf = float(abs(end - smp.q[-1]).max())
            print(f"  {name:<24}{rate:>7.0f}Hz{mj.final_error:>11.2e}{pn.final_error:>11.2e}"
                  f"{p.check.replay_error:>11.2e}{mjcf:>11.2e}{t_mj:>10.2f}  "
                  f"{mj.passive_damping:g} N m s/rad")


if __name__ == "__main__":
    main()
