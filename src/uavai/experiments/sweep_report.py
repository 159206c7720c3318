"""Figures and report of a parameter sweep, drawn from its table as read back from disk.

One figure per swept parameter (``sweep_<parameter>.png``): one panel per (metric, N), the metric
against the parameter's values, one line per method, mean ± one standard deviation over the rows with
that value (instances, root seeds and every other swept parameter pooled). ``report.md``: the run, the
points, and the table behind each figure.
"""

from __future__ import annotations

import json
import re
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from uavai.experiments.figures import label, method_style, save_png
from uavai.experiments.sweep_config import SweepConfig, SweepPoint
from uavai.experiments.tables import Table

#: Units of the metrics in figures and tables.
UNITS = {"completion_time_s": "s", "makespan_s": "s", "sum_rate_mbps": "Mbit/s", "distance_m": "m",
         "similarity_pct": "%", "plan_time_ms": "ms", "plan_ms": "ms", "replan_ms_p50": "ms",
         "replan_ms_max": "ms"}


def figure_name(param: str) -> str:
    return "sweep_" + re.sub(r"[^A-Za-z0-9]+", "_", param) + ".png"


def _groups(columns: Sequence[tuple[str, str]], rows: Table, param: str, metric: str
            ) -> dict[tuple[Any, int, str], np.ndarray]:
    names = [c for c, _ in columns]
    ip, inn, im, iv = (names.index(c) for c in (param, "n_hotspots", "method", metric))
    out: dict[tuple[Any, int, str], list[float]] = {}
    for r in rows:
        out.setdefault((r[ip], r[inn], r[im]), []).append(float(r[iv]))
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def _stats(v: np.ndarray) -> tuple[float, float, int]:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan"), float("nan"), 0
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0, int(v.size)


def _values(config: SweepConfig, points: Sequence[SweepPoint], param: str) -> list[Any]:
    vals = list(dict.fromkeys(dict(p.values)[param] for p in points))
    if all(isinstance(v, int | float) for v in vals):
        return sorted(vals)
    return vals


def parameter_figure(config: SweepConfig, points: Sequence[SweepPoint], columns: Sequence[tuple[str, str]],
                     rows: Table, param: str) -> Figure:
    """The metrics of ``config`` against ``param``, one panel per (metric, N), one line per method."""
    values = _values(config, points, param)
    numeric = all(isinstance(v, int | float) for v in values)
    xs = np.asarray(values, dtype=float) if numeric else np.arange(len(values), dtype=float)
    ns, metrics = config.hotspots, config.metrics
    fig = Figure(figsize=(3.6 * len(ns) + 0.6, 3.0 * len(metrics) + 0.4), layout="constrained")
    axes = fig.subplots(len(metrics), len(ns), squeeze=False)
    span = (xs.max() - xs.min()) if len(xs) > 1 else 1.0
    for a, metric in enumerate(metrics):
        groups = _groups(columns, rows, param, metric)
        for b, n in enumerate(ns):
            ax = axes[a][b]
            for k, m in enumerate(config.methods):
                st = [_stats(groups[(v, n, m)]) if (v, n, m) in groups else (np.nan, np.nan, 0)
                      for v in values]
                mean = np.array([s[0] for s in st])
                std = np.array([s[1] for s in st])
                if not np.isfinite(mean).any():
                    continue
                dodge = (k - (len(config.methods) - 1) / 2) * 0.01 * (span or 1.0)
                ax.errorbar(xs + dodge, mean, yerr=std, capsize=3, lw=1.3, ms=4, label=label(m),
                            **method_style(m))
            if not numeric:
                ax.set_xticks(xs, [str(v) for v in values], fontsize=8)
            ax.set_xlabel(param)
            unit = UNITS.get(metric)
            ax.set_ylabel(f"{metric} ({unit})" if unit else metric, fontsize=9)
            ax.set_title(f"N = {n}", fontsize=10)
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=8)
    handles, labels = axes[0][0].get_legend_handles_labels()
    if handles:
        axes[0][-1].legend(handles, labels, fontsize=8)
    title = f"{', '.join(metrics)} against {param} (mean ± std; other parameters pooled)"
    fig.suptitle(textwrap.fill(title, width=max(40, 48 * len(ns))), fontsize=10)
    return fig


def _fmt(x: float, metric: str) -> str:
    if not np.isfinite(x):
        return "-"
    digits = 0 if abs(x) >= 100 else 2 if abs(x) < 10 else 1
    return f"{x:.{digits}f}"


def parameter_table(config: SweepConfig, points: Sequence[SweepPoint], columns: Sequence[tuple[str, str]],
                    rows: Table, param: str) -> str:
    """Markdown: one line per (value, N, method), mean ± std of every metric."""
    values = _values(config, points, param)
    groups = {m: _groups(columns, rows, param, m) for m in config.metrics}
    head = f"| {param} | N | method | rows | " + " | ".join(
        f"{m} ({UNITS[m]})" if m in UNITS else m for m in config.metrics) + " |"
    lines = [head, "|" + "---|" * (3 + 1 + len(config.metrics))]
    for v in values:
        for n in config.hotspots:
            for method in config.methods:
                cells = []
                count = 0
                for m in config.metrics:
                    g = groups[m].get((v, n, method))
                    if g is None:
                        cells.append("-")
                        continue
                    mean, std, count = _stats(g)
                    cells.append(f"{_fmt(mean, m)} ± {_fmt(std, m)}")
                if count:
                    lines.append(f"| {v} | {n} | {label(method)} | {count} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_figures(out_dir: Path, config: SweepConfig, points: Sequence[SweepPoint],
                  columns: Sequence[tuple[str, str]], rows: Table) -> list[tuple[str, str]]:
    """One figure per swept parameter; (parameter, file name)."""
    figs = []
    for param in config.swept:
        name = figure_name(param)
        save_png(parameter_figure(config, points, columns, rows, param), out_dir / name)
        figs.append((param, name))
    return figs


def build_report(config: SweepConfig, points: Sequence[SweepPoint], columns: Sequence[tuple[str, str]],
                 rows: Table, figures: Sequence[tuple[str, str]], *, command: str, executor: str,
                 elapsed_s: float, tasks_run: int, models: Sequence[str]) -> str:
    """``report.md`` of a sweep: every number computed from ``rows``."""
    out = ["# Parameter sweep", ""]
    what = {"static": "paper §4: every method plans each instance once",
            "dynamic": "missions with hotspots that appear and disappear, replanned online",
            "fleet": "K UAVs (fleet.uavs) at the depot, every method's fleet planner plans each instance "
                     "once"}[config.experiment]
    out.append(f"Command: `{command}`. Experiment: **{config.experiment}** ({what}). "
               f"{len(points)} points x {len(config.hotspots)} N x {config.instances} instances = "
               f"{config.n_tasks} tasks"
               + (f" ({tasks_run} run now, the rest read back from an earlier run)"
                  if tasks_run < config.n_tasks else "") + ", "
               f"{len(rows)} rows, {elapsed_s:.1f} s on: {executor}.")
    out.append("")
    methods = ", ".join(label(m) for m in config.methods)
    out.append(f"Methods: {methods}. The learned methods plan with a model trained on "
               f"{config.examples} demonstrations (seed {config.model_seed}) of each point's scenario "
               "parameters, with the default UAV and channel: a point whose UAV or channel differs from "
               "the defaults tests the learned methods on a world they were not trained on."
               if any(m != "optimizer" for m in config.methods) else f"Methods: {methods}.")
    if models:
        out.append("")
        out.append("Model files: " + ", ".join(f"`{m}`" for m in models) + ".")
    out += ["", "Rows: `results.parquet` (and the same table as `results.csv`): one row per (point, "
            "instance, method).", ""]
    out += ["## Points", ""]
    keys = config.swept
    out.append("| point | root seed | " + " | ".join(keys) + " |")
    out.append("|" + "---|" * (2 + len(keys)))
    for p in points[:200]:
        out.append(f"| {p.index} | {p.root_seed} | " + " | ".join(str(v) for _, v in p.values) + " |")
    if len(points) > 200:
        out.append(f"\n({len(points) - 200} more points: see `results.parquet`.)")
    if config.base:
        out += ["", "Fixed at every point: " + ", ".join(f"`{k} = {v!r}`" for k, v in config.base) + "."]
    for param, name in figures:
        out += ["", f"## {param}", "",
                f"Mean ± standard deviation over the rows with each value of `{param}` (instances, root "
                "seeds and the other swept parameters pooled).", "",
                parameter_table(config, points, columns, rows, param),
                f"![{param}]({name})"]
    if not figures:
        out += ["", "## Results", "", "No parameter is swept (one point).", ""]
    out += ["", "## Configuration", "", "```json", json.dumps(config.to_dict(), indent=2), "```", ""]
    return "\n".join(out)
