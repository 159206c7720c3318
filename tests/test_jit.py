"""uavai.jit: kernels compiled once, then loaded from numba's cache without initialising all of numba;
the same results either way."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import uavai.jit

SRC = str(Path(__file__).resolve().parents[1] / "src")

RUN = """
import json, sys
import numpy as np
from uavai.routing.solvers import solve
from uavai.routing.tspwp import Problem
n = int(sys.argv[1])                    # up to 12: exact (Held-Karp); above: ils (the local search)
rng = np.random.default_rng(3)
p = Problem([500.0, 500.0], rng.uniform(0, 1000, (n, 2)), rng.uniform(1, 60, n), rng.uniform(0, 50, n))
route = solve(p, "default", seed=1).route.tolist()
from uavai.routing import exact, local_search
kernel = exact._held_karp if n <= 12 else local_search._kicks
print(json.dumps({"route": route, "hits": sum(kernel.stats.cache_hits.values()),
                  "refreshed": "numba.np.arraymath" in sys.modules}))
"""


def _run(n: int, cache: Path | None = None) -> dict:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    out = subprocess.run([sys.executable, "-c", RUN, str(n)], capture_output=True, text=True, env=env,
                         timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not uavai.jit.fast_loading(), reason="numba release not tested with the fast loading")
def test_a_cached_kernel_loads_without_numba_initialising_everything(tmp_path) -> None:
    compiled = _run(9, tmp_path)               # empty cache: numba compiles (and initialises everything)
    assert compiled["hits"] == 0 and compiled["refreshed"]
    loaded = _run(9, tmp_path)                 # the same kernel, read from the cache
    assert loaded["hits"] > 0 and not loaded["refreshed"]
    assert loaded["route"] == compiled["route"]


@pytest.mark.skipif(not uavai.jit.fast_loading(), reason="numba release not tested with the fast loading")
def test_the_local_search_loads_from_the_cache_the_same_way() -> None:
    first = _run(30)                           # numba's usual cache (compiled here if not yet there)
    again = _run(30)
    assert again["hits"] > 0 and not again["refreshed"]
    assert again["route"] == first["route"]


def test_njit_is_numbas_njit() -> None:
    @uavai.jit.njit
    def plain(x):
        return x + 1

    @uavai.jit.njit(cache=False)
    def options(x):
        return 2 * x

    assert plain(1) == 2 and options(3) == 6
    with pytest.raises(TypeError, match="explicit signatures"):
        uavai.jit.njit("int64(int64)")
