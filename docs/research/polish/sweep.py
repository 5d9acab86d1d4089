"""Grid sensitivity of the polished time on the paper's example (planar_2r, (0,0)->(0.524,1.571))."""
import numpy as np, nonholo
import polish as P
arm = nonholo.load("planar_2r")
pl = nonholo.plan(arm, [0, 0], [0.524, 1.571], optimize_profiles=True)
print(f"exact plan {pl.durations.total:.4f} s")
for N, M, free in [(30, 4, False), (40, 3, False), (50, 2, False), (60, 2, False), (80, 1, False),
                   (30, 4, True), (40, 3, True)]:
    r = P.polish(arm, pl, N=N, M=M, free_steps=free)
    v = P.verify(arm, r)
    print(f"N={N:3d} RK4x{M} {'free steps' if free else 'uniform   '}: T={r['T']:.4f} s  "
          f"{r['iters']:3d} it  {r['wall']:.2f} s  {r['status']:<27s} replay err {v['err_replay_pos']:.1e} rad", flush=True)
