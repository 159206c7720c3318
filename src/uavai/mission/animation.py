"""Animated GIF of a mission: the UAV flying its trajectory, hotspots appearing, being served and
vanishing (paper Fig. 1). Drawing only: the mission comes from :mod:`uavai.mission.simulator`.

Frames are drawn with matplotlib (Agg) and written as one GIF by Pillow, atomically.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from uavai.errors import ParameterError
from uavai.fileio import write_with
from uavai.mission.simulator import MissionResult
from uavai.network.events import APPEAR, DISAPPEAR, EventSchedule
from uavai.network.scenario import Scenario


@dataclass(frozen=True)
class HotspotTimeline:
    """When each hotspot that was ever active appeared, vanished and was served (inf: never)."""

    ids: tuple[str, ...]
    centres: np.ndarray
    appear_s: np.ndarray
    vanish_s: np.ndarray
    served_s: np.ndarray


def hotspot_timeline(scenario: Scenario, schedule: EventSchedule | None,
                     result: MissionResult) -> HotspotTimeline:
    """The :class:`HotspotTimeline` of a mission (a hotspot that reappears keeps its last life)."""
    ids = list(scenario.ids)
    centres = {h: scenario.centres[i] for i, h in enumerate(ids)}
    appear = dict.fromkeys(ids, 0.0)
    vanish = dict.fromkeys(ids, math.inf)
    for e in schedule or ():
        if e.kind == APPEAR:
            if e.hotspot not in appear:
                ids.append(e.hotspot)
            centres[e.hotspot], appear[e.hotspot], vanish[e.hotspot] = e.centre, e.time_s, math.inf
        elif e.kind == DISAPPEAR:
            vanish[e.hotspot] = e.time_s
    served = dict.fromkeys(ids, math.inf)
    for v in result.visits:
        served[v.hotspot] = v.depart_s
    return HotspotTimeline(tuple(ids), np.array([centres[h] for h in ids]).reshape(-1, 2),
                           np.array([appear[h] for h in ids]), np.array([vanish[h] for h in ids]),
                           np.array([served[h] for h in ids]))


def animate_mission(path: str | os.PathLike, scenario: Scenario, result: MissionResult,
                    schedule: EventSchedule | None = None, *, frames: int = 40, fps: float = 8.0,
                    size_in: float = 4.0, dpi: int = 80) -> int:
    """Write the GIF of ``result`` to ``path``; returns the number of frames.

    Each frame is one instant (evenly spaced from take-off to the return): pending hotspots are
    blue circles (orange: appeared during the mission), served ones green, vanished ones grey
    crosses; the UAV is a red triangle with its path so far.
    """
    if not isinstance(frames, int) or not 2 <= frames <= 500:
        raise ParameterError(f"animation.frames: expected an integer in [2, 500], got {frames!r}")
    if not (isinstance(fps, int | float) and 0 < fps <= 50):
        raise ParameterError(f"animation.fps: expected a number in (0, 50], got {fps!r}")
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from PIL import Image

    timeline = hotspot_timeline(scenario, schedule, result)
    wt, wx, wy = result.waypoints.T
    end = max(result.completion_time_s, 1e-9)
    times = np.linspace(0.0, end, frames)
    params = scenario.params
    fig, ax = plt.subplots(figsize=(size_in, size_in), dpi=dpi)
    images = []
    try:
        for tau in times:
            ax.clear()
            ax.set_xlim(0, params.width_m)
            ax.set_ylim(0, params.height_m)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
            alive = (timeline.appear_s <= tau) & (tau < timeline.vanish_s)
            gone = timeline.vanish_s <= tau
            done = alive & (timeline.served_s <= tau)
            todo = alive & ~done
            c = timeline.centres
            new = timeline.appear_s > 0
            ax.scatter(c[todo & ~new, 0], c[todo & ~new, 1], s=18, facecolors="none",
                       edgecolors="tab:blue", lw=1)
            ax.scatter(c[todo & new, 0], c[todo & new, 1], s=24, facecolors="none",
                       edgecolors="tab:orange", lw=1.5)
            ax.scatter(c[done, 0], c[done, 1], s=18, color="tab:green")
            ax.scatter(c[gone, 0], c[gone, 1], s=18, marker="x", color="0.6", lw=1)
            seen = wt <= tau
            px, py = np.interp(tau, wt, wx), np.interp(tau, wt, wy)
            ax.plot(np.append(wx[seen], px), np.append(wy[seen], py), color="tab:red", lw=0.8)
            ax.plot(*scenario.depot, marker="s", color="k", ms=5)
            ax.plot(px, py, marker="^", color="tab:red", ms=7)
            ax.set_title(f"{result.method}  t = {tau:7.0f} s  served {int(done.sum())}"
                         f"  pending {int(todo.sum())}", fontsize=7)
            fig.canvas.draw()
            rgba = np.asarray(fig.canvas.buffer_rgba())
            images.append(Image.fromarray(rgba[..., :3]).convert("P", palette=Image.Palette.ADAPTIVE,
                                                                 colors=64))
    finally:
        plt.close(fig)
    duration = round(1000.0 / fps)
    write_with(path, lambda fh: images[0].save(fh, format="GIF", save_all=True,
                                                append_images=images[1:], duration=duration, loop=0))
    return len(images)


__all__ = ["HotspotTimeline", "animate_mission", "hotspot_timeline"]
