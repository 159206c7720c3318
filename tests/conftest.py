"""Shared fixtures: small named instances."""

from __future__ import annotations

import pytest

from uavai.network.scenario import Scenario, random_scenario
from uavai.routing import Problem


@pytest.fixture
def tiny_scenario() -> Scenario:
    """Five hotspots of the training map, users from seed 7."""
    return random_scenario(5, seed=7, which="train")


@pytest.fixture
def tiny_problem(tiny_scenario: Scenario) -> Problem:
    return Problem.from_scenario(tiny_scenario)
