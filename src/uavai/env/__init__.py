"""Gymnasium environments of uavai's missions and the adapter that turns a policy into a planner.

Importing this package registers (docs/environment.md):

- ``uavai/HotspotTour-v0``: :class:`HotspotTourEnv`, a static mission (every hotspot active);
- ``uavai/DynamicMission-v0``: :class:`DynamicMissionEnv`, hotspots appear, disappear and change users.

``gymnasium.make("uavai/HotspotTour-v0")`` after ``import uavai.env``, or
``gymnasium.make("uavai.env:uavai/HotspotTour-v0")`` without. An edge module of the pipeline: it uses
the scenario, channel and mission code; nothing below imports it.
"""

from __future__ import annotations

import gymnasium as gym

from uavai.env.hotspot_tour import DynamicMissionEnv, HotspotTourEnv
from uavai.env.policy import PolicyPlanner

ENV_IDS = ("uavai/HotspotTour-v0", "uavai/DynamicMission-v0")

for _id, _entry in zip(ENV_IDS, ("uavai.env.hotspot_tour:HotspotTourEnv",
                                 "uavai.env.hotspot_tour:DynamicMissionEnv"), strict=True):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry, disable_env_checker=False)

__all__ = ["ENV_IDS", "DynamicMissionEnv", "HotspotTourEnv", "PolicyPlanner"]
