"""Shared fixtures: small named instances; the grouping of tests for parallel runs."""

from __future__ import annotations

import pytest

from uavai.network.scenario import Scenario, random_scenario
from uavai.routing import Problem

#: Fixture scopes made once per module, package or session: a test using one runs beside the others.
_SHARED_SCOPES = ("class", "module", "package", "session")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist's ``--dist loadgroup`` (pyproject.toml), the tests that share a fixture made
    once per module (or per package or session, from a conftest) are one group, run by one worker: the
    fixture is made once, not once in each worker. Every other test is scheduled alone. The order of
    the tests is unchanged."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    parent: dict[str, str] = {}

    def root(key: str) -> str:
        while parent.setdefault(key, key) != key:
            key = parent[key]
        return key

    keys_of = {}
    for item in items:
        info = getattr(item, "_fixtureinfo", None)    # pytest's FuncFixtureInfo; absent: no grouping
        keys = []
        for name, defs in sorted(getattr(info, "name2fixturedefs", {}).items()):
            fixturedef = defs[-1]
            if fixturedef.scope not in _SHARED_SCOPES or fixturedef.baseid == "":   # "": a plugin's
                continue
            keys.append(item.nodeid.split("::")[0] if fixturedef.scope in ("class", "module")
                        else f"{fixturedef.baseid}::{name}")
        for key in keys[1:]:
            parent[root(key)] = root(keys[0])
        keys_of[item] = keys
    for item, keys in keys_of.items():
        if keys and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(root(keys[0])))


@pytest.fixture
def tiny_scenario() -> Scenario:
    """Five hotspots of the training map, users from seed 7."""
    return random_scenario(5, seed=7, which="train")


@pytest.fixture
def tiny_problem(tiny_scenario: Scenario) -> Problem:
    return Problem.from_scenario(tiny_scenario)
