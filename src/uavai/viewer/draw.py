"""Drawing pieces shared by the plot, the GIF and the HTML viewer: one style for the map."""

from __future__ import annotations

import numpy as np

#: Colours of the hotspot states (the HTML viewer uses the same ones).
PENDING = "#1f77b4"        # blue: known, not served yet
APPEARED = "#ff7f0e"       # orange: appeared during the mission, not served yet
SERVED = "#2ca02c"         # green
MISSED = "#9a9a9a"         # grey: vanished (or otherwise missed) unserved
UAV = "#d62728"            # red
DEPOT = "#000000"
#: One colour per trajectory (per method, or per UAV of a fleet), in order.
#: (Not the hotspots' blue, so that a route never looks like the hotspots under it.)
TRAJECTORY_COLOURS = ("#d62728", "#9467bd", "#ff7f0e", "#2ca02c", "#8c564b", "#e377c2", "#17becf",
                      "#bcbd22", "#7f7f7f", "#000080")


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, never a window)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def setup_axes(ax, width_m: float, height_m: float, *, fontsize: float = 8) -> None:
    """The map's axes: the whole area, equal scales, labelled in metres."""
    ax.set_xlim(0, width_m)
    ax.set_ylim(0, height_m)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)", fontsize=fontsize)
    ax.set_ylabel("y (m)", fontsize=fontsize)
    ax.tick_params(labelsize=fontsize - 1)
    ax.grid(True, lw=0.3, alpha=0.4)


def marker_sizes(rate_mbps: np.ndarray, rate_max: float, n: int) -> np.ndarray:
    """Marker areas (pt^2) proportional to the sum-rate R_n, smaller when there are many hotspots."""
    shrink = float(np.clip(np.sqrt(100.0 / max(n, 1)), 0.2, 1.0))
    top = max(rate_max, 1e-9)
    return shrink * (8.0 + 140.0 * np.asarray(rate_mbps, dtype=float) / top)


def size_legend_values(rate_max: float) -> list[float]:
    """Two or three round sum-rates for a marker-size legend."""
    if rate_max <= 0:
        return []
    return [float(f"{v:.2g}") for v in (rate_max, rate_max / 2, rate_max / 4)]


__all__ = ["APPEARED", "DEPOT", "MISSED", "PENDING", "SERVED", "TRAJECTORY_COLOURS", "UAV", "marker_sizes",
           "pyplot", "setup_axes", "size_legend_values"]
