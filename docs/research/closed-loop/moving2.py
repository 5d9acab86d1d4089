"""Edge-seeking search for Swing C from a rotating state (see moving.py)."""
import time, numpy as np
import nonholo.integrate as I
from nonholo.swing import Swing
from nonholo.constants import TWO_PI
from moving import MovingJob, integrate_jobs, kappa_max, MovingPlan


def _connect(th1, r1, kc, thB, rB, kbm, min_free):
    with np.errstate(divide="ignore", invalid="ignore"):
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


def plan_moving(robot, theta_a0, theta_p0, omega, goal, *, max_acc=4 * np.pi, span=np.pi,
                step=np.pi / 90, F=16, kmin=0.15, min_free=0.1, coarse=32, fine=256,
                finalists=12, delay=0.0, robust=(0.01, 0.03), robust_top=8):
    """Best Swing C (θ_a0 -> θ_m, κ_C) from the passive joint at θ_p0 turning at ω (active at
    rest), then free rotation and Swing B (θ_m -> goal). ``delay`` (s): Swing C starts that
    much later (the passive joint moves ω·delay meanwhile: the re-plan's own time)."""
    w0 = time.perf_counter()
    theta_a0 = np.atleast_1d(np.asarray(theta_a0, float))
    theta_p0 = float(theta_p0) + omega * delay
    goal = np.asarray(goal, float)
    goal_a, goal_p = goal[robot.a], goal[robot.p]
    fr = np.geomspace(kmin, 1.0, F)
    k = np.arange(-int(round(span / step)), int(round(span / step)) + 1)
    k = k[k != 0]
    mids = theta_a0[None] + (k * step)[:, None]
    mids = mids[np.all(np.abs(mids - goal_a[None]) > 1e-9, axis=1)]
    M = mids.shape[0]
    kc_max = kappa_max(mids - theta_a0[None], max_acc).min(axis=1)
    kb_max = kappa_max(goal_a[None] - mids, max_acc).min(axis=1)
    KC = kc_max[:, None] * fr[None]
    sw_c = Swing(np.repeat(np.broadcast_to(theta_a0, mids.shape), F, 0), np.repeat(mids, F, 0))
    sw_b = Swing(mids, np.broadcast_to(goal_a, mids.shape))
    pc, pb = integrate_jobs(robot, [MovingJob(sw_c, np.full(M * F, theta_p0), False,
                                              (omega / KC).ravel()),
                                    I.SwingJob(sw_b, np.full(M, goal_p), True)], coarse)
    th1 = pc.theta[:, -1].reshape(M, F); r1 = pc.dtheta[:, -1].reshape(M, F)
    thB = pb.theta[:, 0][:, None]; rB = pb.dtheta[:, 0][:, None]
    tot, free, kb, w1 = _connect(th1, r1, KC, thB, rB, kb_max[:, None], min_free)
    t_coarse = time.perf_counter() - w0
    # candidates: grid minima and the edges along κ where the free rotation shrinks to min_free
    cands = []  # (predicted total, row, kappa)
    for idx in np.argsort(tot, axis=None)[:finalists]:
        i, j = np.unravel_index(idx, tot.shape)
        if np.isfinite(tot[i, j]):
            cands.append((tot[i, j], i, KC[i, j]))
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.sign(w1) * (thB - th1) - min_free * np.abs(w1)
        n = np.floor(h / TWO_PI)
    okg = np.isfinite(tot)
    ii, jj = np.nonzero(okg[:, :-1] & okg[:, 1:] & (n[:, :-1] != n[:, 1:])
                        & (np.sign(w1[:, :-1]) == np.sign(w1[:, 1:])))
    for i, j in zip(ii, jj):
        c = TWO_PI * max(n[i, j], n[i, j + 1])
        e0, e1 = h[i, j] - c, h[i, j + 1] - c
        if e0 == e1:
            continue
        u = e0 / (e0 - e1)
        kap = KC[i, j] + u * (KC[i, j + 1] - KC[i, j])
        # predicted total at the edge (free = min_free)
        t_pred = 1 / kap + min_free + rB[i, 0] / (kap * (r1[i, j] + u * (r1[i, j + 1] - r1[i, j])))
        kbp = kap * (r1[i, j] + u * (r1[i, j + 1] - r1[i, j])) / rB[i, 0]
        if kbp <= kb_max[i] and kbp > 0:
            cands.append((t_pred, i, kap))
    cands.sort(key=lambda c: c[0])
    cands = cands[:finalists]
    if not cands:
        return None
    cm, ck = [], []
    for _, i, kap in cands:
        for f in (1.0, 0.998, 1.002, 0.99, 1.01, 0.97, 1.03):
            for dm in (0.0,):
                cm.append(mids[i] + dm); ck.append(min(kap * f, kc_max[i]))
    cm = np.array(cm); ck = np.array(ck)
    kbm = kappa_max(goal_a[None] - cm, max_acc).min(axis=1)
    sc = Swing(np.broadcast_to(theta_a0, cm.shape), cm)
    sb = Swing(cm, np.broadcast_to(goal_a, cm.shape))
    pc2, pb2 = integrate_jobs(robot, [MovingJob(sc, np.full(len(cm), theta_p0), False, omega / ck),
                                      I.SwingJob(sb, np.full(len(cm), goal_p), True)], fine)
    t2, f2, kb2, w12 = _connect(pc2.theta[:, -1], pc2.dtheta[:, -1], ck, pb2.theta[:, 0],
                                pb2.dtheta[:, 0], kbm, min_free)
    if robust is not None and np.isfinite(t2).any():
        # robustness: the best few again with the start state perturbed; score = worst total
        dth, dw = robust
        top = np.argsort(t2)[:robust_top]
        top = top[np.isfinite(t2[top])]
        pert = [(dth, 1.0), (-dth, 1.0), (0.0, 1.0 + dw), (0.0, 1.0 - dw)]
        cmr = np.repeat(cm[top], len(pert), 0); ckr = np.repeat(ck[top], len(pert))
        th0 = np.tile([theta_p0 + a for a, _ in pert], len(top))
        om0 = np.tile([omega * f for _, f in pert], len(top))
        scr = Swing(np.broadcast_to(theta_a0, cmr.shape), cmr)
        pcr = integrate_jobs(robot, [MovingJob(scr, th0, False, om0 / ckr)], fine)[0]
        tr, *_ = _connect(pcr.theta[:, -1], pcr.dtheta[:, -1], ckr,
                          np.repeat(pb2.theta[top, 0], len(pert)),
                          np.repeat(pb2.dtheta[top, 0], len(pert)),
                          np.repeat(kbm[top], len(pert)), 0.5 * min_free)
        worst = np.maximum(t2[top], tr.reshape(len(top), len(pert)).max(axis=1))
        score = np.full_like(t2, np.inf); score[top] = worst
    else:
        score = t2
    b = int(np.argmin(score))
    if not np.isfinite(t2[b]):
        return None
    return MovingPlan(mid=cm[b], kappa_c=float(ck[b]), kappa_b=float(kb2[b]), free=float(f2[b]),
                      total=float(t2[b]) + delay, theta_p1=float(pc2.theta[b, -1]),
                      omega1=float(w12[b]), theta_pB=float(pb2.theta[b, 0]),
                      swing_c=Swing(theta_a0.copy(), cm[b]), swing_b=Swing(cm[b], goal_a.copy()),
                      path_c=pc2.rows(slice(b, b + 1)), path_b=pb2.rows(slice(b, b + 1)),
                      t_search=time.perf_counter() - w0, candidates=M * F + len(cm),
                      robust_total=float(score[b]) if robust is not None else float(t2[b]))
