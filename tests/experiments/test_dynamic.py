"""The dynamic-mission experiment: rows, determinism (serial = parallel), table and figure."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest

from uavai.errors import ParameterError
from uavai.experiments.dynamic import (
    COLUMNS,
    TIMING,
    DynamicConfig,
    dynamic_instance,
    dynamic_table,
    plot_dynamic,
    run_dynamic,
    save_dynamic_figure,
)
from uavai.experiments.runner import instance_seeds
from uavai.network.scenario import random_scenario

CONFIG = DynamicConfig(hotspots=(6, 9), instances=2, methods=("optimizer",), appear_frac=0.34,
                       disappear_frac=0.34, users_frac=0.2)


def strip(rows):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


def test_instances_are_the_static_ones_plus_events():
    scenario, schedule, seed, _ = dynamic_instance(CONFIG, 9, 1)
    assert seed == instance_seeds(0, 9, 1)[0]
    assert scenario.ids == random_scenario(9, seed).ids
    kinds = [e.kind for e in schedule]
    assert CONFIG.counts(9) == (3, 0, 3, 2)
    assert (kinds.count("appear"), kinds.count("disappear"), kinds.count("users")) == (3, 3, 2)
    # at N = 100 every test-map hotspot is active: the appearing ones are fresh
    assert DynamicConfig(appear_frac=0.1).counts(100) == (0, 10, 10, 5)
    assert DynamicConfig(appear_frac=0.1).counts(95) == (5, 5, 10, 5)
    _, schedule, _, _ = dynamic_instance(DynamicConfig(hotspots=(100,), methods=("optimizer",)), 100, 0)
    assert sorted(e.hotspot for e in schedule if e.kind == "appear") == [f"new{k:03d}" for k in range(10)]


def test_rows_are_complete_and_deterministic():
    rows = run_dynamic(CONFIG)
    assert len(rows) == 4 and all(tuple(r) == COLUMNS for r in rows)
    for r in rows:
        assert r["served"] + r["missed_skipped"] + r["missed_vanished"] + r["missed_deadline"] \
            + r["missed_late"] == r["known"] == r["n_hotspots"] + r["n_appear"]
        assert r["replans"] == len(r["replan_ms_events"].split())
    assert strip(rows) == strip(run_dynamic(CONFIG))
    with ThreadPoolExecutor(2) as pool:
        assert strip(run_dynamic(CONFIG, executor=pool)) == strip(rows)


def test_table_and_figure(tmp_path):
    rows = run_dynamic(CONFIG)
    table = dynamic_table(rows).splitlines()
    assert len(table) == 2 + 2 and table[2].startswith("| 6 | optimizer | 2 |")
    fig = plot_dynamic(rows)
    assert len(fig.axes) == 4
    save_dynamic_figure(rows, tmp_path / "dyn.png")
    assert (tmp_path / "dyn.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_config_is_checked():
    with pytest.raises(ParameterError, match=r"DynamicConfig\.appear_frac"):
        DynamicConfig(appear_frac=1.5)
    with pytest.raises(ParameterError, match=r"disappear_frac \+ users_frac must be <= 1"):
        DynamicConfig(disappear_frac=0.7, users_frac=0.5)
    with pytest.raises(ParameterError, match=r"DynamicConfig\.hotspots"):
        DynamicConfig(hotspots=(0,))


def test_fractions_summing_to_one_are_feasible_for_odd_n():
    """disappear_frac + users_frac <= 1 is accepted, so every N must give a schedule (round(1.5) = 2)."""
    config = DynamicConfig(hotspots=(3,), instances=1, methods=("optimizer",), appear_frac=0.0,
                           disappear_frac=0.5, users_frac=0.5)
    for n in range(1, 12):
        _, _, disappear, users = config.counts(n)
        assert disappear + users <= n
    assert config.counts(3) == (0, 0, 2, 1)
    _, schedule, _, _ = dynamic_instance(config, 3, 0)
    kinds = [e.kind for e in schedule]
    assert (kinds.count("disappear"), kinds.count("users")) == (2, 1)
