import numpy as np, casadi as ca, nonholo, time
from polish import *
arm = nonholo.load("planar_2r")
dyn = PassiveDyn(arm)
for free in (False, True):
    N=5; sh = Shooting(dyn, N, 2, [1,1,10,10], [4*np.pi], free, 0.3)
    rng=np.random.default_rng(0); w=rng.standard_normal(sh.nw)*0.5; w[sh.it:]=1.0+0.1*rng.random(sh.nt)
    g,J = sh.evaluate(w)
    Jd = np.array(ca.DM(sh.sp, J).full())
    Jfd=np.zeros_like(Jd); eps=1e-6
    for j in range(sh.nw):
        wp=w.copy(); wp[j]+=eps; wm=w.copy(); wm[j]-=eps
        Jfd[:,j]=(sh.evaluate(wp)[0]-sh.evaluate(wm)[0])/(2*eps)
    print(free, "max |J-Jfd|", np.abs(Jd-Jfd).max(), "max|J|", np.abs(Jd).max())
