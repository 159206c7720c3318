"""The MaskablePPO recipe (``uavai.env.ppo``): skipped when the optional ``rl`` extra is absent (CI
installs ``.[dev,solvers]``); its figures are benchmarks/rl.py's, not these tests'."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("sb3_contrib", reason="the rl extra (sb3-contrib, torch) is not installed")

import torch

from uavai.env import PolicyPlanner
from uavai.env.hotspot_tour import HotspotTourEnv
from uavai.env.ppo import SlotExtractor, make_vec_env, train
from uavai.network.scenario import random_scenario


def _logits(model, obs: dict) -> np.ndarray:
    t, _ = model.policy.obs_to_tensor(obs)
    with torch.no_grad():
        return model.policy.get_distribution(t).distribution.logits.numpy()[0]


def test_a_tiny_training_flies_valid_routes_and_scores_hotspots_not_slots() -> None:
    model = train(8, steps=256, seed=0, n_envs=2, n_steps=64, batch_size=64, n_epochs=2, embed=16)
    assert model.num_timesteps >= 256
    planner = PolicyPlanner(model, max_hotspots=8, env_options={"normalize": True})
    s = random_scenario(8, 5)
    route = planner.plan(s)
    assert sorted(route.tolist()) == list(range(8)) and planner.invalid_actions == 0
    # permuting the hotspots permutes the logits: a hotspot's score does not depend on its slot
    perm = np.random.default_rng(1).permutation(8)
    o, _ = HotspotTourEnv(s, max_hotspots=8, normalize=True).reset(seed=0)
    p, _ = HotspotTourEnv(s.subset(perm), max_hotspots=8, normalize=True).reset(seed=0)
    lo, lp = _logits(model, o), _logits(model, p)
    assert np.ptp(lo) > 0 and np.allclose(lp, lo[perm], atol=1e-5)


def test_the_slot_policy_needs_the_normalised_observation() -> None:
    with pytest.raises(ValueError, match="normalize=True"):
        SlotExtractor(HotspotTourEnv(n_hotspots=5, max_hotspots=5).observation_space)
    venv = make_vec_env(5, n_envs=2, seed=3)
    a, b = venv.reset(), make_vec_env(5, n_envs=2, seed=3).reset()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.array_equal(a["hotspots"][0], a["hotspots"][1])       # environment i: seed + i


def test_the_same_seed_trains_the_same_agent_and_a_saved_agent_loads(tmp_path) -> None:
    from sb3_contrib import MaskablePPO

    a, b = (train(5, steps=64, seed=7, n_envs=2, n_steps=32, batch_size=32, n_epochs=1, embed=8)
            for _ in range(2))
    sa, sb = a.policy.state_dict(), b.policy.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    a.save(tmp_path / "agent.zip")
    loaded = MaskablePPO.load(tmp_path / "agent.zip", device="cpu")
    s = random_scenario(5, 2)
    routes = [PolicyPlanner(m, max_hotspots=5, env_options={"normalize": True}).plan(s) for m in (a, loaded)]
    assert np.array_equal(*routes)
