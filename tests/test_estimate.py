"""Fits through quantised angles (nonholo.estimate): exact on the motions they assume, their
noise as the formula says, the ring buffer, and refusals."""

from __future__ import annotations

import numpy as np
import pytest

import nonholo
from nonholo.constants import TWO_PI
from nonholo.estimate import MAX_WINDOW, MIN_SAMPLES, AngleHistory, Observer, window

H = 1e-3  # s, the control period
RES = TWO_PI / 2**16  # rad, a 16-bit encoder


def filled(f, n: int, t0: float = 0.0, capacity: int | None = None) -> AngleHistory:
    hist = AngleHistory(np.atleast_1d(f(t0)).size, capacity or n)
    for k in range(n):
        hist.push(t0 + k * H, np.atleast_1d(f(t0 + k * H)))
    return hist


def test_a_line_is_exact_for_a_constant_rate_and_uses_only_the_samples_since():
    hist = filled(lambda t: np.array([0.3 + 1.7 * t, -2.0 - 0.4 * t]), 200)
    t_last = 199 * H
    theta, rate = hist.line(t_last - 0.05)
    np.testing.assert_allclose(theta, [0.3 + 1.7 * t_last, -2.0 - 0.4 * t_last], atol=1e-12)
    np.testing.assert_allclose(rate, [1.7, -0.4], atol=1e-9)
    # A kink before the window does not reach into it.
    kinked = filled(lambda t: np.array([np.where(t < 0.1, 0.0, 2.0 * (t - 0.1))]), 200)
    np.testing.assert_allclose(kinked.line(0.12)[1], [2.0], atol=1e-9)
    assert abs(float(kinked.line(0.0)[1][0]) - 2.0) > 0.1  # across the kink: not a line
    assert hist.line(t_last + 1.0) is None  # no sample since then


def test_the_centred_fit_is_exact_for_a_quintic_at_its_centre_and_shifted():
    c = np.array([0.2, -1.0, 3.0, 5.0, -20.0, 40.0])
    q = np.polynomial.Polynomial(c)
    dq, ddq = q.deriv(), q.deriv(2)
    hist = filled(lambda t: np.array([q(t)]), 101)
    half = 0.03
    t_c = 100 * H - half
    for shift in (0.0, 0.5 * H, -0.01):
        t, theta, rate, acc = hist.centred(half, shift=shift)
        assert t == pytest.approx(t_c + shift)
        assert theta[0] == pytest.approx(q(t), abs=1e-10)
        assert rate[0] == pytest.approx(dq(t), abs=1e-7)
        assert acc[0] == pytest.approx(ddq(t), abs=1e-4)
    assert hist.centred(0.2) is None  # the window is longer than the history


def test_fits_average_the_quantisation_as_the_window_formula_says():
    rng = np.random.default_rng(3)
    W = window(RES, H, 1e-3)
    n = round(W / H)
    rates, diffs, centred = [], [], []
    for _ in range(200):
        q0, w = rng.uniform(-3, 3), rng.uniform(-2, 2)
        f = (lambda a, b: lambda t: np.array([RES * np.round((a + b * t) / RES)]))(q0, w)
        hist = filled(f, 2 * n + 1)
        rates.append(float(hist.line((n + 1) * H)[1][0]) - w)
        diffs.append((f(2 * n * H) - f((2 * n - 1) * H))[0] / H - w)
        centred.append(float(hist.centred(n * H)[2][0]) - w)
    sd_line = float(np.std(rates))
    assert 0.5e-3 < sd_line < 2e-3  # the wanted 1e-3 rad/s, within the formula's rounding
    assert float(np.std(diffs)) > 30 * sd_line  # one period's difference: r / h
    assert float(np.std(centred)) < 10e-3


def test_the_ring_keeps_the_last_samples():
    hist = filled(lambda t: np.array([t * t]), 500, capacity=50)
    assert len(hist) == 50
    theta, rate = hist.line(-np.inf)  # all it holds: the last 50, t from 0.450 to 0.499 s
    t = np.arange(450, 500) * H
    slope, icpt = np.polyfit(t, t * t, 1)
    assert rate[0] == pytest.approx(slope, rel=1e-9)
    assert theta[0] == pytest.approx(slope * t[-1] + icpt, rel=1e-9)


def test_the_observer_follows_a_motion_from_a_wrong_start_and_through_quantisation():
    """The α-β observer under the true accelerations: from a rate 0.5 rad/s off it converges;
    on a 16-bit encoder's angles its rate's noise stays far below a difference's (r / h =
    0.1 rad/s)."""
    acc = lambda t: np.array([3.0 * np.sin(2.0 * t)])  # noqa: E731
    q = lambda t: np.array([-0.75 * np.sin(2.0 * t) + 1.5 * t])  # q(0) = 0, dq(0) = 0
    dq = lambda t: np.array([-1.5 * np.cos(2.0 * t) + 1.5])
    obs = Observer(q(0.0), dq(0.0) + 0.5)
    errs = []
    for k in range(1, 2000):
        obs.predict(acc((k - 1) * H), H)
        obs.correct(RES * np.round(q(k * H) / RES), H)
        errs.append(float(obs.dtheta[0] - dq(k * H)[0]))
    errs = np.array(errs)
    assert abs(errs[0]) < 0.5  # moving towards the truth
    assert np.abs(errs[500:]).max() < 0.01 and np.std(errs[500:]) < 3e-3
    with pytest.raises(nonholo.InputError, match="alpha"):
        Observer(np.zeros(1), np.zeros(1), alpha=1.5)


def test_window_clips_and_refuses():
    assert window(1e-12, H, 1.0) == pytest.approx(MIN_SAMPLES * H)
    assert window(1.0, H, 1e-9) == pytest.approx(MAX_WINDOW)
    w = window(RES, H, 5e-4)
    assert w == pytest.approx((RES * np.sqrt(H) / 5e-4) ** (2 / 3))
    for bad in ((0.0, H, 1e-3), (RES, -H, 1e-3), (RES, H, np.nan)):
        with pytest.raises(nonholo.InputError, match="must be positive"):
            window(*bad)
    with pytest.raises(nonholo.InputError, match="capacity"):
        AngleHistory(2, 2)
    hist = filled(lambda t: np.array([t]), 20)
    for half, degree in ((0.0, 5), (0.005, 4)):
        with pytest.raises(nonholo.InputError, match="degree odd"):
            hist.centred(half, degree=degree)
