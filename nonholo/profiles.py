"""Swing timing profiles f(s) (Eq. 6 and Sec. 5): s in [0, 1] -> [0, 1], f(0) = 0, f(1) = 1,
f'(0) = f'(1) = 0, so a swing starts and ends at rest for any time-scaling factor κ (Sec. 3.1).

A swing moves the path coordinate as x_a(s) = L f(s) (L the path length), with s = κ t, so
ẋ_a = κ L f'(s) and ẍ_a = κ² L f''(s). ``peak_ddf`` (max |f''|) turns an acceleration limit into
a bound on κ; ``peak_df`` (max |f'|) does the same for a velocity limit, and ``peak_dddf``
(the peak of the third derivative) for a jerk limit (the jerk of x_a is κ³ L times it).

The paper fixes the cycloid and leaves f_A, f_B free for optimisation (end of Sec. 3.2). Three
families, each usable per swing:

- :class:`Cycloid`: the paper's, smooth;
- :class:`BangBang`: f'' = 2/σ then −2/(1−σ), a switch at σ: the least peak |f''| (4, at
  σ = ½) of any profile, hence the shortest swing under an acceleration limit;
- :class:`Trapezoid`: the same with each acceleration phase a trapezoid whose ramps take the
  fraction ρ of it, so that f'' is continuous and its derivative bounded (a jerk limit).

``kinks`` are the interior s where f'' or its derivative jumps; the integrators put a node on
each (:func:`profile_grid`) and evaluate the profile on the correct side of it, so Eq. 8 is
integrated to the integrator's order across them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .constants import TWO_PI


class Profile(Protocol):
    """A normalised rest-to-rest timing law (dimensionless)."""

    name: str
    peak_df: float
    peak_ddf: float
    peak_dddf: float
    kinks: tuple[float, ...]

    @property
    def params(self) -> dict[str, float]:
        """The family's parameters (for reports)."""
        ...

    def f(self, s: np.ndarray | float) -> np.ndarray: ...

    def df(self, s: np.ndarray | float) -> np.ndarray: ...

    def ddf(self, s: np.ndarray | float) -> np.ndarray: ...

    def at(self, s: float) -> tuple[float, float, float]:
        """f, f', f'' at one s (floats): the integrators' hot path."""
        ...


@dataclass(frozen=True)
class Cycloid:
    """The paper's cycloidal swing (Sec. 5, errata): f = s − sin(2πs)/(2π).

    f' = 1 − cos 2πs (peak 2 at s = ½), f'' = 2π sin 2πs (peak 2π at s = ¼ and ¾).
    """

    name: str = "cycloid"
    peak_df: float = 2.0
    peak_ddf: float = TWO_PI
    peak_dddf: float = TWO_PI**2
    kinks: tuple[float, ...] = ()

    @property
    def params(self) -> dict[str, float]:
        return {}

    def f(self, s: np.ndarray | float) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return s - np.sin(TWO_PI * s) / TWO_PI

    def df(self, s: np.ndarray | float) -> np.ndarray:
        return 1.0 - np.cos(TWO_PI * np.asarray(s, dtype=float))

    def ddf(self, s: np.ndarray | float) -> np.ndarray:
        return TWO_PI * np.sin(TWO_PI * np.asarray(s, dtype=float))

    def at(self, s: float) -> tuple[float, float, float]:
        w = TWO_PI * s
        sw = math.sin(w)
        return s - sw / TWO_PI, 1.0 - math.cos(w), TWO_PI * sw


CYCLOID = Cycloid()


def family_of(profiles: Iterable[Profile]) -> type | None:
    """The profile family (its class) of a plan's swings: the first that is not the
    cycloid (the other swing may be), None where every one is the cycloid."""
    return next((type(f) for f in profiles if not isinstance(f, Cycloid)), None)


def _check_fraction(name: str, value: float, lo: float, hi: float, closed_hi: bool) -> float:
    from .errors import InputError

    v = float(value)
    if not (math.isfinite(v) and (lo < v < hi or (closed_hi and v == hi))):
        end = "]" if closed_hi else ")"
        raise InputError(f"{name} must be in ({lo:g}, {hi:g}{end}, got {value!r}")
    return v


@dataclass(frozen=True)
class BangBang:
    """Bang-bang acceleration with the switch at σ ∈ (0, 1): f'' = 2/σ on [0, σ), −2/(1−σ) on
    (σ, 1]. f = s²/σ, then 1 − (1−s)²/(1−σ); f' peaks at 2 at s = σ. Peak |f''| is
    max(2/σ, 2/(1−σ)), at least 4 (σ = ½). Its jerk is unbounded."""

    sigma: float = 0.5
    name: str = "bangbang"
    peak_df: float = 2.0
    peak_dddf: float = math.inf

    def __post_init__(self) -> None:
        _check_fraction("the bang-bang switch sigma", self.sigma, 0.0, 1.0, False)

    @property
    def peak_ddf(self) -> float:
        return max(2.0 / self.sigma, 2.0 / (1.0 - self.sigma))

    @property
    def kinks(self) -> tuple[float, ...]:
        return (self.sigma,)

    @property
    def params(self) -> dict[str, float]:
        return {"sigma": self.sigma}

    def f(self, s: np.ndarray | float) -> np.ndarray:
        s, g = np.asarray(s, dtype=float), self.sigma
        return np.where(s < g, s * s / g, 1.0 - (1.0 - s) ** 2 / (1.0 - g))

    def df(self, s: np.ndarray | float) -> np.ndarray:
        s, g = np.asarray(s, dtype=float), self.sigma
        return np.where(s < g, 2.0 * s / g, 2.0 * (1.0 - s) / (1.0 - g))

    def ddf(self, s: np.ndarray | float) -> np.ndarray:
        s, g = np.asarray(s, dtype=float), self.sigma
        return np.where(s < g, 2.0 / g, -2.0 / (1.0 - g))

    def at(self, s: float) -> tuple[float, float, float]:
        g = self.sigma
        if s < g:
            return s * s / g, 2.0 * s / g, 2.0 / g
        return 1.0 - (1.0 - s) ** 2 / (1.0 - g), 2.0 * (1.0 - s) / (1.0 - g), -2.0 / (1.0 - g)


@dataclass(frozen=True)
class Trapezoid:
    """Trapezoidal acceleration (an S-curve): the acceleration phase [0, σ] and the deceleration
    phase [σ, 1] are each a trapezoid of f'' whose two linear ramps take the fraction ρ ∈ (0, 1]
    of the phase (ρ = 1: triangles). f'' is continuous and its slope (the jerk) is piecewise
    constant, so a jerk limit bounds κ. As for the bang-bang profile f' peaks at 2 at s = σ;
    the accelerations are a1 = 2/(σ(1 − ρ/2)) and a2 = 2/((1 − σ)(1 − ρ/2)).
    """

    sigma: float = 0.5
    rho: float = 0.5
    name: str = "trapezoid"
    peak_df: float = 2.0

    def __post_init__(self) -> None:
        _check_fraction("the trapezoid's switch sigma", self.sigma, 0.0, 1.0, False)
        _check_fraction("the trapezoid's ramp fraction rho", self.rho, 0.0, 1.0, True)

    @property
    def _amps(self) -> tuple[float, float]:
        c = 1.0 - 0.5 * self.rho
        return 2.0 / (self.sigma * c), 2.0 / ((1.0 - self.sigma) * c)

    @property
    def peak_ddf(self) -> float:
        return max(self._amps)

    @property
    def peak_dddf(self) -> float:
        a1, a2 = self._amps
        r = self.rho
        return max(2.0 * a1 / (r * self.sigma), 2.0 * a2 / (r * (1.0 - self.sigma)))

    @property
    def kinks(self) -> tuple[float, ...]:
        g, r = self.sigma, self.rho
        w1, w2 = 0.5 * r * g, 0.5 * r * (1.0 - g)
        pts = (w1, g - w1, g, g + w2, 1.0 - w2)
        return tuple(sorted({p for p in pts if 0.0 < p < 1.0}))

    @property
    def params(self) -> dict[str, float]:
        return {"sigma": self.sigma, "rho": self.rho}

    def _pulse(self, s: np.ndarray, lo: float, width: float, amp: float, order: int
               ) -> np.ndarray:
        """One trapezoid pulse of f'' of height ``amp`` on [lo, lo + width] (order 0), its
        integral from lo (order 1: the change of f') and that integral's (order 2)."""
        w = 0.5 * self.rho * width  # ramp width
        u = np.clip(s - lo, 0.0, width)
        jerk = amp / w
        u1 = np.minimum(u, w)  # ramp up
        u2 = np.clip(u - w, 0.0, width - 2 * w)  # flat
        u3 = np.clip(u - (width - w), 0.0, w)  # ramp down
        if order == 0:
            return jerk * (u1 - u3)
        if order == 1:
            return 0.5 * jerk * u1**2 + amp * u2 + amp * u3 - 0.5 * jerk * u3**2
        v1 = 0.5 * jerk * w**2  # f' change at the end of the ramp up
        v2 = v1 + amp * (width - 2 * w)  # ... and of the flat part
        return (jerk * u1**3 / 6.0 + v1 * u2 + 0.5 * amp * u2**2
                + v2 * u3 + 0.5 * amp * u3**2 - jerk * u3**3 / 6.0)

    def _eval(self, s: np.ndarray | float, order: int) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        g = self.sigma
        a1, a2 = self._amps
        out = self._pulse(s, 0.0, g, a1, order) + self._pulse(s, g, 1.0 - g, -a2, order)
        if order == 2:  # f: after σ the speed 2 reached at σ carries on
            out = out + 2.0 * np.clip(s - g, 0.0, None)
        return out

    def f(self, s: np.ndarray | float) -> np.ndarray:
        return self._eval(s, 2)

    def df(self, s: np.ndarray | float) -> np.ndarray:
        return self._eval(s, 1)

    def ddf(self, s: np.ndarray | float) -> np.ndarray:
        return self._eval(s, 0)

    def at(self, s: float) -> tuple[float, float, float]:
        return float(self.f(s)), float(self.df(s)), float(self.ddf(s))


PROFILES = {"cycloid": Cycloid, "bangbang": BangBang, "trapezoid": Trapezoid}


def make_profile(name: str, **params: float) -> Profile:
    """A profile by family name (``cycloid``, ``bangbang``, ``trapezoid``) and parameters."""
    from .errors import InputError

    if name not in PROFILES:
        raise InputError(f"unknown profile {name!r}: choose one of {', '.join(PROFILES)}")
    try:
        return PROFILES[name](**params)
    except TypeError as exc:
        raise InputError(f"profile {name}: {exc}") from exc


def profile_grid(profile: Profile, steps: int) -> np.ndarray:
    """``steps`` + 1 nodes on [0, 1] with a node on every kink: the steps are shared out among
    the pieces between kinks in proportion to their lengths (at least one each)."""
    cuts = np.array([0.0, *profile.kinks, 1.0])
    if cuts.size == 2:
        return np.arange(steps + 1) / steps
    lengths = np.diff(cuts)
    if steps < lengths.size:
        from .errors import InputError

        raise InputError(f"{steps} integrator steps cannot cover the {lengths.size} pieces of "
                         f"the {profile.name} profile between its kinks; use more steps")
    share = np.maximum(1, np.round(lengths * steps).astype(int))
    while share.sum() < steps:  # the rest to the pieces with the longest steps
        share[np.argmax(lengths / share)] += 1
    while share.sum() > steps:  # or away from those with the shortest
        share[np.argmin(np.where(share > 1, lengths / share, np.inf))] -= 1
    nodes = [np.linspace(a, b, k + 1)[:-1] for a, b, k in zip(cuts[:-1], cuts[1:], share)]
    return np.append(np.concatenate(nodes), 1.0)
