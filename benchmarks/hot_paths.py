"""The hot paths of the planners and learning kernels, warm, one at a time: for profiling them
(``benchmarks/kernel_perf.py --script benchmarks/hot_paths.py -- PATH N REPS``) and for paired CPU
comparisons of two trees (``PYTHONPATH=<tree>/src python benchmarks/hot_paths.py PATH N REPS``).

Paths (N: hotspots or letters; REPS: repetitions, each on its own instance where there are instances):

- ``ain`` / ``ain-paper``: the planner's plan of ``random_scenario(N, 100 + r)`` and one replan
  (a hotspot of the later three quarters re-inserted, as benchmarks/planner.py does);
- ``insertion``: the insertion by least expected surprise (eq. 8, all pairs) on factored pooled tables
  of N random nodes (:func:`~uavai.planners.active_inference.insert_least_surprise_parts`);
- ``insertion-full``: the same on full (N, N) tables that are not pooled (the plain kernel);
- ``reference``: the reference word of N hotspots (eqs. 5-6: 50 probable words and their least
  Levenshtein distance to the dictionary);
- ``words``: the distances alone (``_least_distances_pruned``) of 20 batches of 100 probable words
  (both orientations) of N hotspots' known letters, REPS times;
- ``filter``: REPS in-flight filter events (``InFlightFilter.observe``);
- ``qlearning``: REPS trainings of the modified Q-learning, one epoch over the demonstrations.

The world model: 5000 demonstrations, seed 0 (solved once into ~/.cache/uavai). Prints the CPU seconds
of the measured part (warm-up excluded) and a hash of every result: two trees that compute the same
results print the same hash.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time

import numpy as np


def _world():
    from uavai.learning.world_model import learn_world_model

    return learn_world_model(_demos())


def _demos():
    from uavai.learning.demonstrations import make_demonstrations

    return make_demonstrations(5000, 0, cache_dir=os.path.expanduser("~/.cache/uavai"), progress=False)


def _planner(name: str, n: int, reps: int, h) -> float:
    from uavai.network.scenario import random_scenario
    from uavai.planners import make_planner

    planner = make_planner(name, _world(), seed=0)
    warm = random_scenario(30, 1)
    planner.plan(warm)
    planner.replan(warm, warm.centres[0], np.arange(1, 10), np.array([12]))
    scenarios = [random_scenario(n, 100 + r) for r in range(reps)]
    start = time.process_time()
    for sc in scenarios:
        route = np.asarray(planner.plan(sc))
        h.update(route.tobytes())
        if len(route) >= 4:
            k = len(route) // 4
            later = route[k + 1:]
            added = int(later[len(later) // 2])
            h.update(np.asarray(planner.replan(sc, sc.centres[route[k]], later[later != added],
                                               np.array([added]))).tobytes())
    return time.process_time() - start


def _insertion(n: int, reps: int, h, full: bool) -> float:
    from uavai.planners import active_inference as ai

    cases = []
    for r in range(reps):
        rng = np.random.default_rng(r)
        pts = rng.random((n, 2)) * 1000
        if full:
            cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
            mean = np.stack([rng.random((n, n)), cost / 10], axis=-1)
            cov = np.broadcast_to(1e-3 * np.eye(2), (n, n, 2, 2)) * (1 + rng.random((n, n, 1, 1)))
            cases.append((mean, cov))
        else:
            lc = np.broadcast_to(1e-3 * np.eye(2), (n, 2, 2)) * (1 + rng.random((n, 1, 1)))
            cases.append((pts, rng.random((n, 2)), lc))
    ai.warm_up_full_tables() if full else ai.warm_up_insertion()
    start = time.process_time()
    for case in cases:
        if full:
            seq = ai.insert_least_surprise(*case, np.array([0, 1, 0]), np.arange(2, n), 1e-2)
        else:
            seq = ai.insert_least_surprise_parts(*case, 10.0, np.array([0, 1, 0]), np.arange(2, n), 1e-2)
        h.update(seq.tobytes())
    return time.process_time() - start


def _reference(n: int, reps: int, h) -> float:
    from uavai.network.scenario import random_scenario
    from uavai.planners.active_inference import known_reference, warm_up_insertion

    world = _world()
    warm_up_insertion()
    scenarios = [random_scenario(n, 100 + r) for r in range(reps)]
    start = time.process_time()
    for r, sc in enumerate(scenarios):
        h.update(repr(known_reference(world, sc, 50, np.random.default_rng(r))).encode())
    return time.process_time() - start


def _words(n: int, reps: int, h) -> float:
    from uavai.learning import word_distance as wd
    from uavai.learning.dictionary import CHAR_BASE
    from uavai.network.scenario import random_scenario
    from uavai.planners.active_inference import probable_rows, split_letters

    world = _world()
    wd.warm_up()
    batches = []
    for r in range(20):
        sc = random_scenario(n, 100 + r)
        ids = [x for x, k in zip(sc.ids, split_letters(world, sc.ids, sc.centres), strict=True) if k][:64]
        rows = probable_rows(world, ids, 50, np.random.default_rng(r))
        letters = np.array([world.letter_index[x] for x in ids])
        codes = np.ascontiguousarray(letters[rows] + CHAR_BASE, dtype="<u4")
        words = codes.view(f"<U{len(ids)}").ravel().tolist()
        batches.append(wd._codes(words + [w[::-1] for w in words]))
    dictionary = wd._dictionary_codes(world)
    for b in batches:
        h.update(wd._least_distances_pruned(dictionary, b, world.n_letters + 1).tobytes())
    start = time.process_time()
    for _ in range(reps):
        for b in batches:
            wd._least_distances_pruned(dictionary, b, world.n_letters + 1)
    return time.process_time() - start


def _filter(reps: int, h) -> float:
    from uavai.learning.filtering import InFlightFilter

    world = _world()
    f = InFlightFilter(world, threshold=1.0, obs_noise=0.05)
    m, c = world.letter_mean[1], world.letter_cov[1]
    for _ in range(100):
        f.observe("h", m, c, 30.0, 50.0, 200.0)
    start = time.process_time()
    for _ in range(reps):
        out = f.observe("h", m, c, 30.0, 50.0, 200.0)
    h.update(repr(out).encode())
    return time.process_time() - start


def _qlearning(reps: int, h) -> float:
    from uavai.learning.qlearning import QLearningParams, qlearning_generator, train_qtable

    world, demos = _world(), _demos()
    params = QLearningParams(epochs=1)
    train_qtable(demos.words[:50], qlearning_generator(0), params, letters=world.letters)
    start = time.process_time()
    for r in range(reps):
        table = train_qtable(demos.words, qlearning_generator(r), params, letters=world.letters)
        h.update(np.asarray(table.curve).tobytes())
    return time.process_time() - start


def main() -> int:
    paths = ("ain", "ain-paper", "insertion", "insertion-full", "reference", "words", "filter",
             "qlearning")
    if len(sys.argv) != 4 or sys.argv[1] not in paths:
        print(f"usage: hot_paths.py {{{','.join(paths)}}} N REPS", file=sys.stderr)
        return 2
    path, n, reps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    h = hashlib.sha256()
    if path in ("ain", "ain-paper"):
        cpu = _planner(path, n, reps, h)
    elif path.startswith("insertion"):
        cpu = _insertion(n, reps, h, full=path == "insertion-full")
    elif path == "reference":
        cpu = _reference(n, reps, h)
    elif path == "words":
        cpu = _words(n, reps, h)
    elif path == "filter":
        cpu = _filter(reps, h)
    else:
        cpu = _qlearning(reps, h)
    print(f"{path} N={n} x {reps}: {cpu:.3f} s CPU (measured part), results hash {h.hexdigest()[:16]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
