"""The ``nonholo`` command line.

    nonholo plan (--urdf FILE | --robot NAME) [--passive JOINT] [--lock JOINT=VALUE ..]
                 --start A1 .. An --goal A1 .. An [--max-acc X ..] [--torque-limits T ..]
                 [--velocity-limits V ..] [--gravity on|off] [--json] [--out FILE.npz|FILE.csv]
    nonholo simulate (the plan's arguments) [--controller feedback|feedforward] [--from a|b]
                 [--passive-error RAD] [--mass-error F ..] [--inertia-error F ..] [--com-error M ..]
                 [--torque-noise NM]
                 [--encoder RAD] [--period S] [--seed N] [--json] [--out FILE]
    nonholo map (--urdf FILE | --robot NAME) --start A1 .. An --grid J=LO:HI:STEP J=LO:HI:STEP
                 --csv FILE.csv [--image FIG.png] [--fix J=V ..] [--search fast|grid] [--workers N]
    nonholo plot FILE.npz .. [--kind state|time|postures|tracking] --out FIG.png|FIG.svg
    nonholo play (the plan's arguments) [--simulate [landing|feedback|feedforward]]
                 [--passive-error RAD] [--mass-error F ..] [--inertia-error F ..]
                 [--com-error M ..] [--encoder RAD] [--speed S] [--rate FPS]
                 [--html FILE.html] [--open]
    nonholo demo [--json] [--html FILE.html|none]
    nonholo verify PLAN.npz (--urdf FILE | --robot NAME) [--engine mujoco|pinocchio] [--closed-loop]
    nonholo export PLAN.npz (--urdf FILE | --robot NAME) [--mjcf ARM.xml] [--controls CTRL.csv]
                 [--trajectory TRAJ.yaml|TRAJ.json] [--rate HZ] [--key-rate HZ]
    nonholo robots

Bad input gives one line on stderr naming the problem, and exit code 2 — never a traceback.
"""

from __future__ import annotations

import argparse
import ast
import json
import logging
import re
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from typing import TYPE_CHECKING

from .constants import DEFAULT_STEPS, PAPER_FIG5, PAPER_GOAL, PAPER_MAX_ACC, PAPER_START
from .errors import InputError, NonholoError
from .output import FIGURE_SUFFIXES, HTML_SUFFIXES, check_output_path, write_samples
from .profiles import Profile, make_profile
from .robots import DEFAULT_ROBOT, bundled_robots, load

if TYPE_CHECKING:
    from .integrate import RK4, Adaptive
    from .model import UnderactuatedRobot
    from .results import Plan

# The planner and what it needs (Pinocchio, scipy) are imported by the commands that plan,
# so that `nonholo --help` and `nonholo robots` start at once.


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit code 2, which reads -1e-3 and -inf as
    numbers (argparse alone takes them for options)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(
            r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE
        )

    #: Defaults of the options that take several values: they accept them together or
    #: repeated (action "extend"), so their defaults are filled in after parsing, never
    #: extended by what is given.
    LIST_DEFAULTS = {"max_acc": [PAPER_MAX_ACC], "torque_limits": ["urdf"],
                     "velocity_limits": ["urdf"]}

    def parse_known_args(self, args: Any = None, namespace: Any = None) -> Any:
        ns, extra = super().parse_known_args(args, namespace)
        for name, default in self.LIST_DEFAULTS.items():
            if hasattr(ns, name) and getattr(ns, name) is None:
                setattr(ns, name, list(default))
        return ns, extra

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _robot_args(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--urdf", metavar="FILE", help="a URDF file")
    src.add_argument("--robot", metavar="NAME",
                     help=f"a robot we ship ({', '.join(bundled_robots())}) or an "
                          "example-robot-data name (ur5, panda, double_pendulum, ...)")
    p.add_argument("--passive", metavar="JOINT",
                   help="the passive joint (default: the joint with <limit effort=\"0\">)")
    p.add_argument("--gravity", choices=("on", "off"), default="on",
                   help="keep the model's gravity (on, default) or switch it off; gravity must "
                        "exert no torque on the passive joint")
    p.add_argument("--armature", nargs="+", action="extend", default=[],
                   metavar="VALUE|JOINT=VALUE",
                   help="rotor inertia reflected on the joints, kg m^2: one value for every "
                        "joint or JOINT=VALUE (a URDF has none; example-robot-data's SRDFs "
                        "give theirs, which this replaces where given)")
    p.add_argument("--lock", nargs="+", action="extend", default=[], metavar="JOINT=VALUE",
                   help="fix joints at angles (rad, or m), e.g. a gripper's fingers "
                        "(pinocchio.buildReducedModel); angles are then given for the others; "
                        "repeat it or give several")


def _plan_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--start", type=float, nargs="+", action="extend", required=True, metavar="A",
                   help="start joint angles, rad, one per joint in model order")
    p.add_argument("--goal", type=float, nargs="+", action="extend", required=True, metavar="A",
                   help="goal joint angles, rad, one per joint in model order")
    p.add_argument("--max-acc", type=float, nargs="+", action="extend", metavar="X",
                   help="peak |acceleration| of the active joints, rad/s^2: one value or one per "
                        "active joint (default 4*pi, the paper's)")
    p.add_argument("--torque-limits", nargs="+", action="extend", metavar="T",
                   help="peak |torque| of the active joints, N m: 'urdf' (default: the URDF "
                        "efforts; no limit where the URDF gives none or 0), 'none', or one "
                        "value / one per active joint")
    p.add_argument("--velocity-limits", nargs="+", action="extend", metavar="V",
                   help="peak |velocity| of every joint, rad/s, passive joint included: 'urdf' "
                        "(default: the URDF velocities; no limit where none or 0), 'none', or "
                        "one value / one per joint")
    p.add_argument("--integrator", choices=("rk4", "adaptive"), default="rk4",
                   help="Eq. 8 integrator: the paper's RK4 (default) or adaptive DOP853")
    p.add_argument("--steps", type=int, default=DEFAULT_STEPS,
                   help=f"RK4 steps per swing (default {DEFAULT_STEPS}; the paper's: 256)")
    p.add_argument("--tol", type=float, default=1e-10,
                   help="relative tolerance of the adaptive integrator (default 1e-10)")
    p.add_argument("--search", choices=("fast", "grid"), default="fast",
                   help="fast (default): a coarse search refined where it matters; grid: the "
                        "paper's exhaustive search, every candidate integrated in full (the "
                        "reference)")
    p.add_argument("--seed", type=int, default=0, help="seed of the Sobol search (n-DOF)")
    p.add_argument("--candidates", type=int, default=256, metavar="N",
                   help="size of the Sobol set of intermediate postures (several active "
                        "joints; default 256)")
    p.add_argument("--profile", choices=("cycloid", "bangbang", "trapezoid"), default=None,
                   help="swing timing: cycloid (default, the paper's), bangbang (switch at "
                        "--sigma), trapezoid (trapezoidal acceleration, --sigma, --rho)")
    p.add_argument("--sigma", type=float, default=0.5,
                   help="switch point of the bang-bang / trapezoid profile, in (0, 1)")
    p.add_argument("--rho", type=float, default=0.5,
                   help="share of each acceleration phase the trapezoid's ramps take, (0, 1]")
    p.add_argument("--jerk", type=float, nargs="+", action="extend", default=None, metavar="J",
                   help="peak jerk of the active joints, rad/s^3 (default none)")
    p.add_argument("--optimize-profiles", action="store_true",
                   help="optimise each swing's profile parameters with the posture (bang-bang, "
                        "or trapezoid under --jerk, unless --profile names the family)")
    p.add_argument("--polish", action="store_true",
                   help="polish the exact plan into a near-time-optimal motion (a free-time "
                        "optimal control solve by IPOPT from it; pip install "
                        "'nonholo[polish]'); kept only if it passes the check and is shorter")
    p.add_argument("--polish-nodes", type=int, default=None, metavar="N",
                   help="node intervals of the polish (default 50)")
    p.add_argument("--polish-postures", type=int, default=None, metavar="K",
                   help="also polish from K other exact plans, with the intermediate "
                        "posture on the other sides of the start and goal (default: 2 for "
                        "one active joint, from the plan's own search; 0 for several, where "
                        "each costs a search): a solve more each, often much shorter")
    p.add_argument("--polish-variants", action="store_true",
                   help="also polish from straight lines to the goal and to its turn-shifted "
                        "copies (the passive goal +-2 pi): up to four solves instead of one")
    p.add_argument("--min-free", type=float, default=0.0, metavar="S",
                   help="shortest free rotation, s (default 0); a margin such as 0.05 keeps "
                        "the feedback from missing the passage through theta_pB under errors")
    p.add_argument("--start-rate", type=float, default=0.0, metavar="RAD/S",
                   help="the passive joint's rate at the start, rad/s (default 0: at rest): "
                        "plan from a free rotation's state, the active joints at rest")
    p.add_argument("--robust", type=float, default=None, metavar="F",
                   help="choose the posture for the worst case over every link's mass off by "
                        "-F and +F (e.g. 0.1), as a closed loop that identifies the model "
                        "will run it")
    _scene_args(p)


def _finite(obj: Any) -> Any:
    """``obj`` with every NaN or infinite float replaced by None (JSON has neither)."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, np.floating):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _json(obj: Any) -> str:
    """Strict JSON of a summary: NaN and infinities as null."""
    return json.dumps(_finite(obj), allow_nan=False)


def _scene_args(p: argparse.ArgumentParser) -> None:
    """--floor, --scene, --clearance (a robot with collision geometry)."""
    p.add_argument("--floor", default="auto", metavar="HEIGHT|none",
                   help="height of the surface the base stands on, m (default: the lowest "
                        "point of the base's geometry), or none; for a robot with collision "
                        "geometry")
    p.add_argument("--scene", default=None, metavar="SCENE.yaml",
                   help="obstacles (boxes, spheres, cylinders, capsules, meshes with poses) "
                        "the motion keeps --clearance from")
    p.add_argument("--clearance", type=float, default=0.01, metavar="M",
                   help="smallest distance to the floor, the obstacles and between the "
                        "robot's links, m (default 0.01)")


def _number(text: str) -> float:
    """A number written with +, -, *, / and pi (e.g. 'pi/12', '-pi', '0.5*pi')."""
    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return float(np.pi)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            return ev(node.operand) if isinstance(node.op, ast.UAdd) else -ev(node.operand)
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)

    return ev(ast.parse(text.strip(), mode="eval"))


_OPS: dict[type, Any] = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b,
                         ast.Mult: lambda a, b: a * b, ast.Div: lambda a, b: a / b}


def parse_axis(text: str) -> tuple[str, np.ndarray]:
    """'JOINT=LO:HI:STEP' (rad; 'pi' allowed, e.g. -pi:pi:pi/12) -> name, values (HI included)."""
    name, sep, rng = text.partition("=")
    parts = rng.split(":")
    if not sep or not name or len(parts) != 3:
        raise InputError(f"--grid takes JOINT=LO:HI:STEP, got '{text}'")
    try:
        lo, hi, step = (_number(p) for p in parts)
    except (ValueError, SyntaxError, ZeroDivisionError, OverflowError):
        raise InputError(f"--grid {text}: LO, HI and STEP must be numbers (pi allowed, e.g. "
                         "-pi:pi:pi/12)") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and np.isfinite(step) and step > 0
            and hi >= lo):
        raise InputError(f"--grid {text}: need LO <= HI and STEP > 0")
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    if n > MAX_AXIS:
        raise InputError(f"--grid {text}: {n} values on one axis; at most {MAX_AXIS}, take a "
                         "larger STEP")
    return name, lo + step * np.arange(n)


def _truth_args(p: argparse.ArgumentParser, prefix: str = "") -> None:
    """The simulated arm's errors and encoder (simulate, play --simulate)."""
    p.add_argument("--passive-error", type=float, default=0.0, metavar="RAD",
                   help=prefix + "error of the passive angle at the start, rad")
    p.add_argument("--mass-error", type=float, nargs="+", default=[0.0], metavar="F",
                   help=prefix + "every link's mass is (1 + F) times the model's (inertia about "
                        "the centre of mass unchanged); or one F per link, in the joints' order")
    p.add_argument("--inertia-error", type=float, nargs="+", default=[0.0], metavar="F",
                   help=prefix + "every link's inertia about its centre of mass is (1 + F) times "
                        "the model's (mass unchanged); or one F per link")
    p.add_argument("--com-error", type=float, nargs="+", default=None, metavar="M",
                   help=prefix + "every link's centre of mass moved by X Y Z (m, in the frame of "
                        "its joint); or 3 values per link")
    p.add_argument("--encoder", type=float, default=0.0, metavar="RAD",
                   help=prefix + "encoder resolution, rad (default 0: exact measurement); the "
                        "landing controller then runs on the measured angles alone")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="nonholo", description="Time-scaling planning for arms with one "
                     "passive joint (Arai, Tanie, Shiroma 1998).")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="say which automatic choices were made (search fallbacks, "
                             "retried postures)")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("plan", help="plan a rest-to-rest positioning (Sec. 3)")
    _robot_args(p)
    _plan_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="FILE",
                   help="write t, q, dq, ddq, tau sampled at --rate to FILE.npz or FILE.csv")
    p.add_argument("--rate", type=float, default=1000.0, metavar="HZ",
                   help="samples per second of --out (default 1000); the check says where a "
                        "replay of the file's torques (linear between samples) ends")

    sm = sub.add_parser("simulate", help="plan, then simulate the plan closed loop (the landing "
                                         "controller, Sec. 4 or feed-forward) on a perturbed "
                                         "robot")
    _robot_args(sm)
    _plan_args(sm)
    sm.add_argument("--controller", choices=("landing", "feedback", "feedforward"),
                    default="landing",
                    help="landing (default): re-plans from the measured state and identifies "
                         "the model until the arm is at the goal at rest; feedback: Sec. 4 "
                         "path tracking with switching and kappa_B re-scaling, as in the paper; "
                         "feedforward: the plan replayed in time")
    sm.add_argument("--from", dest="start_phase", choices=("a", "b"), default="a",
                    help="start at the start (a, default) or at the start of Swing B (b: the "
                         "paper's Fig. 7 case)")
    _truth_args(sm)
    sm.add_argument("--torque-noise", type=float, default=0.0, metavar="NM",
                    help="standard deviation of Gaussian noise on each active torque, N m")
    sm.add_argument("--velocity", choices=("difference", "observer"), default="difference",
                    help="with --encoder, the rates handed to the controller: low-passed "
                         "differences (default) or a nominal-model observer")
    sm.add_argument("--period", type=float, default=1e-3, metavar="S",
                    help="control period, s, zero-order hold (default 0.001: 1 kHz)")
    sm.add_argument("--json", action="store_true", help="print one JSON object")
    sm.add_argument("--out", metavar="FILE",
                    help="write t, q, dq, ddq, tau, e_p, de_p, law sampled at --rate to "
                         "FILE.npz or FILE.csv")
    sm.add_argument("--rate", type=float, default=1000.0, metavar="HZ",
                    help="samples per second of --out (default 1000): states interpolated, "
                         "torques and laws as held by the controller")
    sm.add_argument("--plot", metavar="FIG",
                    help="write e_p against time (the Fig. 7 kind) with the re-plans marked "
                         "to FIG.png or FIG.svg")

    mp = sub.add_parser("map", help="plan to every goal of a grid (the paper's Fig. 4): CSV "
                                    "and heat map")
    _robot_args(mp)
    mp.add_argument("--start", type=float, nargs="+", action="extend", required=True,
                    metavar="A",
                    help="start joint angles, rad")
    mp.add_argument("--grid", nargs="+", action="extend", required=True,
                    metavar="JOINT=LO:HI:STEP",
                    help="two axes: an active joint and the passive joint, rad, 'pi' allowed "
                         "(e.g. joint1=0:pi:pi/12 joint2=-pi:pi:pi/12)")
    mp.add_argument("--fix", nargs="+", action="extend", default=[], metavar="JOINT=VALUE",
                    help="angles of the other joints in the goals (default: as at the start)")
    mp.add_argument("--max-acc", type=float, nargs="+", action="extend", metavar="X",
                    help="peak |acceleration| of the active joints, rad/s^2 (default 4*pi)")
    mp.add_argument("--search-span", type=float, default=np.pi, metavar="RAD",
                    help="search theta_a0 +/- this (default pi, the paper's)")
    mp.add_argument("--search-step", type=float, default=np.pi / 180, metavar="RAD",
                    help="search step (default pi/180, the paper's)")
    mp.add_argument("--search", choices=("fast", "grid"), default="fast",
                    help="fast (default): a coarse search refined where it matters; grid: the "
                         "paper's exhaustive search at --search-step (the reference)")
    mp.add_argument("--bound", type=float, default=10.0, metavar="S",
                    help="intervals above this are drawn '+' (default 10 s, the paper's)")
    mp.add_argument("--workers", type=int, default=None,
                    help="processes of the local pool (default: one per core; 1: no pool)")
    _scene_args(mp)
    mp.add_argument("--csv", required=True, metavar="FILE.csv", help="the map as a table")
    mp.add_argument("--image", metavar="FIG.png", help="the heat map (PNG or SVG)")

    pl = sub.add_parser("plot", help="draw the paper's figures from files written by "
                                     "'plan --out X.npz' or 'simulate --out Y.npz'")
    pl.add_argument("files", nargs="+", metavar="FILE.npz",
                    help="one plan file (Figs. 1/2, 5, 6), or simulation files (Fig. 7: one "
                         "line each, e.g. a feedforward and a feedback run)")
    pl.add_argument("--kind", choices=("state", "time", "postures", "tracking"),
                    default=None, help="state (Figs. 1-2), time (Fig. 5), postures (Fig. 6) "
                    "for a plan; tracking (Fig. 7) for simulations (the default for them); "
                    "default for a plan: state")
    pl.add_argument("--out", required=True, metavar="FIG", help="FIG.png or FIG.svg")

    pv = sub.add_parser("play", help="replay a plan (or a simulation of it) in Meshcat, or "
                                     "write it as an offline HTML replay")
    _robot_args(pv)
    _plan_args(pv)
    pv.add_argument("--simulate", choices=("landing", "feedback", "feedforward"), default=None,
                    nargs="?", const="landing",
                    help="replay a simulation under this controller (default landing) instead "
                         "of the plan")
    _truth_args(pv, "with --simulate: ")
    pv.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1: "
                                                             "real time)")
    pv.add_argument("--rate", type=float, default=30.0,
                    help="animation keyframes per second (default 30)")
    pv.add_argument("--html", metavar="FILE.html",
                    help="write a self-contained HTML replay and exit (no browser needed)")
    pv.add_argument("--open", action="store_true", help="open the scene in a browser")

    d = sub.add_parser("demo", help="the paper's example (Fig. 5) on planar_2r, beside the "
                                    "paper's numbers")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.add_argument("--html", metavar="FILE.html", default="nonholo-demo.html",
                   help="where to write the HTML replay of the example (default "
                        "nonholo-demo.html; 'none' for no replay)")

    vf = sub.add_parser("verify", help="replay a plan file (or a simulated run) in an "
                                       "independent engine and say where it ends")
    vf.add_argument("file", metavar="PLAN.npz", help="written by 'plan --out' or 'simulate --out'")
    _robot_args(vf)
    vf.add_argument("--engine", choices=("mujoco", "pinocchio"), default="mujoco",
                    help="mujoco (default; pip install 'nonholo[mujoco]') or pinocchio")
    vf.add_argument("--closed-loop", action="store_true",
                    help="add a servo on the active joints (PD on the file's angles and rates)")
    vf.add_argument("--json", action="store_true", help="print one JSON object")

    ex = sub.add_parser("export", help="the arm as an MJCF for MuJoCo (the plan as keyframes, "
                                       "its torques as a control file) and the plan as a ROS 2 "
                                       "JointTrajectory")
    ex.add_argument("file", metavar="PLAN.npz", help="written by 'plan --out' or 'simulate --out'")
    _robot_args(ex)
    ex.add_argument("--mjcf", metavar="ARM.xml", help="the MJCF: motors on the active joints "
                    "only, the passive joint free, the plan as keyframes")
    ex.add_argument("--controls", metavar="CTRL.csv", help="the motors' torques against time")
    ex.add_argument("--trajectory", metavar="TRAJ.yaml|TRAJ.json",
                    help="a trajectory_msgs/JointTrajectory of the active joints")
    ex.add_argument("--rate", type=float, default=None, metavar="HZ",
                    help="points per second of --trajectory (default: the file's samples)")
    ex.add_argument("--key-rate", type=float, default=30.0, metavar="HZ",
                    help="keyframes per second of --mjcf (default 30)")

    sub.add_parser("robots", help="list the arms that can be planned: ours and "
                                   "example-robot-data's, with their joints and a passive joint")
    return parser


def _pairs(items: list[str], flag: str) -> dict[str, float]:
    """JOINT=VALUE items (--lock, --fix, --armature) as a mapping."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise InputError(f"{flag} takes JOINT=VALUE, got '{item}'")
        try:
            out[name] = float(value)
        except ValueError:
            raise InputError(f"{flag} {item}: '{value}' is not a number") from None
    return out


def _lock(items: list[str]) -> dict[str, float]:
    return _pairs(items, "--lock")


def _armature(items: list[str]) -> float | dict[str, float] | None:
    """--armature: one number for every joint, or JOINT=VALUE pairs."""
    if not items:
        return None
    if len(items) == 1 and "=" not in items[0]:
        try:
            return float(items[0])
        except ValueError:
            raise InputError(f"--armature takes a number or JOINT=VALUE, got '{items[0]}'"
                             ) from None
    return _pairs(items, "--armature")


def _limit_arg(values: list[str], flag: str) -> Any:
    """'urdf', None ('none') or a list of floats."""
    if len(values) == 1 and values[0].lower() in ("urdf", "none"):
        return None if values[0].lower() == "none" else "urdf"
    try:
        return [float(v) for v in values]
    except ValueError:
        raise InputError(f"{flag} takes 'urdf', 'none' or numbers, got {' '.join(values)}"
                         ) from None


def _profile(args: argparse.Namespace) -> Profile:
    """The --profile, --sigma and --rho arguments as a profile (checked)."""
    name = args.profile or "cycloid"
    if name == "bangbang":
        return make_profile(name, sigma=args.sigma)
    if name == "trapezoid":
        return make_profile(name, sigma=args.sigma, rho=args.rho)
    return make_profile(name)


def _integrator(args: argparse.Namespace) -> RK4 | Adaptive:
    from .integrate import RK4, Adaptive

    if args.integrator == "rk4":
        if args.steps < 1:
            raise InputError(f"--steps must be at least 1, got {args.steps}")
        return RK4(steps=args.steps)
    if not args.tol > 0:
        raise InputError(f"--tol must be positive, got {args.tol}")
    return Adaptive(rtol=args.tol, atol=args.tol * 1e-2)


def _fmt(x: float, unit: str = "") -> str:
    return f"{x:.4f}{unit}"


def _describe(profile: Profile) -> str:
    params = ", ".join(f"{k} {v:.3f}" for k, v in profile.params.items())
    return f"{profile.name} ({params})" if params else profile.name


def _table(result: Plan, elapsed: float) -> str:
    r, d = result.robot, result.durations
    if result.kind == "polished":
        rep = result.polish
        assert rep is not None
        lines = [
            f"robot {r.name}: joints {', '.join(r.joint_names)}; passive {r.passive_name}",
            f"  polished motion       {_fmt(d.total, ' s')}   (the exact plan: "
            f"{_fmt(rep.exact_total, ' s')}, {100 * (1 - d.total / rep.exact_total):.1f} % "
            "shorter)",
            f"  polish                IPOPT {rep.status}, {rep.iterations} iterations, "
            f"{rep.wall:.2f} s; planned in {elapsed:.2f} s",
        ]
        return "\n".join(lines + _check_lines(result))
    lines = [
        f"robot {r.name}: joints {', '.join(r.joint_names)}; passive {r.passive_name}",
        f"  intermediate posture  {np.round(result.intermediate, 4).tolist()} rad "
        f"({', '.join(r.active_names)})",
        f"  swing A               {_fmt(d.swing_a, ' s')}   (kappa_A {result.kappa_a:.4f})",
        f"  free rotation         {_fmt(d.free, ' s')}   (passive rate "
        f"{result.passive_rate:.4f} rad/s)",
        f"  swing B               {_fmt(d.swing_b, ' s')}   (kappa_B {result.kappa_b:.4f})",
        f"  total                 {_fmt(d.total, ' s')}",
        f"  profiles              A {_describe(result.swing_a.profile)}, "
        f"B {_describe(result.swing_b.profile)}",
        f"  search                {result.search.method}: {result.search.candidates} candidates,"
        f" {result.search.feasible} met the sign condition; planned in {elapsed:.2f} s",
    ]
    if result.binding is not None:
        b = result.binding
        lines.append(f"  set by                Swing A: {b['swing_a']}; Swing B: {b['swing_b']}")
    from .planner import SLOW, slow_reason

    if d.total > SLOW:
        lines.append(f"  slow                  {slow_reason(result)}")
    if result.polish is not None:
        lines.append(f"  polish                not used: {result.polish.reason}")
    return "\n".join(lines + _check_lines(result))


def _check_lines(result: Plan) -> list[str]:
    """The lines of a plan's self-check in :func:`_table`."""
    lines: list[str] = []
    if result.check is not None:
        c = result.check
        lines.append(f"  check                 exact: re-simulated by forward dynamics, segments "
                     f"land within {c.defect:.1e} rad, {c.defect_rate:.1e} rad/s of the plan; "
                     f"passive torque residual {c.residual_max:.1e} N m")
        lines.append(f"  open loop             a replay of the torques ends {c.final_error:.1e} "
                     f"rad from the goal ({c.replay_error:.1e} rad with them sampled at "
                     f"{c.replay_rate:g} Hz); a start error grows {c.amplification:.3g}-fold")
        if np.isfinite(c.clearance):
            lines.append(f"  clearance             {c.clearance * 100:.3g} cm at the closest "
                         f"({c.clearance_pair})")
        if c.sensitive:
            lines.append("  advice                the motion is sensitive: run it closed loop "
                         "(nonholo simulate), or sample it faster (--rate)")
    return lines


def _load_and_plan(args: argparse.Namespace, *, verify: bool) -> tuple[Plan, float]:
    """The robot and plan of the plan arguments shared by plan, simulate and play, and the
    planning time (s)."""
    from .planner import plan
    from .search import SearchOptions

    torque = _limit_arg(args.torque_limits, "--torque-limits")
    velocity = _limit_arg(args.velocity_limits, "--velocity-limits")
    robot = _robot_of(args)
    if hasattr(args, "mass_error"):  # simulate, play: the true robot, refused before planning
        args.truth = _truth(args, robot)
    uncertainty = None
    if args.robust is not None:
        from .robust import Uncertainty

        if not (np.isfinite(args.robust) and 0 < args.robust < 1):
            raise InputError(f"--robust takes a mass error F in (0, 1), e.g. 0.1, got "
                             f"{args.robust}")
        uncertainty = Uncertainty(mass=(-args.robust, args.robust))
    scene = _scene(args)
    polish = _polish_args(args)
    t0 = time.perf_counter()
    result = plan(robot, args.start, args.goal, max_acc=args.max_acc, torque_limits=torque,
                  velocity_limits=velocity, integrator=_integrator(args),
                  profile=_profile(args), optimize_profiles=args.optimize_profiles,
                  max_jerk=args.jerk,
                  search_options=SearchOptions(mode=args.search, seed=args.seed,
                                               candidates=args.candidates,
                                               min_free=args.min_free),
                  verify=verify, start_rate=args.start_rate, uncertainty=uncertainty,
                  replay_rate=args.rate if args.command in ("plan", "simulate") else 1000.0,
                  scene=scene, clearance=args.clearance, polish=polish)
    return result, time.perf_counter() - t0


def _polish_args(args: argparse.Namespace) -> Any:
    """``plan``'s polish of --polish, --polish-nodes, --polish-postures, --polish-variants."""
    from .polish import PolishOptions

    if not args.polish:
        used = [f for f, v in (("--polish-nodes", args.polish_nodes is not None),
                               ("--polish-postures", args.polish_postures is not None),
                               ("--polish-variants", args.polish_variants)) if v]
        if used:
            raise InputError(f"{' and '.join(used)} tune the polish: add --polish")
        return False
    kw: dict[str, Any] = {}
    if args.polish_nodes is not None:
        kw["nodes"] = args.polish_nodes
    if args.polish_postures is not None:
        kw["postures"] = args.polish_postures
    if args.polish_variants:
        kw["variants"] = True
    return PolishOptions(**kw)


def _scene(args: argparse.Namespace) -> Any:
    """The scene of --floor and --scene."""
    from .collision import AUTO, Scene, load_scene

    text = str(args.floor).strip().lower()
    if text == "none":
        floor: float | str | None = None
    elif text == AUTO:
        floor = AUTO
    else:
        try:
            floor = _number(args.floor)
        except (ValueError, SyntaxError, ZeroDivisionError, OverflowError):
            raise InputError(f"--floor takes a height in m, auto or none, got {args.floor!r}") \
                from None
    if not (np.isfinite(args.clearance) and args.clearance >= 0):
        raise InputError(f"--clearance must be a distance >= 0 in m, got {args.clearance}")
    if args.scene:  # the file's floor, unless --floor says otherwise
        sc = load_scene(args.scene)
        return sc if text == AUTO else Scene(floor, sc.obstacles)
    return Scene(floor)


#: The most values of a map's axis, and the most samples a file of a motion may hold.
MAX_AXIS = 10_000
MAX_FILE_SAMPLES = 20_000_000


def _check_rate(rate: float, flag: str = "--rate") -> None:
    if not (np.isfinite(rate) and 0 < rate <= 1e7):
        raise InputError(f"{flag} must be a number of samples per second in (0, 1e7], got {rate}")


def _check_samples(total: float, rate: float, flag: str = "--rate") -> None:
    """Refuse a file that would hold more samples than :data:`MAX_FILE_SAMPLES`."""
    if total * rate > MAX_FILE_SAMPLES:
        raise InputError(f"{flag} {rate:g} over {total:.4g} s gives {total * rate:.3g} samples; "
                         f"at most {MAX_FILE_SAMPLES:g}: take a lower rate")


def _cmd_plan(args: argparse.Namespace) -> int:
    _check_rate(args.rate)
    if args.out:
        check_output_path(args.out)
    result, elapsed = _load_and_plan(args, verify=True)
    robot = result.robot
    if args.out:
        _check_samples(result.durations.total, args.rate)
        if args.out.lower().endswith(".npz"):
            # the samples and the plan's own arrays (s-tables, κ, durations): `nonholo plot`
            from .planfile import PlanFile

            PlanFile.from_plan(result, args.rate).save(args.out)
        else:
            smp = result.sample_rate(args.rate)
            write_samples(args.out, robot.joint_names, {"t": smp.t, "q": smp.q, "dq": smp.dq,
                                                        "ddq": smp.ddq, "tau": smp.tau})
    if args.json:
        print(_json(result.summary()))
    else:
        print(_table(result, elapsed))
        if args.out:
            print(f"  wrote                 {args.out}")
    return 0


def _truth(args: argparse.Namespace, robot: UnderactuatedRobot) -> UnderactuatedRobot | None:
    """The simulated true robot of --mass-error, --inertia-error and --com-error (None: the
    model itself): each flag one value (or X Y Z) for every link, or as many per link."""
    from .model import perturbed

    links = robot.model.njoints - 1
    errors = {}
    for flag, key, width in (("--mass-error", "mass_error", 1),
                             ("--inertia-error", "inertia_error", 1),
                             ("--com-error", "com_error", 3)):
        values = getattr(args, key, None)
        if values is None:
            continue
        v = np.asarray(values, dtype=float)
        if v.size not in (width, width * links):
            one = "one value" if width == 1 else "X Y Z"
            raise InputError(f"{flag} takes {one} (for every link) or {width * links} values "
                             f"({one} per link, the links of {', '.join(robot.joint_names)}), "
                             f"got {v.size}")
        if not np.isfinite(v).all():
            raise InputError(f"{flag} must be finite numbers, got {values}")
        if width == 1 and (v <= -1.0).any():
            raise InputError(f"{flag} must be greater than -1 (a factor 1 + F > 0), got {values}")
        if v.size == width:  # one for every link
            errors[key] = v if width == 3 else float(v[0])
        else:  # one per link
            errors[key] = v.reshape(links, 3) if width == 3 else v
    if not any(np.any(np.asarray(e) != 0) for e in errors.values()):
        return None
    return perturbed(robot, **errors)


def _check_simulated(args: argparse.Namespace) -> None:
    """--passive-error finite, --encoder finite and not negative (simulate, play)."""
    for flag, value in (("--passive-error", args.passive_error), ("--encoder", args.encoder)):
        if not np.isfinite(value):
            raise InputError(f"{flag} must be a finite number, got {value}")
    if args.encoder < 0:
        raise InputError(f"--encoder must not be negative, got {args.encoder}")


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .feedback import LAW_NAMES
    from .simulate import simulate

    _check_rate(args.rate)
    if args.out:
        check_output_path(args.out)
    _check_simulated(args)
    for flag, value in (("--torque-noise", args.torque_noise), ("--period", args.period)):
        if not np.isfinite(value):
            raise InputError(f"{flag} must be a finite number, got {value}")
    if args.torque_noise < 0:
        raise InputError(f"--torque-noise must not be negative, got {args.torque_noise}")
    if not args.period > 0:
        raise InputError(f"--period must be positive, got {args.period}")
    if args.plot:
        check_output_path(args.plot, (".png", ".svg"), "figure file")
    result, _ = _load_and_plan(args, verify=False)
    robot = result.robot
    sim = simulate(result, args.controller, start_phase=args.start_phase,
                   passive_error=args.passive_error, truth=args.truth,
                   torque_noise=args.torque_noise,
                   encoder_resolution=args.encoder, velocity=args.velocity, period=args.period,
                   seed=args.seed)
    if args.out:
        _check_samples(float(sim.samples.t[-1]), args.rate)
        passive = {"passive": np.asarray(robot.p)} if args.out.lower().endswith(".npz") else {}
        write_samples(args.out, robot.joint_names, {**sim.arrays(args.rate), **passive})
    summary = {"controller": args.controller, "final_error": sim.final_error,
               "final_passive_error": sim.final_passive_error, "final_rate": sim.final_rate,
               "rest_time": sim.rest_time, "finished_at": sim.finished_at,
               "diverged": sim.diverged, "kappa_b": sim.kappa_b,
               "planned_kappa_b": result.kappa_b, "planned_total": result.durations.total,
               "laws": {LAW_NAMES[k]: int((sim.law == k).sum()) for k in LAW_NAMES},
               "replans": [{"t": x.t, "kind": x.kind, "wall": x.wall,
                            "remaining": x.remaining if np.isfinite(x.remaining) else None,
                            "used": x.used, "budget": x.budget} for x in sim.replans]}
    if args.json:
        print(_json(summary))
    else:
        rest = ("still moving at the end" if sim.rest_time is None
                else f"at rest from t = {sim.rest_time:.3f} s")
        done = ("" if sim.finished_at is None
                else f"; finished at t = {sim.finished_at:.3f} s")
        if sim.diverged:
            done = (f"; diverged at t = {sim.samples.t[-1]:.3f} s (the true state stopped "
                    "being finite: the controller went unstable)")
        print(f"{args.controller} on {robot.name}: final error {sim.final_error:.2e} rad "
              f"(passive {sim.final_passive_error:+.2e} rad), final speed "
              f"{sim.final_rate:.2e} rad/s, {rest}{done}; "
              + (f"kappa_B {sim.kappa_b:.4f} (planned {result.kappa_b:.4f}); "
                 if result.kind == "exact" else "a polished motion; ")
              + f"planned total {result.durations.total:.3f} s")
        if sim.replans:
            print(_replan_line(sim.replans))
        if args.out:
            print(f"wrote {args.out}")
    if args.plot:
        from .plots import figure_tracking_error, save

        marks = [(x.t, x.kind) for x in sim.replans if x.used]
        save(figure_tracking_error({args.controller: (sim.samples.t, sim.e_p)}, marks=marks,
                                   title=f"{args.controller}: passive path error e_p"),
             args.plot)
        if not args.json:
            print(f"wrote {args.plot}")
    return 0


def _replan_line(replans: Any) -> str:
    """One line on a landing controller's re-plans."""
    kinds: dict[str, int] = {}
    for x in replans:
        if x.used:
            kinds[x.kind] = kinds.get(x.kind, 0) + 1
    walls = np.array([x.wall for x in replans]) * 1e3
    over = sum(1 for x in replans if x.wall > x.budget)
    used = ", ".join(f"{k} {v}" for k, v in kinds.items()) or "none"
    return (f"re-plans: {len(replans)} computed ({used} used), wall time median "
            f"{np.median(walls):.1f} ms, worst {walls.max():.1f} ms, {over} over their budget")


def _cmd_map(args: argparse.Namespace) -> int:
    from .maps import RobotSpec, feasibility_map
    from .search import SearchOptions

    if not (np.isfinite(args.bound) and args.bound > 0):
        raise InputError(f"--bound must be a positive time in s, got {args.bound}")
    csv_path = check_output_path(args.csv, (".csv",), "--csv")
    if args.image:
        check_output_path(args.image, FIGURE_SUFFIXES, "--image")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1, got {args.workers}")
    if not (args.search_step > 0 and args.search_span > 0):
        raise InputError("--search-span and --search-step must be positive")
    if len(args.grid) != 2:
        raise InputError(f"--grid takes two axes (an active joint and the passive joint), got "
                         f"{len(args.grid)}: {' '.join(args.grid)}")
    axes = dict(parse_axis(a) for a in args.grid)
    if len(axes) != 2:
        raise InputError(f"--grid names joint '{next(iter(axes))}' twice: give two --grid axes, "
                         "an active joint and the passive joint")
    lock = _lock(args.lock)
    armature = _armature(args.armature)
    spec = RobotSpec(robot=args.robot, urdf=args.urdf, passive=args.passive,
                     gravity=args.gravity == "on", lock=tuple(sorted(lock.items())),
                     armature=tuple(sorted(armature.items())) if isinstance(armature, dict)
                     else armature)
    spec.load()  # refuse a bad robot before starting workers
    options = SearchOptions(mode=args.search, span=args.search_span, step=args.search_step)
    fmap = feasibility_map(spec, args.start, axes, fixed=_pairs(args.fix, "--fix"), workers=args.workers,
                           progress=sys.stderr.isatty(), max_acc=args.max_acc,
                           search_options=options, scene=_scene(args),
                           clearance=args.clearance)
    fmap.write_csv(csv_path)
    found = [p for p in fmap.points if p.found]
    under = [p for p in found if p.total <= args.bound]
    cells = len(axes[fmap.axes[0]]) * len(axes[fmap.axes[1]])
    left = (f" ({cells} grid points, {cells - len(fmap.points)} of them the start, left out)"
            if cells > len(fmap.points) else "")
    hit = sum(1 for p in fmap.points if p.outcome == "collides")
    print(f"{len(fmap.points)} goals{left}: {len(found)} planned, {len(under)} within "
          f"{args.bound:g} s" + (f", {hit} collide" if hit else "") + f"; wrote {csv_path}")
    if args.image:
        from . import plots

        plots.save(plots.figure_map(fmap, args.bound), args.image)
        print(f"wrote {args.image}")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from . import plots
    from .planfile import PlanFile

    out = check_output_path(args.out, FIGURE_SUFFIXES, "figure file")
    curves = {}
    for f in args.files:
        path = Path(f)
        if not path.is_file():
            raise InputError(f"file not found: {path}")
        try:
            with np.load(path) as z:
                keys = set(z.files)
                if "e_p" in keys:
                    curves[path.stem] = (z["t"], z["e_p"])
        except Exception as exc:
            raise InputError(f"{path} is not a .npz file written by nonholo ({exc})") from None
    kind = args.kind or ("tracking" if curves else "state")
    if kind == "tracking":
        if len(curves) != len(args.files):
            raise InputError("Fig. 7 (--kind tracking) needs simulation files "
                             "('nonholo simulate --out FILE.npz')")
        fig = plots.figure_tracking_error(curves)
    else:
        if len(args.files) != 1:
            raise InputError(f"--kind {kind} draws one plan: give one file")
        fig = plots.FIGURES[kind](PlanFile.load(args.files[0]))
    plots.save(fig, out)
    print(f"wrote {out}")
    return 0


def _check_html_path(path: str) -> None:
    check_output_path(path, HTML_SUFFIXES, "HTML file")


def _cmd_play(args: argparse.Namespace) -> int:
    from .simulate import simulate
    from .viewer import show

    if args.html:
        _check_html_path(args.html)
    if not (args.speed > 0 and args.rate > 0):
        raise InputError(f"--speed and --rate must be positive, got {args.speed}, {args.rate}")
    _check_simulated(args)
    if args.simulate is None:
        given = [flag for flag, value, default in (
            ("--passive-error", args.passive_error, 0.0), ("--mass-error", args.mass_error, [0.0]),
            ("--inertia-error", args.inertia_error, [0.0]), ("--com-error", args.com_error, None),
            ("--encoder", args.encoder, 0.0)) if value != default]
        if given:
            raise InputError(f"{', '.join(given)} set the simulated arm: add --simulate (or "
                             "leave them out to replay the plan)")
    result, _ = _load_and_plan(args, verify=False)
    sim = (simulate(result, args.simulate, passive_error=args.passive_error,
                    truth=args.truth, encoder_resolution=args.encoder)
           if args.simulate else None)
    replay = show(result, sim, rate=args.rate, speed=args.speed, open_browser=args.open)
    if args.html:
        replay.write_html(args.html)
        print(f"wrote {args.html}: {len(replay.times)} keyframes at {args.rate:g} fps, "
              f"speed {args.speed:g}; open it in a browser (works offline)")
        return 0
    print(f"meshcat is serving the replay at {replay.url} ({len(replay.times)} keyframes); "
          "press Ctrl-C to stop")
    sys.stdout.flush()
    # A shell starts background jobs with SIGINT ignored, and Python then never raises
    # KeyboardInterrupt: take Ctrl-C (and a plain kill) back, so that serving always stops.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        while True:  # serve until Ctrl-C (main() turns it into exit code 130)
            time.sleep(1.0)
    finally:
        replay.close()


def demo_plans() -> tuple[Plan, Plan]:
    """The paper's example planned with the paper's search, and refined."""
    from .planner import plan
    from .search import SearchOptions

    robot = load(DEFAULT_ROBOT, passive="joint2")
    paper = plan(robot, PAPER_START, PAPER_GOAL, max_acc=PAPER_MAX_ACC,
                 search_options=SearchOptions(mode="grid"))
    refined = plan(robot, PAPER_START, PAPER_GOAL, max_acc=PAPER_MAX_ACC)
    return paper, refined


def _cmd_demo(args: argparse.Namespace) -> int:
    html = None if args.html.lower() == "none" else args.html
    if html:
        _check_html_path(html)
    paper, refined = demo_plans()
    if html:
        from .viewer import show

        show(refined).write_html(html)
    if args.json:
        print(_json({"paper": PAPER_FIG5, "grid": paper.summary(),
                          "refined": refined.summary(), "html": html}))
        return 0

    def row(name: str, ref: float, a: float, b: float, unit: str) -> str:
        return f"  {name:<22}{ref:>10.3f}{a:>16.3f}{b:>12.3f}  {unit}"

    print("The paper's example (Sec. 5, Fig. 5) on planar_2r: L = 0.3 m, lambda = 0.2 m,")
    print("from (0, 0) to (0.524, 1.571) rad, |acceleration| <= 4*pi rad/s^2, "
          f"RK4 {DEFAULT_STEPS} steps.")
    print(f"  {'':<22}{'paper':>10}{'paper search':>16}{'refined':>12}")
    print(row("intermediate angle", PAPER_FIG5["intermediate"], paper.intermediate[0],
              refined.intermediate[0], "rad"))
    for key, name in (("swing_a", "swing A"), ("free", "free rotation"),
                      ("swing_b", "swing B"), ("total", "total")):
        a = paper.durations.total if key == "total" else getattr(paper.durations, key)
        b = refined.durations.total if key == "total" else getattr(refined.durations, key)
        print(row(name, PAPER_FIG5[key], a, b, "s"))
    for label, p in (("paper search", paper), ("refined", refined)):
        c = p.check
        assert c is not None
        print(f"  check ({label}): passive torque residual {c.residual_max:.1e} N m; "
              f"a replay of its torques ends {c.final_error:.1e} rad from the goal")
    print("'paper search': theta_a0 +/- pi at pi/180, every candidate integrated (--search "
          "grid); 'refined': the default fast search, 16 times finer, up to where the free "
          "rotation vanishes.")
    if html:
        print(f"wrote {html}: a replay of the refined plan; open it in a browser")
    return 0


def _robot_of(args: argparse.Namespace) -> Any:
    return load(args.robot, urdf=args.urdf, passive=args.passive, gravity=args.gravity == "on",
                lock=_lock(args.lock), armature=_armature(args.armature))


def _cmd_verify(args: argparse.Namespace) -> int:
    from .mjcf import replay
    from .planfile import load_motion

    motion = load_motion(args.file)
    robot = _robot_of(args)
    r = replay(robot, motion, engine=args.engine, closed_loop=args.closed_loop)
    if args.json:
        print(_json(r.summary()))
        return 0
    loop = "closed loop (servo on the active joints)" if r.closed_loop else "open loop"
    print(f"{r.engine}, {loop}: {args.file} on {robot.name} ends {r.final_error:.3e} rad from "
          f"where the file ends (passive {r.final_passive_error:+.3e} rad), turning at "
          f"{r.final_rate:.3e} rad/s")
    if r.damping or r.friction:
        print(f"  the URDF's joint damping {r.damping or 'none'} and friction "
              f"{r.friction or 'none'} were kept")
    if r.passive_damping or r.passive_friction:
        print(f"  warning: the passive joint '{robot.passive_name}' has damping "
              f"{r.passive_damping:g} N m s/rad and friction {r.passive_friction:g} N m in the "
              "URDF; the method assumes none, so the plan cannot land open loop")
    if r.dropped:
        print(f"  {len(r.dropped)} mesh files MuJoCo cannot read were dropped (geometry only)")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from .planfile import load_motion

    if not (args.mjcf or args.controls or args.trajectory):
        raise InputError("export needs at least one of --mjcf, --controls, --trajectory")
    if args.mjcf:
        check_output_path(args.mjcf, (".xml",), "MJCF file")
    if args.controls:
        check_output_path(args.controls, (".csv",), "control file")
    if args.trajectory:
        from .trajectory import SUFFIXES

        check_output_path(args.trajectory, SUFFIXES, "trajectory file")
    _check_rate(args.key_rate, "--key-rate")
    if args.rate is not None:
        _check_rate(args.rate)
    motion = load_motion(args.file)
    robot = _robot_of(args)
    from .mjcf import check_joints

    check_joints(robot, motion)
    T = float(motion.samples.t[-1])
    _check_samples(T, args.key_rate, "--key-rate")
    if args.rate is not None:
        _check_samples(T, args.rate)
    if args.mjcf:
        from .mjcf import export_mjcf

        _, dropped = export_mjcf(robot, args.mjcf, motion, args.key_rate)
        note = f" ({len(dropped)} mesh files MuJoCo cannot read dropped)" if dropped else ""
        print(f"wrote {args.mjcf}: motors on {', '.join(robot.active_names)}; "
              f"{robot.passive_name} free; the plan as keyframes at {args.key_rate:g} Hz{note}")
    if args.controls:
        from .mjcf import write_controls

        write_controls(robot, motion, args.controls)
        print(f"wrote {args.controls}: the motors' torques at the file's samples")
    if args.trajectory:
        from .trajectory import joint_trajectory, write_trajectory

        msg = joint_trajectory(motion, robot.passive_name, args.rate)
        write_trajectory(msg, args.trajectory)
        print(f"wrote {args.trajectory}: trajectory_msgs/JointTrajectory of "
              f"{len(msg['joint_names'])} joints, {len(msg['points'])} points")
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from .robots import load, plannable_arms

    print("ours (urdf/ in the package):")
    for name in bundled_robots():
        arm = load(name)
        print(f"  {name:<26} {arm.n} joints, passive {arm.passive_name}: "
              f"{', '.join(arm.joint_names)}")
    print("example-robot-data arms that can be planned (fixed base, one serial chain; "
          "--gravity off unless the passive axis is vertical):")
    for a in plannable_arms():
        lock = f" --lock {' '.join(f'{j}=0' for j in a.lock)}" if a.lock else ""
        note = f"  ({a.note})" if a.note else ""
        print(f"  {a.name:<26} {len(a.joints)} joints, e.g. --passive {a.passive}{lock}{note}")
        print(f"  {'':<26} joints: {', '.join(a.joints)}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``nonholo`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verbose:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("nonholo: %(message)s"))
        pkg = logging.getLogger("nonholo")
        pkg.addHandler(handler)
        pkg.setLevel(logging.INFO)
    handlers: dict[str, Any] = {
        "plan": _cmd_plan, "simulate": _cmd_simulate, "plot": _cmd_plot, "map": _cmd_map,
        "play": _cmd_play, "demo": _cmd_demo, "robots": _cmd_robots, "verify": _cmd_verify,
        "export": _cmd_export,
    }
    try:
        return int(handlers[args.command](args))
    except NonholoError as exc:
        sys.stderr.write(f"nonholo: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("nonholo: interrupted\n")
        return 130
    except BrokenPipeError:  # the reader went away (e.g. `| head`): no traceback
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
