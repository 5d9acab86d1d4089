"""Hardening (the issue's second file): the bad-input audit, killed writes, degenerate plans.

(a) The bad-input list of the issue, through the API (the exact typed exception of
    nonholo.errors, a one-line message naming the problem) and through the CLI (exit code 2,
    one line on stderr, no traceback). Already covered elsewhere, and not repeated here:

    =============================  ============================================  ==============
    bad input                      API (tests/test_refusals.py unless named)     CLI (test_cli)
    =============================  ============================================  ==============
    missing file                   test_missing_urdf_file                        missing-urdf
    URDF that is not XML           test_malformed_urdf_not_xml (+ empty, root)   urdf-not-xml
    floating base                  test_floating_joint                           floating-joint
    mimic joint                    test_mimic_joint_in_model, _on_passive_joint  mimic-joint
    spherical joint                -- here --                                    -- here --
    prismatic passive joint        test_prismatic_passive_joint                  prismatic-...
    unknown joint name (passive)   test_unknown_passive_joint_name (+ ur5)       unknown-pass..
    unknown joint name (--lock)    -- here --                                    -- here --
    wrong count of angles          test_wrong_number_of_angles                   start-3-angles
    NaN or inf angles              test_non_finite_angles (+ property)           goal-nan *,
                                                                                 start-inf
    goal outside the joint limits  test_ndof::test_goal_outside_limits_is_...    -- here --
                                   (passive joint, type only); -- here --
                                   (active and passive, start and goal, text)
    zero or negative max-acc       test_bad_acceleration_limit (+ property)      max-acc-0, -neg
    start equal to goal            test_start_equals_goal                        start-equals-..
    integrable passive joint       test_integrable_* (ur5, planar_2r, CoM)       integrable-*
    gravity on the passive joint   test_gravity_on_passive_joint (ur5)           gravity-on-* *
    output folder that is missing  test_output_path_folder_missing,              bad_output_..*
                                   test_output::test_bad_output_paths_are_...
    =============================  ============================================  ==============

    * also as a real process there. The new cases run here in-process (nonholo.cli.main) and
    two of them once more as real processes of the console script. Also here: plan()'s search
    arguments (step, span, starts, candidates), which reached Python's own errors, the
    velocity-limit count message, and an acceleration limit so small that the plan lasts a
    day.

(b) A real ``nonholo plan ... --out`` process writing over an existing file is killed with
    SIGKILL at random moments, including in the middle of the write (the child slows the write
    down through ``nonholo.output``'s file object, and reports each chunk); a second child
    writes huge arrays with ``nonholo.output.write_samples`` in a loop and is killed at random
    times. The target must be the old file byte for byte or a complete, valid new file.

(c) Degenerate plans: an intermediate posture equal to the start or the goal (a swing of zero
    length), a goal reached by the passive joint alone, a passive rate of zero after Swing A
    (and at Swing B, in the controller), a singular coefficient in Eq. 21 (near the goal, and
    exactly 0, also 0/0).
"""

from __future__ import annotations

import math
import os
import random
import signal
import stat
import subprocess
import sys
import textwrap
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from helpers import (_joint, _link, assert_one_line_refusal, console, refused, run_cli,
                     two_link, write_urdf)

import nonholo
from nonholo.errors import (
    InputError,
    NoPlanError,
    UnsupportedRobotError,
)
from nonholo.integrate import RK4
from nonholo.connection import connect
from nonholo.constraints import make_constraints
from nonholo.problem import Problem
from nonholo.robots import load, load_urdf, read_urdf

PAPER_START = ["0", "0"]
PAPER_GOAL = ["0.524", "1.571"]


# ----------------------------------------------------------------------------- helpers

def spherical_urdf(folder: Path) -> Path:
    """Two planar links, then a spherical joint (not a URDF type; tools that accept it give
    a 3-DoF ball joint)."""
    return write_urdf(folder, "ball", two_link() + _joint("ball", "spherical", "l2", "l3",
                                                          origin="0.3 0 0") + _link("l3"))


def limited_urdf(folder: Path) -> Path:
    """j1 active, revolute within [-1, 1] rad; j2 passive (effort 0), revolute within [-1, 1]."""
    body = (_joint("j1", "revolute", "base_link", "l1") + _link("l1")
            + _joint("j2", "revolute", "l1", "l2", origin="0.3 0 0", effort=0.0) + _link("l2"))
    return write_urdf(folder, "limited", body)


# ============================================================================= (a) audit

def test_spherical_joint_is_refused_by_the_api(tmp_path: Path) -> None:
    path = spherical_urdf(tmp_path)
    for call in (lambda: load_urdf(path, passive="j2"), lambda: load(urdf=path),
                 lambda: read_urdf(path)):
        msg = refused(UnsupportedRobotError, call)
        assert "'ball'" in msg and "spherical" in msg and "ball.urdf" in msg
        assert "revolute, continuous or prismatic" in msg  # what is supported


@pytest.mark.parametrize("which, start, goal, joint, value", [
    ("goal", [0.0, 0.0], [1.5, 0.3], "j1", "1.5"),        # active joint above its upper limit
    ("goal", [0.0, 0.0], [-1.25, 0.3], "j1", "-1.25"),    # active joint below its lower limit
    ("goal", [0.0, 0.0], [0.5, 2.0], "j2", "2"),          # passive joint outside its limits
    ("start", [0.0, -1.5], [0.5, 0.3], "j2", "-1.5"),
    ("start", [1.0000001, 0.0], [0.5, 0.3], "j1", "1"),   # just outside
])
def test_posture_outside_joint_limits_is_refused_by_the_api(
        tmp_path: Path, which, start, goal, joint, value) -> None:
    arm = load(urdf=limited_urdf(tmp_path))
    assert arm.passive_name == "j2" and arm.upper.tolist() == [1.0, 1.0]
    msg = refused(InputError, nonholo.plan, arm, start, goal)
    assert msg.startswith(f"{which}: joint '{joint}' at {value}")
    assert "outside its limits [-1, 1]" in msg


def test_posture_on_the_joint_limits_is_accepted(tmp_path: Path) -> None:
    """The control: the limits themselves are inside (refused only with a plan's reason)."""
    arm = load(urdf=limited_urdf(tmp_path))
    try:
        nonholo.plan(arm, [-1.0, 0.0], [1.0, 0.5], integrator=RK4(64), verify=False)
    except NoPlanError:
        pass  # refused for a planning reason, not for the limits


def test_unknown_or_passive_lock_joint_is_refused_by_the_api() -> None:
    msg = refused(InputError, load, "planar_3r", lock={"elbow": 0.0})
    assert "cannot lock 'elbow'" in msg and "joint1, joint2, joint3" in msg
    msg = refused(InputError, load, "planar_3r", lock={"joint3": 0.0})
    assert "'joint3'" in msg and "passive" in msg and "locked" in msg


def _cli_cases(folder: Path) -> dict[str, tuple[list[str], tuple[str, ...]]]:
    ball, limited = str(spherical_urdf(folder)), str(limited_urdf(folder))
    plan = ["plan", "--start", *PAPER_START]
    return {
        "spherical": (["plan", "--urdf", ball, "--start", "0", "0", "--goal", "0.5", "0.5"],
                      ("'ball'", "spherical")),
        "goal-outside-active-limits": (
            ["plan", "--urdf", limited, "--start", "0", "0", "--goal", "1.5", "0.3"],
            ("goal: joint 'j1' at 1.5", "outside its limits [-1, 1]")),
        "goal-outside-passive-limits": (
            ["plan", "--urdf", limited, "--start", "0", "0", "--goal", "0.5", "-2"],
            ("goal: joint 'j2' at -2", "outside its limits [-1, 1]")),
        "start-outside-limits": (
            ["plan", "--urdf", limited, "--start", "-3", "0", "--goal", "0.5", "0.3"],
            ("start: joint 'j1' at -3", "outside its limits")),
        "lock-unknown-joint": (
            ["plan", "--robot", "planar_3r", "--lock", "elbow=0", "--start", "0", "0",
             "--goal", "0.5", "0.5"], ("cannot lock 'elbow'", "joint1, joint2, joint3")),
        "lock-passive-joint": (
            ["plan", "--robot", "planar_3r", "--lock", "joint3=0", "--start", "0", "0",
             "--goal", "0.5", "0.5"], ("'joint3'", "passive", "locked")),
        "lock-not-joint-equals-value": (
            ["plan", "--robot", "planar_3r", "--lock", "joint1", "--start", "0", "0", "0",
             "--goal", "0.5", "0.5", "0.5"], ("--lock takes JOINT=VALUE", "'joint1'")),
        "unknown-passive-on-a-urdf": (
            ["plan", "--urdf", limited, "--passive", "j9", *plan[1:], "--goal", "0.5", "0.3"],
            ("no joint 'j9'", "j1, j2")),
    }


CLI_CASES = ["spherical", "goal-outside-active-limits", "goal-outside-passive-limits",
             "start-outside-limits", "lock-unknown-joint", "lock-passive-joint",
             "lock-not-joint-equals-value", "unknown-passive-on-a-urdf"]


@pytest.mark.parametrize("name", CLI_CASES)
def test_cli_refusal_in_process(name: str, tmp_path: Path, capfd) -> None:
    argv, needles = _cli_cases(tmp_path)[name]
    assert_one_line_refusal(*run_cli(argv, capfd), *needles)


@pytest.fixture(scope="module")
def real_processes(tmp_path_factory) -> dict[str, subprocess.CompletedProcess]:
    """The new CLI refusals once more as real processes of the console script (one at a
    time: the machine is shared)."""
    folder = tmp_path_factory.mktemp("hardening_cli")
    cwd = tmp_path_factory.mktemp("hardening_cwd")
    cases = _cli_cases(folder)
    done = {}
    for name in ("spherical", "goal-outside-active-limits"):
        argv, _ = cases[name]
        done[name] = subprocess.run(console() + argv, cwd=cwd, capture_output=True, text=True,
                                    timeout=120, check=False)
    assert list(cwd.iterdir()) == []
    return done


@pytest.mark.parametrize("name", ["spherical", "goal-outside-active-limits"])
def test_cli_refusal_real_process(name: str, real_processes, tmp_path: Path) -> None:
    res = real_processes[name]
    needles = _cli_cases(tmp_path)[name][1]
    assert_one_line_refusal(res.returncode, res.stdout, res.stderr, *needles)


# --------------------------------------------------------------- search parameters (API)

#: Found by this file: plan() did not validate these (step=0 raised ZeroDivisionError in
#: planner._search_1d, step < 0 / NaN and span NaN / <= 0 numpy's and scipy's ValueErrors,
#: starts=0 "attempt to get argmin of an empty sequence", candidates <= 0 was taken as 2);
#: fixed in e2a705c.
@pytest.mark.parametrize("robot_name, kwargs, needle", [
    pytest.param("planar_2r", {"step": 0.0}, "step", id="2r-step-zero"),
    pytest.param("planar_2r", {"step": -0.01}, "step", id="2r-step-negative"),
    pytest.param("planar_2r", {"step": math.nan}, "step", id="2r-step-nan"),
    pytest.param("planar_2r", {"span": math.nan}, "span", id="2r-span-nan"),
    pytest.param("planar_2r", {"span": 0.0}, "span", id="2r-span-zero"),
    pytest.param("planar_2r", {"span": -1.0}, "span", id="2r-span-negative"),
    pytest.param("planar_3r", {"starts": 0}, "starts", id="3r-starts-zero"),
    pytest.param("planar_3r", {"candidates": 0}, "candidates", id="3r-candidates-zero"),
    pytest.param("planar_3r", {"candidates": -5}, "candidates", id="3r-candidates-negative"),
    pytest.param("planar_3r", {"span": math.nan}, "span", id="3r-span-nan"),
    pytest.param("planar_2r", {"min_free": -1.0}, "min_free", id="2r-min-free-negative"),
    pytest.param("planar_2r", {"min_free": math.nan}, "min_free", id="2r-min-free-nan"),
    pytest.param("planar_2r", {"ranking_steps": 0}, "ranking_steps", id="2r-ranking-steps-zero"),
])
def test_bad_search_parameters_are_input_errors(robot_name, kwargs, needle) -> None:
    """plan()'s own keyword arguments are input too: a typed InputError naming the argument,
    not ZeroDivisionError or numpy's and scipy's messages (the last three are the controls:
    validated already)."""
    robot = nonholo.load(robot_name)
    start, goal = ([0, 0], [0.524, 1.571]) if robot.n == 2 else ([0, 0, 0], [0.6, -0.4, 1.2])
    msg = refused(InputError, lambda: nonholo.plan(
        robot, start, goal, integrator=RK4(64), verify=False,
        search_options=nonholo.SearchOptions(**kwargs)))
    assert needle in msg


def test_velocity_limit_count_message_names_all_joints(planar_2r) -> None:
    """Velocity limits are one per joint, the passive one included (README); the message
    must not ask for one per *active* joint while listing the passive joint too."""
    msg = refused(InputError, nonholo.plan, planar_2r, [0, 0], [0.524, 1.571],
                  velocity_limits=[1.0, 2.0, 3.0])
    assert "got 3" in msg and "joint1, joint2" in msg
    assert "active" not in msg, msg


# ============================================================================= (b) killed writes

SLOW_CHILD = textwrap.dedent('''
    """A real `nonholo plan` whose output write is slowed down and reported, chunk by chunk:
    argv = progress_file chunk_bytes pause_s -- nonholo arguments..."""
    import os, sys, time
    progress, chunk, pause = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    argv = sys.argv[sys.argv.index("--") + 1:]

    def mark(c):
        with open(progress, "a") as fh:
            fh.write(c)

    class SlowFile:
        def __init__(self, fh):
            self._fh = fh
        def write(self, data):
            view = memoryview(data)
            for i in range(0, len(view), chunk):
                self._fh.write(view[i:i + chunk])
                self._fh.flush()
                mark("w")
                time.sleep(pause)
            return len(view)
        def __enter__(self):
            self._fh.__enter__()
            return self
        def __exit__(self, *exc):
            return self._fh.__exit__(*exc)
        def __getattr__(self, name):
            return getattr(self._fh, name)

    class Os:
        """nonholo.output's view of the os module: slow files, reported renames."""
        def __getattr__(self, name):
            return getattr(os, name)
        def fdopen(self, *args, **kwargs):
            return SlowFile(os.fdopen(*args, **kwargs))
        def replace(self, src, dst):
            mark("R")
            os.replace(src, dst)
            mark("D")

    import nonholo.output
    nonholo.output.os = Os()
    from nonholo.cli import main
    mark("S")
    sys.exit(main(argv))
''')

LOOP_CHILD = textwrap.dedent('''
    """write_samples() of huge arrays in a loop, variant 1, 2, 1, 2, ...:
    argv = target rows package_folder. nonholo.output is imported without the package's
    __init__ (which imports Pinocchio, 2 s), from the same source."""
    import sys, types
    import numpy as np
    target, rows, folder = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    pkg = types.ModuleType("nonholo")
    pkg.__path__ = [folder]
    sys.modules["nonholo"] = pkg
    from nonholo.output import write_samples
    t = np.arange(rows, dtype=float)
    print("ready", flush=True)
    k = 0
    while True:
        v = 1.0 + (k % 2)
        write_samples(target, ["j1", "j2"], {"t": t, "q": np.full((rows, 2), v)})
        print(f"wrote {v}", flush=True)
        k += 1
''')


def _plan_argv(out: Path) -> list[str]:
    return ["plan", "--robot", "planar_2r", "--start", *PAPER_START, "--goal", *PAPER_GOAL,
            "--steps", "64", "--search", "grid", "--out", str(out)]


def _old_npz(path: Path) -> bytes:
    """A valid .npz standing for a previous run's output."""
    import io

    buf = io.BytesIO()
    np.savez(buf, t=np.zeros(5), q=np.ones((5, 2)), old=np.array([1]))
    path.write_bytes(buf.getvalue())
    return buf.getvalue()


def _complete_plan_file(path: Path) -> None:
    """The target is a whole file written by `nonholo plan --out`: every member of the zip
    reads back with a good CRC, and the samples are those of a plan."""
    if path.suffix == ".csv":
        lines = path.read_text().splitlines()
        assert lines[0].startswith("t,q_joint1,q_joint2,")
        table = np.loadtxt(path, delimiter=",", skiprows=1)
        assert table.shape[1] == 9 and table.shape[0] > 2000
        assert table[-1, 0] == pytest.approx(2.6, abs=0.1)  # the whole motion is there
        return
    with zipfile.ZipFile(path) as zf:
        assert zf.testzip() is None
    with np.load(path) as z:
        assert {"t", "q", "dq", "ddq", "tau"} <= set(z.files) and "old" not in z.files
        t, q = z["t"], z["q"]
        assert q.shape == (t.size, 2) and t.size > 2000 and np.all(np.isfinite(q))
        np.testing.assert_allclose(q[-1, 0], 0.524, atol=1e-6)


def _leftovers(folder: Path, target: Path) -> list[str]:
    """Files other than the target: only hidden temporary files of the target's writer."""
    others = sorted(p.name for p in folder.iterdir() if p.name != target.name)
    for name in others:
        assert name.startswith(f".{target.name}.") and name.endswith(".tmp"), others
    return others


def _run_and_kill(folder: Path, target: Path, mode: str, rng: random.Random,
                  chunk: int, pause: float) -> str:
    """Start the slow `nonholo plan --out target` child, SIGKILL it as ``mode`` says, and
    return what its progress file said (S started, w a chunk, R/D around the rename)."""
    progress = folder / "progress"  # beside the output folder, not in it
    progress.write_text("")
    script = folder / "slow_child.py"
    script.write_text(SLOW_CHILD)
    proc = subprocess.Popen([sys.executable, str(script), str(progress), str(chunk),
                             str(pause), "--", *_plan_argv(target)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    if mode == "random-time":
        wait = rng.uniform(0.0, 4.0)
        end = time.monotonic() + wait
        while time.monotonic() < end and proc.poll() is None:
            time.sleep(0.001)
    elif mode.startswith("chunk-"):
        want = int(mode.split("-")[1])
        while progress.read_text().count("w") < want and proc.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.0005)
    elif mode == "at-rename":
        while "R" not in progress.read_text() and proc.poll() is None:
            assert time.monotonic() < deadline
            time.sleep(0.0002)
    elif mode == "complete":
        proc.wait(timeout=120)
    if proc.poll() is None:
        proc.send_signal(signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    said = progress.read_text()
    if mode == "complete":
        assert proc.returncode == 0, err
    else:
        assert proc.returncode in (0, -signal.SIGKILL), (proc.returncode, err)
    return said


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_killed_plan_leaves_the_old_file_or_a_complete_new_one(tmp_path: Path,
                                                              suffix: str) -> None:
    """SIGKILL at a random time, after a random chunk of the write, and at the rename; the
    stray temporary files of the killed runs are left where they are, and a last, complete
    run writes a whole file beside them."""
    rng = random.Random(20240611 + len(suffix))
    out = tmp_path / "out"
    out.mkdir()
    target = out / f"big{suffix}"
    chunk, pause = 4096, 0.003
    old = _old_npz(target) if suffix == ".npz" else b"t,old\n0,1\n"
    modes = (["random-time", f"chunk-{rng.randint(1, 40)}", "at-rename"] if suffix == ".npz"
             else [f"chunk-{rng.randint(1, 40)}"])
    for mode in modes:
        target.write_bytes(old)
        said = _run_and_kill(tmp_path, target, mode, rng, chunk, pause)
        got = target.read_bytes()
        if mode.startswith("chunk-"):
            assert "w" in said and "R" not in said, said  # killed in the middle of the write
            assert got == old, f"{mode}: the target changed before the rename"
        elif got != old:
            _complete_plan_file(target)  # (zip entries carry the time: not byte-equal to new)
        else:
            assert "D" not in said
        # stray files: hidden temporary files of the writer only, never named like an output
        stray = _leftovers(out, target)
        assert not any(Path(name).suffix in (".npz", ".csv") for name in stray)
    assert _leftovers(out, target), "a kill in the middle of a write leaves its temporary file"
    if suffix == ".csv":
        return
    # a complete run over the old file, beside the killed runs' temporary files
    target.write_bytes(old)
    said = _run_and_kill(tmp_path, target, "complete", rng, 1 << 16, 0.0)
    assert said.startswith("S") and said.endswith("wRD"), said
    _complete_plan_file(target)
    _leftovers(out, target)


def test_killed_writer_of_huge_arrays_never_truncates(tmp_path: Path) -> None:
    """write_samples() at full speed on 41 MB files in a loop (about 0.2 s a write), killed at
    random times: the old file or a whole new one, never a mixture or a truncated zip."""
    rng = random.Random(7)
    rows = 1_700_000  # t (m,) and q (m, 2): 40.8 MB of float64
    out = tmp_path / "out"
    out.mkdir()
    target = out / "huge.npz"
    old = _old_npz(target)
    script = tmp_path / "loop_child.py"
    script.write_text(LOOP_CHILD)
    seen = set()
    for _ in range(4):
        target.write_bytes(old)
        proc = subprocess.Popen([sys.executable, str(script), str(target), str(rows),
                                 str(Path(nonholo.__file__).parent)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.0, 1.0))
        proc.send_signal(signal.SIGKILL)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == -signal.SIGKILL, err
        got = target.read_bytes()
        if got == old:
            seen.add("old")
        else:
            with zipfile.ZipFile(target) as zf:
                assert zf.testzip() is None
            with np.load(target) as z:
                q, t = z["q"], z["t"]
                assert q.shape == (rows, 2) and t.shape == (rows,)
                values = np.unique(q)
                assert values.size == 1 and values[0] in (1.0, 2.0)
                seen.add(float(values[0]))
        for name in _leftovers(out, target):  # a killed write's temporary file
            (out / name).unlink()
    assert seen


def test_output_file_gets_the_usual_permissions(tmp_path: Path) -> None:
    from nonholo.output import write_samples

    target = tmp_path / "x.npz"
    target.write_bytes(b"old")
    target.chmod(0o644)
    umask = os.umask(0o022)
    os.umask(umask)
    write_samples(target, ["j1"], {"t": np.zeros(3)})
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


# ============================================================================= (c) degenerate plans

@pytest.fixture
def strict_numpy():
    """Any RuntimeWarning (an unguarded division, an invalid operation) fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        yield


def _problem(robot, start, goal, steps: int = 64) -> Problem:
    return Problem(robot, np.asarray(start, float), np.asarray(goal, float),
                   make_constraints(robot, 4 * np.pi), RK4(steps))


@pytest.mark.parametrize("robot_name, start, goal", [
    ("planar_2r", [0.0, 0.0], [0.524, 1.571]),
    ("planar_3r", [0.0, 0.0, 0.0], [0.6, -0.4, 1.2]),
    ("planar_3r_middle", [0.0, 0.0, 0.0], [0.6, 1.2, -0.4]),
])
def test_intermediate_posture_equal_to_start_or_goal_is_ruled_out(
        robot_name, start, goal, strict_numpy) -> None:
    robot = nonholo.load(robot_name)
    problem = _problem(robot, start, goal)
    good = problem.start_a + 0.7 * (problem.goal_a - problem.start_a) - 0.9
    mids = np.stack([problem.start_a, problem.goal_a, good])
    conn, path_a, path_b = problem.evaluate(mids, table=True)
    # a swing of zero length leaves the passive joint at rest: the rate there is exactly 0
    assert path_a.dtheta[0, -1] == 0.0 and path_b.dtheta[1, 0] == 0.0
    assert np.all(path_a.theta[0] == start[robot.p])
    for arr in (path_a.theta, path_a.dtheta, path_b.theta, path_b.dtheta):
        assert np.all(np.isfinite(arr))
    assert not conn.ok[0] and not conn.ok[1]
    assert np.all(np.isinf(conn.total[:2])) and np.all(np.isinf(conn.free[:2]))
    assert not np.any(np.isnan(conn.total)) and not np.any(np.isnan(conn.swing_a))
    # the control: a proper posture is judged on its merits (finite when ok)
    if conn.ok[2]:
        assert np.isfinite(conn.total[2]) and conn.kappa_a[2] > 0 and conn.kappa_b[2] > 0


@pytest.mark.parametrize("robot_name, start, goal", [
    ("planar_2r", [0.0, 0.0], [0.0, 1.0]),            # only the passive joint moves
    ("planar_3r", [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
])
def test_goal_reached_by_the_passive_joint_alone(robot_name, start, goal) -> None:
    """θ_ad = θ_a0: Swing B returns to the start posture. A plan or NoPlanError, never a plan
    whose intermediate posture is the start (a zero swing, ruled out above)."""
    robot = nonholo.load(robot_name)
    kw = {} if robot.n == 2 else {"search_options": nonholo.SearchOptions(candidates=64)}
    try:
        p = nonholo.plan(robot, start, goal, **kw)
    except NoPlanError as exc:
        assert "\n" not in str(exc)
        return
    assert np.abs(p.intermediate - np.asarray(start)[robot.a]).max() > 1e-6
    assert p.check is not None and p.check.final_error <= 1e-4
    assert all(math.isfinite(v) for v in (p.kappa_a, p.kappa_b, p.durations.total))


def test_connect_with_zero_passive_rates(strict_numpy) -> None:
    """Eq. 9–11 when a rate is 0 (±), NaN or of the other sign: ruled out without a warning;
    times inf where ruled out and finite where not, never NaN."""
    rate_a = np.array([0.0, -0.0, 1.0, 0.0, 1.0, -2.0, 1.0, np.nan, 1.0, 0.7])
    rate_b = np.array([1.0, 1.0, 0.0, 0.0, -1.0, -1.0, 1.0, 1.0, np.nan, 0.3])
    n = rate_a.size
    th_a, th_b = np.full(n, 0.3), np.full(n, -0.2)
    k_max = np.full(n, 2.0)
    for wrap in (True, False):
        c = connect(th_a, rate_a, th_b, rate_b, k_max, k_max, wrap=wrap)
        for arr in (c.total, c.free, c.swing_a, c.swing_b):
            assert not np.any(np.isnan(arr))
        ok = c.ok
        assert not ok[[0, 1, 2, 3, 4, 7, 8]].any()
        assert np.array_equal(ok, np.isfinite(c.total))
        assert np.all(c.kappa_a[ok] > 0) and np.all(c.kappa_b[ok] > 0)
        if wrap:
            assert ok[[5, 6, 9]].all()  # same signs: proper connections
            # Eq. 11: the rates meet; one factor is at its bound
            np.testing.assert_allclose(c.kappa_a[ok] * rate_a[ok], c.kappa_b[ok] * rate_b[ok])
            assert np.all(np.maximum(c.kappa_a[ok], c.kappa_b[ok]) == 2.0)
    # a zero-length swing has no acceleration bound (inf); the other swing sets the scale
    c = connect(np.array([0.3]), np.array([1.0]), np.array([0.5]), np.array([2.0]),
                np.array([np.inf]), np.array([3.0]))
    assert c.ok[0] and np.isfinite(c.total[0]) and c.kappa_b[0] == 3.0


def test_connect_ok_means_finite_times(strict_numpy) -> None:
    rate_a = np.array([1.0, 5e-324, 1.0])
    rate_b = np.array([5e-324, 1.0, 1e-300])
    k = np.full(3, 2.0)
    c = connect(np.zeros(3), rate_a, np.ones(3), rate_b, k, k)
    assert np.array_equal(c.ok, np.isfinite(c.total)), (c.ok, c.total)
    assert np.all(c.total[c.ok] < 1e9), c.total  # a candidate of 1e300 s is no plan either


def test_zero_passive_rate_at_swing_b_in_the_controller(paper_plan) -> None:
    """Started at Swing B with the passive joint at rest (it should turn at θ̇_pB): the
    re-scaling κ_B = θ̇_pB(measured)/θ̇_pB(κ=1) would be 0; the controller keeps the plan's
    κ_B and commands finite torques."""
    from nonholo.feedback import Controller

    plan = paper_plan
    t_b = plan.durations.swing_a + plan.durations.free
    ref = plan.sample(t_b)
    theta, dtheta = ref.q[0].copy(), np.zeros(plan.robot.n)
    ctrl = Controller(plan, "feedback", start_phase="b")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        tau = ctrl.command(0.0, theta, dtheta, hold=1e-3)
    assert np.all(np.isfinite(tau)) and tau[plan.robot.p] == 0.0
    assert math.isfinite(ctrl.kappa_b) and ctrl.kappa_b > 0  # (it falls back to the plan's)


def test_zero_passive_rate_after_swing_a_in_the_controller(paper_plan_grid) -> None:
    """Swing A ends with the passive joint at rest (the plan expects it to turn on to θ_pB,
    0.017 s away): the controller holds θ_am and waits for the passage through θ_pB; it
    does not start Swing B on its own, and its torques stay finite."""
    from nonholo.feedback import Controller

    plan = paper_plan_grid
    assert plan.durations.free > 0.005
    r = plan.robot
    ctrl = Controller(plan, "feedback")
    T_a = plan.durations.swing_a
    for t in np.arange(0.0, T_a + 0.2, 1e-3):
        smp = plan.sample(min(t, T_a))
        theta, dtheta = smp.q[0].copy(), smp.dq[0].copy()
        if t >= T_a:
            dtheta[r.p] = 0.0
        tau = ctrl.command(float(t), theta, dtheta, hold=1e-3)
        assert np.all(np.isfinite(tau))
    assert ctrl.phase == nonholo.Phase.FREE
    stuck = plan.sample(T_a).q[0]
    for t in np.arange(T_a + 0.2, T_a + 1.0, 1e-2):
        tau = ctrl.command(float(t), stuck, np.zeros(r.n), hold=1e-3)
        assert np.all(np.isfinite(tau))
        assert ctrl.phase == nonholo.Phase.FREE
        np.testing.assert_allclose(tau[r.a], r.rnea(stuck, np.zeros(r.n), np.zeros(r.n))[r.a],
                                   atol=1e-9)  # holds θ_am: gravity (here none) only


def _swing_b_state(plan, s: float, e_p: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    t = plan.durations.swing_a + plan.durations.free + s / plan.kappa_b
    smp = plan.sample(t)
    theta, dtheta = smp.q[0].copy(), smp.dq[0].copy()
    theta[plan.robot.p] += e_p
    return theta, dtheta


def test_eq21_near_its_singular_end_is_bounded(paper_plan) -> None:
    """Eq. 21 kept on to the end of Swing B (no hand-over to Eq. 28): its coefficient
    m_p⁻¹m_a + dθ_pd/dx_a goes to 0 at the goal (Sec. 4.3); the commanded acceleration stays
    finite and within the controller's cap, for a path error of either sign."""
    from nonholo.feedback import Controller, Gains

    plan = paper_plan
    r = plan.robot
    L = float(plan.swing_b.length)
    gains = Gains(s_off=2.0)  # never hand over
    cap = gains.max_acc_factor * plan.kappa_b**2 * L * plan.swing_b.profile.peak_ddf
    for e_p in (1e-3, -1e-3, 0.0):
        for s in (0.5, 0.9, 0.99, 0.999, 0.99999, 1 - 1e-9):
            ctrl = Controller(plan, "feedback", gains=gains, start_phase="b")
            theta, dtheta = _swing_b_state(plan, s, e_p)
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)
                tau = ctrl.command(0.0, theta, dtheta)
            assert np.all(np.isfinite(tau)), (s, e_p, tau)
            acc = r.forward_dynamics(theta, dtheta, tau)  # what the torques do (physics)
            xdd = float(acc[r.a] @ plan.swing_b.direction)
            assert abs(xdd) <= cap * (1 + 1e-6), (s, e_p, xdd, cap)


@pytest.mark.parametrize("numerator_zero", [
    False,
    True,
])
def test_eq21_with_an_exactly_singular_coefficient(paper_plan, monkeypatch,
                                                   numerator_zero: bool) -> None:
    """Eq. 21's coefficient m_p⁻¹m_a + dθ_pd/dx_a made exactly 0 mid-swing (the constraint's
    m_a replaced by −m_p dθ_pd/dx_a, m_p by 1), on the desired path (e_p = ė_p = 0): with a
    non-zero numerator (→ ±inf) and with a zero one (b = −d²θ_pd/dx_a² ẋ_a²: 0/0). The
    controller must not raise and must not command NaN torques."""
    import nonholo.feedback as fb
    from nonholo.swing import ReducedConstraint

    plan = paper_plan
    r = plan.robot
    theta, dtheta = _swing_b_state(plan, 0.5)
    path = fb.DesiredPath(plan.swing_b, plan.path_b, 2 * np.pi * plan.turns)
    u = plan.swing_b.direction
    x = float(u @ (theta[r.a] - plan.swing_b.start))
    xd = float(u @ dtheta[r.a])
    th_pd, d1, d2, _ = path.at(x)
    theta[r.p], dtheta[r.p] = th_pd, d1 * xd  # exactly on the path: e_p = ė_p = 0
    real = fb.reduced_constraint

    def singular(robot, swing, x_a, theta_p, dx_a, dtheta_p):
        rc = real(robot, swing, x_a, theta_p, dx_a, dtheta_p)
        b = -(d2 * dx_a**2) if numerator_zero else rc.b
        return ReducedConstraint(m_a=-d1, m_p=1.0, b=b)

    monkeypatch.setattr(fb, "reduced_constraint", singular)
    ctrl = fb.Controller(plan, "feedback", start_phase="b")
    tau = ctrl.command(0.0, theta, dtheta)
    assert ctrl.code in (fb.LAW_TRACK, fb.LAW_BLEND)  # Eq. 21 was in force
    assert np.all(np.isfinite(tau)), tau


def test_a_plan_lasting_a_day_is_refused_or_returned_not_a_memory_error(tmp_path) -> None:
    """`nonholo plan --max-acc 1e-8`: positive and finite, so accepted; the plan lasts about
    a day. In a real process limited to 2 GB of address space: a plan or a one-line refusal
    (exit code 0 or 2), never a traceback."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    argv = ["plan", "--robot", "planar_2r", "--start", *PAPER_START, "--goal", *PAPER_GOAL,
            "--max-acc", "1e-8"]
    res = subprocess.run(console() + argv, cwd=tmp_path, capture_output=True, text=True,
                         timeout=300, preexec_fn=limit, check=False)
    assert "Traceback" not in res.stderr, res.stderr[-400:]
    assert res.returncode in (0, 2), res.returncode
    if res.returncode == 2:
        assert_one_line_refusal(res.returncode, res.stdout, res.stderr)
