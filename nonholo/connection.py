"""Joining Swing A and Swing B by time-scaling (Sec. 3.2, Eq. 9–11).

Swing A ends with the passive joint at θ_pA turning at dθ_pA/ds (κ_A = 1); Swing B starts at
θ_pB turning at dθ_pB/ds (κ_B = 1). Where the two rates have the same sign (the sign
condition), time-scaling joins them:

    κ_A / κ_B = (dθ_pB/ds) / (dθ_pA/ds)                                         (Eq. 11)

and the passive joint rotates freely at ω = κ_A dθ_pA/ds for the smallest non-negative pause
(θ_pB − θ_pA + 2nπ)/ω. The factors are as large as the limits allow: one swing's bound is
reached, the other's is within it (Sec. 5).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .constants import MAX_TOTAL, TWO_PI


@dataclass(frozen=True)
class Connection:
    """The joining of Swing A and Swing B for a batch of intermediate postures (Eq. 9–11).

    All arrays have shape (B,); ``ok`` marks the candidates meeting the sign condition.
    Times in s, rates in rad/s, angles in rad.
    """

    theta_pA: np.ndarray
    rate_pA: np.ndarray  # dθ_pA/ds, i.e. θ̇_pA for κ_A = 1
    theta_pB: np.ndarray
    rate_pB: np.ndarray  # dθ_pB/ds, i.e. θ̇_pB for κ_B = 1
    ok: np.ndarray
    kappa_a: np.ndarray
    kappa_b: np.ndarray
    swing_a: np.ndarray
    free: np.ndarray
    swing_b: np.ndarray
    total: np.ndarray
    turns: np.ndarray  # n with θ_pA + ω·pause = θ_pB + 2πn


def connect(
    theta_pA: np.ndarray,
    rate_pA: np.ndarray,
    theta_pB: np.ndarray,
    rate_pB: np.ndarray,
    kappa_a_max: np.ndarray,
    kappa_b_max: np.ndarray,
    wrap: bool = True,
    min_free: float = 0.0,
) -> Connection:
    """Eq. 9–11 and the free-rotation pause, vectorised over candidates.

    ``kappa_*_max`` are the largest factors each swing's limits allow (inf for no motion).
    A candidate is ``ok`` when the rates have the same (non-zero) sign and both factors are
    finite and positive; otherwise its times are inf. With ``wrap=False`` (a passive joint
    with position limits) the free rotation may not pass through 2π: the passive joint must
    already be heading from θ_pA towards θ_pB. ``min_free`` (s) is the shortest free
    rotation allowed: a shorter one waits for a later passage through θ_pB (more turns),
    or, for a passive joint with limits, rules the candidate out. A margin there keeps a
    feedback controller from missing the passage when the arm arrives early (Sec. 4).
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = rate_pB / rate_pA  # κ_A / κ_B, Eq. 11
        kappa_b = np.minimum(kappa_b_max, kappa_a_max / ratio)
        kappa_a = ratio * kappa_b
        ok = (
            (rate_pA * rate_pB > 0)
            & np.isfinite(ratio)
            & np.isfinite(kappa_a) & np.isfinite(kappa_b)
            & (kappa_a > 0) & (kappa_b > 0)
        )
        omega = kappa_a * rate_pA
        ahead = np.sign(omega) * (theta_pB - theta_pA)
        if wrap:
            gap = np.mod(ahead, TWO_PI)
            gap = np.where(TWO_PI - gap < 1e-12, 0.0, gap)
        else:
            ok &= ahead >= -1e-12
            gap = np.maximum(ahead, 0.0)
        free = gap / np.abs(omega)
        if min_free > 0:
            short = free < min_free
            if wrap:
                turn = TWO_PI / np.abs(omega)  # wait as many passages as it takes
                free = np.where(short, free + np.ceil((min_free - free) / turn) * turn, free)
            else:
                ok &= ~short
        turns = np.round((theta_pA + omega * free - theta_pB) / TWO_PI)
        t_a, t_b = 1.0 / kappa_a, 1.0 / kappa_b
        # A factor may underflow, or a rate be so small that the motion would outlast any
        # use (MAX_TOTAL): then there is no plan.
        ok &= np.isfinite(t_a + free + t_b) & (t_a + free + t_b < MAX_TOTAL)
        inf = np.full_like(free, np.inf)
        return Connection(
            theta_pA=theta_pA, rate_pA=rate_pA, theta_pB=theta_pB, rate_pB=rate_pB, ok=ok,
            kappa_a=np.where(ok, kappa_a, np.nan), kappa_b=np.where(ok, kappa_b, np.nan),
            swing_a=np.where(ok, t_a, inf), free=np.where(ok, free, inf),
            swing_b=np.where(ok, t_b, inf), total=np.where(ok, t_a + free + t_b, inf),
            turns=np.where(ok, turns, 0).astype(int),
        )


def mask(conn: Connection, keep: np.ndarray) -> Connection:
    """The connection with the candidates outside ``keep`` marked infeasible."""
    inf = np.where(keep, 0.0, np.inf)
    return Connection(
        theta_pA=conn.theta_pA, rate_pA=conn.rate_pA, theta_pB=conn.theta_pB,
        rate_pB=conn.rate_pB, ok=conn.ok & keep, kappa_a=np.where(keep, conn.kappa_a, np.nan),
        kappa_b=np.where(keep, conn.kappa_b, np.nan), swing_a=conn.swing_a + inf,
        free=conn.free + inf, swing_b=conn.swing_b + inf, total=conn.total + inf,
        turns=np.where(keep, conn.turns, 0),
    )


def take(conn: Connection, i: int) -> Connection:
    """Candidate ``i`` of a connection, as a batch of one."""
    return take_rows(conn, slice(i, i + 1))


def take_rows(conn: Connection, rows: slice | np.ndarray) -> Connection:
    """The candidates ``rows`` of a connection (a slice or an index array)."""
    return Connection(**{f.name: getattr(conn, f.name)[rows] for f in fields(conn)})
