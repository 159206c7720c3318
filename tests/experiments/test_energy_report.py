"""The reproduction's energy section (uavai.experiments.energy; docs/energy.md): energies derived from the
rows equal the route energies of the routing code, and the section and figure are drawn from them."""

from __future__ import annotations

import pytest

from uavai.experiments.energy import energy_figure, energy_rows, energy_section
from uavai.network.energy import hover_power_w
from uavai.network.scenario import random_scenario
from uavai.params import UAVParams
from uavai.routing import Problem, solve


def _rows():
    rows = []
    for n in (5, 12):
        for i in range(2):
            p = Problem.from_scenario(random_scenario(n, 10 * n + i))
            for method, solver in (("optimizer", "default"), ("two-opt", "two-opt")):
                sol = solve(p, solver, seed=i)
                m = sol.metrics
                rows.append({"method": method, "n_hotspots": n, "instance": i, "distance_m": m.distance_m,
                             "completion_time_s": m.completion_time_s, "energy": m.energy_j,
                             "hover_s": float(p.service_s[sol.route].sum())})
    return rows


def test_energy_from_the_rows_equals_the_route_energy() -> None:
    rows = _rows()
    for r, e in zip(rows, energy_rows(rows), strict=True):
        assert e["energy_kj"] * 1e3 == pytest.approx(r["energy"], rel=1e-9)
        assert e["hover_share_pct"] == pytest.approx(100 * hover_power_w(UAVParams()) * r["hover_s"]
                                                     / r["energy"], rel=1e-9)
        assert 0 < e["hover_share_pct"] < 100


def test_section_and_figure() -> None:
    rows = _rows()
    text = energy_section(rows, ["optimizer", "two-opt"])
    assert "| method | N = 5 | N = 12 |" in text and "% hover)" in text and "12.60 J/m" in text
    fig = energy_figure(rows, ["optimizer", "two-opt"])
    assert len(fig.axes) == 2
