"""The ``nonholo`` command line: every refusal (exit code 2, one line on stderr naming the
problem, no traceback, nothing on stdout) and the happy path of ``nonholo plan``.

Most cases call :func:`nonholo.cli.main` in-process (fast); a few run the real console script
to show the same from a real process. The paper's example is planned twice in this file
(``--json --out .npz``, then the table with ``--out .csv``), about 3 s each.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import nonholo.cli as cli
from nonholo.cli import build_parser, main
from helpers import _joint, _link, assert_one_line_refusal, console, two_link
from helpers import run_cli as run
from helpers import write_urdf as _write_urdf

SHIPPED_2R = Path(__file__).resolve().parents[1] / "urdf" / "planar_2r.urdf"
PAPER_START = ["0", "0"]
PAPER_GOAL = ["0.524", "1.571"]
ZEROS6 = ["0"] * 6
OTHER6 = ["0", "0.5", "0", "0", "0", "0"]


# ----------------------------------------------------------------------------- URDF builders
# Chains from helpers.py, written to files.

def write_urdf(tmp_path: Path, name: str, body: str) -> str:
    return str(_write_urdf(tmp_path, name, body))


URDFS = {
    "not_xml": lambda: '<robot name="x"><link name="a"></robot',
    "not_robot": lambda: '<?xml version="1.0"?>\n<sdf version="1.6"><model name="m"/></sdf>\n',
}


def urdf_file(tmp_path: Path, kind: str) -> str:
    """Write one of the test robots to ``tmp_path`` and return its path."""
    if kind in URDFS:
        path = tmp_path / f"{kind}.urdf"
        path.write_text(URDFS[kind]())
        return str(path)
    bodies = {
        "floating": (_joint("base_float", "floating", "base_link", "l0") + _link("l0")
                     + two_link(parent1="l0")),
        "planar": two_link() + _joint("slide", "planar", "l2", "l3", origin="0.3 0 0")
                  + _link("l3"),
        "prismatic": two_link("prismatic", axis2="1 0 0"),
        "com_on_axis": two_link(com2="0 0 0"),
        "mimic": two_link() + _joint("j3", "continuous", "l2", "l3", origin="0.3 0 0",
                                     extra='<mimic joint="j1" multiplier="1" offset="0"/>')
                 + _link("l3"),
        "all_active": two_link(effort2=100.0),
        "orphan": (_joint("j1", "continuous", "nolink", "l1") + _link("l1")
                   + _joint("j2", "continuous", "l1", "l2", origin="0.3 0 0", effort=0)
                   + _link("l2")),
    }
    return write_urdf(tmp_path, kind, bodies[kind])


# ----------------------------------------------------------------------------- helpers

def plan_args(*rest: str, robot: str = "planar_2r", start=PAPER_START, goal=PAPER_GOAL
              ) -> list[str]:
    return ["plan", "--robot", robot, "--start", *start, "--goal", *goal, *rest]


def urdf_args(path: str, *rest: str, start=PAPER_START, goal=PAPER_GOAL) -> list[str]:
    return ["plan", "--urdf", path, "--start", *start, "--goal", *goal, *rest]


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make loading and planning fail the test: a refusal must come before either."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the CLI loaded a robot or planned before refusing")

    import nonholo.planner

    monkeypatch.setattr(cli, "load", forbidden)
    monkeypatch.setattr(nonholo.planner, "plan", forbidden)  # the CLI imports it when it plans


# ----------------------------------------------------------------------------- refusals, in-process

REFUSALS = [
    pytest.param(lambda t: plan_args(robot="nosuchrobot"),
                 ("unknown robot 'nosuchrobot'", "planar_2r"), id="unknown-robot"),
    pytest.param(lambda t: plan_args("--passive", "elbow"),
                 ("no joint 'elbow'", "joint1, joint2"), id="unknown-passive-joint"),
    pytest.param(lambda t: plan_args(start=["0", "0", "0"]),
                 ("start: expected 2 angles", "got 3"), id="start-3-angles"),
    pytest.param(lambda t: plan_args(goal=["1"]),
                 ("goal: expected 2 angles", "got 1"), id="goal-1-angle"),
    pytest.param(lambda t: plan_args(goal=["nan", "1"]),
                 ("goal:", "finite", "nan"), id="goal-nan"),
    pytest.param(lambda t: plan_args(start=["0", "inf"]),
                 ("start:", "finite", "inf"), id="start-inf"),
    pytest.param(lambda t: urdf_args(str(t / "missing.urdf")),
                 ("URDF file not found", "missing.urdf"), id="missing-urdf"),
    pytest.param(lambda t: urdf_args(urdf_file(t, "not_xml"), "--passive", "j2"),
                 ("not_xml.urdf", "not valid XML"), id="urdf-not-xml"),
    pytest.param(lambda t: urdf_args(urdf_file(t, "not_robot"), "--passive", "j2"),
                 ("not_robot.urdf", "not a URDF", "<sdf>"), id="urdf-root-not-robot"),
    pytest.param(lambda t: urdf_args(urdf_file(t, "floating")),
                 ("'base_float'", "floating"), id="floating-joint"),
    pytest.param(lambda t: urdf_args(urdf_file(t, "planar")),
                 ("'slide'", "planar joint"), id="planar-joint"),
    pytest.param(lambda t: urdf_args(urdf_file(t, "prismatic"), "--passive", "j2"),
                 ("passive joint 'j2' is prismatic", "revolute"), id="prismatic-passive"),
    pytest.param(lambda t: plan_args("--passive", "shoulder_pan_joint", "--gravity", "off",
                                     robot="ur5", start=ZEROS6, goal=OTHER6),
                 ("'shoulder_pan_joint'", "integrable"), id="integrable-ur5-pan"),
    pytest.param(lambda t: urdf_args(urdf_file(t, "com_on_axis")),
                 ("'j2'", "integrable", "centre of mass"), id="integrable-com-on-axis"),
    pytest.param(lambda t: plan_args("--passive", "shoulder_lift_joint", robot="ur5",
                                     start=ZEROS6, goal=OTHER6),
                 ("gravity exerts", "'shoulder_lift_joint'", "--gravity off"),
                 id="gravity-on-passive-shoulder-lift"),
    pytest.param(lambda t: plan_args("--passive", "elbow_joint", "--gravity", "on", robot="ur5",
                                     start=ZEROS6, goal=OTHER6),
                 ("gravity exerts", "'elbow_joint'", "--gravity off"),
                 id="gravity-on-passive-elbow"),
    pytest.param(lambda t: plan_args("--max-acc", "0"),
                 ("acceleration limits must be positive and finite", "0.0"), id="max-acc-0"),
    pytest.param(lambda t: plan_args("--max-acc", "-12.5"),
                 ("positive and finite", "-12.5"), id="max-acc-negative"),
    pytest.param(lambda t: plan_args("--max-acc", "nan"),
                 ("positive and finite", "nan"), id="max-acc-nan"),
    pytest.param(lambda t: plan_args("--max-acc", "1", "2"),
                 ("acceleration limit", "joint1", "got 2"), id="max-acc-count"),
    pytest.param(lambda t: plan_args(start=PAPER_GOAL, goal=PAPER_GOAL),
                 ("start equals goal",), id="start-equals-goal"),
    pytest.param(lambda t: urdf_args(urdf_file(t, "mimic")),
                 ("'j3' mimics 'j1'", "mimic joints are not supported"), id="mimic-joint"),
    pytest.param(lambda t: urdf_args(urdf_file(t, "all_active")),
                 ("all_active.urdf", "name the passive joint", "--passive", 'effort="0"'),
                 id="no-passive-declared"),
    pytest.param(lambda t: plan_args(robot="ur5", start=ZEROS6, goal=OTHER6),
                 ("name the passive joint", "--passive"), id="ur5-no-passive"),
    pytest.param(lambda t: plan_args("--steps", "0"),
                 ("--steps", "at least 1"), id="rk4-steps-0"),
    pytest.param(lambda t: plan_args("--integrator", "adaptive", "--tol", "0"),
                 ("--tol", "positive"), id="adaptive-tol-0"),
    pytest.param(lambda t: plan_args("--steps", "64", "--search", "grid",
                                     goal=["-0.01", "0.01"]),
                 ("no intermediate posture", "sign condition"), id="no-plan"),
    pytest.param(lambda t: plan_args("--steps", "8"),
                 ("fails its own check", "--steps"), id="plan-fails-its-check"),
    pytest.param(lambda t: ["simulate", *plan_args("--mass-error", "0.1", "0.1", "0.1")[1:]],
                 ("--mass-error", "one value", "or 2 values", "joint1, joint2", "got 3"),
                 id="simulate-mass-error-count"),
    pytest.param(lambda t: ["simulate", *plan_args("--com-error", "0.01")[1:]],
                 ("--com-error", "X Y Z", "or 6 values", "got 1"), id="simulate-com-error-count"),
    pytest.param(lambda t: ["simulate", *plan_args("--inertia-error", "0", "-1")[1:]],
                 ("--inertia-error", "greater than -1"), id="simulate-inertia-error-minus-1"),
    pytest.param(lambda t: ["play", *plan_args("--simulate", "landing", "--mass-error",
                                               "nan")[1:]],
                 ("--mass-error", "finite"), id="play-mass-error-nan"),
    pytest.param(lambda t: ["play", *plan_args("--simulate", "--encoder", "-1e-4")[1:]],
                 ("--encoder", "not be negative"), id="play-encoder-negative"),
    pytest.param(lambda t: ["play", *plan_args("--com-error", "0", "0", "0.01")[1:]],
                 ("--com-error", "add --simulate"), id="play-errors-without-simulate"),
]


@pytest.mark.parametrize("make_argv, needles", REFUSALS)
def test_refusal(make_argv, needles, tmp_path: Path, capfd) -> None:
    code, out, err = run(make_argv(tmp_path), capfd)
    assert_one_line_refusal(code, out, err, *needles)


def test_refusal_urdf_with_missing_link_is_one_line(tmp_path: Path, capfd) -> None:
    code, out, err = run(urdf_args(urdf_file(tmp_path, "orphan")), capfd)
    assert_one_line_refusal(code, out, err, "nolink")


@pytest.mark.parametrize("passive", ["shoulder_lift_joint", "elbow_joint"])
def test_gravity_off_lets_the_passive_joint_load(passive: str, capfd) -> None:
    # With gravity off the robot loads: the refusal is then the (later) start == goal one.
    argv = plan_args("--passive", passive, "--gravity", "off", robot="ur5",
                     start=ZEROS6, goal=ZEROS6)
    code, out, err = run(argv, capfd)
    line = assert_one_line_refusal(code, out, err, "start equals goal")
    assert "gravity" not in line


def test_planar_2r_urdf_needs_no_passive(capfd) -> None:
    # joint2 carries effort="0": the file loads without --passive (refused later, at the limit)
    for argv in (urdf_args(str(SHIPPED_2R), "--max-acc", "0"), plan_args("--max-acc", "0")):
        code, out, err = run(argv, capfd)
        assert_one_line_refusal(code, out, err, "acceleration limits must be positive")


@pytest.mark.parametrize("target, needles", [
    ("/nonexistent/dir/x.npz", ("/nonexistent/dir", "does not exist")),
    ("{tmp}/x.txt", ("x.txt", ".npz or .csv")),
    ("{tmp}/x", (".npz or .csv",)),
    ("{tmp}/missing/x.csv", ("missing", "does not exist")),
    ("{tmp}/is_a_dir.npz", ("is a folder",)),
])
def test_bad_output_path_refused_before_loading_or_planning(
        target: str, needles, tmp_path: Path, capfd, no_work) -> None:
    (tmp_path / "is_a_dir.npz").mkdir()
    out_path = target.format(tmp=tmp_path)
    before = sorted(tmp_path.rglob("*"))
    code, out, err = run(plan_args("--out", out_path), capfd)
    assert_one_line_refusal(code, out, err, *needles)
    assert sorted(tmp_path.rglob("*")) == before  # nothing written
    assert not Path(out_path).is_file()


def test_bad_output_path_wins_over_a_bad_robot(tmp_path: Path, capfd) -> None:
    # Unpatched: the output path is checked first, so its refusal is the one reported.
    code, out, err = run(plan_args("--out", str(tmp_path / "x.txt"), robot="nosuchrobot"),
                         capfd)
    line = assert_one_line_refusal(code, out, err, ".npz or .csv")
    assert "nosuchrobot" not in line
    assert not (tmp_path / "x.txt").exists()


def test_failed_plan_writes_no_output(tmp_path: Path, capfd) -> None:
    target = tmp_path / "x.npz"
    code, out, err = run(plan_args("--out", str(target), goal=["nan", "1"]), capfd)
    assert_one_line_refusal(code, out, err, "finite")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- argparse refusals

@pytest.mark.parametrize("argv, needle", [
    ([], "required"),
    (["fly"], "invalid choice"),
    (["plan", "--robot", "planar_2r", "--start", "0", "0"], "--goal"),
    (["plan", "--start", "0", "0", "--goal", "0", "1"], "--urdf"),
    (plan_args() + ["--urdf", "x.urdf"], "not allowed with"),
    (plan_args(start=["zero", "0"]), "invalid float value"),
    (plan_args("--max-acc", "fast"), "invalid float value"),
    (plan_args("--gravity", "maybe"), "invalid choice"),
])
def test_usage_errors_are_one_line(argv, needle, capfd) -> None:
    with pytest.raises(SystemExit) as info:
        main(argv)
    out, err = capfd.readouterr()
    assert_one_line_refusal(info.value.code, out, err, needle,
                            prefix=("nonholo: error: ", "nonholo plan: error: "))


def test_parser_accepts_negative_angles() -> None:
    args = build_parser().parse_args(plan_args(start=["-1", "0"], goal=["-0.5", "-.25"]))
    assert args.start == [-1.0, 0.0] and args.goal == [-0.5, -0.25]
    assert args.gravity == "on" and args.max_acc == [4 * math.pi]


def test_parser_accepts_negative_angles_in_exponent_notation(capfd) -> None:
    # a finite angle: the run must get past the parser (here to the start == goal refusal)
    code, out, err = run(plan_args(start=["-1e-3", "0"], goal=["-1e-3", "0"]), capfd)
    assert_one_line_refusal(code, out, err, "start equals goal")


def test_minus_inf_angle_is_refused_as_not_finite(capfd) -> None:
    code, out, err = run(plan_args(goal=["-inf", "1"]), capfd)
    assert_one_line_refusal(code, out, err, "goal:", "finite", "-inf")


# ----------------------------------------------------------------------------- real processes

PROCESS_CASES = {
    "unknown-robot": (plan_args(robot="nosuchrobot"), ("unknown robot 'nosuchrobot'",)),
    "goal-nan": (plan_args(goal=["nan", "1"]), ("goal:", "finite", "nan")),
    "out-folder-missing": (plan_args("--out", "/nonexistent/dir/x.npz", robot="nosuchrobot"),
                           ("/nonexistent/dir", "does not exist")),
    "gravity-on-passive": (plan_args("--passive", "elbow_joint", robot="ur5",
                                     start=ZEROS6, goal=OTHER6),
                           ("gravity exerts", "'elbow_joint'")),
}


@pytest.fixture(scope="module")
def processes(tmp_path_factory) -> dict[str, subprocess.CompletedProcess]:
    """Run every PROCESS_CASES command line as a real process, all at once."""
    cwd = tmp_path_factory.mktemp("cli_processes")
    procs = {name: subprocess.Popen(console() + argv, cwd=cwd, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
             for name, (argv, _) in PROCESS_CASES.items()}
    done = {}
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=120)
        done[name] = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    assert list(cwd.iterdir()) == []  # no process wrote anything
    return done


@pytest.mark.parametrize("name", list(PROCESS_CASES))
def test_real_process_refusal(name: str, processes) -> None:
    res = processes[name]
    assert_one_line_refusal(res.returncode, res.stdout, res.stderr, *PROCESS_CASES[name][1])


def test_real_process_bad_output_path_is_checked_first(processes) -> None:
    assert "nosuchrobot" not in processes["out-folder-missing"].stderr


# ----------------------------------------------------------------------------- happy path

@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """`nonholo plan` on the paper's example with --json --out x.npz (one planning)."""
    folder = tmp_path_factory.mktemp("paper_npz")
    target = folder / "x.npz"
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(plan_args("--passive", "joint2", "--json", "--out", str(target)))
    return code, out.getvalue(), err.getvalue(), target


@pytest.fixture(scope="module")
def summary(paper_run) -> dict:
    code, out, err, _ = paper_run
    assert code == 0, err
    assert err == ""
    assert out.count("\n") == 1  # one JSON object on one line
    return json.loads(out)


@pytest.fixture(scope="module")
def npz(paper_run) -> dict[str, np.ndarray]:
    target = paper_run[3]
    assert target.is_file()
    with np.load(target) as data:
        return {k: data[k] for k in data.files}


def test_json_keys(summary) -> None:
    for key in ("intermediate", "durations", "kappa", "passive_rate", "check"):
        assert key in summary
    assert isinstance(summary["intermediate"], list) and len(summary["intermediate"]) == 1
    assert set(summary["durations"]) == {"swing_a", "free", "swing_b", "total"}
    assert set(summary["kappa"]) == {"a", "b"}
    assert {"residual_max", "final_error"} <= set(summary["check"])
    assert isinstance(summary["passive_rate"], float)
    assert summary["joints"] == ["joint1", "joint2"] and summary["passive"] == "joint2"
    assert summary["start"] == [0.0, 0.0] and summary["goal"] == [0.524, 1.571]


def test_json_values(summary) -> None:
    d = summary["durations"]
    assert all(math.isfinite(v) and v >= 0 for v in d.values())
    assert d["swing_a"] + d["free"] + d["swing_b"] == pytest.approx(d["total"], abs=1e-12)
    assert summary["kappa"]["a"] > 0 and summary["kappa"]["b"] > 0
    assert d["swing_a"] == pytest.approx(1 / summary["kappa"]["a"], rel=1e-9)
    assert d["swing_b"] == pytest.approx(1 / summary["kappa"]["b"], rel=1e-9)
    assert summary["passive_rate"] != 0
    # the paper's Fig. 5: total 2.615 s, intermediate -0.541 rad (refined: a little better)
    assert 2.5 < d["total"] <= 2.62
    assert summary["intermediate"][0] == pytest.approx(-0.541, abs=0.03)
    assert 0 <= summary["check"]["residual_max"] < 1e-4
    assert 0 <= summary["check"]["final_error"] < 1e-4


def test_npz_arrays(npz, summary) -> None:
    assert {"t", "q", "dq", "ddq", "tau"} <= set(npz)
    t = npz["t"]
    m = len(t)
    for key in ("q", "dq", "ddq", "tau"):
        assert npz[key].shape == (m, 2), key
        assert np.all(np.isfinite(npz[key])), key
    total = summary["durations"]["total"]
    assert t[0] == 0.0
    assert t[-1] == pytest.approx(total, abs=1e-12)
    assert m in (math.floor(total * 1000) + 1, math.floor(total * 1000) + 2)
    step = np.diff(t)
    np.testing.assert_allclose(step[:-1], 1e-3, rtol=0, atol=1e-12)
    assert 0 < step[-1] <= 1e-3 + 1e-12


def test_npz_starts_and_ends_at_rest(npz, summary) -> None:
    q, dq = npz["q"], npz["dq"]
    np.testing.assert_allclose(q[0], summary["start"], atol=1e-12)
    goal = np.array(summary["goal"])
    assert abs(q[-1, 0] - goal[0]) < 1e-6
    wrapped = math.remainder(q[-1, 1] - goal[1], 2 * math.pi)  # passive angle modulo 2π
    assert abs(wrapped) < 1e-6
    assert np.abs(dq[0]).max() < 1e-9 and np.abs(dq[-1]).max() < 1e-9
    assert np.all(npz["tau"][:, 1] == 0.0)  # no torque on the passive joint
    assert np.abs(npz["tau"][:, 0]).max() > 0.0


def test_csv_output_and_table(npz, tmp_path: Path, capfd) -> None:
    """The same plan from the shipped URDF, no --passive (effort="0"), as a table and a .csv."""
    target = tmp_path / "x.csv"
    code, out, err = run(urdf_args(str(SHIPPED_2R), "--out", str(target)), capfd)
    assert code == 0, err
    assert err == ""
    assert "passive joint2" in out and "total" in out and "swing A" in out
    assert f"wrote                 {target}" in out
    lines = target.read_text().splitlines()
    assert lines[0] == ("t,q_joint1,q_joint2,dq_joint1,dq_joint2,ddq_joint1,ddq_joint2,"
                        "tau_joint1,tau_joint2")
    table = np.loadtxt(target, delimiter=",", skiprows=1)
    assert table.shape == (len(npz["t"]), 9)
    expected = np.column_stack([npz["t"], npz["q"], npz["dq"], npz["ddq"], npz["tau"]])
    np.testing.assert_allclose(table, expected, rtol=1e-9, atol=1e-12)
    assert [p.name for p in tmp_path.iterdir()] == ["x.csv"]  # no temporary file left


def test_play_simulates_the_true_arm_and_encoder_it_is_given(tmp_path, monkeypatch, capsys):
    """play --simulate hands the per-link errors and the encoder to the simulation (none is
    dropped): the simulated truth has link 2's centre of mass 1 cm out and 10 % less mass."""
    import nonholo.simulate

    seen = {}
    real = nonholo.simulate.simulate

    def spy(plan, controller, **kw):
        seen.update(kw)
        return real(plan, controller, **kw)

    monkeypatch.setattr(nonholo.simulate, "simulate", spy)
    out = tmp_path / "play.html"
    assert cli.main(["play", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
                     "1.571", "--simulate", "feedforward", "--mass-error", "0", "-0.1",
                     "--com-error", "0", "0", "0", "0.01", "0", "0", "--encoder", "1e-4",
                     "--html", str(out)]) == 0
    true = seen["truth"]
    assert true.model.inertias[2].mass == pytest.approx(0.9)
    np.testing.assert_allclose(true.model.inertias[2].lever, [0.16, 0.0, 0.0])
    assert true.model.inertias[1].mass == pytest.approx(1.0)
    assert seen["encoder_resolution"] == 1e-4 and out.is_file()
