"""Shared fixtures: the paper's arm and its Fig. 5 plans (computed once per test session)."""

from __future__ import annotations

import pytest
from hypothesis import settings

# The same examples on every run (CI must not be flaky); failures found once are kept as
# explicit regression tests.
settings.register_profile("nonholo", derandomize=True, deadline=None)
settings.load_profile("nonholo")

import nonholo
from nonholo.constants import PAPER_GOAL, PAPER_START


@pytest.fixture(scope="session")
def planar_2r() -> nonholo.UnderactuatedRobot:
    return nonholo.load("planar_2r", passive="joint2")


@pytest.fixture(scope="session")
def paper_plan_grid(planar_2r: nonholo.UnderactuatedRobot) -> nonholo.Plan:
    """Fig. 5 with the paper's own search (θ_a0 ± π at π/180, no refinement)."""
    return nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL, search_options=nonholo.SearchOptions(mode="grid"))


@pytest.fixture(scope="session")
def paper_plan(planar_2r: nonholo.UnderactuatedRobot) -> nonholo.Plan:
    """Fig. 5 with the default search (grid, then refined)."""
    return nonholo.plan(planar_2r, PAPER_START, PAPER_GOAL)
