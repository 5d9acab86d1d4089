"""Feasibility maps (the paper's Fig. 4), in parallel on any Executor (issue 6, maps part)."""

from __future__ import annotations

import csv
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from nonholo.cli import PAPER_FIG5, main
from nonholo.maps import RobotSpec, feasibility_map, parse_axis

SPEC = RobotSpec(robot="planar_2r", passive="joint2")


def test_parse_axis_reads_pi():
    name, v = parse_axis("joint2=-pi:pi:pi/12")
    assert name == "joint2" and len(v) == 25
    assert v[0] == pytest.approx(-np.pi) and v[-1] == pytest.approx(np.pi)
    for bad in ("joint2=0:1", "joint2=0:1:0", "joint2=a:b:c", "joint2=__import__('os'):1:1"):
        with pytest.raises(Exception, match="--grid"):
            parse_axis(bad)


@pytest.fixture(scope="module")
def fig4(tmp_path_factory):
    """The paper's Fig. 4 grid with the paper's search, through the CLI (2 processes)."""
    d = tmp_path_factory.mktemp("fig4")
    code = main(["map", "--robot", "planar_2r", "--passive", "joint2", "--start", "0", "0",
                 "--grid", "joint1=0:pi:pi/12", "joint2=-pi:pi:pi/12", "--workers", "2",
                 "--csv", str(d / "fig4.csv"), "--image", str(d / "fig4.png")])
    assert code == 0
    with open(d / "fig4.csv") as fh:
        rows = list(csv.DictReader(fh))
    return rows, d


def test_fig4_most_goals_within_10_s(fig4):
    rows, d = fig4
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
    kw = dict(step=np.pi / 36, refine=False)
    local = feasibility_map(SPEC, [0, 0], axes, workers=1, **kw)
    with ThreadPoolExecutor(2) as ex:
        threaded = feasibility_map(SPEC, [0, 0], axes, executor=ex, **kw)
    assert local.points == threaded.points
    assert all(p.found for p in local.points)


def test_dask_local_cluster_gives_the_same_map():
    distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")
    axes = {"joint1": np.array([0.5, 1.5]), "joint2": np.array([-1.0, 1.0])}
    kw = dict(step=np.pi / 36, refine=False)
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


def test_default_search_is_never_worse_than_the_exhaustive_one(fig4):
    """Over the Fig. 4 goals, the default search (candidates ranked with RK4 64, refined,
    finalists re-planned with RK4 256) is never more than 1e-3 s above the paper's exhaustive
    ±π at π/180 search with RK4 256, and finds every goal that it finds."""
    rows, _ = fig4
    exhaustive = {(round(float(r["goal_joint1"]), 9), round(float(r["goal_joint2"]), 9)):
                  (r["found"] == "1", float(r["total"])) for r in rows}
    axes = dict([parse_axis("joint1=0:pi:pi/12"), parse_axis("joint2=-pi:pi:pi/12")])
    fast = feasibility_map(SPEC, [0, 0], axes, workers=2, refine=True)
    better = 0
    for p in fast.points:
        found, total = exhaustive[(round(p.goal[0], 9), round(p.goal[1], 9))]
        if found:
            assert p.found, p
            assert p.total <= total + 1e-3, (p.goal, p.total, total)
            better += p.total < total - 1e-6
    assert better > 0.9 * len(fast.points)  # refinement pays almost everywhere
