"""nonholo: plan and control arms with one passive joint by time-scaling.

The method of Arai, Tanie and Shiroma (1998).

Quick start::

    import nonholo
    arm = nonholo.load("planar_2r", passive="joint2")          # any URDF or example-robot-data arm
    plan = nonholo.plan(arm, start=[0, 0], goal=[0.524, 1.571])  # Sec. 3, |θ̈_a| <= 4π rad/s²
    plan.durations.total, plan.intermediate, plan.check          # s, rad, self-check
    samples = plan.sample_rate(1000.0)                           # t, q, dq, ddq, tau at 1 kHz
    run = nonholo.simulate(plan, "feedback", mass_error=0.05)    # Sec. 4 on a perturbed arm

The package is layered, and a module imports only modules below it:
constants, errors → model, robots → profiles → swing → integrate → constraints → connection →
problem → search → results → replay → check → planner → feedback → simulate → output,
planfile, maps, plots, viewer → cli.
"""

import logging

from .check import verify
from .constants import PAPER_FIG5, PAPER_GOAL, PAPER_MAX_ACC, PAPER_START
from .constraints import (
    AccelerationLimit,
    Constraint,
    ConstraintSet,
    FreeRotation,
    JerkLimit,
    PositionLimit,
    Resolution,
    TorqueLimit,
    VelocityLimit,
)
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
from .feedback import Gains
from .integrate import RK4, Adaptive
from .maps import RobotSpec, feasibility_map
from .model import UnderactuatedRobot
from .planner import plan
from .problem import SwingACache
from .profiles import CYCLOID, BangBang, Cycloid, Profile, Trapezoid, make_profile
from .results import Check, Durations, Phase, Plan, Samples
from .robots import bundled_robots, load, load_urdf
from .search import SearchOptions
from .simulate import Simulation, simulate, simulate_open_loop

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.1.0"

__all__ = [
    "AccelerationLimit", "Adaptive", "BangBang", "CYCLOID", "Check", "Constraint",
    "ConstraintSet", "Cycloid", "Durations", "FreeRotation", "Gains", "GravityOnPassiveError",
    "InputError", "IntegrableConstraintError", "JerkLimit", "NoPlanError", "NonholoError",
    "NotRevoluteError", "PAPER_FIG5", "PAPER_GOAL", "PAPER_MAX_ACC", "PAPER_START",
    "PassiveJointError", "Phase", "Plan", "PositionLimit", "Profile", "RK4", "Resolution",
    "RobotLoadError", "RobotSpec", "Samples", "SearchOptions", "Simulation", "SwingACache",
    "TorqueLimit", "Trapezoid", "UnderactuatedRobot", "UnsupportedRobotError", "VelocityLimit",
    "bundled_robots", "feasibility_map", "load", "load_urdf", "make_profile", "plan",
    "simulate", "simulate_open_loop", "verify", "__version__",
]
