"""uavai.jit: kernels compiled once, then loaded from numba's cache without initialising all of numba;
the same results either way."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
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
    if cache is not None:                      # an empty cache, nothing shipped: numba compiles
        env.update(NUMBA_CACHE_DIR=str(cache), UAVAI_SHIPPED_KERNELS="off")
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
           "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "UAVAI_KERNELS": "compile",
           "UAVAI_SHIPPED_KERNELS": "off"}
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


KERNELS = '''
from uavai.jit import njit

@njit(cache=True)
def double(x):
    return 2 * x

@njit(cache=True)
def square(x):
    return x * x
'''

LOAD_ALL = """
import json, os, sys, time
sys.path.insert(0, sys.argv[1])
from uavai import jit
import kmod
jit.announce_compiling(7)
pids = []
def step(kernel, value):
    def run():
        kernel(value)
        pids.append(os.getpid())
    return run
steps = [jit.WarmUp("double", step(kmod.double, 3), 2.0),
         jit.WarmUp("square", step(kmod.square, 3), 1.0),
         jit.WarmUp("square float", step(kmod.square, 1.5), 1.0, ("square",))]
compiled = jit.load_all(steps, processes=2)
print(json.dumps({"compiled": sorted(compiled), "here": pids.count(os.getpid()),
                  "hits": sum(sum(k.stats.cache_hits.values()) for k in (kmod.double, kmod.square)),
                  "values": [kmod.double(3), kmod.square(3), kmod.square(1.5)]}))
"""


def _load_all(tmp_path: Path) -> tuple[dict, str]:
    (tmp_path / "kmod.py").write_text(KERNELS, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": SRC, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    env.pop("UAVAI_KERNELS", None)
    out = subprocess.run([sys.executable, "-c", LOAD_ALL, str(tmp_path)], capture_output=True, text=True,
                         env=env, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


@pytest.mark.skipif(not uavai.jit.fast_loading() or not hasattr(os, "fork"),
                    reason="compiling in child processes needs fork and the tested numba")
def test_cold_warm_ups_compile_in_children_and_load_here(tmp_path) -> None:
    """An empty cache: every warm-up compiles in a forked child (the one after its ``after``), this
    process then loads what they wrote (cache hits, nothing compiled here), says so once; a second
    process finds them all cached: no child, no notice, the same values."""
    cold, said = _load_all(tmp_path)
    assert cold["compiled"] == ["double", "square", "square float"]
    assert cold["hits"] == 3 and cold["values"] == [6, 9, 2.25]
    assert cold["here"] == 3                       # each warm-up ran here too (loading)
    assert said.count("compiling kernels, once per install: ~7 s") == 1
    warm, said = _load_all(tmp_path)
    assert warm["compiled"] == [] and warm["hits"] == 3 and warm["values"] == cold["values"]
    assert "compiling" not in said


@pytest.mark.skipif(uavai.jit.interpreting(), reason="kernels interpreted")
def test_load_all_runs_serially_with_one_process(monkeypatch) -> None:
    ran = []
    steps = [uavai.jit.WarmUp(str(i), lambda i=i: ran.append(i)) for i in range(3)]
    assert uavai.jit.load_all(steps, processes=1) == [] and ran == [0, 1, 2]


INTERRUPTED = """
import os, sys, time
sys.path.insert(0, sys.argv[1])
from uavai import jit
import kmod
def slow():
    kmod.double(3)                      # not cached: the probe stops here
    with open(os.path.join(sys.argv[1], "child-%d" % os.getpid()), "w"):
        pass
    time.sleep(60)
jit.load_all([jit.WarmUp("a", slow), jit.WarmUp("b", slow)], processes=2)
"""


@pytest.mark.skipif(not uavai.jit.fast_loading() or not hasattr(os, "fork"),
                    reason="compiling in child processes needs fork and the tested numba")
def test_a_ctrl_c_while_children_compile_leaves_no_process(tmp_path) -> None:
    import signal
    import time

    psutil = pytest.importorskip("psutil")
    (tmp_path / "kmod.py").write_text(KERNELS, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": SRC, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    env.pop("UAVAI_KERNELS", None)
    # SIGINT at its default action in the child (Python then raises KeyboardInterrupt), even when this
    # process ignores it: a shell without job control starts a background job so, and children inherit it
    proc = subprocess.Popen([sys.executable, "-c", INTERRUPTED, str(tmp_path)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while len(list(tmp_path.glob("child-*"))) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    children = [int(p.name.split("-")[1]) for p in tmp_path.glob("child-*")]
    assert len(children) == 2
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    time.sleep(0.5)
    assert not [p for p in children if psutil.pid_exists(p) and psutil.Process(p).status() != "zombie"]


def test_the_cache_lock_is_exclusive(tmp_path) -> None:
    """numba's cache is written under an exclusive lock (two writers of one function's index would
    number their object code alike): a second process cannot take it while it is held."""
    fcntl = pytest.importorskip("fcntl")
    with uavai.jit._cache_lock(str(tmp_path)):
        code = ("import fcntl, sys; f = open(sys.argv[1], 'a+b')\n"
                "try:\n fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB); print('taken')\n"
                "except BlockingIOError:\n print('held')")
        held = subprocess.run([sys.executable, "-c", code, str(tmp_path / "uavai-cache.lock")],
                              capture_output=True, text=True, timeout=60, check=True).stdout.strip()
    assert held == "held"
    with open(tmp_path / "uavai-cache.lock", "a+b") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)          # released when the block ended


@pytest.mark.skipif(not uavai.jit.fast_loading(), reason="numba release not tested with the fast loading")
def test_a_kernel_is_written_to_the_cache_under_the_lock(tmp_path, monkeypatch) -> None:
    import contextlib
    import importlib.util

    folders = []
    lock = uavai.jit._cache_lock

    @contextlib.contextmanager
    def recording(folder):
        folders.append(folder)
        with lock(folder):
            yield

    monkeypatch.setattr(uavai.jit, "_cache_lock", recording)
    (tmp_path / "kmod_lock.py").write_text(KERNELS, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("kmod_lock", tmp_path / "kmod_lock.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.double(4) == 8
    assert folders and (Path(folders[0]) / "uavai-cache.lock").exists()


def test_borrow_is_the_array_itself_outside_kernels() -> None:
    a = np.arange(3)
    assert uavai.jit.borrow(a) is a and uavai.jit.borrow(5) == 5


@pytest.mark.skipif(uavai.jit.interpreting(), reason="kernels interpreted")
def test_a_borrowed_array_is_the_same_memory() -> None:
    """Writes through a borrowed view, also in the kernels it is passed to, reach the caller's array:
    the same results as without it (what it saves, the atomic reference counts, is measured in
    docs/optimizer.md, "Reference counts", not here)."""
    @uavai.jit.njit(cache=False)
    def put(a, i, v):
        if i < len(a):
            a[i] = v

    @uavai.jit.njit(cache=False)
    def fill(a, borrowed):
        b = uavai.jit.borrow(a) if borrowed else a
        for i in range(len(b)):
            put(b, i, 2 * i)
        return b.sum()

    for borrowed in (True, False):
        a = np.zeros(5, dtype=np.int64)
        assert fill(a, borrowed) == 20 and a.tolist() == [0, 2, 4, 6, 8]

    @uavai.jit.njit(cache=False)
    def log(tour, p, v, jr, jn):                 # a write with a journal entry, as the tour moves do
        tour[p] = v
        k = jn[0]
        if k < len(jr):
            jr[k] = p
        jn[0] = k + 1

    @uavai.jit.njit(cache=False)
    def swap_all(tour, jr, jn):
        for i in range(len(tour) // 2):
            a, b = tour[i], tour[len(tour) - 1 - i]
            log(tour, i, b, jr, jn)
            log(tour, len(tour) - 1 - i, a, jr, jn)

    @uavai.jit.njit(cache=False)
    def loop(tour, jr, jn):
        tour, jr, jn = uavai.jit.borrow(tour), uavai.jit.borrow(jr), uavai.jit.borrow(jn)
        for i in range(len(tour) // 2):
            a, b = tour[i], tour[len(tour) - 1 - i]
            log(tour, i, b, jr, jn)
            log(tour, len(tour) - 1 - i, a, jr, jn)

    results = []
    for kernel in (loop, swap_all):
        tour, jr, jn = np.arange(6), np.zeros(4, dtype=np.int64), np.zeros(1, dtype=np.int64)
        kernel(tour, jr, jn)
        results.append((tour.tolist(), jr.tolist(), jn.tolist()))
    assert results[0] == results[1] == ([5, 4, 3, 2, 1, 0], [0, 5, 1, 4], [6])


@pytest.mark.skipif(uavai.jit.interpreting(), reason="kernels interpreted")
def test_the_last_write_to_a_borrowed_array_stays() -> None:
    """numba's dead-code removal drops a write to an array that is not used afterwards and, for all it
    knows, no argument's alias (a call's result): the last writes to a borrowed array before the kernel
    returns were lost, whether the array was rebound alone or with four others through a tuple."""
    @uavai.jit.njit(cache=False)
    def one(c, tt, a, b):
        tt = uavai.jit.borrow(tt)
        tt[a] = c[0]
        tt[b] = c[1]

    @uavai.jit.njit(cache=False)
    def five(c, deps, rt, ln, tt, a, b):
        c, deps, rt, ln, tt = (uavai.jit.borrow(c), uavai.jit.borrow(deps), uavai.jit.borrow(rt),
                               uavai.jit.borrow(ln), uavai.jit.borrow(tt))
        tt[a] = c[0] + deps[0] + rt[0] + ln[0]
        tt[b] = c[1] + deps[1] + rt[1] + ln[1]

    c = np.array([1.0, 2.0])
    tt = np.zeros(2)
    one(c, tt, 0, 1)
    assert tt.tolist() == [1.0, 2.0]
    tt = np.zeros(2)
    five(c, c, c, c, tt, 0, 1)
    assert tt.tolist() == [4.0, 8.0]
