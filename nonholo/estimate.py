"""Angles, rates and accelerations from quantised angle measurements.

An encoder of resolution r (rad) measures an angle to within ±r/2: a rate differenced over one
control period h is off by up to r/h (a 16-bit encoder at 1 kHz: ±0.1 rad/s), more than the
rate tolerances of a landing (5 mrad/s). Least-squares polynomial fits over windows of samples
average the quantisation out (its error taken as uniform, standard deviation r/√12):

- :meth:`AngleHistory.line`: a straight line through the samples since a time, the angle and
  rate at the latest sample. Exact for a joint at rest or turning at a constant rate (a free
  rotation with the active joints held); the rate's standard deviation is about
  r √h / W^1.5 over a window W (s).
- :class:`Observer`: a model-based α-β observer, for rates in a swing without a window's delay:
  the state predicted over each period by a model's accelerations under the applied torques,
  corrected by the measured angles (gains α, β = α² / (2 − α)).
- :meth:`AngleHistory.centred`: an odd-degree polynomial (quintic) through the samples of the
  last 2L, the angle, rate and acceleration at their centre (L before the latest sample), for
  a joint that accelerates (a swing): the odd and even terms of a symmetric window decouple,
  so the rate and acceleration there are free of the next terms' bias, at L's delay.

:func:`window` sizes W from the resolution for a wanted rate deviation.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError

#: Windows are at least this many samples, and at most this long (s).
MIN_SAMPLES = 4
MAX_WINDOW = 0.5
#: The observer's gain α (β = α² / (2 − α): the Benedict–Bordner pair).
OBSERVER_ALPHA = 0.2
#: The centred fit's polynomial: odd (the symmetric window decouples its odd and even terms),
#: quintic (a cubic's acceleration is biased by the quartic term over the windows a 16-bit
#: encoder needs: measured 4x the quantisation's share on a swing of the paper's arm).
CENTRED_DEGREE = 5


def window(resolution: float, period: float, rate_sigma: float) -> float:
    """The window (s) of a straight-line fit whose rate has standard deviation ``rate_sigma``
    (rad/s) under quantisation of ``resolution`` (rad) sampled every ``period`` (s):
    W = (r √h / σ)^(2/3), within [MIN_SAMPLES · h, MAX_WINDOW]."""
    if not (resolution > 0 and period > 0 and rate_sigma > 0):
        raise InputError(f"window: resolution, period and rate_sigma must be positive, got "
                         f"{resolution!r}, {period!r}, {rate_sigma!r}")
    w = (resolution * np.sqrt(period) / rate_sigma) ** (2.0 / 3.0)
    return float(np.clip(w, MIN_SAMPLES * period, max(MAX_WINDOW, MIN_SAMPLES * period)))


class AngleHistory:
    """The last ``capacity`` samples (t, θ) of n joints (s, rad), and fits through them."""

    def __init__(self, n: int, capacity: int) -> None:
        if capacity < MIN_SAMPLES:
            raise InputError(f"AngleHistory: capacity must be at least {MIN_SAMPLES}")
        self._t = np.zeros(capacity)
        self._q = np.zeros((capacity, n))
        self._size = 0
        self._head = 0  # the next slot

    def push(self, t: float, theta: np.ndarray) -> None:
        """Add a sample (angles continuous from sample to sample, not wrapped)."""
        self._t[self._head] = t
        self._q[self._head] = theta
        self._head = (self._head + 1) % self._t.size
        self._size = min(self._size + 1, self._t.size)

    def __len__(self) -> int:
        return self._size

    def _last(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The last k samples, oldest first."""
        idx = (self._head - k + np.arange(k)) % self._t.size
        return self._t[idx], self._q[idx]

    def _since(self, t0: float) -> tuple[np.ndarray, np.ndarray]:
        t, q = self._last(self._size)
        keep = t >= t0 - 1e-12
        return t[keep], q[keep]

    def line(self, since: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(θ, θ̇) at the latest sample from a straight line through the samples taken at
        ``since`` (s) or later; None with fewer than two."""
        t, q = self._since(since)
        if t.size < 2:
            return None
        tau = t - t[-1]
        A = np.stack([np.ones_like(tau), tau], axis=1)
        c = np.linalg.lstsq(A, q, rcond=None)[0]
        return c[0], c[1]

    def centred(self, half: float, shift: float = 0.0, degree: int = CENTRED_DEGREE
                ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray] | None:
        """(t, θ, θ̇, θ̈) at t = t_c + ``shift`` (s), t_c the latest sample's time − ``half``
        (s), from a polynomial of odd ``degree`` through the samples within ``half`` of t_c;
        None until that span is covered."""
        if not (half > 0 and degree % 2 == 1):
            raise InputError(f"centred: half must be positive and degree odd, got {half!r}, "
                             f"{degree!r}")
        if self._size < max(MIN_SAMPLES, degree + 2):
            return None
        t, q = self._last(self._size)
        t_c = t[-1] - half
        keep = t >= t_c - half - 1e-12
        if t[0] > t_c - half + 1e-12 or keep.sum() < degree + 2:
            return None
        tau = (t[keep] - t_c) / half
        c = np.linalg.lstsq(np.vander(tau, degree + 1, increasing=True), q[keep],
                            rcond=None)[0]
        x = shift / half
        k = np.arange(degree + 1)
        pw = x ** np.maximum(k - 2, 0)
        th = (x ** k) @ c
        rate = ((k * x ** np.maximum(k - 1, 0))[1:] @ c[1:]) / half
        acc = ((k * (k - 1) * pw)[2:] @ c[2:]) / half**2
        return float(t_c + shift), th, rate, acc


class Observer:
    """Angles and rates (rad, rad/s) of n joints from measured angles and a model's
    accelerations: :meth:`correct` by each measurement, :meth:`predict` over each period."""

    def __init__(self, theta: np.ndarray, dtheta: np.ndarray,
                 alpha: float = OBSERVER_ALPHA) -> None:
        if not 0.0 < alpha < 1.0:
            raise InputError(f"Observer: alpha must be in (0, 1), got {alpha!r}")
        self.theta = np.array(theta, dtype=float)
        self.dtheta = np.array(dtheta, dtype=float)
        self.alpha = float(alpha)
        self.beta = alpha**2 / (2.0 - alpha)

    def correct(self, measured: np.ndarray, period: float) -> None:
        """Move the state towards the angles ``measured`` at the end of a ``period`` (s)."""
        r = measured - self.theta
        self.theta = self.theta + self.alpha * r
        self.dtheta = self.dtheta + (self.beta / period) * r

    def predict(self, acceleration: np.ndarray, period: float) -> None:
        """Carry the state over a ``period`` (s) at a constant ``acceleration`` (rad/s²)."""
        self.theta = self.theta + period * self.dtheta + 0.5 * period**2 * acceleration
        self.dtheta = self.dtheta + period * acceleration
