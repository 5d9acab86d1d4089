"""Feasibility maps (the paper's Fig. 4), in parallel on any Executor (issue 6, maps part)."""

from __future__ import annotations

import csv
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import nonholo

from nonholo.cli import main
from nonholo.constants import PAPER_FIG5
from nonholo.cli import parse_axis
from nonholo.maps import RobotSpec, feasibility_map

SPEC = RobotSpec(robot="planar_2r", passive="joint2")


def test_parse_axis_reads_pi():
    name, v = parse_axis("joint2=-pi:pi:pi/12")
    assert name == "joint2" and len(v) == 25
    assert v[0] == pytest.approx(-np.pi) and v[-1] == pytest.approx(np.pi)
    for bad in ("joint2=0:1", "joint2=0:1:0", "joint2=a:b:c", "joint2=__import__('os'):1:1"):
        with pytest.raises(Exception, match="--grid"):
            parse_axis(bad)


def _fig4_map(d, *search: str) -> list[dict[str, str]]:
    code = main(["map", "--robot", "planar_2r", "--passive", "joint2", "--start", "0", "0",
                 "--grid", "joint1=0:pi:pi/12", "joint2=-pi:pi:pi/12", "--workers", "2",
                 "--csv", str(d / "fig4.csv"), "--image", str(d / "fig4.png"), *search])
    assert code == 0
    with open(d / "fig4.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def fig4(tmp_path_factory):
    """The paper's Fig. 4 grid with the paper's exhaustive search, through the CLI (2 procs)."""
    d = tmp_path_factory.mktemp("fig4")
    return _fig4_map(d, "--search", "grid"), d


@pytest.fixture(scope="module")
def fig4_fast(tmp_path_factory):
    """The same map with the default, fast search."""
    d = tmp_path_factory.mktemp("fig4_fast")
    return _fig4_map(d), d


@pytest.mark.parametrize("which", ["fig4", "fig4_fast"])
def test_fig4_most_goals_within_10_s(which, request):
    rows, d = request.getfixturevalue(which)
    assert len(rows) == 324  # 13 x 25 goals, less the start
    found = [r for r in rows if r["found"] == "1"]
    assert len(found) >= 0.95 * 324
    assert sum(float(r["total"]) < 10.0 for r in found) >= 0.90 * 324
    assert (d / "fig4.png").stat().st_size > 20_000


def test_fig4_goal_of_fig5_gives_the_fig5_plan(fig4):
    rows, _ = fig4
    row = min(rows, key=lambda r: abs(float(r["goal_joint1"]) - 0.524)
              + abs(float(r["goal_joint2"]) - 1.571))
    assert float(row["intermediate_joint1"]) == pytest.approx(PAPER_FIG5["intermediate"], abs=0.01)
    for key in ("swing_a", "free", "swing_b", "total"):
        assert float(row[key]) == pytest.approx(PAPER_FIG5[key], abs=0.01)


def test_any_executor_gives_the_same_map():
    """A thread pool and the in-process loop agree (any concurrent.futures.Executor works)."""
    axes = {"joint1": np.array([0.5, 1.5]), "joint2": np.array([-1.0, 1.0])}
    kw = dict(search_options=nonholo.SearchOptions(mode="grid", step=np.pi / 36))
    local = feasibility_map(SPEC, [0, 0], axes, workers=1, **kw)
    with ThreadPoolExecutor(2) as ex:
        threaded = feasibility_map(SPEC, [0, 0], axes, executor=ex, **kw)
    assert local.points == threaded.points
    assert all(p.found for p in local.points)


def test_dask_local_cluster_gives_the_same_map():
    distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")
    axes = {"joint1": np.array([0.5, 1.5]), "joint2": np.array([-1.0, 1.0])}
    kw = dict(search_options=nonholo.SearchOptions(mode="grid", step=np.pi / 36))
    local = feasibility_map(SPEC, [0, 0], axes, workers=1, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = feasibility_map(SPEC, [0, 0], axes, executor=client.get_executor(), **kw)
    assert remote.points == local.points


@pytest.mark.parametrize("argv, needle", [
    (["--grid", "joint1=0:1:0.5", "nosuch=0:1:0.5"], "no joint 'nosuch'"),
    (["--grid", "joint1=0:1:0.5", "joint1=0:1:0.5"], "two --grid axes"),
    (["--grid", "joint1=0:1", "joint2=0:1:0.5"], "JOINT=LO:HI:STEP"),
])
def test_map_cli_refusals(argv, needle, tmp_path, capsys):
    code = main(["map", "--robot", "planar_2r", "--start", "0", "0", *argv,
                 "--csv", str(tmp_path / "m.csv"), "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_default_search_is_never_worse_than_the_exhaustive_one(fig4, fig4_fast):
    """Over the Fig. 4 goals, the default search (5° nodes with RK4 32, splined, finalists
    integrated in full) is never more than 1e-3 s above the paper's exhaustive ±π at π/180
    search (every candidate integrated in full), and finds every goal that it finds."""
    def by_goal(rows):
        return {(round(float(r["goal_joint1"]), 9), round(float(r["goal_joint2"]), 9)):
                (r["found"] == "1", float(r["total"]) if r["found"] == "1" else np.inf)
                for r in rows}

    exhaustive, fast = by_goal(fig4[0]), by_goal(fig4_fast[0])
    assert exhaustive.keys() == fast.keys()
    better = 0
    for goal, (found, total) in exhaustive.items():
        if found:
            assert fast[goal][0], goal
            assert fast[goal][1] <= total + 1e-3, (goal, fast[goal][1], total)
            better += fast[goal][1] < total - 1e-6
    assert better > 0.9 * len(fast)  # the finer, continuous search pays almost everywhere


@pytest.mark.parametrize("goal", [(0.524, 1.571), (2.5, -2.0), (1.0, 0.3)])
def test_batched_and_plain_plans_agree(planar_2r, goal):
    """The same plan (θ_am, times to 1e-9) from one batched Pinocchio call per stage and from the
    plain loop of scalar pin.rnea calls, with the default (fast) search."""
    from nonholo import plan

    a = plan(planar_2r, [0.0, 0.0], list(goal), verify=False, integrator=nonholo.RK4(64))
    b = plan(planar_2r, [0.0, 0.0], list(goal), verify=False,
             integrator=nonholo.RK4(64, kernel="plain"))
    np.testing.assert_allclose(a.intermediate, b.intermediate, atol=1e-9, rtol=0)
    for k in ("swing_a", "free", "swing_b"):
        assert abs(getattr(a.durations, k) - getattr(b.durations, k)) < 1e-9
