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
from uavai.routing import Problem, solve
n = int(sys.argv[1])                    # up to 12: exact (Held-Karp); above: ils (the local search)
rng = np.random.default_rng(3)
p = Problem([500.0, 500.0], rng.uniform(0, 1000, (n, 2)), rng.uniform(1, 60, n), rng.uniform(0, 50, n))
route = solve(p, "default", seed=1).route.tolist()
from uavai.routing.kernels import held_karp, local_search
kernel = held_karp._held_karp if n <= 12 else local_search._kicks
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


@pytest.mark.skipif(uavai.jit.interpreting(), reason="kernels interpreted")
def test_a_kernel_called_with_a_constant_compiles_once_for_its_types() -> None:
    """A kernel that another kernel calls with constants is compiled for the argument types, not once
    per constant value (each specialisation compiled the callee's whole call tree again)."""
    @uavai.jit.njit(cache=False)
    def callee(x, flag):
        return x + 1 if flag else x - 1

    @uavai.jit.njit(cache=False)
    def caller(x):
        return callee(x, True) + callee(x, False) + callee(x, 3 > 2)

    assert caller(1) == 2 + 0 + 2
    assert callee(1, False) == 0                    # called from Python: the same signature
    if uavai.jit._numba_release() in uavai.jit.TESTED_NUMBA:
        assert [str(s) for s in callee.signatures] == ["(int64, bool)"]


@pytest.mark.skipif(uavai.jit.interpreting(), reason="kernels interpreted")
def test_a_command_that_compiles_says_so_once(monkeypatch, capsys) -> None:
    monkeypatch.setattr(uavai.jit, "_announced", False)
    uavai.jit.announce_compiling(12)

    @uavai.jit.njit(cache=False)
    def first(x):
        return x * 3

    @uavai.jit.njit(cache=False)
    def second(x):
        return x * 5

    assert first(2) == 6 and second(2) == 10 and first(2.5) == 7.5
    assert capsys.readouterr().err == "compiling kernels, once per install: ~12 s\n"


def test_a_shell_command_that_loads_cached_kernels_says_nothing_of_compiling(tmp_path) -> None:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "UAVAI_KERNELS": "compile"}
    s = tmp_path / "s.json"
    run = [sys.executable, "-m", "uavai"]
    subprocess.run([*run, "scenario", "--hotspots", "9", "--seed", "1", "--out", str(s)], env=env,
                   check=True, capture_output=True, timeout=600)
    cold = subprocess.run([*run, "solve", str(s), "--json"], env=env, capture_output=True, text=True,
                          timeout=600, check=True)
    warm = subprocess.run([*run, "solve", str(s), "--json"], env=env, capture_output=True, text=True,
                          timeout=600, check=True)
    assert cold.stderr.count("compiling kernels, once per install") == 1
    assert "compiling" not in warm.stderr
    assert json.loads(warm.stdout)["route"] == json.loads(cold.stdout)["route"]


def test_numbas_error_colouring_is_off_unless_the_user_set_it() -> None:
    """numba colours every error it raises and catches while typing (colorama wraps the streams each
    time); uavai.jit turns that off before numba is imported, keeping a value the user gave."""
    code = ("import os, uavai.jit, numba.core.errors as e; "
            "print(os.environ['NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING'], type(e.termcolor()).__name__)")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING"}
    env["PYTHONPATH"] = SRC
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120,
                         check=True).stdout.split()
    assert out == ["1", "NOPColorScheme"]
    mine = {**env, "NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING": "0"}
    kept = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          check=True, env=mine).stdout.split()
    assert kept[0] == "0"
