"""The lives of a mission's hotspots: when each appeared, vanished, was served or missed.

A *life* is one stretch of a hotspot's existence: every hotspot of the scenario has one from t = 0, and
every ``appear`` event starts one (a hotspot that vanishes and appears again has two). The mission
accounts per life (docs/mission.md): each life is served once or missed once, so the counts drawn at
the end of a mission are those of ``uavai mission --json`` (``served``, ``missed``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavai.mission.simulator import VANISHED, VANISHED_DURING, MissionResult
from uavai.network.events import APPEAR, DISAPPEAR, EventSchedule
from uavai.network.scenario import Scenario


@dataclass(frozen=True)
class Lives:
    """Per life (arrays of one length): hotspot id, centre (m), appear, vanish (inf: never), served
    (departure after service; inf: never) and missed (inf: not missed) times in seconds, the missed
    reason ("" if served), the sum-rate R_n at the start of the life and whether it appeared in flight."""

    ids: tuple[str, ...]
    centres: np.ndarray
    appear_s: np.ndarray
    vanish_s: np.ndarray
    served_s: np.ndarray
    missed_s: np.ndarray
    reasons: tuple[str, ...]
    rate_mbps: np.ndarray
    new: np.ndarray

    @property
    def n(self) -> int:
        return len(self.ids)

    def counts(self, t: float) -> dict[str, int]:
        """Served, missed and pending lives at time ``t`` (served stays served after a vanish)."""
        served = self.served_s <= t
        missed = self.missed_s <= t
        alive = (self.appear_s <= t) & ~served & ~missed
        return {"served": int(served.sum()), "missed": int(missed.sum()), "pending": int(alive.sum())}


def mission_lives(scenario: Scenario, schedule: EventSchedule | None, result: MissionResult) -> Lives:
    """The :class:`Lives` of ``result``. A life vanished unserved counts as missed from its vanish time;
    the other missed lives (skipped, deadline, appeared after the return) from the completion time."""
    ids: list[str] = list(scenario.ids)
    centres = [np.asarray(c, dtype=float) for c in scenario.centres]
    appear = [0.0] * scenario.n
    vanish = [math.inf] * scenario.n
    rates = [float(r) for r in scenario.sum_rate_mbps]
    current = {h: i for i, h in enumerate(ids)}
    for e in schedule or ():
        if e.kind == APPEAR:
            current[e.hotspot] = len(ids)
            ids.append(e.hotspot)
            centres.append(np.asarray(e.centre, dtype=float).reshape(2))
            appear.append(float(e.time_s))
            vanish.append(math.inf)
            rates.append(_rate(scenario, e))
        elif e.kind == DISAPPEAR and e.hotspot in current:
            k = current[e.hotspot]
            vanish[k] = min(vanish[k], float(e.time_s))
    n = len(ids)
    served = np.full(n, math.inf)
    by_id: dict[str, list[int]] = {}
    for k, h in enumerate(ids):
        by_id.setdefault(h, []).append(k)
    for v in result.visits:
        lives = [k for k in by_id.get(v.hotspot, [])
                 if appear[k] <= v.arrive_s + 1e-9 and served[k] == math.inf]
        if lives:
            served[lives[-1]] = v.depart_s
    missed = np.full(n, math.inf)
    reasons = [""] * n
    unserved = [k for k in range(n) if served[k] == math.inf]
    end = float(result.completion_time_s)
    pool = {h: [k for k in unserved if ids[k] == h] for h in by_id}
    for h, reason in result.missed:
        if not pool.get(h):
            continue
        k = pool[h].pop(0)
        reasons[k] = reason
        missed[k] = vanish[k] if reason in (VANISHED, VANISHED_DURING) and vanish[k] < math.inf else end
    return Lives(tuple(ids), np.array(centres, dtype=float).reshape(-1, 2), np.array(appear),
                 np.array(vanish), served, missed, tuple(reasons), np.array(rates), np.array(appear) > 0)


def _rate(scenario: Scenario, e) -> float:
    """R_n (eq. 1) of an appearing hotspot with its users."""
    from uavai.network.channel import hotspot_sum_rates

    xy = np.asarray(e.user_xy, dtype=float).reshape(-1, 2)
    if not len(xy):
        return 0.0
    rate = hotspot_sum_rates(xy, np.zeros(len(xy), dtype=np.int64), np.reshape(e.centre, (1, 2)),
                             scenario.uav.altitude_m, scenario.channel, scenario.buildings)
    return float(rate[0])


__all__ = ["Lives", "mission_lives"]
