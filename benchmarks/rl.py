"""MaskablePPO (sb3-contrib) on ``uavai/HotspotTour-v0``, the recipe of ``uavai.env.ppo``: the return
it reaches against random valid actions, nearest neighbour and the TSPWP optimizer, within a stated
CPU budget (docs/environment.md, "Training MaskablePPO"; history in docs/lab/2026-12-25-rl.md).

Run (the RL stack is an optional extra; the CPU-only torch wheel first)::

    pip install torch --index-url https://download.pytorch.org/whl/cpu && pip install -e ".[rl]"
    python benchmarks/rl.py --hotspots 10 --cpu-budget 600 --seeds 0 1 2

For each N and seed: trains on episodes drawn by the environment (``normalize=True``) until
``--cpu-budget`` seconds of this process's training CPU (or ``--steps``), evaluating the greedy agent
every ``--eval-every`` CPU seconds on 30 validation scenarios (seeds 2 x 10**6 + i; the evaluation's
CPU is not counted in the budget) as a learning curve in units of nearest neighbour's return (-1).
Then flies ``--episodes`` held-out scenarios (seeds 10**6 + i, never drawn in training) with each
policy through ``PolicyPlanner`` (the agent given the action mask) and prints the mean return in
seconds (minus the completion time; the hover time is the same for every order), the flight part,
the share of the way from random to the optimizer, and the load average. ``--ppo '{"gamma": 0.99}'``
overrides the recipe's hyper-parameters, ``--mlp`` trains sb3's default ``MultiInputPolicy`` (an MLP
over the flattened observation) instead of the slot policy. One training run at a time, one torch
thread. Never part of the test suite.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from uavai.env import PolicyPlanner
from uavai.env.hotspot_tour import HotspotTourEnv
from uavai.network.scenario import random_scenario

TEST_SEED, VALIDATION_SEED, VALIDATION_EPISODES = 10**6, 2 * 10**6, 30


def fly_return(env: HotspotTourEnv, scenario, order) -> float:
    """The return of flying ``order`` on ``scenario`` in ``env`` (s, or T_ref units if normalised)."""
    env.reset(options={"scenario": scenario})
    total, done = 0.0, False
    for a in order:
        _, r, done, _, _ = env.step(int(a))
        total += r
    assert done
    return total


def nearest(obs, action_masks):
    valid = np.flatnonzero(action_masks)
    return int(valid[np.argmin(np.hypot(*(obs["hotspots"][valid] - obs["uav"]).T))])


class RandomValid:
    """A uniformly random valid action (its own generator)."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs, action_masks) -> int:
        return int(self.rng.choice(np.flatnonzero(action_masks)))


def curve_class(base, n: int, scaled: HotspotTourEnv, validation: list, args):
    """A callback class: stops at the CPU budget; every ``eval_every`` CPU s the greedy agent's mean
    scaled return on the validation scenarios (its CPU taken out of the budget)."""

    class Curve(base):
        def __init__(self) -> None:
            super().__init__()
            self.start, self.excluded, self.next, self.points = time.process_time(), 0.0, 0.0, []

        def used(self) -> float:
            return time.process_time() - self.start - self.excluded

        def _on_step(self) -> bool:
            if self.used() >= self.next:
                c = time.process_time()
                planner = PolicyPlanner(self.model, max_hotspots=n, env_options={"normalize": True})
                r = float(np.mean([fly_return(scaled, s, planner.plan(s)) for s in validation]))
                self.points.append((round(self.used()), self.model.num_timesteps, round(r, 4)))
                self.excluded += time.process_time() - c
                self.next += args.eval_every
            return self.used() < args.cpu_budget

    return Curve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hotspots", type=int, nargs="+", default=[10])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--steps", type=int, default=10**8, help="training timesteps at most")
    ap.add_argument("--cpu-budget", type=float, default=600.0, help="training CPU seconds per run")
    ap.add_argument("--eval-every", type=float, default=60.0, help="CPU seconds between curve points")
    ap.add_argument("--episodes", type=int, default=100, help="held-out evaluation episodes")
    ap.add_argument("--ppo", type=json.loads, default={}, help="JSON overrides of PPO_KWARGS")
    ap.add_argument("--n-envs", type=int, default=None)
    ap.add_argument("--embed", type=int, default=None)
    ap.add_argument("--mlp", action="store_true", help="sb3's MultiInputPolicy instead of SlotPolicy")
    args = ap.parse_args()

    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.callbacks import BaseCallback

    from uavai.env import ppo
    from uavai.routing import Problem, solve

    torch.set_num_threads(1)
    print(f"torch {torch.__version__}, PPO_KWARGS {ppo.PPO_KWARGS | args.ppo}, n_envs "
          f"{args.n_envs or ppo.N_ENVS}, embed {args.embed or ppo.EMBED}, policy "
          f"{'MultiInputPolicy' if args.mlp else 'SlotPolicy'}; load average {os.getloadavg()[0]:.1f}",
          flush=True)

    for n in args.hotspots:
        validation = [random_scenario(n, VALIDATION_SEED + i) for i in range(VALIDATION_EPISODES)]
        scaled = HotspotTourEnv(max_hotspots=n, normalize=True)

        curve_of = curve_class(BaseCallback, n, scaled, validation, args)
        test = [random_scenario(n, TEST_SEED + i) for i in range(args.episodes)]
        flown = HotspotTourEnv(max_hotspots=n)
        hover = float(np.mean([s.service_s.sum() for s in test]))
        base = {
            "random valid action": PolicyPlanner(RandomValid(0), max_hotspots=n),
            "nearest neighbour": PolicyPlanner(nearest, max_hotspots=n),
        }
        returns = {name: [fly_return(flown, s, p.plan(s)) for s in test] for name, p in base.items()}
        returns["TSPWP optimizer"] = [fly_return(flown, s, solve(Problem.from_scenario(s), "default",
                                                                 seed=0).route) for s in test]
        for seed in args.seeds:
            curve = curve_of()
            w0, load0 = time.perf_counter(), os.getloadavg()[0]
            if args.mlp:
                model = MaskablePPO("MultiInputPolicy", ppo.make_vec_env(
                    n, n_envs=args.n_envs or ppo.N_ENVS, seed=seed), seed=seed, device="cpu",
                    **(ppo.PPO_KWARGS | args.ppo))
                model.learn(args.steps, callback=curve)
            else:
                extra = {} if args.embed is None else {"embed": args.embed}
                model = ppo.train(n, steps=args.steps, seed=seed, n_envs=args.n_envs or ppo.N_ENVS,
                                  callback=curve, **extra, **args.ppo)
            cpu, wall = curve.used(), time.perf_counter() - w0
            agent = PolicyPlanner(model, max_hotspots=n, env_options={"normalize": True})
            name = f"MaskablePPO seed {seed}"
            returns[name] = [fly_return(flown, s, agent.plan(s)) for s in test]
            print(f"N = {n}, seed {seed}: {model.num_timesteps} steps in {cpu:.0f} s training CPU "
                  f"({wall:.0f} s wall with the curve), load average {load0:.1f} -> "
                  f"{os.getloadavg()[0]:.1f}; invalid actions {agent.invalid_actions}", flush=True)
            print("  curve (training CPU s, steps, validation return, nearest neighbour = -1): "
                  + ", ".join(f"{c}s {s} {r}" for c, s, r in curve.points), flush=True)
        ppo_names = [k for k in returns if k.startswith("MaskablePPO")]
        if len(ppo_names) > 1:
            returns["MaskablePPO, mean of seeds"] = list(np.mean([returns[k] for k in ppo_names], axis=0))
        rand, opt = np.mean(returns["random valid action"]), np.mean(returns["TSPWP optimizer"])
        near = np.mean(returns["nearest neighbour"])
        print(f"N = {n}, {args.episodes} held-out episodes (hover {hover:.1f} s on average)")
        print(f"{'policy':28s} {'mean return (s)':>16s} {'flight part (s)':>16s} {'random->optimizer':>18s}"
              f" {'vs nearest':>11s}")
        for name, r in returns.items():
            m = float(np.mean(r))
            print(f"{name:28s} {m:16.1f} {-m - hover:16.1f} {100 * (m - rand) / (opt - rand):17.1f}%"
                  f" {m - near:+10.1f}s", flush=True)


if __name__ == "__main__":
    main()
