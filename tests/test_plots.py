"""The paper's figures (issue 5, plots part): produced, non-empty, and drawn from the plan's
own arrays."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from nonholo import plots  # noqa: E402
from nonholo.planfile import PlanFile  # noqa: E402
from nonholo.cli import main  # noqa: E402
from nonholo.simulate import simulate  # noqa: E402


@pytest.fixture(scope="module")
def arrays(paper_plan):
    return PlanFile.from_plan(paper_plan)


def _ink(path) -> float:
    """Fraction of pixels of a PNG that are not white."""
    import matplotlib.image as mpimg

    img = mpimg.imread(path)[..., :3]
    return float((img.min(axis=-1) < 0.9).mean())


def test_state_space_curves_are_the_plans_arrays(arrays, paper_plan):
    fig = plots.figure_state_space(arrays)
    ax_active, ax_passive = fig.axes[:2]
    thin_a, thick_a = ax_passive.lines[0], ax_passive.lines[2]
    np.testing.assert_array_equal(thin_a.get_xdata(), paper_plan.path_a.theta[0])
    np.testing.assert_array_equal(thin_a.get_ydata(), paper_plan.path_a.dtheta[0])
    np.testing.assert_allclose(thick_a.get_ydata(), paper_plan.kappa_a * paper_plan.path_a.dtheta[0])
    # Fig. 2's scaled curves meet: the free rotation joins Swing A's end to Swing B's start
    free = ax_passive.lines[3]
    assert free.get_ydata()[0] == pytest.approx(free.get_ydata()[1], rel=1e-9)
    # Fig. 1: the scaled active swing's peak rate is κ times the κ = 1 one
    assert np.max(np.abs(ax_active.lines[1].get_ydata())) == pytest.approx(
        paper_plan.kappa_a * np.max(np.abs(ax_active.lines[0].get_ydata())))


@pytest.mark.parametrize("kind", ["state", "time", "postures"])
def test_each_plan_figure_is_drawn(arrays, kind, tmp_path):
    out = plots.save(plots.FIGURES[kind](arrays), tmp_path / f"{kind}.png")
    assert out.stat().st_size > 10_000
    assert _ink(out) > 0.02


def test_postures_end_at_the_goal(arrays, paper_plan):
    """Fig. 6's last posture is the goal: link 1 at 0.524 rad, link 2 at 0.524 + 1.571 rad."""
    pts = arrays.points[-1]
    elbow, tip = pts[2], pts[-1]
    assert np.arctan2(elbow[1], elbow[0]) == pytest.approx(0.524, abs=1e-6)
    d = tip - elbow
    assert np.arctan2(d[1], d[0]) == pytest.approx(0.524 + 1.571, abs=1e-6)
    assert np.linalg.norm(d[:2]) == pytest.approx(0.3, abs=1e-9)  # the rod's far end


def test_cli_plan_file_to_figures_and_fig7(tmp_path, paper_plan, capsys):
    plan_file = tmp_path / "plan.npz"
    assert main(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
                 "1.571", "--out", str(plan_file)]) == 0
    loaded = PlanFile.load(plan_file)
    np.testing.assert_allclose(loaded.table_a[1], paper_plan.path_a.dtheta[0])
    for kind, ext in (("state", "png"), ("time", "svg"), ("postures", "png")):
        fig = tmp_path / f"{kind}.{ext}"
        assert main(["plot", str(plan_file), "--kind", kind, "--out", str(fig)]) == 0
        assert fig.stat().st_size > 5_000
    sims = []
    for law in ("feedforward", "feedback"):
        sim = simulate(paper_plan, law, start_phase="b", passive_error=0.1)
        f = tmp_path / f"{law}.npz"
        np.savez(f, t=sim.samples.t, e_p=sim.e_p)
        sims.append(str(f))
    fig7 = tmp_path / "fig7.png"
    assert main(["plot", *sims, "--out", str(fig7)]) == 0
    assert _ink(fig7) > 0.02
    capsys.readouterr()
    assert main(["plot", str(plan_file), "--out", str(tmp_path / "x.pdf")]) == 2
    assert main(["plot", str(tmp_path / "missing.npz"), "--out", str(fig7)]) == 2
    err = capsys.readouterr().err
    assert "png or .svg" in err and "not found" in err


def test_swings_with_different_profiles_keep_their_own_nodes(planar_2r, tmp_path):
    """Bang-bang swings switching at different σ have their nodes at different s (a node on
    each kink): the plan file keeps both node sets, and each swing's active arrays are
    taken at its own nodes, point for point with its passive table."""
    from nonholo import BangBang, plan

    p = plan(planar_2r, [0, 0], [0.524, 1.571], profile=(BangBang(0.3), BangBang(0.6)),
             verify=False)
    assert not np.array_equal(p.path_a.s, p.path_b.s)
    arr = PlanFile.from_plan(p)
    np.savez(tmp_path / "p.npz", joints=np.array(arr.joints), **arr.arrays())
    back = PlanFile.load(tmp_path / "p.npz")
    np.testing.assert_array_equal(back.s, p.path_a.s)
    np.testing.assert_array_equal(back.s_b, p.path_b.s)
    sw = p.swing_b
    np.testing.assert_allclose(back.active_b[0][:, 0],
                               sw.start[0] + sw.profile.f(p.path_b.s) * sw.delta[0])
    assert back.active_b.shape[1] == back.table_b.shape[1]
