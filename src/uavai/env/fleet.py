"""A PettingZoo parallel environment for K UAVs: ``FleetTourParallelEnv`` (docs/fleet.md).

K UAVs (agents ``uav_0`` .. ``uav_{K-1}``) serve the hotspots of one scenario together, all from the
depot, with the flight and hover model of the mission simulator (speed v, hover tau_n = demand / R_n of
eq. 1). Time is continuous: a step ends at the next *decision*, when some UAV has finished a service
(or at the start) and hotspots are still unclaimed.

- Observation of each agent (a Dict, padded to ``max_hotspots`` slots): ``uav`` (its own position),
  ``others`` (the other UAVs' positions, in agent order), ``depot``, ``hotspots`` (slot centres),
  ``open`` (0/1: active and neither served nor claimed by a UAV), ``sum_rate_mbps``, ``service_s``,
  ``elapsed_s``.
- Action of each agent: ``Discrete(max_hotspots + 1)``: a slot to fly to and serve, or the last
  action, *wait* (no-op). Only an agent at a decision acts (``infos[agent]["action_mask"]``; a busy
  agent's mask has only *wait*, and whatever it sends is ignored). An agent that chooses a slot that is
  not open, or one that another agent with a lower index chose in the same step, is refused: it stays
  where it is, its reward gets ``-invalid_penalty_s``. An agent at a decision that waits while hotspots
  are open does nothing until the next decision.
- When no hotspot is open, every idle UAV flies back to the depot and is terminated when it lands.
- Reward (the same for every agent, a cooperative game): minus the time the step took (s) and minus
  the penalties, so that the episode's return is minus the makespan (the last UAV's return) when no
  action is refused. ``infos`` carry each agent's distance flown and the fleet's sum-rate.
- Truncation of every agent after ``max_steps`` steps.
"""

from __future__ import annotations

import functools
import os
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from uavai.env.hotspot_tour import COORD_LIMIT, INVALID_PENALTY_S, VALUE_LIMIT
from uavai.errors import ParameterError
from uavai.network.fleet import MAX_UAVS
from uavai.network.scenario import Scenario, random_scenario
from uavai.params import ScenarioParams, check_int, check_range

#: Hotspots of a drawn scenario when ``n_hotspots`` is not given.
DEFAULT_HOTSPOTS = 20


def _box(shape: tuple[int, ...], lo: float, hi: float) -> spaces.Box:
    return spaces.Box(np.float32(lo), np.float32(hi), shape=shape, dtype=np.float32)


class FleetTourParallelEnv(ParallelEnv):
    """K UAVs serving one scenario's hotspots together (module docstring). ``scenario``: flown every
    episode; without one each reset draws ``n_hotspots`` test-map hotspots with new users."""

    metadata = {"name": "uavai_fleet_tour_v0", "render_modes": []}  # noqa: RUF012 - PettingZoo's API

    def __init__(self, scenario: Scenario | str | os.PathLike | None = None, *, uavs: int = 2,
                 n_hotspots: int | None = None, max_hotspots: int = 100,
                 invalid_penalty_s: float = INVALID_PENALTY_S, max_steps: int | None = None,
                 scenario_params: ScenarioParams | None = None) -> None:
        own = type(self).__name__
        self.k = check_int(f"{own}: uavs", uavs, 1)
        if self.k > MAX_UAVS:
            raise ParameterError(f"{own}: uavs expected at most {MAX_UAVS}, got {uavs}")
        self.max_hotspots = check_int(f"{own}: max_hotspots", max_hotspots, 1)
        self.n_hotspots = (min(DEFAULT_HOTSPOTS, self.max_hotspots) if n_hotspots is None
                           else check_int(f"{own}: n_hotspots", n_hotspots, 1))
        if self.n_hotspots > self.max_hotspots:
            raise ParameterError(f"{own}: n_hotspots {n_hotspots} exceeds max_hotspots {max_hotspots}")
        check_range(own, "invalid_penalty_s", invalid_penalty_s, 0.0, VALUE_LIMIT)
        self.invalid_penalty_s = float(invalid_penalty_s)
        self.max_steps = (4 * (self.max_hotspots + self.k) if max_steps is None
                          else check_int(f"{own}: max_steps", max_steps, 1))
        self.scenario_params = scenario_params or ScenarioParams()
        if scenario is not None and not isinstance(scenario, Scenario):
            from uavai.network.scenario_io import load_scenario

            scenario = load_scenario(scenario)
        self._fixed = scenario
        if scenario is not None and scenario.n > self.max_hotspots:
            raise ParameterError(f"{own}: the scenario has {scenario.n} hotspots, more than max_hotspots "
                                 f"= {self.max_hotspots}")
        self.possible_agents = [f"uav_{j}" for j in range(self.k)]
        self.agents: list[str] = []
        self._rng = np.random.default_rng()
        self._scenario: Scenario | None = None

    # --- spaces -----------------------------------------------------------------------------------
    @functools.cache  # noqa: B019 - one space per agent, as PettingZoo recommends
    def observation_space(self, agent: str) -> spaces.Dict:
        m = self.max_hotspots
        return spaces.Dict({
            "uav": _box((2,), -COORD_LIMIT, COORD_LIMIT),
            "others": _box((max(self.k - 1, 0), 2), -COORD_LIMIT, COORD_LIMIT),
            "depot": _box((2,), -COORD_LIMIT, COORD_LIMIT),
            "hotspots": _box((m, 2), -COORD_LIMIT, COORD_LIMIT),
            "open": spaces.MultiBinary(m),
            "sum_rate_mbps": _box((m,), 0.0, VALUE_LIMIT),
            "service_s": _box((m,), 0.0, VALUE_LIMIT),
            "elapsed_s": _box((1,), 0.0, VALUE_LIMIT),
        })

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Discrete:
        return spaces.Discrete(self.max_hotspots + 1)

    @property
    def wait(self) -> int:
        """The *wait* action (no-op)."""
        return self.max_hotspots

    # --- episodes ---------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, dict], dict[str, dict]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        options = dict(options or {})              # only "scenario" is read (PettingZoo's test passes others)
        s = options.get("scenario") or self._fixed
        if s is None:
            s = random_scenario(self.n_hotspots, int(self._rng.integers(2**62)), params=self.scenario_params)
        if not isinstance(s, Scenario) or s.n > self.max_hotspots:
            raise ParameterError(f"{type(self).__name__}.reset: options['scenario']: expected a Scenario "
                                 f"of at most {self.max_hotspots} hotspots")
        self._scenario = s
        n, m, k = s.n, self.max_hotspots, self.k
        self._hot = np.zeros((m, 2), dtype=np.float32)
        self._hot[:n] = s.centres
        self._rate = np.zeros(m, dtype=np.float32)
        self._rate[:n] = s.sum_rate_mbps
        self._service = np.zeros(m, dtype=np.float32)
        self._service[:n] = s.service_s
        self._open = np.zeros(m, dtype=np.int8)
        self._open[:n] = 1
        self._v = float(s.uav.speed_mps)
        self._t = 0.0
        self._from = np.tile(s.depot, (k, 1)).astype(float)      # where each UAV's current leg began
        self._to = self._from.copy()                                # where it ends
        self._leg_start = np.zeros(k)                               # when the leg began
        self._arrive = np.zeros(k)                                  # when the UAV gets there
        self._free = np.zeros(k)                                    # when its task ends (arrive + hover)
        self._task = np.full(k, -1)                                 # slot it serves, -1 none
        self._home = np.zeros(k, dtype=bool)                        # flying home
        self._done = np.zeros(k, dtype=bool)
        self._waiting = np.zeros(k, dtype=bool)
        self._distance = np.zeros(k)
        self._sum_rate = 0.0
        self._steps = 0
        self.agents = list(self.possible_agents)
        self._settle()
        return {a: self._obs(j) for j, a in enumerate(self.possible_agents)}, self._infos(set())

    # --- dynamics ---------------------------------------------------------------------------------
    def _busy(self) -> np.ndarray:
        return (self._task >= 0) | self._home

    def _idle(self) -> np.ndarray:
        return ~self._busy() & ~self._done

    def _fly(self, j: int, goal: np.ndarray, hover: float) -> None:
        pos = self._position(j)
        leg = float(np.hypot(*(goal - pos)))
        self._from[j], self._to[j] = pos, goal
        self._leg_start[j], self._arrive[j] = self._t, self._t + leg / self._v
        self._free[j] = self._arrive[j] + hover
        self._distance[j] += leg

    def _position(self, j: int) -> np.ndarray:
        if self._t >= self._arrive[j] or self._arrive[j] <= self._leg_start[j]:
            return self._to[j].copy()
        f = (self._t - self._leg_start[j]) / (self._arrive[j] - self._leg_start[j])
        return self._from[j] + f * (self._to[j] - self._from[j])

    def _settle(self) -> None:
        """Advance to the next decision: an idle, not waiting UAV with hotspots open; send idle UAVs
        home when nothing is open; stop when every UAV is back or nothing can happen."""
        depot = self._scenario.depot.astype(float)
        while True:
            if not self._open.any():
                for j in np.flatnonzero(self._idle()):
                    self._home[j] = True
                    self._fly(int(j), depot, 0.0)
            elif (self._idle() & ~self._waiting).any():
                return
            busy = np.flatnonzero(self._busy())
            if busy.size == 0:
                return
            t_next = float(self._free[busy].min())
            self._t = max(self._t, t_next)
            for j in busy:
                if self._free[j] <= t_next:
                    if self._home[j]:
                        self._home[j], self._done[j] = False, True
                    else:
                        self._sum_rate += float(self._rate[self._task[j]])
                        self._task[j] = -1
                    self._from[j] = self._to[j]
            self._waiting[:] = False

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise ParameterError(f"{type(self).__name__}.step: the episode is over: call reset()")
        live = list(self.agents)
        self._steps += 1
        t0 = self._t
        penalty = dict.fromkeys(live, 0.0)
        refused: set[str] = set()
        idle = self._idle()
        for j, a in enumerate(self.possible_agents):
            if a not in live or not idle[j]:
                continue
            act = actions.get(a, self.wait)
            arr = np.asarray(act)
            slot = int(arr.item()) if arr.size == 1 and np.issubdtype(arr.dtype, np.integer) else -1
            if slot == self.wait:
                self._waiting[j] = True
            elif 0 <= slot < self.max_hotspots and self._open[slot]:
                self._open[slot] = 0
                self._task[j] = slot
                self._fly(j, self._hot[slot].astype(float), float(self._service[slot]))
            else:
                penalty[a] = self.invalid_penalty_s
                refused.add(a)
                self._waiting[j] = True
        self._settle()
        dt = self._t - t0
        truncated = self._steps >= self.max_steps
        obs = {a: self._obs(self.possible_agents.index(a)) for a in live}
        rewards = {a: float(-dt - penalty[a]) for a in live}
        terms = {a: bool(self._done[self.possible_agents.index(a)]) for a in live}
        truncs = {a: bool(truncated and not terms[a]) for a in live}
        infos = self._infos(refused, live)
        self.agents = [a for a in live if not (terms[a] or truncs[a])]
        return obs, rewards, terms, truncs, infos

    # --- observations -----------------------------------------------------------------------------
    def _obs(self, j: int) -> dict[str, np.ndarray]:
        pos = np.array([self._position(i) for i in range(self.k)], dtype=np.float32)
        return {
            "uav": pos[j],
            "others": np.delete(pos, j, axis=0).reshape(-1, 2),
            "depot": self._scenario.depot.astype(np.float32),
            "hotspots": self._hot.copy(),
            "open": self._open.copy(),
            "sum_rate_mbps": self._rate.copy(),
            "service_s": self._service.copy(),
            "elapsed_s": np.array([self._t], dtype=np.float32),
        }

    def _infos(self, refused: set[str], live: list[str] | None = None) -> dict[str, dict]:
        idle = self._idle()
        out = {}
        for j, a in enumerate(self.possible_agents):
            if live is not None and a not in live:
                continue
            mask = np.zeros(self.max_hotspots + 1, dtype=np.int8)
            mask[self.wait] = 1
            if idle[j]:
                mask[: self.max_hotspots] = self._open
            out[a] = {"action_mask": mask, "distance_m": float(self._distance[j]),
                      "sum_rate_mbps": self._sum_rate, "elapsed_s": self._t, "invalid_action": a in refused}
        return out

    @property
    def makespan_s(self) -> float:
        """The last UAV's return once every UAV is back (the episode's completion time)."""
        return self._t


def parallel_env(**kwargs: Any) -> FleetTourParallelEnv:
    """PettingZoo's constructor convention: ``uavai.env.fleet.parallel_env(uavs=3)``."""
    return FleetTourParallelEnv(**kwargs)


__all__ = ["FleetTourParallelEnv", "parallel_env"]
