"""A swing of the active joints (Sec. 3.1, Eq. 6) and its single path coordinate x_a (Eq. 12–15).

A swing is a path θ_a = g(x_a) through the active joints' space (Eq. 12) and a timing
x_a = x(s), s ∈ [0, 1], s = κ t, with x'(0) = x'(1) = 0. The default path is the straight line
from ``start`` to ``end`` with x_a its arc length (rad, or a mix of rad and m), so dg/dx_a is the
unit direction and d²g/dx_a² = 0; the default timing is the paper's cycloid, x(s) = L f(s).

Swings may be batched: ``start`` and ``end`` of shape (B, n-1) describe B swings at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .model import UnderactuatedRobot
from .profiles import CYCLOID, Profile


@dataclass(frozen=True)
class Swing:
    """Straight-line rest-to-rest swing from ``start`` to ``end`` (active joints only).

    Attributes:
        start: (n-1,) or (B, n-1) active angles at s = 0.
        end: Same shape, active angles at s = 1.
        profile: The timing f(s) (Eq. 6), the cycloid by default.
    """

    start: np.ndarray
    end: np.ndarray
    profile: Profile = field(default=CYCLOID)

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", np.asarray(self.start, dtype=float))
        object.__setattr__(self, "end", np.asarray(self.end, dtype=float))

    # --- path g(x_a), Eq. 12
    @property
    def delta(self) -> np.ndarray:
        """end − start."""
        return self.end - self.start

    @property
    def length(self) -> np.ndarray:
        """Path length L: the range of x_a (Eq. 12)."""
        return np.linalg.norm(self.delta, axis=-1)

    @property
    def direction(self) -> np.ndarray:
        """dg/dx_a: the unit direction of the line (zero for a swing of zero length)."""
        L = self.length
        safe = np.where(L > 0, L, 1.0)
        return self.delta / np.asarray(safe)[..., None]

    def g(self, x_a: np.ndarray | float) -> np.ndarray:
        """θ_a = g(x_a) (Eq. 12)."""
        return self.start + self.direction * np.asarray(x_a, dtype=float)[..., None]

    def dg(self, x_a: np.ndarray | float) -> np.ndarray:
        """dg/dx_a (Eq. 13): constant along a straight line."""
        return np.broadcast_to(self.direction, np.shape(self.g(x_a)))

    def ddg(self, x_a: np.ndarray | float) -> np.ndarray:
        """d²g/dx_a² (Eq. 13): zero along a straight line."""
        return np.zeros(np.shape(self.g(x_a)))

    # --- timing x(s)
    def x(self, s: np.ndarray | float) -> np.ndarray:
        """x_a(s) = L f(s)."""
        return self.length * self.profile.f(s)

    def dx(self, s: np.ndarray | float) -> np.ndarray:
        """dx_a/ds = L f'(s)."""
        return self.length * self.profile.df(s)

    def ddx(self, s: np.ndarray | float) -> np.ndarray:
        """d²x_a/ds² = L f''(s)."""
        return self.length * self.profile.ddf(s)

    def active(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """θ_a(s), dθ_a/ds and d²θ_a/ds² (Eq. 13 in s) at one s, for every swing of a batch."""
        f, df, ddf = self.profile.f(s), self.profile.df(s), self.profile.ddf(s)
        d = self.delta
        return self.start + d * f, d * df, d * ddf

    # --- time-scaling bounds (Sec. 5)
    def peak_acceleration(self, kappa: np.ndarray | float) -> np.ndarray:
        """Peak |θ̈_a| per joint when scaled by κ: κ² |Δθ_a| max|f''| (rad/s²)."""
        k = np.asarray(kappa, dtype=float)[..., None]
        return k**2 * np.abs(self.delta) * self.profile.peak_ddf

    def kappa_max(self, max_acc: np.ndarray) -> np.ndarray:
        """Largest κ whose peak active acceleration is within ``max_acc`` (per joint, rad/s²).

        Infinite for a swing of zero length.
        """
        need = np.abs(self.delta) * self.profile.peak_ddf
        with np.errstate(divide="ignore"):
            k = np.sqrt(np.asarray(max_acc, dtype=float) / need)
        return np.min(k, axis=-1)


@dataclass(frozen=True)
class ReducedConstraint:
    """The coefficients of Eq. 14: m_a ẍ_a + m_p θ̈_p + b = 0 (kg m², N m)."""

    m_a: float
    m_p: float
    b: float


def reduced_constraint(
    robot: UnderactuatedRobot,
    swing: Swing,
    x_a: float,
    theta_p: float,
    dx_a: float,
    dtheta_p: float,
) -> ReducedConstraint:
    """m_a, m_p and b of Eq. 15 at a state on a single (unbatched) swing, from Pinocchio.

    m_a = m_pa dg/dx_a, m_p = m_pp, b = b_p(θ, θ̇) + m_pa d²g/dx_a² ẋ_a².
    """
    dg = swing.dg(x_a)
    theta = robot.join(swing.g(x_a), theta_p)
    dtheta = robot.join(dg * dx_a, dtheta_p)
    blk = robot.partition(theta, dtheta)
    return ReducedConstraint(
        m_a=float(blk.m_pa @ dg),
        m_p=blk.m_pp,
        b=blk.b_p + float(blk.m_pa @ swing.ddg(x_a)) * dx_a**2,
    )
