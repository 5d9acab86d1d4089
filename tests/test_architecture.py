"""The package's architecture and public contracts.

- Every module imports alone (in a fresh interpreter; and without the facade, loading only
  modules of lower layers).
- The layers: a module imports only modules strictly earlier in :data:`LAYERS`, anywhere in
  its file (top level, functions, ``if TYPE_CHECKING:``), and :data:`LAYERS` lists exactly the
  package's modules.
- A new constraint is one class, written outside the package.
- Refusals (bad constraints, unknown map keywords, plan files of a newer format), logging,
  the plan file's format and the frozen :class:`~nonholo.Plan`.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import logging
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import nonholo
from nonholo.constraints import Constraint
from nonholo.planfile import FORMAT_VERSION, PlanFile

PACKAGE_DIR = Path(nonholo.__file__).resolve().parent

#: The layers, bottom first: a module may import only modules strictly earlier in the list.
LAYERS = [
    "constants", "errors", "estimate", "model", "robots", "identify", "profiles", "swing", "integrate",
    "constraints", "collision", "connection", "problem", "search", "turning", "robust", "results", "replay",
    "check", "polish",
    "planner", "feedback", "simulate", "output", "planfile", "mjcf", "trajectory", "maps", "plots",
    "viewer", "cli",
]
RANK = {name: i for i, name in enumerate(LAYERS)}
#: Sub-packages of nonholo that hold data, not Python modules (``importlib.resources``).
DATA_PACKAGES = {"urdf"}


def package_modules() -> list[str]:
    """The modules of the package: every nonholo/*.py but the facade."""
    return sorted(p.stem for p in PACKAGE_DIR.glob("*.py") if p.stem != "__init__")


MODULES = package_modules()


# --------------------------------------------------------------------------------------------
# 1. Every module imports alone.


@pytest.mark.parametrize("module", MODULES)
def test_module_imports_alone(module: str) -> None:
    """``import nonholo.X`` in a fresh interpreter."""
    r = subprocess.run([sys.executable, "-c", f"import nonholo.{module}"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"import nonholo.{module} failed:\n{r.stderr}"


# The facade (nonholo/__init__.py) imports nearly everything before ``import nonholo.X`` runs,
# so a module could import only because the facade loaded its dependencies first. This script
# imports each module with the facade replaced by a bare package and reports which nonholo
# modules its import loaded (one interpreter for all modules; nonholo is unloaded in between).
_BARE_IMPORTS = textwrap.dedent("""
    import importlib, json, sys, traceback, types
    package_dir, modules = sys.argv[1], sys.argv[2:]
    out = {}
    for name in modules:
        for key in [k for k in sys.modules if k == "nonholo" or k.startswith("nonholo.")]:
            del sys.modules[key]
        bare = types.ModuleType("nonholo")
        bare.__path__ = [package_dir]
        sys.modules["nonholo"] = bare
        try:
            importlib.import_module("nonholo." + name)
        except BaseException:
            out[name] = {"error": traceback.format_exc()}
        else:
            out[name] = {"loaded": sorted(k[len("nonholo."):] for k in sys.modules
                                          if k.startswith("nonholo."))}
    print(json.dumps(out))
""")


@pytest.fixture(scope="module")
def bare_imports() -> dict[str, dict[str, object]]:
    r = subprocess.run([sys.executable, "-c", _BARE_IMPORTS, str(PACKAGE_DIR), *MODULES],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("module", MODULES)
def test_module_imports_without_the_facade(module: str, bare_imports) -> None:  # type: ignore[no-untyped-def]
    """Without nonholo/__init__.py, importing a module loads only itself and lower layers."""
    res = bare_imports[module]
    assert "error" not in res, f"nonholo.{module} does not import alone:\n{res.get('error')}"
    if module not in RANK:
        pytest.skip(f"{module} is not in LAYERS (test_layers_cover_the_package fails)")
    above = [m for m in res["loaded"]  # type: ignore[union-attr]
             if m != module and m.split(".")[0] not in DATA_PACKAGES
             and RANK.get(m.split(".")[0], len(LAYERS)) >= RANK[module]]
    assert not above, f"importing nonholo.{module} loads higher or unlisted layers: {above}"


# --------------------------------------------------------------------------------------------
# 2. The dependency direction.


def nonholo_imports(source: str, filename: str = "<source>") -> list[tuple[int, str]]:
    """Every import of a nonholo module in ``source`` (anywhere in the file), as (line,
    module) with module a name under nonholo (``"results"``), or ``""`` for the facade
    itself (``import nonholo``, ``from . import plan``)."""
    tree = ast.parse(source, filename)
    found: list[tuple[int, str]] = []

    def add(line: int, dotted: str) -> None:  # dotted: a full name, "nonholo.x.y" or "nonholo"
        parts = dotted.split(".")
        if parts[0] == "nonholo":
            found.append((line, parts[1] if len(parts) > 1 else ""))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(node.lineno, alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative to the package nonholo (it has no Python sub-packages)
                if node.level > 1:
                    found.append((node.lineno, f"<beyond the package: level {node.level}>"))
                    continue
                base = "nonholo" + (f".{node.module}" if node.module else "")
            else:
                base = node.module or ""
            if base == "nonholo":  # from . import x / from nonholo import x
                for alias in node.names:
                    sub = alias.name
                    add(node.lineno, f"nonholo.{sub}" if sub in MODULES or sub in DATA_PACKAGES
                        else "nonholo")
            else:
                add(node.lineno, base)
        elif isinstance(node, ast.Call):  # importlib.import_module("nonholo.x"), __import__
            f = node.func
            fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if fname in ("import_module", "__import__") and node.args:
                arg = node.args[0]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    if arg.value.startswith("."):
                        add(node.lineno, "nonholo" + arg.value)
                    else:
                        add(node.lineno, arg.value)
    return found


def test_import_collector_sees_every_form() -> None:
    """The collector itself: every way of importing a nonholo module is found."""
    src = textwrap.dedent("""
        from __future__ import annotations
        import os
        from typing import TYPE_CHECKING
        from .errors import InputError
        from . import plots
        from . import plan
        from nonholo.results import Plan
        import nonholo.maps
        import nonholo.search as s
        from nonholo import viewer
        import numpy.linalg
        if TYPE_CHECKING:
            from .simulate import Simulation
        def f():
            from .feedback import Gains
            import importlib
            importlib.import_module("nonholo.cli")
        class C:
            def g(self):
                try:
                    from .planfile import PlanFile
                except ImportError:
                    pass
    """)
    got = [m for _, m in nonholo_imports(src)]
    assert sorted(got) == sorted(["errors", "plots", "", "results", "maps", "search", "viewer",
                                  "simulate", "feedback", "cli", "planfile"])


def test_layers_cover_the_package() -> None:
    missing = sorted(set(MODULES) - set(LAYERS))
    gone = sorted(set(LAYERS) - set(MODULES))
    assert not missing, (f"modules not placed in the layer order LAYERS of "
                         f"tests/test_architecture.py: {missing}; add each where it belongs")
    assert not gone, f"LAYERS lists modules that nonholo/ no longer has: {gone}"
    assert len(LAYERS) == len(set(LAYERS)), "LAYERS lists a module twice"


def test_dependencies_point_down() -> None:
    """Each module imports only modules strictly earlier in LAYERS, anywhere in its file."""
    bad = []
    for module in MODULES:
        path = PACKAGE_DIR / f"{module}.py"
        if module not in RANK:
            continue  # reported by test_layers_cover_the_package
        for line, dep in nonholo_imports(path.read_text(encoding="utf-8"), str(path)):
            if dep in DATA_PACKAGES:
                continue
            if dep == "":
                bad.append(f"{module}.py:{line} imports the facade nonholo/__init__.py")
            elif dep not in RANK:
                bad.append(f"{module}.py:{line} imports nonholo.{dep}, which is not in LAYERS")
            elif RANK[dep] >= RANK[module]:
                bad.append(f"{module}.py:{line} imports nonholo.{dep} (layer {RANK[dep]}), "
                           f"not below {module} (layer {RANK[module]})")
    assert not bad, "imports against the layer order:\n" + "\n".join(bad)


# --------------------------------------------------------------------------------------------
# 3. A new constraint is one class.


class ToyCap(Constraint):
    """Caps the passive joint's speed |θ̇_p| during Swing A only (rad/s): θ̇_p = κ dθ_p/ds,
    so κ <= cap / max_s |dθ_p/ds| along Swing A."""

    name = "toy cap"

    def __init__(self, cap: float) -> None:
        self.cap = float(cap)
        self.seen: set[str] = set()

    def reads_table(self, robot) -> bool:  # type: ignore[no-untyped-def]
        return True

    def swing_kappa(self, robot, swing, path, which):  # type: ignore[no-untyped-def]
        self.seen.add(which)
        if which == "a":
            with np.errstate(divide="ignore"):
                return self.cap / np.abs(path.dtheta).max(axis=1)
        return np.full(path.theta.shape[0], np.inf)


def passive_peak(plan: nonholo.Plan, phase: nonholo.Phase) -> float:
    """Peak |θ̇_p| (rad/s) of the plan sampled at 2 kHz during ``phase``."""
    smp = plan.sample_rate(2000.0)
    sel = smp.phase == phase
    assert sel.any(), f"no samples in {phase.label}"
    return float(np.abs(smp.dq[sel, plan.robot.p]).max())


@dataclasses.dataclass
class CapCase:
    arm: nonholo.UnderactuatedRobot
    p0: nonholo.Plan
    p1: nonholo.Plan
    cap: float
    toy: ToyCap


# cap = fraction × p0's Swing A peak. The fractions are chosen so that p1's Swing B moves the
# passive joint faster than the cap: a constraint wrongly applied to Swing B too would fail.
CASES = {
    "planar_2r": (dict(passive="joint2"), nonholo.PAPER_START, nonholo.PAPER_GOAL, 0.4),
    "planar_3r": ({}, (0.0, 0.0, 0.0), (0.6, -0.4, 1.2), 0.1),
}


@pytest.fixture(scope="module")
def arm2() -> nonholo.UnderactuatedRobot:
    return nonholo.load("planar_2r", passive="joint2")


@pytest.fixture(scope="module")
def p0(arm2: nonholo.UnderactuatedRobot) -> nonholo.Plan:
    """The paper's example (Sec. 5), unconstrained beyond the paper's limits."""
    return nonholo.plan(arm2, nonholo.PAPER_START, nonholo.PAPER_GOAL)


@pytest.fixture(scope="module", params=sorted(CASES))
def cap_case(request, arm2, p0) -> CapCase:  # type: ignore[no-untyped-def]
    kw, start, goal, fraction = CASES[request.param]
    if request.param == "planar_2r":
        arm, base = arm2, p0
    else:
        arm = nonholo.load(request.param, **kw)
        base = nonholo.plan(arm, start, goal)
    cap = fraction * passive_peak(base, nonholo.Phase.SWING_A)
    toy = ToyCap(cap)
    return CapCase(arm, base, nonholo.plan(arm, start, goal, constraints=[toy]), cap, toy)


def test_toy_constraint_caps_swing_a(cap_case: CapCase) -> None:
    c = cap_case
    assert c.toy.seen == {"a", "b"}, f"the search asked the constraint about {c.toy.seen}"
    assert passive_peak(c.p0, nonholo.Phase.SWING_A) > 1.5 * c.cap  # the cap is binding
    assert passive_peak(c.p1, nonholo.Phase.SWING_A) <= c.cap * (1 + 1e-3)


def test_toy_constraint_plan_is_verified_and_slower(cap_case: CapCase) -> None:
    c = cap_case
    assert c.p1.check is not None
    assert c.p1.check.final_error < 1e-4
    assert c.p1.durations.total > c.p0.durations.total
    assert any(isinstance(k, ToyCap) for k in c.p1.constraints)


def test_toy_constraint_leaves_swing_b_alone(cap_case: CapCase) -> None:
    c = cap_case
    assert not (np.allclose(c.p1.intermediate, c.p0.intermediate)
                and np.isclose(c.p1.durations.total, c.p0.durations.total))
    peak_b = passive_peak(c.p1, nonholo.Phase.SWING_B)
    assert peak_b > c.cap, (f"Swing B's passive peak {peak_b:.4g} rad/s is within the cap "
                            f"{c.cap:.4g} rad/s meant for Swing A only")


# --------------------------------------------------------------------------------------------
# 4.–6. Refusals and logging.


def test_constraints_must_be_constraint_objects(arm2: nonholo.UnderactuatedRobot) -> None:
    with pytest.raises(nonholo.InputError, match="Constraint"):
        nonholo.plan(arm2, nonholo.PAPER_START, nonholo.PAPER_GOAL, constraints=[object()])


def test_package_logger_has_a_null_handler() -> None:
    handlers = logging.getLogger("nonholo").handlers
    assert any(isinstance(h, logging.NullHandler) for h in handlers), handlers


def test_grid_goals_logs_the_start_left_out(arm2, caplog) -> None:  # type: ignore[no-untyped-def]
    caplog.set_level(logging.INFO, logger="nonholo")
    axes = {"joint1": np.array([0.0, 0.5]), "joint2": np.array([0.0, 1.0])}
    goals = nonholo.maps.grid_goals(arm2, np.array([0.0, 0.0]), axes)
    assert goals.shape == (3, 2)
    assert not any(np.allclose(g, 0.0) for g in goals)
    recs = [r for r in caplog.records if r.name == "nonholo.maps" and r.levelno == logging.INFO]
    assert recs, [(r.name, r.levelname, r.getMessage()) for r in caplog.records]
    assert "start" in recs[0].getMessage()


def test_grid_goals_without_the_start_logs_nothing(arm2, caplog) -> None:  # type: ignore[no-untyped-def]
    caplog.set_level(logging.INFO, logger="nonholo")
    axes = {"joint1": np.array([0.25, 0.5]), "joint2": np.array([0.0, 1.0])}
    goals = nonholo.maps.grid_goals(arm2, np.array([0.0, 0.0]), axes)
    assert goals.shape == (4, 2)
    assert not [r for r in caplog.records if r.name == "nonholo.maps"]


MAP_AXES = {"joint1": np.array([0.0, 0.5]), "joint2": np.array([0.0, 1.0])}


def test_feasibility_map_refuses_unknown_keywords() -> None:
    spec = nonholo.RobotSpec(robot="planar_2r", passive="joint2")
    with pytest.raises(nonholo.InputError, match="refine"):
        nonholo.feasibility_map(spec, [0, 0], MAP_AXES, workers=1, refine=False)


def test_feasibility_map_refuses_before_any_work() -> None:
    """The keywords are checked before the robot is even loaded (an unloadable one here)."""
    spec = nonholo.RobotSpec(robot="no_such_robot_anywhere")
    with pytest.raises(nonholo.InputError, match="refine"):
        nonholo.feasibility_map(spec, [0, 0], MAP_AXES, workers=1, refine=False)


# --------------------------------------------------------------------------------------------
# 7. The plan file.


@pytest.fixture(scope="module")
def plan_file(p0: nonholo.Plan, tmp_path_factory) -> Path:  # type: ignore[no-untyped-def]
    return PlanFile.from_plan(p0).save(tmp_path_factory.mktemp("planfile") / "p.npz")


def test_plan_file_round_trips(p0: nonholo.Plan, plan_file: Path) -> None:
    original = PlanFile.from_plan(p0)
    back = PlanFile.load(plan_file)
    np.testing.assert_array_equal(back.samples.t, original.samples.t)
    np.testing.assert_array_equal(back.samples.q, original.samples.q)
    np.testing.assert_array_equal(back.s_b, original.s_b)
    assert back.joints == list(p0.robot.joint_names) and back.passive == p0.robot.p
    with np.load(plan_file) as z:
        assert int(z["format"]) == FORMAT_VERSION == 3
        assert str(z["kind"]) == "exact"


def test_plan_file_format_2_loads_as_exact(plan_file: Path, tmp_path: Path) -> None:
    old = _rewrite(plan_file, tmp_path / "v2.npz", drop=("kind",), format=2)
    assert PlanFile.load(old).kind == "exact"


def _rewrite(src: Path, dst: Path, drop: tuple[str, ...] = (), **set_: object) -> Path:
    with np.load(src) as z:
        data = {k: z[k] for k in z.files if k not in drop}
    data.update({k: np.asarray(v) for k, v in set_.items()})
    np.savez(dst, **data)
    return dst


def test_plan_file_format_1_still_loads(plan_file: Path, tmp_path: Path) -> None:
    old = _rewrite(plan_file, tmp_path / "v1.npz", drop=("format", "s_b"))
    with np.load(old) as z:
        assert "format" not in z.files and "s_b" not in z.files
    back = PlanFile.load(old)
    np.testing.assert_array_equal(back.s_b, back.s)
    np.testing.assert_array_equal(back.samples.t, PlanFile.load(plan_file).samples.t)


def test_plan_file_of_a_newer_format_is_refused(plan_file: Path, tmp_path: Path) -> None:
    new = _rewrite(plan_file, tmp_path / "v99.npz", format=99)
    with pytest.raises(nonholo.InputError, match="format"):
        PlanFile.load(new)


# --------------------------------------------------------------------------------------------
# 8. The plan is frozen; its check is attached by a copy.


def test_plan_is_frozen(p0: nonholo.Plan) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        p0.check = None  # type: ignore[misc]
    assert p0.check is not None


def test_verify_and_with_check(p0: nonholo.Plan) -> None:
    c = nonholo.verify(p0)
    assert isinstance(c, nonholo.Check)
    assert c.final_error < 1e-4 and c.residual_max < 1e-3
    changed = dataclasses.replace(c, final_error=0.5)
    q = p0.with_check(changed)
    assert q is not p0 and q.check is changed
    assert p0.check is not changed and p0.check.final_error < 1e-4  # the original is unchanged
    assert q.durations == p0.durations and np.array_equal(q.intermediate, p0.intermediate)
