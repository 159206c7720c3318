"""Gymnasium environment speed: step at N = 100 (target <= 20 us median) and reset (target <= 1 ms).

Run: ``python benchmarks/env.py [--episodes 30]``. Prints the median and p90 wall time and the median
CPU time of this process (us; the CPU time is what the machine's load does not inflate) of ``env.step`` and
``env.reset`` of ``uavai/HotspotTour-v0`` and ``uavai/DynamicMission-v0`` at N = 100, unwrapped and
through ``gymnasium.make``'s wrappers, beside Gymnasium's own CartPole-v1 measured in the same run (the
cost of a minimal pure-Python environment). The load average is printed with the figures. Never part
of the test suite.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any

import gymnasium as gym
import numpy as np

import uavai.env  # noqa: F401 - registers the environments
from uavai.env import DynamicMissionEnv, HotspotTourEnv
from uavai.network.scenario import random_scenario


def _q(times: list[tuple[float, float]]) -> tuple[float, float, float]:
    """(median wall, p90 wall, median CPU time of this process) in us."""
    t = np.asarray(times) * 1e6
    return float(np.median(t[:, 0])), float(np.percentile(t[:, 0], 90)), float(np.median(t[:, 1]))


def _timed(fn, *args, **kwargs) -> tuple[Any, tuple[float, float]]:
    c, w = time.process_time(), time.perf_counter()
    out = fn(*args, **kwargs)
    return out, (time.perf_counter() - w, time.process_time() - c)


def steps_of(env, episodes: int, seed: int = 0) -> list[float]:
    """Time of every step of ``episodes`` episodes, the agent taking the first valid slot."""
    times = []
    for e in range(episodes):
        _, info = env.reset(seed=seed + e)
        done = False
        while not done:
            a = int(np.flatnonzero(info["action_mask"])[0])
            (_, _, term, trunc, info), t = _timed(env.step, a)
            times.append(t)
            done = term or trunc
    return times


def resets_of(env, repeats: int, **kwargs) -> list[float]:
    times = []
    for k in range(repeats):
        times.append(_timed(env.reset, seed=k, **kwargs)[1])
    return times


def cartpole(repeats: int) -> tuple[list[float], list[float]]:
    env = gym.make("CartPole-v1").unwrapped
    steps, resets = [], []
    env.reset(seed=0)
    for k in range(repeats):
        (_, _, term, trunc, _), t = _timed(env.step, k % 2)
        steps.append(t)
        if term or trunc:
            resets.append(_timed(env.reset)[1])
    return steps, resets


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=30)
    args = parser.parse_args()
    n = 100
    fixed = random_scenario(n, 1)
    tour = HotspotTourEnv(fixed, max_hotspots=n)
    drawn = HotspotTourEnv(n_hotspots=n, max_hotspots=n)
    dyn = DynamicMissionEnv(n_hotspots=n, max_hotspots=n + 10)
    wrapped = gym.make("uavai/HotspotTour-v0", scenario=fixed, max_hotspots=n)
    for env in (tour, drawn, dyn):                      # warm up
        steps_of(env, 1)
    rows = [
        ("HotspotTour-v0 step, N = 100 (unwrapped)", _q(steps_of(tour, args.episodes)), 20.0),
        ("HotspotTour-v0 step, N = 100 (gymnasium.make wrappers)", _q(steps_of(wrapped, args.episodes)),
         None),
        ("DynamicMission-v0 step, N = 100, 10+10+5 events", _q(steps_of(dyn, args.episodes)), None),
        ("HotspotTour-v0 reset, fixed scenario N = 100", _q(resets_of(tour, 20 * args.episodes)), 1000.0),
        ("HotspotTour-v0 reset, new scenario drawn, N = 100", _q(resets_of(drawn, 20 * args.episodes)),
         1000.0),
        ("DynamicMission-v0 reset, new scenario + 25 events, N = 100",
         _q(resets_of(dyn, 20 * args.episodes)), None),
    ]
    cp_steps, cp_resets = cartpole(200 * args.episodes)
    rows += [("CartPole-v1 step (Gymnasium, reference)", _q(cp_steps), None),
             ("CartPole-v1 reset (Gymnasium, reference)", _q(cp_resets), None)]
    print(f"{platform.python_version()}, numpy {np.__version__}, gymnasium {gym.__version__}, "
          f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f}")
    print(f"{'what':62s} {'median us':>10s} {'p90 us':>10s} {'CPU us':>8s} {'target':>8s}")
    for name, (med, p90, cpu), target in rows:
        tgt = f"<= {target:g}" if target else ""
        flag = "" if target is None or med <= target else "  MISSED"
        print(f"{name:62s} {med:10.1f} {p90:10.1f} {cpu:8.1f} {tgt:>8s}{flag}")


if __name__ == "__main__":
    main()
