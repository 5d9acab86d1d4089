"""Swing-profile families (issue 7): their calculus, Eq. 8 across their kinks, plans with them,
and the joint optimisation of posture and profile parameters on the paper's example."""

from __future__ import annotations

import json

import numpy as np
import pytest

import nonholo
from nonholo.cli import main
from nonholo.constants import PAPER_GOAL, PAPER_START
from nonholo.errors import InputError
from nonholo.integrate import RK4, integrate_swing
from nonholo.profiles import CYCLOID, BangBang, Trapezoid, make_profile, profile_grid
from nonholo.swing import Swing

FAMILIES = [CYCLOID, BangBang(0.3), BangBang(0.5), Trapezoid(0.4, 0.5), Trapezoid(0.65, 1.0),
            Trapezoid(0.5, 0.1)]


@pytest.mark.parametrize("prof", FAMILIES, ids=lambda p: f"{p.name}{p.params}")
def test_profile_calculus(prof):
    """Rest to rest from 0 to 1; f' and f'' are the derivatives of f and f' (finite
    differences); the peaks the limits use are the true peaks."""
    s = np.linspace(0.0, 1.0, 200_001)
    h = s[1] - s[0]
    f, df, ddf = prof.f(s), prof.df(s), prof.ddf(s)
    assert f[0] == pytest.approx(0.0, abs=1e-15) and f[-1] == pytest.approx(1.0, abs=1e-12)
    assert abs(df[0]) < 1e-12 and abs(df[-1]) < 1e-12
    np.testing.assert_allclose(np.gradient(f, h)[2:-2], df[2:-2], atol=2e-5)
    smooth = np.ones_like(s, dtype=bool)
    for k in prof.kinks:  # f'' jumps at a bang-bang kink: skip its neighbourhood
        smooth &= np.abs(s - k) > 3 * h
    np.testing.assert_allclose(np.gradient(df, h)[smooth][2:-2], ddf[smooth][2:-2], atol=1e-4)
    assert np.abs(df).max() == pytest.approx(prof.peak_df, rel=1e-6)
    assert np.abs(ddf).max() == pytest.approx(prof.peak_ddf, rel=1e-6)
    if np.isfinite(prof.peak_dddf):
        assert np.abs(np.gradient(ddf, h))[3:-3].max() == pytest.approx(prof.peak_dddf, rel=1e-3)
    for i in (0, 1000, 77_777, 150_000):
        np.testing.assert_allclose(prof.at(float(s[i])), (f[i], df[i], ddf[i]), atol=1e-12)


def test_bad_profile_parameters_are_refused():
    for make in (lambda: BangBang(0.0), lambda: BangBang(1.0), lambda: Trapezoid(0.5, 0.0),
                 lambda: Trapezoid(0.5, 1.5), lambda: Trapezoid(float("nan"))):
        with pytest.raises(InputError):
            make()
    with pytest.raises(InputError, match="unknown profile"):
        make_profile("sine")


@pytest.mark.parametrize("prof", FAMILIES[1:], ids=lambda p: f"{p.name}{p.params}")
def test_grid_has_a_node_on_every_kink(prof):
    for steps in (8, 33, 128):
        nodes = profile_grid(prof, steps)
        assert nodes.size == steps + 1 and nodes[0] == 0.0 and nodes[-1] == 1.0
        assert np.all(np.diff(nodes) > 0)
        for k in prof.kinks:
            assert np.min(np.abs(nodes - k)) < 1e-15


@pytest.mark.parametrize("prof", [BangBang(0.25), Trapezoid(0.5, 0.5)], ids=lambda p: p.name)
def test_eq8_keeps_fourth_order_across_kinks(planar_2r, prof):
    """With a node on each kink and one-sided stages there, RK4's error still falls ~16x per
    halving of the step (a straddled jump of f'' would leave it first or second order). The
    kinks sit on multiples of 1/8, so the grids are nested."""
    sw = Swing(np.array([0.0]), np.array([-0.9]), prof)
    ref = integrate_swing(planar_2r, sw, 0.0, integrator=RK4(1024))
    err = [abs(integrate_swing(planar_2r, sw, 0.0, integrator=RK4(n)).theta[0, -1]
               - ref.theta[0, -1]) for n in (16, 32, 64)]
    assert err[0] / err[1] > 10 and err[1] / err[2] > 10, err


@pytest.fixture(scope="module")
def profile_plans(planar_2r):
    out = {
        "bangbang": nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, profile="bangbang"),
        "trapezoid": nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, profile="trapezoid",
                                  max_jerk=100.0),
        "mixed": nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL,
                              profile=(BangBang(0.4), CYCLOID)),
        "optimized": nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, optimize_profiles=True),
    }
    return out


@pytest.mark.parametrize("name", ["bangbang", "trapezoid", "mixed", "optimized"])
def test_every_profile_plan_is_verified_and_within_the_acceleration_limit(profile_plans, name):
    p = profile_plans[name]
    c = p.check
    assert c.final_error < 1e-4 and c.final_rate < 1e-3, c
    smp = p.sample_rate(5000.0)
    assert c.residual_max < 1e-5 * np.abs(smp.tau).max(), c
    assert np.abs(smp.ddq[:, p.robot.a]).max() <= 4 * np.pi * (1 + 1e-9)


def test_trapezoid_keeps_the_jerk_limit(profile_plans):
    p = profile_plans["trapezoid"]
    smp = p.sample_rate(20000.0)
    jerk = np.diff(smp.ddq[:, p.robot.a[0]]) / np.diff(smp.t)
    assert np.abs(jerk).max() <= 100.0 * (1 + 1e-3)
    assert np.abs(jerk).max() >= 100.0 * 0.98  # and the limit is what bounds it


def test_optimized_profiles_beat_the_cycloid_on_the_paper_example(profile_plans, paper_plan):
    """Issue 7: <= 2.0 s with --optimize-profiles (the cycloid: 2.617 s, refined 2.596 s)."""
    p = profile_plans["optimized"]
    assert p.durations.total <= 2.0
    assert p.durations.total < paper_plan.durations.total
    s = p.summary()["profiles"]
    assert s["a"]["name"] == p.swing_a.profile.name and "sigma" in s["a"]


def test_bang_bang_alone_is_faster_than_the_cycloid(profile_plans, paper_plan):
    """At the same limit the bang-bang swing needs a peak |f''| of 4, not 2π."""
    assert profile_plans["bangbang"].durations.total < paper_plan.durations.total


def test_bang_bang_under_a_jerk_limit_is_refused(planar_2r):
    with pytest.raises(InputError, match="jerk is unbounded"):
        nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, profile="bangbang", max_jerk=100.0)


def test_optimized_profiles_reduce_planar_3r():
    arm = nonholo.load("planar_3r")
    base = nonholo.plan(arm, [0, 0, 0], [0.6, -0.4, 1.2], verify=False)
    opt = nonholo.plan(arm, [0, 0, 0], [0.6, -0.4, 1.2], optimize_profiles=True)
    assert opt.check.final_error < 1e-4
    assert opt.durations.total < base.durations.total


def test_cli_profiles(capsys):
    code = main(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
                 "1.571", "--profile", "trapezoid", "--sigma", "0.45", "--rho", "0.6",
                 "--jerk", "300", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert out["profiles"]["a"] == {"name": "trapezoid", "sigma": 0.45, "rho": 0.6}
    assert out["check"]["final_error"] < 1e-4
    code = main(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
                 "1.571", "--profile", "bangbang", "--sigma", "1.5"])
    err = capsys.readouterr().err
    assert code == 2 and "sigma" in err and len(err.strip().splitlines()) == 1


def test_optimized_profiles_are_never_worse_than_the_cycloid_on_fig4_goals(planar_2r):
    """Over a spread of the Fig. 4 goals the optimised plan never takes longer than the
    cycloid's (a coarse-ranked pairing once gave motions of days: the search now keeps the
    cycloid's own answer as a candidate)."""
    kw = dict(verify=False, integrator=RK4(64))
    for a in (np.pi / 4, np.pi / 2, np.pi):
        for b in np.linspace(-np.pi, np.pi, 7):
            cyc = nonholo.plan(planar_2r, [0, 0], [a, b], **kw)
            opt = nonholo.plan(planar_2r, [0, 0], [a, b], optimize_profiles=True, **kw)
            assert opt.durations.total <= cyc.durations.total + 1e-9, (a, b)
            assert opt.durations.total < 1e3


def test_optimize_profiles_with_the_exhaustive_search_is_refused(planar_2r):
    with pytest.raises(InputError, match="fast search"):
        nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, optimize_profiles=True,
                     search_options=nonholo.SearchOptions(mode="grid"))


def test_the_family_of_a_plans_profiles_is_the_first_that_is_not_the_cycloid():
    from nonholo.profiles import family_of

    assert family_of((CYCLOID, CYCLOID)) is None
    assert family_of((CYCLOID, Trapezoid(0.4, 0.5))) is Trapezoid
    assert family_of((BangBang(0.3), CYCLOID)) is BangBang
    assert family_of(()) is None
