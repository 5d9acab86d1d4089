"""The landing controller (re-plans from the measured state, online identification, Swing C,
corrections) against the paper's Sec. 4 law, on the paper's arm and planar_3r, with cycloid and
optimised plans; the robust choice of the posture; the simulator's reports and the CLI."""

from __future__ import annotations

import json

import math

import numpy as np
import pytest

import nonholo
from nonholo.cli import main
from nonholo.constants import TWO_PI
from nonholo.estimate import window
from nonholo.feedback import REPLAN_KINDS, Landing, LandingController
from nonholo.profiles import Cycloid
from nonholo.simulate import simulate

TOL = 5e-3  # rad and rad/s: the bar of a landing


def landed(sim: nonholo.Simulation, plan: nonholo.Plan) -> bool:
    """Within 5 mrad of the goal (passive modulo 2π), slower than 5 mrad/s, finished no later
    than 1.5 × the plan's total + 1 s."""
    return (sim.final_error <= TOL and sim.final_rate <= TOL and sim.finished_at is not None
            and sim.finished_at <= 1.5 * plan.durations.total + 1.0)


@pytest.fixture(scope="module")
def arm() -> nonholo.UnderactuatedRobot:
    return nonholo.load("planar_2r")


# Goals of the Fig. 4 grid and model errors (mass error, passive start error).
CASES = [((1.07, -0.93), 0.05, 0.05), ((2.23, 1.87), -0.10, 0.05), ((0.69, 2.8), 0.10, -0.05),
         ((3.0, -0.93), -0.05, -0.05)]


@pytest.mark.parametrize("goal, mass, start", CASES)
def test_landing_lands_where_sec4_does_not(arm, goal, mass, start):
    plan = nonholo.plan(arm, [0, 0], goal)
    sim = simulate(plan, mass_error=mass, passive_error=start)  # the default: landing
    assert landed(sim, plan), (sim.final_error, sim.final_rate, sim.finished_at)
    # the passive joint is at the goal, modulo a turn
    err = (sim.samples.q[-1, arm.p] - goal[1] + np.pi) % TWO_PI - np.pi
    assert abs(err) <= TOL
    paper = simulate(plan, "feedback", mass_error=mass, passive_error=start)
    assert not landed(paper, plan)
    assert paper.final_error > 10 * sim.final_error


def test_landing_lands_on_a_truth_with_each_link_its_own_error(arm):
    """The true arm off the model link by link (link 1 +10 % mass, link 2 −10 % with its
    centre of mass 1.5 cm further out, 10 % of its distance from the joint, and its inertia
    +20 %): the passive dynamics' ratio changes, not only a common scale. The loop lands;
    Sec. 4 does not, and a replay of the plan ends far off."""
    plan = nonholo.plan(arm, [0, 0], (1.8, -2.2))
    true = nonholo.perturbed(arm, mass_error=[0.1, -0.1], inertia_error=[0.0, 0.2],
                             com_error=[[0, 0, 0], [0.015, 0, 0]])
    sim = simulate(plan, truth=true, passive_error=-0.05)
    assert landed(sim, plan), (sim.final_error, sim.final_rate, sim.finished_at)
    paper = simulate(plan, "feedback", truth=true, passive_error=-0.05)
    assert not landed(paper, plan) and paper.final_error > 10 * sim.final_error
    cli = main(["simulate", "--robot", "planar_2r", "--start", "0", "0", "--goal", "1.8", "-2.2",
                "--mass-error", "0.1", "-0.1", "--inertia-error", "0", "0.2", "--com-error",
                "0", "0", "0", "0.015", "0", "0", "--passive-error", "-0.05", "--json"])
    assert cli == 0


@pytest.mark.parametrize("goal, mass, start", CASES[:2])
def test_fitting_exact_angles_lands_as_the_measured_rates_do(arm, goal, mass, start):
    """Told a resolution while the angles are exact, the controller decides on lines and
    centred fits of them (a window late) instead of the measured rates: it still lands, as
    close as the measured rates' run."""
    plan = nonholo.plan(arm, [0, 0], goal)
    kw = dict(mass_error=mass, passive_error=start)
    fitted = simulate(plan, landing=Landing(resolution=TWO_PI / 2**16), **kw)
    assert landed(fitted, plan), (fitted.final_error, fitted.final_rate, fitted.finished_at)
    # The decision at Swing A's (time-based) end waits one window W into the free rotation.
    measured = simulate(plan, **kw)
    first = [next(r.t for r in s.replans if r.kind == "identified") for s in (fitted, measured)]
    w = 1e-3 * round(window(TWO_PI / 2**16, 1e-3, 0.1 * TOL) / 1e-3)
    assert first[0] - first[1] == pytest.approx(w, abs=1.5e-3)


def test_told_a_resolution_the_controller_ignores_the_measured_rates(arm):
    """After the first sample (which starts its observer) the torques depend on the angles
    alone: rates off by up to 0.1 rad/s change nothing."""
    plan = nonholo.plan(arm, [0, 0], (1.07, -0.93))
    s = simulate(plan, mass_error=0.05, passive_error=0.05, max_time=2.0).samples
    rng = np.random.default_rng(0)
    torques = []
    for noise in (0.0, 0.1):
        ctrl = LandingController(plan, landing=Landing(resolution=TWO_PI / 2**16))
        out = []
        for k in range(0, s.t.size, 5):
            off = noise * rng.uniform(-1, 1, arm.n) if k else 0.0
            out.append(ctrl.command(float(s.t[k]), s.q[k], s.dq[k] + off, hold=5e-3))
        torques.append(np.array(out))
    np.testing.assert_array_equal(torques[0], torques[1])
    assert np.abs(torques[0]).max() > 0.1  # it moved
    with pytest.raises(nonholo.InputError, match="control period"):
        LandingController(plan, landing=Landing(resolution=1e-4)).command(0.0, s.q[0], s.dq[0])


def test_landing_settings_refuse_bad_resolutions_and_weights():
    for bad in (-1e-4, float("nan"), True, "1e-4"):
        with pytest.raises(nonholo.InputError, match="resolution"):
            Landing(resolution=bad)
    for bad in (0.0, -1.0, float("inf"), True):
        with pytest.raises(nonholo.InputError, match="passive_weight"):
            Landing(passive_weight=bad)


def test_replans_are_reported_with_their_wall_times(arm):
    plan = nonholo.plan(arm, [0, 0], (1.07, -0.93))
    sim = simulate(plan, mass_error=0.05, passive_error=0.05)
    kinds = [r.kind for r in sim.replans]
    # the robust plan made before the motion (nothing waits for it), then the measured start
    assert kinds[:2] == ["before", "start"] and "identified" in kinds
    assert sim.replans[0].budget == np.inf and sim.replans[1].budget == pytest.approx(0.05)
    assert all(k in REPLAN_KINDS for k in kinds)
    assert all(r.wall > 0 for r in sim.replans)
    assert all(0 <= r.t <= sim.samples.t[-1] for r in sim.replans)
    # the re-plan at the end of Swing A (identification, Swing B re-integrated) is cheap
    ident = [r for r in sim.replans if r.kind == "identified"]
    assert min(r.wall for r in ident) < 0.5


def test_a_plan_without_errors_runs_as_planned(arm):
    """No error and no uncertainty to plan for: no re-plan at the start, the plan's own
    timing, and it lands. With the default uncertainty the robust plan is made before the
    motion, and the start (where the plan's is) is not re-planned."""
    plan = nonholo.plan(arm, [0, 0], (1.07, -0.93))
    sim = simulate(plan, landing=Landing(uncertainty=None))
    assert "start" not in [r.kind for r in sim.replans]
    assert sim.finished_at == pytest.approx(plan.durations.total, abs=0.01)
    assert sim.final_error < 1e-3
    robust = simulate(plan)
    kinds = [r.kind for r in robust.replans]
    assert kinds[0] == "before" and robust.replans[0].used and "start" not in kinds
    assert robust.final_error < 1e-3


def test_without_identification_the_model_error_is_left(arm):
    """Identification is what removes the model error: off, the landing is coarser."""
    plan = nonholo.plan(arm, [0, 0], (2.23, 1.87))
    with_id = simulate(plan, mass_error=-0.1, passive_error=0.05)
    without = simulate(plan, mass_error=-0.1, passive_error=0.05,
                       landing=Landing(identify=False, max_corrections=0))
    assert with_id.final_error < 1e-3
    assert without.final_error > 5 * with_id.final_error


def test_landing_on_planar_3r():
    arm3 = nonholo.load("planar_3r")
    plan = nonholo.plan(arm3, np.zeros(3), [-2.42, 1.57, 2.06])
    sim = simulate(plan, mass_error=-0.1, passive_error=0.05)
    assert landed(sim, plan), (sim.final_error, sim.final_rate, sim.finished_at)


def test_landing_on_an_optimised_plan(arm):
    plan = nonholo.plan(arm, [0, 0], (2.23, 1.87), optimize_profiles=True)
    assert plan.swing_a.profile.name != "cycloid"
    sim = simulate(plan, mass_error=0.1, passive_error=-0.05)
    assert landed(sim, plan), (sim.final_error, sim.final_rate, sim.finished_at)


def test_a_robust_plan_is_no_worse_in_its_worst_case(arm):
    """The robust posture's worst time over the models is at most the nominal optimum's
    (evaluated the same way), and the plan is exact on the nominal model."""
    from nonholo.problem import Problem
    from nonholo.robust import Uncertainty, worst_case
    from nonholo.search import Found

    u = Uncertainty(mass=(-0.1, 0.1))
    goal = (1.65, -2.8)
    nominal = nonholo.plan(arm, [0, 0], goal)
    robust = nonholo.plan(arm, [0, 0], goal, uncertainty=u)
    assert robust.check.defect <= 1e-6
    problem = Problem(arm, nominal.start, nominal.goal, nominal.constraints)

    def worst(p: nonholo.Plan) -> float:
        conn = nonholo.connection.connect(
            np.array([p.theta_pA]), np.array([p.path_a.dtheta[0, -1]]),
            np.array([p.theta_pB]), np.array([p.path_b.dtheta[0, 0]]),
            np.array([p.kappa_a]), np.array([np.inf]))
        return worst_case(problem, Found(p.intermediate, conn, p.path_a, p.path_b,
                                         problem.profiles, p.search, p.intermediate[None]), u)

    assert worst(robust) <= worst(nominal) + 1e-6
    with pytest.raises(nonholo.InputError):
        nonholo.Uncertainty(mass=(-1.5,))


def test_landing_settings_and_start_phase_are_checked(arm):
    plan = nonholo.plan(arm, [0, 0], (1.07, -0.93))
    with pytest.raises(nonholo.InputError, match="tolerance"):
        Landing(tolerance=0.0)
    with pytest.raises(nonholo.InputError, match="uncertainty"):
        Landing(uncertainty=0.1)
    with pytest.raises(nonholo.InputError, match="limit_margin"):
        Landing(limit_margin=1.0)
    with pytest.raises(nonholo.InputError, match="near_factor"):
        Landing(near_factor=float("nan"))
    with pytest.raises(nonholo.InputError, match="start_phase"):
        simulate(plan, start_phase="b")
    with pytest.raises(nonholo.InputError, match="unknown controller"):
        simulate(plan, "pid")


def test_cli_simulate_defaults_to_landing(capsys):
    code = main(["simulate", "--robot", "planar_2r", "--start", "0", "0", "--goal", "1.07",
                 "-0.93", "--mass-error", "0.05", "--passive-error", "0.05", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["controller"] == "landing"
    assert out["final_error"] <= TOL and out["final_rate"] <= TOL
    assert [r["kind"] for r in out["replans"][:2]] == ["before", "start"]
    assert out["replans"][0]["budget"] is None  # inf: made before the motion
    code = main(["simulate", "--robot", "planar_2r", "--start", "0", "0", "--goal", "1.07",
                 "-0.93", "--mass-error", "0.05"])
    text = capsys.readouterr().out
    assert code == 0 and "re-plans:" in text and "landing on planar_2r" in text


def test_cli_simulate_plots_e_p_with_the_replans(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    fig = tmp_path / "ep.png"
    code = main(["simulate", "--robot", "planar_2r", "--start", "0", "0", "--goal", "1.07",
                 "-0.93", "--mass-error", "0.05", "--plot", str(fig)])
    assert code == 0 and fig.stat().st_size > 1000
    assert f"wrote {fig}" in capsys.readouterr().out
    code = main(["simulate", "--robot", "planar_2r", "--start", "0", "0", "--goal", "1.07",
                 "-0.93", "--plot", str(tmp_path / "ep.txt")])
    err = capsys.readouterr().err
    assert code == 2 and ".png" in err and len(err.strip().splitlines()) == 1


def test_tracking_figure_marks_each_instant_once():
    pytest.importorskip("matplotlib")
    from nonholo.plots import figure_tracking_error

    t = np.linspace(0, 1, 11)
    fig = figure_tracking_error({"landing": (t, 0.01 * t)},
                                marks=[(0.0, "start"), (0.5, "identified"), (0.5, "swing c")])
    ax = fig.axes[0]
    assert len(ax.lines) == 1 + 1 + 2  # the curve, the zero line, one line per instant
    labels = [a.get_text() for a in ax.texts]
    assert labels == ["start", "identified, swing c"]


def test_cli_plans_robustly(capsys):
    code = main(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal", "1.65", "-2.8",
                 "--robust", "0.1", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["search"]["method"].startswith("robust over 3 models")
    assert out["check"]["defect"] <= 1e-6
    code = main(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal", "1.65", "-2.8",
                 "--robust", "2"])
    err = capsys.readouterr().err
    assert code == 2 and "--robust" in err


def test_swing_c_is_planned_ahead_from_the_predicted_end_state(arm, monkeypatch):
    """During Swing A the controller predicts (Eq. 4 on its identified model) the passive
    state at the swing's end and plans Swing C from it while the arm moves: the prediction
    matches the simulated truth at the end, the plan made ahead is the one used, its budget
    is the time left in the swing plus the latency, and the arm lands; planned at the end
    instead (lookahead 0), the same case lands too."""
    from nonholo.feedback import LandingController

    seen = []
    after = LandingController._after_swing

    def spy(self, t, theta, dtheta):
        if self._ahead is not None:
            _, theta_p, rate, t_end, *_ = self._ahead
            seen.append((theta[arm.p] - (theta_p + rate * (t - t_end)), dtheta[arm.p] - rate))
        return after(self, t, theta, dtheta)

    monkeypatch.setattr(LandingController, "_after_swing", spy)
    plan = nonholo.plan(arm, [0, 0], (1.46, -2.8))
    sim = simulate(plan, mass_error=0.1, passive_error=-0.05)
    assert landed(sim, plan), (sim.final_error, sim.finished_at)
    ahead = [r for r in sim.replans if r.kind == "swing c ahead"]
    assert ahead and ahead[0].used
    assert "swing c" not in [r.kind for r in sim.replans if r.used]
    latency = Landing().latency
    lead = latency + Landing().ahead_slack  # it starts that long after the swing's end
    assert lead + 0.1 < ahead[0].budget <= lead + Landing().lookahead + 1e-9
    assert seen and max(abs(a) for a, _ in seen) < 5e-3 and max(abs(b) for _, b in seen) < 5e-3
    at_end = simulate(plan, mass_error=0.1, passive_error=-0.05, landing=Landing(lookahead=0))
    assert landed(at_end, plan)
    kinds = [r.kind for r in at_end.replans if r.used]
    assert "swing c" in kinds and "swing c ahead" not in kinds
    assert all(r.budget == latency for r in at_end.replans if r.kind != "before")
    with pytest.raises(nonholo.InputError, match="lookahead"):
        Landing(lookahead=-0.1)


def test_swing_c_is_planned_ahead_when_the_predicted_wait_is_near_the_margin(arm,
                                                                            monkeypatch):
    """A wait predicted just inside ``wait_margin`` can be measured just outside it at the
    swing's end: Swing C is planned ahead then too (unless the predicted wait is within
    AHEAD_WAIT of the margin), so the swing's end re-times it or searches near it instead
    of running the whole search."""
    import nonholo.feedback as feedback
    from nonholo.feedback import LandingController

    waits, nears = [], []
    wait, replan = LandingController._wait, LandingController._replan

    def spy_wait(self, *args):
        out = wait(self, *args)
        waits.append(out[0])
        return out

    def spy_replan(self, theta, rate, *args, near=None, **kw):
        nears.append((self.replans[-1].kind if self.replans else "", near is not None))
        return replan(self, theta, rate, *args, near=near, **kw)

    monkeypatch.setattr(LandingController, "_wait", spy_wait)
    monkeypatch.setattr(LandingController, "_replan", spy_replan)
    plan = nonholo.plan(arm, [0, 0], (0.3, -2.8), optimize_profiles=True)
    sim = simulate(plan, mass_error=-0.1, passive_error=0.05)
    margin = Landing().wait_margin
    # predicted (during the swing) just inside the margin, measured at its end outside it
    assert feedback.AHEAD_WAIT * margin < waits[0] <= margin < waits[1], waits
    assert any(r.kind == "swing c ahead" for r in sim.replans)
    assert "swing c re-timed" in [r.kind for r in sim.replans]
    # any search at the swing's end starts near the plan made ahead (here none is needed)
    at_end = [near for kind, near in nears if kind in ("identified", "swing c re-timed")]
    assert all(at_end)
    assert landed(sim, plan), (sim.final_error, sim.finished_at)
    waits.clear()
    nears.clear()
    monkeypatch.setattr(feedback, "AHEAD_WAIT", 1.0)  # no plan ahead: the whole search
    old = simulate(plan, mass_error=-0.1, passive_error=0.05)
    assert not any(r.kind == "swing c ahead" for r in old.replans)
    assert ("identified", False) in nears


def test_fits_of_a_coarse_encoders_angles_keep_the_landing(arm):
    """A 16-bit encoder: taken as they come, the differenced angles' rates (off by up to
    0.1 rad/s) ruin the identification and the landing (a radian off). The controller told the
    resolution (the default in a simulation with an encoder) fits the angles instead, and
    lands within 5 mrad at rest, with either velocity estimate."""
    plan = nonholo.plan(arm, [0, 0], (1.07, -0.93))
    kw = dict(mass_error=0.05, passive_error=0.05, encoder_resolution=TWO_PI / 2**16)
    raw = simulate(plan, velocity="difference", landing=Landing(resolution=0.0), **kw)
    assert raw.final_error > 0.5
    for velocity in ("difference", "observer"):
        sim = simulate(plan, velocity=velocity, **kw)
        assert sim.final_error <= TOL and sim.final_rate <= TOL, velocity
    with pytest.raises(nonholo.InputError, match="velocity estimate"):
        simulate(plan, velocity="kalman", **kw)


def test_a_hand_over_past_the_swings_end_brakes_instead_of_dividing_by_zero(arm):
    """On a 16-bit encoder's differenced rates taken as they come, Swing B's Eq. 28 hand-over
    can fall where the profile's rate vanishes (the swing's end): the swing brakes to rest
    there (it divided by zero)."""
    plan = nonholo.plan(arm, [0, 0], (3.0, -1.4), scene=None)
    sim = simulate(plan, landing=Landing(resolution=0.0), mass_error=0.05, passive_error=0.05,
                   encoder_resolution=TWO_PI / 2**16)
    assert np.isfinite(sim.samples.tau).all()


def test_the_plan_made_ahead_is_retimed_to_the_measured_passive_state(arm, monkeypatch):
    """At the swing's end the Swing C planned ahead is re-timed (no search) to the measured
    passive state: it starts when the free rotation reaches its start angle, at least the
    latency later, scaled to the measured rate. In the true arm the free rotation keeps
    about that rate (nothing acts on the passive joint; the active joints, held, settle), so
    the re-timed plan starts from the true state to within a few mrad; the arm lands."""
    got = []
    retime = LandingController._retimed

    def spy(self, retiming, t, theta, rate):
        out = retime(self, retiming, t, theta, rate)
        if out is not None:
            got.append((retiming.plan, out, rate))
        return out

    monkeypatch.setattr(LandingController, "_retimed", spy)
    plan = nonholo.plan(arm, [0, 0], (2.3, 1.2))
    runs = []
    for m, e in [(0.05, 0.05), (-0.05, -0.05), (0.10, -0.05), (-0.10, 0.05)]:
        got.clear()
        sim = simulate(plan, mass_error=m, passive_error=e)
        assert landed(sim, plan), (m, e, sim.final_error, sim.finished_at)
        starts = [r.t + r.budget for r in sim.replans if r.kind == "swing c re-timed" and r.used]
        runs += [(sim, *g) for g in got if np.isclose(starts, g[1][1], atol=1e-9).any()]
    assert runs and all(r.budget >= Landing().latency - 1e-12 for sim, *_ in runs
                        for r in sim.replans if r.kind == "swing c re-timed")
    for sim, early, (new, begin, _), rate in runs:
        f = rate / early.start_rate
        assert new.start_rate == pytest.approx(rate) and new.kappa_a / early.kappa_a == \
            pytest.approx(f)
        # the check made ahead, carried scaled: the same angle defect, the residual x f^2
        assert new.check.defect == early.check.defect
        assert new.check.residual_max == pytest.approx(f * f * early.check.residual_max)
        np.testing.assert_array_equal(new.start, early.start)
        k = int(np.argmin(np.abs(sim.samples.t - begin)))
        assert abs(sim.samples.t[k] - begin) <= 1e-3
        # the true passive state where the re-timed plan starts: its start angle and rate
        assert abs(sim.samples.q[k, arm.p] - new.start[arm.p]) < 3e-3
        assert abs(sim.samples.dq[k, arm.p] - new.start_rate) < 3e-3
    with pytest.raises(nonholo.InputError, match="ahead_slack"):
        Landing(ahead_slack=-0.01)


@pytest.mark.parametrize("goal", [(0.3, 2.8), (1.46, -0.93), (2.61, 1.87)])
def test_a_measured_start_is_planned_near_the_plan_made_before(arm, goal):
    """The robust plan (or the nominal one, where the robust one costs too much) is made when
    the controller is, from the plan's start; from a measured start 0.05 rad off it, the loop
    searches about its posture only (robust where it is, exact), and the arm lands."""
    plan = nonholo.plan(arm, [0, 0], goal, scene=None)
    ctrl = LandingController(plan)
    before = ctrl.inner.plan
    robust = bool(np.isfinite(before.search.worst_total))
    assert ctrl.replans[0].kind == "before" and ctrl.replans[0].used
    ctrl.command(0.0, np.array([0.0, 0.05]), np.zeros(2))
    start = ctrl.inner.plan
    assert ctrl.replans[-1].kind == "start" and ctrl.replans[-1].used
    assert "near a seed" in start.search.method
    assert ("robust" in start.search.method) == robust
    assert start.start[arm.p] == pytest.approx(0.05) and nonholo.check.passes(start.check)
    time = (lambda q: q.search.worst_total) if robust else (lambda q: q.durations.total)
    assert time(start) <= Landing().robust_factor * time(before)
    sim = simulate(plan, mass_error=0.05, passive_error=0.05)
    assert landed(sim, plan), (sim.final_error, sim.finished_at)


def test_a_jump_near_the_plan_made_before_or_optimised_profiles_take_the_whole_search(
        arm, monkeypatch):
    """Where the window's worst time is more than robust_factor × the plan's (a passage missed
    on a model: the optimum may lie elsewhere), the whole search decides. With optimised
    profiles (kept near the plan), more than near_factor × already: the family's profiles
    are ranked again near the plan, and the whole search runs only where that is more than
    robust_factor × the plan's."""
    import dataclasses

    import nonholo.planner as planner

    replan, seen, scale, before = planner.replan, [], [100.0], []

    def jumpy(plan, start, **kw):  # noqa: ANN001, ANN202
        out = replan(plan, start, **kw)
        seen.append("reprofile" if kw.get("reprofile") else kw.get("near") is not None)
        if kw.get("near") is not None:
            return dataclasses.replace(out, search=dataclasses.replace(
                out.search, worst_total=scale[0] * out.search.worst_total))
        return out

    def started(plan: nonholo.Plan, factor: float) -> LandingController:
        ctrl = LandingController(plan, landing=Landing(budget=math.inf))  # every refinement
        before[:] = [ctrl.inner.plan]
        seen.clear()
        scale[0] = factor
        ctrl.command(0.0, np.array([0.0, 0.05]), np.zeros(2))
        assert ctrl.replans[-1].kind == "start" and ctrl.replans[-1].used
        return ctrl

    monkeypatch.setattr(planner, "replan", jumpy)
    cfg = Landing()
    assert cfg.near_factor < 1.2 < cfg.robust_factor
    plan = nonholo.plan(arm, [0, 0], (1.46, -0.93), scene=None)
    ctrl = started(plan, 100.0)
    assert seen[0] and not any(seen[1:]) and len(seen) == 3  # near, then nominal and robust
    assert "near a seed" not in ctrl.inner.plan.search.method
    started(plan, 1.2)
    assert seen == [True]  # the cycloid: within robust_factor, kept
    opt = nonholo.plan(arm, [0, 0], (1.46, -0.93), optimize_profiles=True, scene=None)
    ctrl = started(opt, 1.0)
    assert np.isfinite(before[0].search.worst_total)  # robust, its profiles optimised
    assert not all(isinstance(sw.profile, Cycloid) for sw in (before[0].swing_a,
                                                               before[0].swing_b))
    assert seen == [True] and "near a seed" in ctrl.inner.plan.search.method
    now = ctrl.inner.plan
    assert (now.swing_a.profile, now.swing_b.profile) == (
        before[0].swing_a.profile, before[0].swing_b.profile)
    ctrl = started(opt, 1.2)
    assert seen == [True, "reprofile"]  # within robust_factor after the profiles' ranking
    assert "near a seed" in ctrl.inner.plan.search.method
    assert "profile pairings" in ctrl.inner.plan.search.method
    ctrl = started(opt, 100.0)
    assert seen == [True, "reprofile", False, False]
    assert "near a seed" not in ctrl.inner.plan.search.method


def test_where_nothing_passes_near_the_plan_the_controller_runs_the_whole_search_once(
        arm, monkeypatch):
    """The window's search is asked not to fall back by itself (fallback=False): where nothing
    passes there, the controller runs the whole searches, each once, within its budget (the
    nominal one alone where the robust one does not fit; both without a budget)."""
    import nonholo.planner as planner

    replan, seen = planner.replan, []

    def empty_window(plan, start, **kw):  # noqa: ANN001, ANN202
        seen.append(("again" if kw.get("reprofile") else kw.get("near") is not None,
                     kw.get("uncertainty") is not None, kw.get("fallback", True)))
        if kw.get("near") is not None:
            raise nonholo.NoPlanError("nothing in the window")
        return replan(plan, start, **kw)

    for optimise in (False, True):
        plan = nonholo.plan(arm, [0, 0], (1.46, -0.93), optimize_profiles=optimise,
                            scene=None)
        for budget, calls in ((1e-6, [(True, True, False), (False, False, True)]),
                              (math.inf, [(True, True, False), (False, False, True),
                                          (False, True, True)])):
            ctrl = LandingController(plan, landing=Landing(budget=budget))
            assert np.isfinite(ctrl.inner.plan.search.worst_total)  # the robust plan
            monkeypatch.setattr(planner, "replan", empty_window)
            seen.clear()
            ctrl.command(0.0, np.array([0.0, 0.05]), np.zeros(2))
            monkeypatch.setattr(planner, "replan", replan)
            assert seen == calls, (optimise, budget)
            assert ctrl.replans[-1].kind == "start" and ctrl.replans[-1].used
            assert not ctrl.inner.plan.search.near
            assert nonholo.check.passes(ctrl.inner.plan.check)


def test_replan_without_fallback_raises_where_nothing_passes_near_the_seed(arm, monkeypatch):
    """replan(near=, fallback=False): the window's refusal, not the whole search."""
    import nonholo.planner as planner

    plan = nonholo.plan(arm, [0, 0], (1.46, -0.93), scene=None)
    search, calls = planner.search, []

    def window_fails(problem, options, family=None, near=None):  # noqa: ANN001, ANN202
        calls.append(near is not None)
        if near is not None:
            raise nonholo.NoPlanError("nothing in the window")
        return search(problem, options, family, near=near)

    monkeypatch.setattr(planner, "search", window_fails)
    with pytest.raises(nonholo.NoPlanError, match="nothing in the window"):
        nonholo.replan(plan, [0.0, 0.05], near=plan, fallback=False)
    assert calls == [True]
    calls.clear()
    assert not nonholo.replan(plan, [0.0, 0.05], near=plan).search.near  # the whole search
    assert calls == [True, False]
    with pytest.raises(nonholo.InputError, match="fallback"):
        nonholo.replan(plan, [0.0, 0.05], near=plan, fallback="no")


def test_the_plan_from_a_measured_start_keeps_to_its_budget(arm, monkeypatch):
    """With a budget nothing fits in, the whole robust search does not run: where the window
    jumps beyond robust_factor × the plan's, the whole nominal search alone runs, and the
    window's robust plan is kept unless it costs more than robust_factor × the nominal one's
    time. Ranking the profiles again is not bounded."""
    import dataclasses

    import nonholo.planner as planner

    replan, seen, scale = planner.replan, [], [1.0]

    def jumpy(plan, start, **kw):  # noqa: ANN001, ANN202
        out = replan(plan, start, **kw)
        seen.append(("again" if kw.get("reprofile") else kw.get("near") is not None,
                     kw.get("uncertainty") is not None))
        if kw.get("near") is not None:
            return dataclasses.replace(out, search=dataclasses.replace(
                out.search, worst_total=scale[0] * out.search.worst_total))
        return out

    tight = Landing(budget=1e-6)
    opt = nonholo.plan(arm, [0, 0], (1.46, -0.93), optimize_profiles=True, scene=None)
    monkeypatch.setattr(planner, "replan", jumpy)

    def started(factor: float) -> tuple[nonholo.Plan, nonholo.Plan]:
        ctrl = LandingController(opt, landing=tight)
        before = ctrl.inner.plan
        assert np.isfinite(before.search.worst_total)
        assert not all(isinstance(sw.profile, Cycloid)
                       for sw in (before.swing_a, before.swing_b))
        seen.clear()
        scale[0] = factor
        ctrl.command(0.0, np.array([0.0, 0.05]), np.zeros(2))
        start = ctrl.inner.plan
        assert ctrl.replans[-1].kind == "start" and ctrl.replans[-1].used
        assert nonholo.check.passes(start.check) and start.start[arm.p] == pytest.approx(0.05)
        return before, start

    for factor, calls in ((1.2, [(True, True), ("again", True)]),
                          (100.0, [(True, True), ("again", True), (False, False)])):
        before, start = started(factor)
        assert seen == calls, factor
        if factor == 1.2:  # near the plan's posture, the profiles ranked again there
            assert start.search.near and "profile pairings" in start.search.method
        else:  # 100 × the nominal plan's time: the nominal plan
            assert not start.search.near and not np.isfinite(start.search.worst_total)


@pytest.mark.parametrize("budget", [0.0, -1.0, float("nan"), "fast", True])
def test_a_budget_that_is_no_positive_wall_time_is_refused(budget):
    with pytest.raises(nonholo.InputError, match="Landing.budget"):
        Landing(budget=budget)


def test_a_nominal_plan_made_before_is_refined_within_the_budget_too(arm, monkeypatch):
    """The plan made before is the nominal one (its robust one too slow): where the window's
    plan from the measured start jumps, a tight budget runs the whole nominal search alone
    (not the robust one) and takes the shorter of the two; where that finds nothing, the
    window's plan."""
    import dataclasses

    import nonholo.planner as planner
    from nonholo.results import Durations

    replan, seen, whole_fails = planner.replan, [], [False]

    def jumpy(plan, start, **kw):  # noqa: ANN001, ANN202
        seen.append((kw.get("near") is not None, kw.get("uncertainty") is not None))
        if kw.get("near") is None and whole_fails[0]:
            raise nonholo.NoPlanError("nothing anywhere")
        out = replan(plan, start, **kw)
        if kw.get("near") is not None:  # 100 × slower: beyond robust_factor
            d = out.durations
            return dataclasses.replace(out, durations=Durations(
                100 * d.swing_a, 100 * d.free, 100 * d.swing_b))
        return out

    tight = Landing(budget=1e-6, robust_factor=1.0)  # the robust plan never taken
    plan = nonholo.plan(arm, [0, 0], (1.46, -0.93), scene=None)
    for fails in (False, True):
        ctrl = LandingController(plan, landing=tight)
        assert not np.isfinite(ctrl.inner.plan.search.worst_total)  # nominal
        monkeypatch.setattr(planner, "replan", jumpy)
        seen.clear()
        whole_fails[0] = fails
        ctrl.command(0.0, np.array([0.0, 0.05]), np.zeros(2))
        monkeypatch.setattr(planner, "replan", replan)
        assert seen == [(True, False), (False, False)], fails
        start = ctrl.inner.plan
        assert ctrl.replans[-1].kind == "start" and ctrl.replans[-1].used
        assert start.search.near == fails  # the whole search's plan, or the window's
        assert start.start[arm.p] == pytest.approx(0.05)


def test_the_simulation_runs_long_enough_for_each_plan_the_controller_goes_on_with(
        arm, monkeypatch):
    """By default the simulation allows 3 × the plan's total + 5 s, and with the landing
    controller as long again after the start of each plan it goes on with (a long
    corrective motion is not cut off); a max_time given is kept."""
    plan = nonholo.plan(arm, [0, 0], (0.524, 1.571), scene=None)
    total = plan.durations.total
    # A controller that never finishes, its motion said to start 2 s in.
    monkeypatch.setattr(LandingController, "finished", property(lambda self: False))
    monkeypatch.setattr(LandingController, "motion", property(lambda self: (2.0, plan)))
    t_end = simulate(plan).samples.t[-1]
    assert t_end == pytest.approx(2.0 + 3.0 * total + 5.0, abs=2e-3)
    assert simulate(plan, max_time=1.0).samples.t[-1] == pytest.approx(1.0, abs=2e-3)
    t_end = simulate(plan, "feedback").samples.t[-1]  # Sec. 4: the plan's allowance alone
    assert t_end <= 3.0 * total + 5.0 + 2e-3
