"""Eq. 12–15: the single path coordinate x_a, and the cycloid profile of Sec. 5."""

from __future__ import annotations

import numpy as np
import pytest

import nonholo
from nonholo.swing import Swing, reduced_constraint


def test_cycloid_profile_matches_errata():
    s = np.linspace(0, 1, 101)
    c = nonholo.CYCLOID
    np.testing.assert_allclose(c.f(s), s - np.sin(2 * np.pi * s) / (2 * np.pi))
    # derivatives by finite differences
    h = 1e-6
    np.testing.assert_allclose((c.f(s + h) - c.f(s - h)) / (2 * h), c.df(s), atol=1e-8)
    np.testing.assert_allclose((c.df(s + h) - c.df(s - h)) / (2 * h), c.ddf(s), atol=1e-6)
    assert c.f(0) == 0 and c.f(1) == pytest.approx(1) and c.df(0) == 0 and c.df(1) == 0
    assert np.abs(c.ddf(s)).max() == pytest.approx(c.peak_ddf)
    assert np.abs(c.df(s)).max() == pytest.approx(c.peak_df)


def test_swing_path_coordinate_is_arc_length():
    sw = Swing(np.array([0.1, -0.2]), np.array([0.7, 0.6]))
    assert sw.length == pytest.approx(1.0)
    np.testing.assert_allclose(sw.g(sw.x(1.0)), sw.end)
    np.testing.assert_allclose(np.linalg.norm(sw.dg(0.3)), 1.0)
    th, dth, ddth = sw.active(0.25)
    np.testing.assert_allclose(dth, sw.dg(0) * sw.dx(0.25))  # Eq. 13 in s
    np.testing.assert_allclose(ddth, sw.dg(0) * sw.ddx(0.25) + sw.ddg(0) * sw.dx(0.25) ** 2)


def test_kappa_max_puts_one_joint_at_its_limit():
    sw = Swing(np.array([0.0, 0.0]), np.array([-0.5, 2.0]))
    acc = np.array([4 * np.pi, 1.0])
    k = sw.kappa_max(acc)
    peak = sw.peak_acceleration(k)
    assert np.all(peak <= acc * (1 + 1e-12))
    assert np.any(np.isclose(peak, acc))


def test_reduced_constraint_agrees_with_eq4():
    """m_a ẍ_a + m_p θ̈_p + b = 0 (Eq. 14) with θ̈_p from Eq. 4, on the UR5 with elbow passive."""
    r = nonholo.load("ur5", passive="elbow_joint", gravity=False)
    rng = np.random.default_rng(2)
    sw = Swing(rng.normal(size=5), rng.normal(size=5))
    for _ in range(5):
        x, dx, ddx = rng.uniform(0, sw.length), rng.normal(), rng.normal()
        thp, dthp = rng.normal(), rng.normal()
        rc = reduced_constraint(r, sw, x, thp, dx, dthp)
        th = r.join(sw.g(x), thp)
        dth = r.join(sw.dg(x) * dx, dthp)
        dda = sw.ddg(x) * dx**2 + sw.dg(x) * ddx  # Eq. 13
        ddp = r.passive_acceleration(th[None], dth[None], dda[None])[0]
        assert rc.m_a * ddx + rc.m_p * ddp + rc.b == pytest.approx(0.0, abs=1e-10)
