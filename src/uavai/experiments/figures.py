"""The evaluation's figures (paper Figs. 4-6, and the modified-QL learning curve), drawn from data.

Every function takes rows as read back from ``results.csv`` (:func:`uavai.experiments.runner.read_results`)
and returns a :class:`matplotlib.figure.Figure` (no pyplot, no global state); :func:`save_png` writes
one atomically. Hotspot positions come from the test map, fixed by ``ScenarioParams.map_seed``.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from uavai.experiments.runner import REFERENCE, ExperimentConfig, Row, instance_scenario, summarise
from uavai.fileio import write_with

#: How each method is named in figures and the report: the paper's method is "AIn (paper, §3.2)"; the
#: default ``ain`` is named by what it is (active inference + local search, docs/planner.md).
LABELS = {"optimizer": "TSPWP optimizer", "ain": "AIn + local search", "ain-paper": "AIn (paper, §3.2)",
          "ql": "modified-QL"}
#: One colour and marker per method, the same in every figure (the optimizer is the grey reference).
_COLOURS = {"optimizer": "#444444", "ain": "#1f77b4", "ain-paper": "#17becf", "ql": "#d62728"}
_MARKERS = {"optimizer": "s", "ain": "o", "ain-paper": "^", "ql": "v"}
_FALLBACK_COLOURS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#ff7f0e")
_FALLBACK_MARKERS = ("D", "P", "X", "h", "<", ">")


def label(method: str) -> str:
    return LABELS.get(method, method)


def method_style(method: str) -> dict:
    """Colour and marker of ``method``: fixed for the built-in methods; for any other name derived from
    the name itself (not from its position in a list), so one method looks the same in every figure."""
    if method in _COLOURS:
        return {"color": _COLOURS[method], "marker": _MARKERS[method]}
    h = zlib.crc32(method.encode("utf-8"))
    return {"color": _FALLBACK_COLOURS[h % len(_FALLBACK_COLOURS)],
            "marker": _FALLBACK_MARKERS[(h // 7) % len(_FALLBACK_MARKERS)]}


def sum_rates_coincide(rows: Sequence[Row]) -> bool:
    """True when every method serves every hotspot on every instance: the total sum-rate (eq. 1) does
    not depend on the visiting order, so the methods' sum-rate curves are then identical."""
    return bool(rows) and all(int(r["skipped"]) == 0 for r in rows)


def _methods(rows: Sequence[Row], methods: Sequence[str] | None) -> list[str]:
    present = list(dict.fromkeys(r["method"] for r in rows))
    if methods is None:
        return present
    return [m for m in methods if m in present]


def nearest_sizes(available: Sequence[int], wanted: Sequence[int]) -> list[int]:
    """For each wanted N, the closest N the results have (duplicates removed, order kept)."""
    avail = sorted(set(available))
    if not avail:
        return []
    picked = [min(avail, key=lambda n: (abs(n - w), n)) for w in wanted]
    return list(dict.fromkeys(picked))


def trajectory_figure(rows: Sequence[Row], config: ExperimentConfig, *, sizes: Sequence[int] = (20, 50),
                      methods: Sequence[str] = ("ain", "ql"), instance: int = 0) -> Figure:
    """Paper Fig. 4: each method's route against the optimizer's, at each N in ``sizes``.

    One panel per (N, method): hotspots (marker area ~ sum-rate), the depot, the optimizer's tour
    (dashed) and the method's tour (solid). Methods missing from the results are left out; with
    none, the optimizer's tour is shown alone.
    """
    ns = nearest_sizes([r["n_hotspots"] for r in rows if r["instance"] == instance], sizes)
    shown = [m for m in _methods(rows, methods) if m != REFERENCE] or [REFERENCE]
    by = {(r["n_hotspots"], r["instance"], r["method"]): r for r in rows}
    fig = Figure(figsize=(4.2 * len(shown), 4.2 * max(1, len(ns))), layout="constrained")
    axes = fig.subplots(max(1, len(ns)), len(shown), squeeze=False)
    letters = "abcdefghijklmnop"
    for a, n in enumerate(ns):
        scen = instance_scenario(config, n, instance)
        pos = {h: scen.centres[k] for k, h in enumerate(scen.ids)}
        rate = scen.sum_rate_mbps
        for b, method in enumerate(shown):
            ax = axes[a][b]
            ax.scatter(scen.centres[:, 0], scen.centres[:, 1], s=8 + 60 * rate / max(rate.max(), 1e-9),
                       c="#bbbbbb", edgecolors="#666666", linewidths=0.5, zorder=2, label="hotspots")
            tours = [(method, dict(ls="-", lw=1.6, color=method_style(method)["color"]))]
            if method != REFERENCE:
                tours.insert(0, (REFERENCE, dict(ls="--", lw=1.2, color=method_style(REFERENCE)["color"])))
            for name, style in tours:
                row = by.get((n, instance, name))
                if row is None:
                    continue
                xy = np.array([scen.depot, *(pos[h] for h in row["route"].split()), scen.depot])
                ax.plot(xy[:, 0], xy[:, 1], zorder=3, label=f"{label(name)} "
                        f"({row['completion_time_s'] / 1e3:.1f} ks)", **style)
            ax.scatter(*scen.depot, marker="*", s=160, c="gold", edgecolors="k", zorder=4, label="depot")
            ax.set_xlim(0, config.scenario.width_m)
            ax.set_ylim(0, config.scenario.height_m)
            ax.set_aspect("equal")
            ax.set_xlabel("x (m)", fontsize=8)
            ax.set_ylabel("y (m)", fontsize=8)
            panel = letters[(a * len(shown) + b) % len(letters)]
            ax.set_title(f"({panel}) {label(method)} ({n} hotspots)", fontsize=10)
            ax.tick_params(labelsize=7)
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=2, frameon=False)
    return fig


def _vs_n(ax, rows: Sequence[Row], metric: str, methods: Sequence[str], scale: float = 1.0,
          bounds: tuple[float, float] | None = None) -> None:
    """Mean ± one standard deviation per N, one line per method; bars clipped to ``bounds``."""
    stats = summarise(rows, metric)
    for k, m in enumerate(methods):
        ns = sorted(n for (mm, n) in stats if mm == m)
        if not ns:
            continue
        mean = np.array([stats[(m, n)].mean for n in ns]) * scale
        std = np.array([stats[(m, n)].std for n in ns]) * scale
        st = method_style(m)
        dodge = (k - (len(methods) - 1) / 2) * 0.008 * (max(ns) - min(ns) or 1)   # error bars side by side
        lo, hi = mean - std, mean + std
        if bounds is not None:
            lo, hi = np.clip(lo, *bounds), np.clip(hi, *bounds)
        ax.errorbar(np.asarray(ns) + dodge, mean, yerr=np.vstack([mean - lo, hi - mean]), capsize=3, lw=1.4,
                    ms=5, label=label(m), **st)
    ax.set_xlabel("number of hotspots N")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no results", ha="center", va="center", transform=ax.transAxes)


def performance_figure(rows: Sequence[Row], methods: Sequence[str] | None = None) -> Figure:
    """Paper Fig. 5: (a) total sum-rate and (b) completion time against N (mean, +- one std)."""
    ms = _methods(rows, methods)
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    _vs_n(ax1, rows, "sum_rate_mbps", ms)
    ax1.set_ylabel("total sum-rate (Mbit/s)")
    ax1.set_title("(a) Sum-rate")
    if sum_rates_coincide(rows):
        ax1.text(0.02, 0.98, "every method serves every hotspot:\nthe sum-rates coincide (eq. 1 does not\n"
                 "depend on the visiting order)", transform=ax1.transAxes, va="top", fontsize=7,
                 color="#555555")
    _vs_n(ax2, rows, "completion_time_s", ms)
    ax2.set_ylabel("completion time (s)")
    ax2.set_title("(b) Completion time")
    return fig


def similarity_figure(rows: Sequence[Row], methods: Sequence[str] | None = None) -> Figure:
    """Paper Fig. 6: similarity (%) of each method's word to the optimizer's, against N (the std bars
    clipped to [0, 100])."""
    ms = [m for m in _methods(rows, methods) if m != REFERENCE]
    fig = Figure(figsize=(5.5, 4), layout="constrained")
    ax = fig.subplots()
    _vs_n(ax, rows, "similarity_pct", ms, bounds=(0.0, 100.0))
    ax.set_ylabel("similarity to the optimizer's word (%)")
    ax.set_ylim(0, 105)
    ax.set_title("Similarity rate")
    return fig


def learning_curve_figure(episodes: np.ndarray, values: np.ndarray, *, ylabel: str = "reward per episode",
                          window: int = 50, epsilon: np.ndarray | None = None) -> Figure:
    """The modified-QL learning curve: the recorded value per training episode, a moving mean, and the
    exploration rate epsilon (right axis) when given."""
    episodes = np.asarray(episodes, dtype=float)
    values = np.asarray(values, dtype=float)
    fig = Figure(figsize=(6, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.plot(episodes, values, lw=0.4, alpha=0.12, color="#d62728", label="per episode")
    w = max(1, min(window, len(values)))
    if len(values) >= w > 1:
        smooth = np.convolve(values, np.ones(w) / w, mode="valid")
        ax.plot(episodes[w - 1:], smooth, lw=1.8, color="#8b0000", label=f"moving mean ({w})")
    if epsilon is not None:
        ax_eps = ax.twinx()
        ax_eps.plot(episodes, np.asarray(epsilon, dtype=float), lw=1.0, ls=":", color="#555555")
        ax_eps.set_ylabel("epsilon (dotted)")
        ax_eps.set_ylim(-0.02, 1.02)
    ax.set_xlabel("training episode")
    ax.set_ylabel(ylabel)
    ax.set_title("modified-QL learning curve")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def save_png(fig: Figure, path: str | os.PathLike, *, dpi: int = 120) -> None:
    """Write ``fig`` as a PNG, atomically, cropped to what is drawn (titles and legends are never cut)."""
    write_with(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi, bbox_inches="tight", pad_inches=0.08))
