"""The fast check (nonholo.check) against tight references, the replay rate, and start-up.

The check re-simulates a plan by forward dynamics (Pinocchio ABA, nothing of Eq. 8): its
multiple-shooting defects tell exactness, its transition matrices sensitivity. Here it is held
against slow, tight references: one DOP853 simulation of the whole plan (rtol 1e-13) and each
segment by DOP853, and its estimate of what a replay of sampled torques misses against such a
replay itself.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from helpers import run_cli
from scipy.integrate import solve_ivp

import nonholo
from nonholo.check import reference, reference_defects, verify
from nonholo.constants import PAPER_GOAL, PAPER_START

CASES = {
    "fig5": (dict(robot="planar_2r", passive="joint2"), list(PAPER_START), list(PAPER_GOAL)),
    "planar_3r": (dict(robot="planar_3r"), [0.0, 0.0, 0.0], [0.6, -0.4, 1.2]),
    "ur5": (dict(robot="ur5", passive="elbow_joint", gravity=False), [0.0] * 6,
            [0.4, -0.3, 1.0, 0.2, -0.2, 0.1]),
}


@pytest.fixture(scope="module", params=list(CASES))
def planned(request) -> nonholo.Plan:
    kw, start, goal = CASES[request.param]
    # scene=None: the UR5's zero posture lies on the table (its wrist below the floor), and
    # these tests are about the check, not collisions
    return nonholo.plan(nonholo.load(**kw), start, goal, scene=None)


def test_fast_check_agrees_with_a_tight_reference_simulation(planned) -> None:
    """Where the fast check says an open-loop replay of the plan's torques ends, against one
    DOP853 simulation of the whole plan at rtol 1e-13: within 1e-7 rad."""
    c = planned.check
    err, rate = reference(planned)
    assert abs(c.final_error - err) <= 1e-7, (c, err)
    assert abs(c.final_rate - rate) <= 1e-6, (c, rate)
    assert c.final_error <= 1e-5 and not c.sensitive  # these three land open loop


def test_defects_agree_with_segments_re_simulated_by_dop853(planned) -> None:
    """The defects themselves: each segment re-simulated by DOP853 from the plan's state lands
    where the check's RK4 says, to well below the exactness bar (1e-6 rad)."""
    c = planned.check
    ref_q, ref_v = reference_defects(planned)
    assert ref_q <= 1e-6 and c.defect <= 1e-6
    assert abs(c.defect - ref_q) <= 1e-8, (c.defect, ref_q)
    assert abs(c.defect_rate - ref_v) <= 2e-7, (c.defect_rate, ref_v)


def test_a_plan_with_a_wrong_swing_is_not_exact(paper_plan) -> None:
    """The check has teeth: Swing B scaled 1 % off Eq. 11 breaks the dynamics, and the
    defects (not only the end) say so."""
    import dataclasses

    kb = paper_plan.kappa_b * 1.01
    bad = dataclasses.replace(paper_plan, kappa_b=kb, durations=nonholo.Durations(
        paper_plan.durations.swing_a, paper_plan.durations.free, 1.0 / kb))
    c = verify(bad)
    assert c.defect > 1e-4 or c.defect_rate > 1e-3, c
    assert not nonholo.check.passes(c)


def test_a_wrong_free_rotation_is_not_exact(paper_plan) -> None:
    """The free rotation's longer segments keep their teeth: its rate 0.1 % off breaks the
    joining of the phases, and the defects say so."""
    import dataclasses

    bad = dataclasses.replace(paper_plan, passive_rate=paper_plan.passive_rate * 1.001)
    c = verify(bad, sensitivity=False)
    assert not nonholo.check.passes(c), c
    assert nonholo.check.passes(verify(paper_plan, sensitivity=False))


@pytest.mark.parametrize("factor", [0.25, 2.0])
def test_a_plan_slowed_or_sped_up_is_checked_alike_in_its_path_coordinate(paper_plan, factor):
    """A swing at κ is the one at κ = 1 in scaled time: the swings are cut into the same
    segments in s and their limits read at the same s, so a fresh check of the plan ``factor``
    times as fast finds the original's defects (rad; the rates × f) however slow its swings,
    and its sampled limit excess is the one the original's samples carry (no fixed rate in
    time: a slow plan costs no more to check)."""
    from nonholo.check import SEGMENT_FREE, _LimitSamples, _segments, limit_excess

    fast = paper_plan.scaled(factor)
    base, fresh = verify(paper_plan, sensitivity=False), verify(fast, sensitivity=False)
    d = paper_plan.durations
    free = int(np.ceil(d.free / SEGMENT_FREE - 1e-9))
    # the swings' segments are the same whatever the factor; the free rotation's by its length
    assert fresh.segments - int(np.ceil(d.free / factor / SEGMENT_FREE - 1e-9)) \
        == base.segments - free
    assert len(_segments(fast)) == fresh.segments + 1
    assert fresh.defect == pytest.approx(base.defect, rel=1e-6)
    assert fresh.defect_rate == pytest.approx(factor * base.defect_rate, rel=1e-6)
    assert limit_excess(fast)[0] == pytest.approx(_LimitSamples(paper_plan).excess(factor)[0],
                                                  rel=1e-9)


def test_exactness_alone_gives_the_same_defects_and_no_sensitivity(planned, paper_plan) -> None:
    """``sensitivity=False`` (a closed loop's re-plans): the same multiple shooting, so the
    same defects and residual; the sensitivity fields are NaN, not a stale or made-up value;
    and it still refuses a plan that breaks the dynamics."""
    import dataclasses

    full, alone = verify(planned), verify(planned, sensitivity=False)
    assert alone.defect == pytest.approx(full.defect, rel=1e-9, abs=1e-15)
    assert alone.defect_rate == pytest.approx(full.defect_rate, rel=1e-9, abs=1e-15)
    assert alone.residual_max == full.residual_max and alone.segments == full.segments
    for name in ("final_error", "final_rate", "amplification", "replay_error"):
        assert np.isnan(getattr(alone, name)) and np.isfinite(getattr(full, name))
    assert alone.sensitive is None and full.sensitive in (True, False)  # unknown, not "no"
    assert alone.summary()["sensitive"] is None
    kb = paper_plan.kappa_b * 1.01
    bad = dataclasses.replace(paper_plan, kappa_b=kb, durations=nonholo.Durations(
        paper_plan.durations.swing_a, paper_plan.durations.free, 1.0 / kb))
    assert not nonholo.check.passes(verify(bad, sensitivity=False))


def _replay_of_file(plan: nonholo.Plan, rate: float) -> float:
    """A replay of the torques sampled at ``rate`` Hz, linear between samples, by DOP853 step
    by step between samples: max |θ(T) − goal| (rad)."""
    r = plan.robot
    smp = plan.sample_rate(rate)
    y = np.concatenate([plan.start, np.zeros(r.n)])
    for k in range(smp.t.size - 1):
        t0, t1 = smp.t[k], smp.t[k + 1]
        a, b = smp.tau[k], smp.tau[k + 1]

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            tau = a + (t - t0) / (t1 - t0) * (b - a)
            return np.concatenate([x[r.n:], r.forward_dynamics(x[:r.n], x[r.n:], tau)])

        y = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    return float(np.abs(y[:r.n] - plan.goal_unwrapped).max())


def test_replay_error_at_a_rate_matches_a_replay_of_the_sampled_torques(paper_plan) -> None:
    """What the check says a file's torques miss by at 250 Hz, against a replay of exactly
    those torques; a faster file misses by less."""
    slow, fast = verify(paper_plan, rate=250.0), verify(paper_plan, rate=4000.0)
    actual = _replay_of_file(paper_plan, 250.0)
    assert actual > 1e-5  # the sampling matters at this rate
    assert slow.replay_error == pytest.approx(actual, rel=0.3), (slow.replay_error, actual)
    assert fast.replay_error < 0.1 * slow.replay_error


def test_cli_reports_exactness_sensitivity_and_the_files_rate(tmp_path, capfd) -> None:
    out = tmp_path / "p.csv"
    code, text, _ = run_cli(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal",
                             "0.524", "1.571", "--rate", "250", "--out", str(out), "--json"],
                            capfd)
    assert code == 0
    c = json.loads(text)["check"]
    assert c["replay_rate"] == 250.0 and c["defect"] <= 1e-6 and c["sensitive"] is False
    assert c["amplification"] > 1.0 and c["replay_error"] > 1e-5
    t = np.loadtxt(out, delimiter=",", skiprows=1)[:, 0]
    np.testing.assert_allclose(np.diff(t)[:-1], 1 / 250.0, rtol=1e-9)
    code, text, _ = run_cli(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal",
                             "0.524", "1.571"], capfd)
    assert code == 0 and "open loop" in text and "grows" in text and "1000 Hz" in text


def test_cli_rate_must_be_positive(capfd) -> None:
    code, out, err = run_cli(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal",
                              "0.5", "1", "--rate", "0"], capfd)
    assert code == 2 and "--rate" in err and out == ""


@pytest.mark.parametrize("code, absent", [
    ("import nonholo", ("scipy", "pinocchio", "meshcat", "matplotlib", "yourdfpy")),
    ("import nonholo; nonholo.plan", ("scipy", "meshcat", "matplotlib", "yourdfpy",
                                      "example_robot_data")),
    ("import sys; sys.argv = ['nonholo', '--help']\n"
     "import nonholo.cli\ntry:\n    nonholo.cli.main()\nexcept SystemExit:\n    pass",
     ("scipy", "pinocchio", "meshcat", "matplotlib", "yourdfpy")),
])
def test_start_up_imports_only_what_is_used(code, absent, tmp_path) -> None:
    """The heavy parts are imported where they are used: not by ``import nonholo``, not by
    the planner's import, not by ``nonholo --help``. (Run outside the checkout, so that the
    installed package is the one imported.)"""
    probe = code + ("\nimport sys\nprint('LOADED:', sorted(m for m in %r if m in sys.modules))"
                    % (absent,))
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "LOADED: []", res.stdout


def test_a_planar_plan_through_the_cli_imports_no_scipy(tmp_path) -> None:
    """Fig. 5 through the CLI, check included, needs neither scipy nor yourdfpy."""
    probe = ("import sys; sys.argv = ['nonholo', 'plan', '--robot', 'planar_2r', '--start', "
             "'0', '0', '--goal', '0.524', '1.571', '--json']\nimport nonholo.cli\n"
             "code = nonholo.cli.main()\n"
             "print(code, [m for m in ('scipy', 'yourdfpy', 'meshcat') if m in sys.modules])")
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "0 []", res.stdout
