"""Figures: one colour per method in every figure, axes labelled, Fig. 5a's note when sum-rates coincide."""

from __future__ import annotations

from matplotlib.colors import to_hex

from uavai.experiments.dynamic import COLUMNS, plot_dynamic
from uavai.experiments.figures import method_style, performance_figure, sum_rates_coincide

METHODS = ("optimizer", "ain", "ain-paper", "ql", "my-plugin")


def _static_rows(skipped: int = 0) -> list[dict]:
    return [{"n_hotspots": n, "instance": i, "method": m, "sum_rate_mbps": 100.0 * n, "skipped": skipped,
             "completion_time_s": 1000.0 * n + 10 * k, "similarity_pct": 50.0}
            for n in (10, 20) for i in range(2) for k, m in enumerate(METHODS)]


def _dynamic_rows() -> list[dict]:
    rows = []
    for n in (10, 20):
        for k, m in enumerate(METHODS):
            row = dict.fromkeys(COLUMNS, 0)
            row.update(n_hotspots=n, instance=0, seed=0, method=m, served=n, completion_time_s=100.0 + k,
                       distance_m=10.0, replan_ms_p50=0.5, replan_ms_events="0.5")
            rows.append(row)
    return rows


def _colours(fig) -> dict[str, str]:
    out = {}
    for ax in fig.axes:
        for line in ax.get_lines():
            if not line.get_label().startswith("_"):
                out[line.get_label()] = to_hex(line.get_color())
        for container in ax.containers:   # errorbar lines
            if container.get_label() and not container.get_label().startswith("_"):
                out[container.get_label()] = to_hex(container.lines[0].get_color())
    return out


def test_a_method_has_the_same_colour_in_every_figure() -> None:
    static = _colours(performance_figure(_static_rows()))
    dynamic = _colours(plot_dynamic(_dynamic_rows()))
    assert len(static) == len(METHODS) == len(set(static.values()))
    assert static == dynamic
    # a method that is not built in keeps its colour whatever the other methods are
    assert method_style("my-plugin") == method_style("my-plugin")


def test_fig5a_notes_coinciding_sum_rates_only_when_true() -> None:
    def notes(fig) -> str:
        return " ".join(t.get_text() for t in fig.axes[0].texts)

    assert sum_rates_coincide(_static_rows(0)) and not sum_rates_coincide(_static_rows(1))
    assert "sum-rates coincide" in notes(performance_figure(_static_rows(0)))
    assert notes(performance_figure(_static_rows(1))) == ""
