import numpy as np, nonholo
from sim import run
from land import LandController
from ident import params_of
arm = nonholo.load("planar_2r", passive="joint2")
plan = nonholo.plan(arm, [0, 0], [1.2, -0.1])
ctrl = LandController(plan, margin=1e9)  # never Swing C
sim = run(plan, ctrl)
rob = ctrl.robot
print("pi id ", np.round(params_of(rob), 6)); print("pi nom", np.round(params_of(arm), 6))
rng = np.random.default_rng(0)
for _ in range(3):
    q, v, a = rng.normal(size=(3, 2))
    print(rob.rnea(q, v, a), arm.rnea(q, v, a))
print("M id", rob.mass_matrix(np.array([0.3, 0.7])), "\nM nom", arm.mass_matrix(np.array([0.3, 0.7])))
