"""Collision-aware planning: the robot's geometry (coal through Pinocchio), the floor, obstacles,
the Clearance constraint in the search, the plan's clearance report, scene files and the CLI.

The planned motions are checked by a separate distance pass at 2 kHz (coal distances of every
pair at every sample), not by the bound the planner uses between its samples."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import nonholo
from nonholo.cli import main
from nonholo.collision import Clearance, CollisionWorld, Scene, box, load_scene, sphere

URDF = Path(__file__).parent / "data" / "planar_2r_collision.urdf"
CLEAR = 0.01


@pytest.fixture(scope="module")
def arm() -> nonholo.UnderactuatedRobot:
    return nonholo.load(urdf=URDF)


def dense_min(plan: nonholo.Plan, world: CollisionWorld, rate: float = 2000.0) -> float:
    """The smallest distance of any checked pair over the plan sampled at ``rate``."""
    t = np.linspace(0.0, plan.durations.total, int(plan.durations.total * rate) + 1)
    return float(world.distances(plan.sample(t).q).min())


def tip(arm: nonholo.UnderactuatedRobot, theta: np.ndarray) -> np.ndarray:
    """Where link 2's far end is (m)."""
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, arm.configuration(theta[None])[:, 0])
    return data.oMi[2].act(np.array([0.3, 0.0, 0.0]))


def test_robots_without_geometry_plan_as_before():
    """The paper's arm has no collision geometry: the scene changes nothing, to the bit."""
    paper = nonholo.load("planar_2r")
    a = nonholo.plan(paper, [0, 0], nonholo.PAPER_GOAL)
    b = nonholo.plan(paper, [0, 0], nonholo.PAPER_GOAL, scene=None)
    assert a.constraints.of(Clearance) is None
    assert a.durations.total == b.durations.total
    assert np.array_equal(a.intermediate, b.intermediate)
    assert np.isnan(a.check.clearance) and a.check.clearance_pair == ""
    with pytest.raises(nonholo.InputError, match="no collision geometry"):
        nonholo.plan(paper, [0, 0], nonholo.PAPER_GOAL, scene=Scene(obstacles=(sphere(0.1),)))
    with pytest.raises(nonholo.InputError, match="clearance"):  # checked even where unused
        nonholo.plan(paper, [0, 0], nonholo.PAPER_GOAL, clearance=float("nan"))


def test_world_pairs_floor_and_reach(arm):
    w = CollisionWorld(arm, Scene(obstacles=(box([0.1, 0.1, 0.1], [1.0, 0, 0], name="b"),)))
    # joint-adjacent links are not paired (no SRDF); the base stands on the floor
    assert not any("base_link" in p and "link1" in p for p in w.pairs)
    assert w.floor == pytest.approx(-0.04)
    assert not any(p.startswith("base_link") and p.endswith("floor") for p in w.pairs)
    assert any(p.endswith("– b") for p in w.pairs)
    # reach: joint 1 moves geometry out to about 0.6 m, joint 2 about 0.3 m
    assert 0.55 < w.reach[:, 0].max() < 0.7 and 0.28 < w.reach[:, 1].max() < 0.36
    assert not w.reach[w.robot_geoms:].any()  # the scene does not move
    # the distance to the box: link 2's tip at x = 0.6, the box's face at x = 0.95
    d = w.distances(np.zeros((1, 2)))[0]
    assert min(d[i] for i, p in enumerate(w.pairs) if p.endswith("– b")) == pytest.approx(
        0.35 - 0.0, abs=0.02)


def test_the_bound_between_samples_is_conservative(arm):
    """A path checked at two far-apart samples reports no more than the truth in between."""
    w = CollisionWorld(arm, Scene(obstacles=(sphere(0.03, [0.0, 0.45, 0.025], name="s"),)))
    path = np.array([[-0.6, 0.0], [0.6, 0.0]])  # link 1 sweeps past the sphere's side
    fine = np.column_stack([np.linspace(-0.6, 0.6, 2001), np.zeros(2001)])
    truth = float(w.distances(fine).min())
    assert w.clear(path, target=0.5).distance <= truth + 1e-9  # a proof-only bound
    assert truth - 2e-3 <= w.clear(path).distance <= truth + 1e-9  # the minimum, within tol
    assert w.clear(path, target=truth - 0.005).distance >= truth - 0.005  # proved clear
    assert w.clear(path, target=truth + 0.005).distance < truth + 0.005  # not clear


def test_a_joint_that_turns_back_between_samples_is_bounded(arm):
    """The passive joint swings out to 1 rad and back between two samples that are the same
    configuration, into a sphere: a bound that takes |Δθ| as the joint's whole motion would
    call the path clear; with its curvature (|d²θ_p/du²| ≤ 8 rad) it is halved on the path
    and the collision found."""
    out = np.array([0.0, 1.0])
    where = tip(arm, out)  # link 2's tip at the swing's height
    w = CollisionWorld(arm, Scene(floor=None, obstacles=(sphere(0.03, where, name="s"),)))

    def at(u: np.ndarray) -> np.ndarray:
        u = np.atleast_1d(u)
        return np.column_stack([np.zeros(u.size), 4.0 * u * (1.0 - u)])  # θ_p'' = −8

    samples, params = at(np.array([0.0, 1.0])), np.array([0.0, 1.0])
    assert float(w.distances(samples).min()) > 0.1  # both samples are far from the sphere
    truth = float(w.distances(at(np.linspace(0.0, 1.0, 2001))).min())
    assert truth < 0.0  # the tip passes through it
    blind = w.clear(samples, target=0.01, at=at, params=params)
    assert blind.distance > 0.01  # the monotone bound alone is fooled
    seen = w.clear(samples, target=0.01, at=at, params=params, curvature=np.array([0.0, 8.0]))
    assert seen.distance < 0.01
    assert truth - 2e-3 <= w.clear(samples, at=at, params=params,
                                   curvature=np.array([0.0, 8.0])).distance <= truth + 1e-9


def test_an_obstacle_on_the_optimum_gives_the_next_clear_posture(arm):
    goal = (1.0, -2.0)
    free = nonholo.plan(arm, [0, 0], goal)
    assert free.check.clearance >= CLEAR
    # a sphere where link 2's tip passes during the optimum's motion, clear of the start and
    # the goal
    for t in np.linspace(0.1, 0.9, 9) * free.durations.total:
        obstacle = sphere(0.02, tip(arm, free.sample(np.array([t])).q[0]), name="ball")
        world = CollisionWorld(arm, Scene(obstacles=(obstacle,)))
        ends = world.distances(np.array([free.start, free.goal]))
        if ends[:, [i for i, p in enumerate(world.pairs) if "ball" in p]].min() > 2 * CLEAR:
            break
    else:
        pytest.fail("no point of the optimum's path is clear of its start and goal")
    assert dense_min(free, world) < 0  # the optimum goes through it
    blocked = nonholo.plan(arm, [0, 0], goal, scene=Scene(obstacles=(obstacle,)))
    assert not np.allclose(blocked.intermediate, free.intermediate, atol=1e-3)
    assert blocked.durations.total >= free.durations.total - 1e-9
    assert blocked.check.clearance >= CLEAR
    assert dense_min(blocked, world) >= CLEAR - 1e-6
    assert blocked.check.defect <= 1e-6  # exact as ever


def test_no_clear_posture_refuses_naming_the_pair(arm):
    """Walls beside link 1 at the start: every swing of the active joint runs into one."""
    walls = tuple(box([0.2, 0.01, 0.05], [0.2 * np.cos(a), 0.2 * np.sin(a), 0.0],
                      [0.0, 0.0, a], name=f"wall{k}") for k, a in enumerate((0.6, -0.6)))
    with pytest.raises(nonholo.NoPlanError, match=r"link\d_0 – wall\d"):
        nonholo.plan(arm, [0, 0], (2.0, 1.0), scene=Scene(obstacles=walls))


def test_a_start_or_goal_within_the_clearance_is_refused(arm):
    near = sphere(0.02, [0.3, 0.0, 0.025], name="ball")  # on the elbow at the start
    with pytest.raises(nonholo.InputError, match="start: .*ball"):
        nonholo.plan(arm, [0, 0], (1.0, -2.0), scene=Scene(obstacles=(near,)))
    with pytest.raises(nonholo.InputError, match="clearance"):
        nonholo.plan(arm, [0, 0], (1.0, -2.0), clearance=-1.0)
    with pytest.raises(nonholo.InputError, match="floor"):
        Scene(floor="low")


def test_scene_files(tmp_path):
    f = tmp_path / "scene.yaml"
    f.write_text("floor: 0.1\nobstacles:\n  - {name: crate, box: [0.2, 0.3, 0.4], xyz: [1, 0, 0.2]}\n"
                 "  - {sphere: 0.05, xyz: [0.3, 0.3, 0.4]}\n"
                 "  - {cylinder: [0.04, 0.6], xyz: [0.4, -0.3, 0.3], rpy: [1.57, 0, 0]}\n"
                 "  - {capsule: [0.03, 0.4]}\n")
    sc = load_scene(f)
    assert sc.floor == 0.1 and [o.shape for o in sc.obstacles] == ["box", "sphere", "cylinder",
                                                                      "capsule"]
    assert sc.obstacles[0].name == "crate" and sc.obstacles[0].size == (0.2, 0.3, 0.4)
    for text, match in (("obstacles:\n  - {box: [1, 2]}\n", "takes 3"),
                        ("obstacles:\n  - {cone: 1}\n", "exactly one of"),
                        ("walls: []\n", "unknown keys"),
                        ("obstacles:\n  - {sphere: -1}\n", "positive"),
                        ("obstacles:\n  - {mesh: missing.stl}\n", "not found"),
                        ("obstacles: [\n", "YAML")):
        f.write_text(text)
        with pytest.raises(nonholo.InputError, match=match):
            load_scene(f)
    with pytest.raises(nonholo.InputError, match="not found"):
        load_scene(tmp_path / "none.yaml")


def test_cli_scene_floor_and_clearance(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    scene.write_text("obstacles:\n  - {name: ball, sphere: 0.05, xyz: [0.0, 0.55, 0.025]}\n")
    code = main(["plan", "--robot", str(URDF), "--start", "0", "0", "--goal", "1.0", "-2.0",
                 "--scene", str(scene), "--clearance", "0.02", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["check"]["clearance"] >= 0.02 and " – " in out["check"]["clearance_pair"]
    code = main(["plan", "--robot", str(URDF), "--start", "0", "0", "--goal", "1.0", "-2.0",
                 "--floor", "none"])
    text = capsys.readouterr().out
    assert code == 0 and "clearance" in text and "floor" not in text.split("clearance")[-1]
    for argv, what in ((["--floor", "low"], "--floor"), (["--floor", "1/0"], "--floor"),
                       (["--clearance", "-1"], "--clearance"),
                       (["--scene", str(tmp_path / "x.yaml")], "not found")):
        code = main(["plan", "--robot", str(URDF), "--start", "0", "0", "--goal", "1.0", "-2.0",
                     *argv])
        err = capsys.readouterr().err
        assert code == 2 and what in err and len(err.strip().splitlines()) == 1


class _Node:
    """A stand-in for a meshcat scene node: records what is drawn where."""

    def __init__(self) -> None:
        self.children: dict[str, _Node] = {}
        self.object = None
        self.transform = None

    def __getitem__(self, name: str) -> "_Node":
        return self.children.setdefault(name, _Node())

    def set_object(self, obj, material=None) -> None:
        self.object = obj

    def set_transform(self, T) -> None:
        self.transform = np.asarray(T)


def test_the_viewer_draws_the_floor_and_the_obstacles(arm):
    from nonholo.viewer import _draw_scene

    ball = sphere(0.03, [0.0, 0.55, 0.025], name="ball")
    p = nonholo.plan(arm, [0, 0], (1.0, -2.0), scene=Scene(obstacles=(ball,)), verify=False)
    node = _Node()
    assert _draw_scene(node, p, 0.6, np.zeros(3)) == 2
    assert set(node.children) == {"floor", "ball"}
    np.testing.assert_allclose(node["ball"].transform[:3, 3], [0.0, 0.55, 0.025])
    assert node["floor"].transform[2, 3] < -0.04  # just under the floor's surface
    paper = nonholo.plan(nonholo.load("planar_2r"), [0, 0], nonholo.PAPER_GOAL, verify=False)
    assert _draw_scene(_Node(), paper, 0.6, np.zeros(3)) == 0


def test_a_map_marks_the_goals_that_collide(tmp_path, capsys):
    import csv

    scene = tmp_path / "scene.yaml"
    tip = 0.6 * np.array([np.cos(1.5), np.sin(1.5)])  # link 2's tip at the goal (1.5, 0)
    scene.write_text(f"obstacles:\n  - {{name: ball, sphere: 0.05, xyz: [{tip[0]:.4f}, "
                     f"{tip[1]:.4f}, 0.025]}}\n")
    out = tmp_path / "map.csv"
    code = main(["map", "--urdf", str(URDF), "--start", "0", "0", "--grid", "joint1=0.5:2.5:1.0",
                 "joint2=-2:2:2", "--scene", str(scene), "--workers", "1", "--csv", str(out),
                 "--image", str(tmp_path / "map.png")])
    assert code == 0
    text = capsys.readouterr().out
    rows = list(csv.DictReader(open(out)))
    assert {r["outcome"] for r in rows} <= {"planned", "no plan", "collides"}
    hit = [r for r in rows if r["outcome"] == "collides"]
    assert hit and all("ball" in r["pair"] for r in hit)
    assert any(float(r["goal_joint1"]) == 1.5 and float(r["goal_joint2"]) == 0.0 for r in hit)
    assert any(r["outcome"] == "planned" for r in rows)
    assert f"{len(hit)} collide" in text and (tmp_path / "map.png").stat().st_size > 1000


def test_json_is_strict_without_collision_geometry(capsys):
    """No clearance to report: null, not NaN (which is not JSON)."""
    code = main(["plan", "--robot", "planar_2r", "--start", "0", "0", "--goal", "0.524",
                 "1.571", "--json"])
    assert code == 0

    def no_constants(name: str) -> None:
        raise AssertionError(f"non-JSON constant {name}")

    out = json.loads(capsys.readouterr().out, parse_constant=no_constants)
    assert out["check"]["clearance"] is None and out["check"]["clearance_pair"] == ""


def test_the_reach_bounds_every_point_in_every_configuration(arm):
    """Σ_j |Δθ_j| R_gj bounds how far any point of a geometry moves, folded or not."""
    w = CollisionWorld(arm, Scene(floor=None))
    from nonholo.collision import _act, _points

    model, data = w.model, w.model.createData()
    rng = np.random.default_rng(3)

    def points(q: np.ndarray) -> list[np.ndarray]:
        pin.forwardKinematics(model, data, arm.configuration(q[None])[:, 0])
        return [_act(data.oMi[g.parentJoint] * g.placement, _points(g))
                for g in w.geom.geometryObjects[:w.robot_geoms]]

    worst = 0.0
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, arm.n)
        dq = rng.uniform(-0.05, 0.05, arm.n)
        moved = [np.linalg.norm(b - a, axis=1).max() for a, b in zip(points(q), points(q + dq))]
        bound = np.abs(dq) @ w.reach[:w.robot_geoms].T
        worst = max(worst, float(np.max(np.array(moved) / np.maximum(bound, 1e-12))))
    assert worst <= 1.0 + 1e-9


def test_a_free_rotation_that_would_take_a_turn_more_is_kept_short(arm):
    """With min_free, connect() adds a turn where the short way is too quick: through an
    obstacle, κ_A is bounded so that the short way lasts min_free instead."""
    from nonholo.constraints import FreeRotation

    ball = sphere(0.03, [0.3, 0.2, 0.025], name="ball")  # on link 2 at θ_p = π/2
    c = Clearance(CollisionWorld(arm, Scene(floor=None, obstacles=(ball,))))
    rot = lambda min_free: FreeRotation(np.array([[0.0]]), np.array([0.0]), np.array([2.0]),
                                        np.array([0.1]), True, min_free)
    fine = nonholo.Resolution.FINE
    assert np.isinf(c.free_kappa(arm, rot(0.0), fine)[0])
    assert c.free_kappa(arm, rot(0.5), fine)[0] == pytest.approx(0.1 / (2.0 * 0.5))


def test_a_table_under_the_base_does_not_block_it(arm):
    table = box([1.0, 1.0, 0.1], [0.0, 0.0, -0.09], name="table")  # the base sits on it
    p = nonholo.plan(arm, [0, 0], (1.0, -2.0), scene=Scene(floor=None, obstacles=(table,)))
    assert p.check.clearance >= CLEAR and "table" in " ".join(
        CollisionWorld(arm, Scene(floor=None, obstacles=(table,))).pairs)
