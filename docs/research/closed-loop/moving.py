"""Planning from a state that is not at rest: the passive joint turning at a measured rate
while the active joints rest (the free rotation's own state). Prototype for issue 13.

Swing C (θ_a0 -> θ_m) starts with the passive joint at θ_p0 turning at ω; in s = κ t its
Eq. 8 starts from dθ_p/ds = ω/κ, so the swing's end depends on κ: a search over (θ_m, κ).
Then the free rotation to θ_pB(θ_m) and Swing B (θ_m -> goal) as usual.
"""
import dataclasses, inspect, textwrap, time
import numpy as np
import nonholo.integrate as I
from nonholo.integrate import RK4, PassivePath
from nonholo.swing import Swing
from nonholo.profiles import CYCLOID
from nonholo.constants import TWO_PI


@dataclasses.dataclass(frozen=True)
class MovingJob(I.SwingJob):
    """A SwingJob whose passive joint starts with dθ_p/ds = ``rate0`` (B,) (forward only)."""
    rate0: np.ndarray | None = None


# The package's RK4 kernel with one change: the initial dθ_p/ds of each job.
_src = textwrap.dedent(inspect.getsource(I._rk4))
_old = "    YT[0] = Y\n"
assert _old in _src
_src = _src.replace(_old, "    Y[1] = np.concatenate([np.broadcast_to(np.asarray(getattr(j, 'rate0', None) if getattr(j, 'rate0', None) is not None else 0.0, float), (b,)) for j, b in zip(jobs, sizes)])\n" + _old, 1)
_src = _src.replace("def _rk4(", "def _rk4_moving(", 1)
_ns = dict(vars(I))
exec(compile(_src, "<rk4_moving>", "exec"), _ns)
_rk4_moving = _ns["_rk4_moving"]


def integrate_jobs(robot, jobs, steps):
    swings = [I._as_batch(j.swing) for j in jobs]
    jj = []
    for sw, j in zip(swings, jobs):
        B = sw.start.shape[0]
        th = np.broadcast_to(np.asarray(j.theta_rest, float), (B,)).copy()
        r0 = getattr(j, "rate0", None)
        r0 = None if r0 is None else np.broadcast_to(np.asarray(r0, float), (B,)).copy()
        jj.append(MovingJob(sw, th, j.backward, r0))
    return _rk4_moving(robot, jj, RK4(steps))[0]


def kappa_max(delta, max_acc, profile=CYCLOID):
    d = np.abs(np.asarray(delta, float))
    with np.errstate(divide="ignore"):
        return np.sqrt(max_acc / (d * profile.peak_ddf))


@dataclasses.dataclass
class MovingPlan:
    mid: np.ndarray          # θ_m (n-1,)
    kappa_c: float
    kappa_b: float
    free: float
    total: float             # remaining time: Swing C + free + Swing B
    theta_p1: float          # passive angle at the end of Swing C
    omega1: float            # passive rate during the free rotation
    theta_pB: float
    swing_c: Swing
    swing_b: Swing
    path_c: PassivePath      # table of Swing C at kappa_c (its s-rates)
    path_b: PassivePath
    t_search: float
    candidates: int
    robust_total: float = float('nan')


def plan_moving(robot, theta_a0, theta_p0, omega, goal, *, max_acc=4 * np.pi, span=np.pi,
                step=np.pi / 90, kappa_fracs=None, min_free=0.1, coarse=32, fine=256,
                refine=True, wait_option=True):
    """Best (θ_m, κ_C) for a Swing C from the rotating state, then free rotation and Swing B.

    Returns a MovingPlan or None. A 'mid' equal to theta_a0 means: no Swing C (wait)."""
    w0 = time.perf_counter()
    theta_a0 = np.atleast_1d(np.asarray(theta_a0, float))
    p = robot.p
    goal = np.asarray(goal, float)
    goal_a, goal_p = goal[robot.a], goal[p]
    if kappa_fracs is None:
        kappa_fracs = np.geomspace(0.15, 1.0, 12)
    k = np.arange(-int(round(span / step)), int(round(span / step)) + 1)
    k = k[k != 0]
    mids = theta_a0[None] + (k * step)[:, None]          # (M, n-1)
    mids = mids[np.all(np.abs(mids - goal_a[None]) > 1e-9, axis=1)]
    M, F = mids.shape[0], len(kappa_fracs)
    kc_max = kappa_max(mids - theta_a0[None], max_acc).min(axis=1)   # (M,)
    kb_max = kappa_max(goal_a[None] - mids, max_acc).min(axis=1)
    KC = kc_max[:, None] * np.asarray(kappa_fracs)[None]               # (M, F)
    sw_c = Swing(np.repeat(np.broadcast_to(theta_a0, mids.shape), F, 0), np.repeat(mids, F, 0))
    sw_b = Swing(mids, np.broadcast_to(goal_a, mids.shape))
    jc = MovingJob(sw_c, np.full(M * F, theta_p0), False, (omega / KC).ravel())
    jb = I.SwingJob(sw_b, np.full(M, goal_p), True)
    pc, pb = integrate_jobs(robot, [jc, jb], coarse)

    def connect(th1, r1, kc, thB, rB, kbm):
        w1 = kc * r1
        kb = w1 / rB
        ok = (r1 * rB > 0) & (kb > 0) & (kb <= kbm * (1 + 1e-9))
        gap = np.mod(np.sign(w1) * (thB - th1), TWO_PI)
        free = gap / np.abs(w1)
        turn = TWO_PI / np.abs(w1)
        short = free < min_free
        free = np.where(short, free + np.ceil((min_free - free) / turn) * turn, free)
        tot = 1 / kc + free + 1 / kb
        return np.where(ok, tot, np.inf), free, kb, w1

    th1 = pc.theta[:, -1].reshape(M, F); r1 = pc.dtheta[:, -1].reshape(M, F)
    thB = pb.theta[:, 0][:, None]; rB = pb.dtheta[:, 0][:, None]
    tot, free, kb, w1 = connect(th1, r1, KC, thB, rB, kb_max[:, None])
    n_cand = M * F
    order = np.argsort(tot, axis=None)[:6]
    best = None
    # refine: each of the best coarse candidates on a local (θ_m, κ) grid at full accuracy
    if refine:
        cand_m, cand_k = [], []
        for idx in order:
            i, j = np.unravel_index(idx, tot.shape)
            if not np.isfinite(tot[i, j]):
                continue
            for dm in np.linspace(-step, step, 5):
                for fk in np.linspace(0.9, 1.1, 5) if kappa_fracs[j] < 1 else np.linspace(0.85, 1.0, 5):
                    cand_m.append(mids[i] + dm); cand_k.append(KC[i, j] * fk)
        if not cand_m:
            return None
        cm = np.array(cand_m); ck = np.array(cand_k)
        kcm = kappa_max(cm - theta_a0[None], max_acc).min(axis=1)
        ck = np.minimum(ck, kcm)
        kbm = kappa_max(goal_a[None] - cm, max_acc).min(axis=1)
        sc = Swing(np.broadcast_to(theta_a0, cm.shape), cm)
        sb = Swing(cm, np.broadcast_to(goal_a, cm.shape))
        pc2, pb2 = integrate_jobs(robot, [MovingJob(sc, np.full(len(cm), theta_p0), False, omega / ck),
                                          I.SwingJob(sb, np.full(len(cm), goal_p), True)], fine)
        t2, f2, kb2, w12 = connect(pc2.theta[:, -1], pc2.dtheta[:, -1], ck, pb2.theta[:, 0],
                                   pb2.dtheta[:, 0], kbm)
        b = int(np.argmin(t2))
        if not np.isfinite(t2[b]):
            return None
        best = MovingPlan(mid=cm[b], kappa_c=float(ck[b]), kappa_b=float(kb2[b]), free=float(f2[b]),
                          total=float(t2[b]), theta_p1=float(pc2.theta[b, -1]), omega1=float(w12[b]),
                          theta_pB=float(pb2.theta[b, 0]), swing_c=Swing(theta_a0.copy(), cm[b]),
                          swing_b=Swing(cm[b], goal_a.copy()), path_c=pc2.rows(slice(b, b + 1)),
                          path_b=pb2.rows(slice(b, b + 1)), t_search=time.perf_counter() - w0,
                          candidates=n_cand + len(cm))
    return best
