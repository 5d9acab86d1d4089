"""nonholo: plan and control arms with one passive joint by time-scaling.

The method of Arai, Tanie and Shiroma (1998).

Quick start::

    import nonholo
    arm = nonholo.load("planar_2r", passive="joint2")          # any URDF or example-robot-data arm
    plan = nonholo.plan(arm, start=[0, 0], goal=[0.524, 1.571])  # Sec. 3, |θ̈_a| <= 4π rad/s²
    plan.durations.total, plan.intermediate, plan.check          # s, rad, self-check
    samples = plan.sample_rate(1000.0)                           # t, q, dq, ddq, tau at 1 kHz
"""

from .errors import (
    GravityOnPassiveError,
    InputError,
    IntegrableConstraintError,
    NonholoError,
    NoPlanError,
    NotRevoluteError,
    PassiveJointError,
    RobotLoadError,
    UnsupportedRobotError,
)
from .integrate import RK4, Adaptive, integrate_swing
from .model import Blocks, UnderactuatedRobot
from .planner import PAPER_MAX_ACC, Check, Durations, Plan, Samples, plan
from .profiles import CYCLOID, BangBang, Cycloid, Profile, Trapezoid, make_profile
from .robots import bundled_robots, load, load_urdf
from .simulate import simulate_open_loop
from .swing import ReducedConstraint, Swing, reduced_constraint

__version__ = "0.1.0"

__all__ = [
    "Adaptive", "BangBang", "Blocks", "CYCLOID", "Check", "Cycloid", "Durations", "GravityOnPassiveError",
    "InputError", "IntegrableConstraintError", "NoPlanError", "NonholoError", "NotRevoluteError",
    "PAPER_MAX_ACC", "PassiveJointError", "Plan", "Profile", "RK4", "ReducedConstraint",
    "RobotLoadError", "Samples", "Swing", "Trapezoid", "UnderactuatedRobot",
    "UnsupportedRobotError", "bundled_robots", "integrate_swing", "load", "load_urdf",
    "make_profile", "plan", "reduced_constraint",
    "simulate_open_loop", "__version__",
]
