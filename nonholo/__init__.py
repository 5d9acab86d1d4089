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
constants, errors → model, robots → identify → profiles → swing → integrate → constraints →
connection → problem → search → results → replay → check → polish → planner → feedback → simulate →
output, planfile, mjcf, trajectory, maps, plots, viewer → cli.
"""

import logging
from importlib import import_module
from typing import TYPE_CHECKING, Any

#: Public name -> the module that defines it. Modules are imported on first use, so that
#: ``import nonholo`` and the CLI pay only for what they touch (scipy, meshcat, matplotlib,
#: yourdfpy and example-robot-data are imported where they are used).
_EXPORTS = {
    "verify": "check",
    "PAPER_FIG5": "constants", "PAPER_GOAL": "constants", "PAPER_MAX_ACC": "constants",
    "PAPER_START": "constants",
    **{name: "constraints" for name in (
        "AccelerationLimit", "Constraint", "ConstraintSet", "FreeRotation", "JerkLimit",
        "PositionLimit", "Resolution", "TorqueLimit", "VelocityLimit")},
    **{name: "collision" for name in (
        "Clearance", "CollisionWorld", "Obstacle", "Scene", "box", "capsule", "cylinder",
        "load_scene", "mesh", "sphere")},
    **{name: "errors" for name in (
        "CollisionError", "GravityOnPassiveError", "InputError", "IntegrableConstraintError", "NonholoError",
        "NoPlanError", "NotRevoluteError", "PassiveJointError", "RobotLoadError",
        "UnsupportedRobotError")},
    **{name: "feedback" for name in ("Gains", "Landing", "LandingController", "Replan")},
    **{name: "identify" for name in ("FitReport", "InertialFit", "robot_with_parameters")},
    "RK4": "integrate", "Adaptive": "integrate",
    "RobotSpec": "maps", "feasibility_map": "maps",
    "UnderactuatedRobot": "model", "perturbed": "model",
    "plan": "planner", "replan": "planner",
    "PolishOptions": "polish", "PolishedPlan": "polish", "polish_plan": "polish",
    "Uncertainty": "robust",
    "SwingACache": "problem",
    **{name: "profiles" for name in (
        "CYCLOID", "BangBang", "Cycloid", "Profile", "Trapezoid", "make_profile")},
    **{name: "results" for name in ("Check", "Durations", "Phase", "Plan", "PolishReport",
                                    "Samples")},
    "bundled_robots": "robots", "load": "robots", "load_urdf": "robots",
    "SearchOptions": "search",
    "Simulation": "simulate", "simulate": "simulate", "simulate_open_loop": "simulate",
}

#: The package's modules (``nonholo.check`` and the like work without importing them first).
_MODULES = frozenset({
    "check", "cli", "collision", "connection", "constants", "constraints", "errors", "estimate", "feedback",
    "identify", "integrate", "maps", "mjcf", "model", "output", "planfile", "planner", "plots", "polish", "problem",
    "profiles", "replay", "results", "robots", "robust", "search", "simulate", "swing",
    "trajectory", "turning", "viewer"})

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .check import verify
    from .constants import PAPER_FIG5, PAPER_GOAL, PAPER_MAX_ACC, PAPER_START
    from .collision import (Clearance, CollisionWorld, Obstacle, Scene, box, capsule,
                            cylinder, load_scene, mesh, sphere)
    from .constraints import (AccelerationLimit, Constraint, ConstraintSet, FreeRotation,
                              JerkLimit, PositionLimit, Resolution, TorqueLimit, VelocityLimit)
    from .errors import (CollisionError, GravityOnPassiveError, InputError, IntegrableConstraintError,
                         NonholoError, NoPlanError, NotRevoluteError, PassiveJointError,
                         RobotLoadError, UnsupportedRobotError)
    from .feedback import Gains, Landing, LandingController, Replan
    from .identify import FitReport, InertialFit, robot_with_parameters
    from .integrate import RK4, Adaptive
    from .maps import RobotSpec, feasibility_map
    from .model import UnderactuatedRobot, perturbed
    from .planner import plan, replan
    from .polish import PolishedPlan, PolishOptions, polish_plan
    from .robust import Uncertainty
    from .problem import SwingACache
    from .profiles import CYCLOID, BangBang, Cycloid, Profile, Trapezoid, make_profile
    from .results import Check, Durations, Phase, Plan, PolishReport, Samples
    from .robots import bundled_robots, load, load_urdf
    from .search import SearchOptions
    from .simulate import Simulation, simulate, simulate_open_loop

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.1.0"

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        if name in _MODULES:  # nonholo.maps, nonholo.check, ...: the submodule itself
            return import_module(f".{name}", __name__)
        raise AttributeError(f"module 'nonholo' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value  # the next access is a plain lookup
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
