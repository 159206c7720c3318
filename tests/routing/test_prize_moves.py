"""The compiled greedy moves of the prize-collecting step (uavai.routing.prize.moves) give the same
routes as the vectorised NumPy moves (uavai.routing.prize.step, run when the kernels are interpreted), move
by move and over whole prize_collect runs, with and without a budget, a start and required hotspots."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.params import TSPWPParams
from uavai.routing import Problem
from uavai.routing.prize import step as prize
from uavai.routing.prize.moves import pairwise_sum


def reference_collect(problem: Problem, route: np.ndarray, max_rounds: int = 10) -> np.ndarray:
    """prize_collect's rounds (no re-optimiser, no search) on the vectorised moves."""
    pts = prize.extended_points(problem)
    required = prize._required_mask(problem)
    route = np.asarray(route, dtype=np.int64)
    for _ in range(max_rounds):
        new = prize._fit_budget_vectorised(problem, pts, route, required)
        new = prize._add_vectorised(problem, pts, prize._drop_vectorised(problem, pts, new, required))
        new = prize._add_vectorised(problem, pts, prize._swap_vectorised(problem, pts, new, required))
        changed = not np.array_equal(new, route)
        route = new
        if not changed:
            break
    return route


# ---- the cases -----------------------------------------------------------------------------------

def _case(seed: int) -> tuple[Problem, np.ndarray]:
    rng = np.random.default_rng(np.random.SeedSequence([515, seed]))
    n = int(rng.integers(1, 45))
    centres = rng.uniform(0, 3000, (n, 2))
    rates = rng.uniform(5, 120, n) * (10.0 ** rng.uniform(-1, 1, n))
    service = rng.uniform(10, 400, n)
    start = rng.uniform(0, 3000, 2) if rng.random() < 0.5 else None
    required = np.sort(rng.choice(n, size=int(rng.integers(0, min(n, 3) + 1)), replace=False))
    kind = rng.integers(3)
    weights = TSPWPParams()
    if kind:        # a budget from a fraction of the time of the tour over every hotspot
        budget = float(rng.uniform(0.05, 1.2)) * (float(service.sum()) + 4 * 3000 * n ** 0.5 / 10)
        weights = TSPWPParams(budget_s=budget)
    alpha = float(rng.choice([0.5, 0.9, 0.99, 0.999]))
    weights = TSPWPParams(alpha=alpha, beta=1.0 - alpha, budget_s=weights.budget_s)
    problem = Problem([1500.0, 1500.0], centres, rates, service, 10.0, weights,
                      required=required if len(required) and rng.random() < 0.4 else None, start=start)
    route = rng.permutation(n)[: int(rng.integers(0, n + 1))]
    if problem.required is not None:
        route = np.concatenate([route, np.setdiff1d(problem.required, route)])
    return problem, route.astype(np.int64)


def test_pairwise_sum_is_numpys_sum() -> None:
    rng = np.random.default_rng(1)
    for n in [*range(0, 300), 511, 1000, 1029, 4097]:
        x = rng.uniform(0, 1000, n) * 10.0 ** rng.uniform(-4, 4, n)
        assert pairwise_sum(x, 0, n) == x.sum()


@pytest.mark.parametrize("block", range(4))
def test_moves_and_rounds_equal_the_vectorised_ones(block: int) -> None:
    checked = {"budget": 0, "changed": 0, "raised": 0}
    for seed in range(block * 150, (block + 1) * 150):
        problem, route = _case(seed)
        pts = prize.extended_points(problem)
        req = prize._required_mask(problem)
        try:
            expect = prize._fit_budget_vectorised(problem, pts, route, req)
        except SolverError:
            with pytest.raises(SolverError, match="within the budget"):
                prize._fit_budget(problem, pts, route, req)
            checked["raised"] += 1
            continue
        got = prize._fit_budget(problem, pts, route, req)
        assert np.array_equal(got, expect), seed
        for ours, ref in [(prize._drop, prize._drop_vectorised), (prize._swap, prize._swap_vectorised)]:
            assert np.array_equal(ours(problem, pts, expect, req), ref(problem, pts, expect, req)), seed
        assert np.array_equal(prize._add(problem, pts, expect),
                              prize._add_vectorised(problem, pts, expect)), seed
        rounds = reference_collect(problem, route)
        ours = prize.prize_collect(problem, route)
        assert np.array_equal(ours, prize._no_worse_than_the_extremes(problem, rounds, route, req)), seed
        checked["budget"] += problem.weights.budget_s is not None
        checked["changed"] += not np.array_equal(rounds, route)
    assert checked["budget"] > 50 and checked["changed"] > 50      # the cases exercise the moves
