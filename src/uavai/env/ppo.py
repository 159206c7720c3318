"""The recipe of docs/environment.md: MaskablePPO (sb3-contrib) on ``uavai/HotspotTour-v0``.

Needs the optional ``rl`` extra (``pip install -e ".[rl]"``, after the CPU-only torch wheel); nothing
else in uavai imports this module.

- Observation: ``normalize=True`` (coordinates in units of the area, times in units of the episode's
  nearest-neighbour tour T_ref, and per slot the offset and distance from the UAV and the distance to
  the depot).
- Policy, :class:`SlotPolicy`: one small network scores every slot from that slot's features and a
  summary of all pending ones (a Deep Sets encoder, Zaheer et al., NeurIPS 2017: a sum over slots, so
  the score of a hotspot does not depend on which slot it sits in); the logits are those scores,
  masked by sb3-contrib. The value is read from the same summary. A plain MLP over the flattened
  observation has to learn that slot i's distance matters for action i, for every i separately.
- Reward: the environment's scaled one, minus the step's mission time in units of T_ref (a return of
  -1 is nearest neighbour's); ``gamma = 1``, so the optimum is the shortest mission, as unscaled.
- :data:`PPO_KWARGS`: the hyper-parameters measured in benchmarks/rl.py (docs/lab/2026-12-25-rl.md).
"""

from __future__ import annotations

import time
from typing import Any

try:
    import torch
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from stable_baselines3.common.vec_env import DummyVecEnv
    from torch import nn
except ImportError as exc:                       # pragma: no cover - depends on the installed extras
    raise ImportError("uavai.env.ppo needs the rl extra: pip install torch (the CPU wheel), then "
                      'pip install -e ".[rl]" (docs/environment.md)') from exc

from uavai.env.hotspot_tour import DynamicMissionEnv, HotspotTourEnv

#: Per-slot inputs of :class:`SlotExtractor` (from the normalised observation).
SLOT_FEATURES = 7
#: Global inputs: the UAV's position, the elapsed time, the share of slots still pending.
GLOBAL_FEATURES = 4

#: MaskablePPO's hyper-parameters of the recipe (measured: docs/lab/2026-12-25-rl.md).
PPO_KWARGS: dict[str, Any] = {
    "n_steps": 128,          # per environment; x N_ENVS = 1024 transitions per update
    "batch_size": 256,
    "n_epochs": 10,
    "gamma": 1.0,            # undiscounted: the return is minus the mission time
    "gae_lambda": 0.95,
    "ent_coef": 0.01,
    "learning_rate": 3e-4,
    "clip_range": 0.2,
}
#: Environments stepped side by side in one process (``DummyVecEnv``).
N_ENVS = 8
#: Width of the slot encoder and of the scoring network.
EMBED = 64


class SlotExtractor(BaseFeaturesExtractor):
    """Slot scores and a value summary from the normalised observation.

    Per slot: offset from the UAV (2), distance from the UAV, distance to the depot, hover time and
    sum-rate (scaled), pending flag. ``phi`` embeds each slot; the context is the mean embedding of
    the pending slots with the global inputs; ``rho`` scores each slot from its embedding and the
    context. Output: ``max_hotspots`` scores, then ``embed`` value features.
    """

    def __init__(self, observation_space: Any, embed: int = EMBED) -> None:
        m = int(observation_space["active"].shape[0])
        super().__init__(observation_space, features_dim=m + embed)
        if "distance" not in observation_space.spaces:
            raise ValueError("SlotExtractor needs the normalised observation: HotspotTourEnv(normalize=True)")
        self.m = m
        self.phi = nn.Sequential(nn.Linear(SLOT_FEATURES, embed), nn.ReLU(),
                                 nn.Linear(embed, embed), nn.ReLU())
        ctx = embed + GLOBAL_FEATURES
        self.rho = nn.Sequential(nn.Linear(embed + ctx, embed), nn.ReLU(), nn.Linear(embed, 1))
        self.value = nn.Sequential(nn.Linear(2 * embed + GLOBAL_FEATURES, embed), nn.ReLU())

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        pending = obs["active"] * (1.0 - obs["served"])                       # (B, m)
        slot = torch.cat([obs["offset"], obs["distance"][..., None], obs["to_depot"][..., None],
                          obs["service_s"][..., None] * self.m, obs["sum_rate_mbps"][..., None],
                          pending[..., None]], dim=-1)
        e = self.phi(slot)                                                   # (B, m, E)
        w = pending[..., None]
        total = (e * w).sum(dim=1)                                           # (B, E)
        count = w.sum(dim=1)
        mean = total / count.clamp(min=1.0)
        glob = torch.cat([obs["uav"], obs["elapsed_s"], count / self.m], dim=-1)
        ctx = torch.cat([mean, glob], dim=-1)
        scores = self.rho(torch.cat([e, ctx[:, None, :].expand(-1, self.m, -1)], dim=-1)).squeeze(-1)
        value = self.value(torch.cat([total / self.m, mean, glob], dim=-1))
        return torch.cat([scores, value], dim=-1)


class _Scores(nn.Module):
    """The action logits: the first ``m`` features (the slot scores), untouched."""

    def __init__(self, m: int) -> None:
        super().__init__()
        self.m = m

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        return latent[..., :self.m]


class SlotPolicy(MaskableActorCriticPolicy):
    """sb3-contrib's masked actor-critic with :class:`SlotExtractor`: the logits are its slot scores
    (no linear layer over all slots), the value a linear read-out of its features."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("features_extractor_class", SlotExtractor)
        kwargs.setdefault("net_arch", {"pi": [], "vf": []})
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        self.action_net = _Scores(int(self.action_space.n))
        last = self.features_extractor.rho[-1]
        nn.init.orthogonal_(last.weight, gain=0.01)                          # near-uniform at the start
        nn.init.zeros_(last.bias)
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1),
                                              **self.optimizer_kwargs)


def make_vec_env(n_hotspots: int, *, max_hotspots: int | None = None, n_envs: int = N_ENVS,
                 seed: int = 0, dynamic: bool = False, **env_kwargs: Any) -> DummyVecEnv:
    """``n_envs`` normalised environments of drawn episodes in one process; environment i draws its
    episodes from ``seed + i`` (MaskablePPO seeds them so again with its own ``seed``)."""
    cls = DynamicMissionEnv if dynamic else HotspotTourEnv
    m = n_hotspots if max_hotspots is None else max_hotspots

    def make() -> HotspotTourEnv:
        return cls(n_hotspots=n_hotspots, max_hotspots=m, normalize=True, **env_kwargs)

    venv = DummyVecEnv([make] * n_envs)
    venv.seed(seed)                                  # environment i draws from seed + i
    return venv


class CpuBudget(BaseCallback):
    """Stops training once this process has used ``seconds`` of CPU since ``start``."""

    def __init__(self, seconds: float, start: float | None = None) -> None:
        super().__init__()
        self.seconds = seconds
        self.start = time.process_time() if start is None else start

    def _on_step(self) -> bool:
        return time.process_time() - self.start < self.seconds


def train(n_hotspots: int, *, steps: int = 1_000_000, cpu_budget: float | None = None, seed: int = 0,
          max_hotspots: int | None = None, n_envs: int = N_ENVS, embed: int = EMBED,
          verbose: int = 0, callback: BaseCallback | None = None, **ppo_kwargs: Any) -> MaskablePPO:
    """Train the recipe's agent: at most ``steps`` transitions or ``cpu_budget`` s of this process's
    CPU (and until ``callback`` stops it). ``ppo_kwargs`` override :data:`PPO_KWARGS`. One torch
    thread (small networks)."""
    torch.set_num_threads(1)
    start = time.process_time()
    env = make_vec_env(n_hotspots, max_hotspots=max_hotspots, n_envs=n_envs, seed=seed)
    model = MaskablePPO(SlotPolicy, env, seed=seed, device="cpu", verbose=verbose,
                        policy_kwargs={"features_extractor_kwargs": {"embed": embed}},
                        **(PPO_KWARGS | ppo_kwargs))
    callbacks = [c for c in (callback, None if cpu_budget is None else CpuBudget(cpu_budget, start)) if c]
    model.learn(total_timesteps=steps, callback=CallbackList(callbacks) if len(callbacks) > 1
                else (callbacks or [None])[0])
    return model


__all__ = ["EMBED", "N_ENVS", "PPO_KWARGS", "CpuBudget", "SlotExtractor", "SlotPolicy", "make_vec_env",
           "train"]
