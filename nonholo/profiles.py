"""Swing timing profiles f(s) (Eq. 6 and Sec. 5): s in [0, 1] -> [0, 1], f(0) = 0, f(1) = 1,
f'(0) = f'(1) = 0, so a swing starts and ends at rest for any time-scaling factor κ (Sec. 3.1).

A swing moves the path coordinate as x_a(s) = L f(s) (L the path length), with s = κ t, so
ẋ_a = κ L f'(s) and ẍ_a = κ² L f''(s). ``peak_ddf`` (max |f''|) turns an acceleration limit into
a bound on κ; ``peak_df`` (max |f'|) does the same for a velocity limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

TWO_PI = 2.0 * np.pi


class Profile(Protocol):
    """A normalised rest-to-rest timing law (dimensionless)."""

    name: str
    peak_df: float
    peak_ddf: float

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
