"""MaskablePPO (sb3-contrib) on ``uavai/HotspotTour-v0``: the return it reaches against random valid
actions, nearest neighbour and the TSPWP optimizer, within a stated CPU budget (docs/environment.md,
"Training MaskablePPO").

Run (the RL stack is an optional extra; the CPU-only torch wheel first)::

    pip install torch==2.13.0 && pip install -e ".[rl]"
    python benchmarks/rl.py --hotspots 10 --steps 100000

Trains on episodes drawn by the environment (``normalize=True``: coordinates in units of the area,
times and rewards in units of the episode's nearest-neighbour tour), stops at ``--steps`` timesteps or
``--cpu-budget`` seconds of this process's CPU, whichever comes first, then flies ``--episodes``
held-out scenarios (seeds 10**6 + i, never drawn in training) with each policy through
``PolicyPlanner`` (the agent given the action mask) and prints the mean return in seconds (minus the
completion time; the hover time is the same for every order) and the flight part, with the load
average. Never part of the test suite.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from uavai.env import PolicyPlanner
from uavai.env.hotspot_tour import HotspotTourEnv
from uavai.network.scenario import random_scenario


def fly_return(env: HotspotTourEnv, scenario, order) -> float:
    """The return (s) of flying ``order`` on ``scenario`` in the unnormalised environment."""
    env.reset(options={"scenario": scenario})
    total = 0.0
    for a in order:
        _, r, done, _, _ = env.step(int(a))
        total += r
    assert done
    return total


def nearest(obs, action_masks):
    valid = np.flatnonzero(action_masks)
    return int(valid[np.argmin(np.hypot(*(obs["hotspots"][valid] - obs["uav"]).T))])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hotspots", type=int, default=10)
    ap.add_argument("--steps", type=int, default=100_000, help="training timesteps at most")
    ap.add_argument("--cpu-budget", type=float, default=600.0, help="CPU seconds of training at most")
    ap.add_argument("--episodes", type=int, default=50, help="held-out evaluation episodes")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    n = args.hotspots

    class Budget(BaseCallback):
        def __init__(self, start: float) -> None:
            super().__init__()
            self.start = start

        def _on_step(self) -> bool:
            return time.process_time() - self.start < args.cpu_budget

    train_env = HotspotTourEnv(n_hotspots=n, max_hotspots=n, normalize=True)
    c0, w0 = time.process_time(), time.perf_counter()
    model = MaskablePPO("MultiInputPolicy", train_env, seed=args.seed, verbose=0, device="cpu")
    model.learn(total_timesteps=args.steps, callback=Budget(c0))
    cpu, wall, steps = time.process_time() - c0, time.perf_counter() - w0, model.num_timesteps

    from uavai.routing import Problem, solve

    flown = HotspotTourEnv(max_hotspots=n)
    rng = np.random.default_rng(args.seed)
    policies = {
        "random valid action": PolicyPlanner(lambda obs, action_masks: int(rng.choice(
            np.flatnonzero(action_masks))), max_hotspots=n),
        "nearest neighbour": PolicyPlanner(nearest, max_hotspots=n),
        "MaskablePPO (trained)": PolicyPlanner(model, max_hotspots=n, env_options={"normalize": True}),
    }
    returns: dict[str, list[float]] = {name: [] for name in [*policies, "TSPWP optimizer"]}
    hover = []
    for i in range(args.episodes):
        s = random_scenario(n, 10**6 + i)
        hover.append(float(s.service_s.sum()))
        for name, planner in policies.items():
            returns[name].append(fly_return(flown, s, planner.plan(s)))
        best = solve(Problem.from_scenario(s), "default", seed=0).route
        returns["TSPWP optimizer"].append(fly_return(flown, s, best))
    invalid = policies["MaskablePPO (trained)"].invalid_actions
    print(f"N = {n}: MaskablePPO trained {steps} steps in {cpu:.0f} s CPU ({wall:.0f} s wall), "
          f"budget {args.cpu_budget:.0f} s CPU; load average {os.getloadavg()[0]:.1f}; "
          f"{args.episodes} held-out episodes; invalid actions of the agent: {invalid}")
    h = float(np.mean(hover))
    rand, opt = np.mean(returns["random valid action"]), np.mean(returns["TSPWP optimizer"])
    print(f"{'policy':24s} {'mean return (s)':>16s} {'flight part (s)':>16s} {'random->optimizer':>18s}")
    for name, r in returns.items():
        m = float(np.mean(r))
        print(f"{name:24s} {m:16.1f} {-m - h:16.1f} {100 * (m - rand) / (opt - rand):17.1f}%")


if __name__ == "__main__":
    main()
