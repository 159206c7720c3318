"""The kernels shipped with uavai (uavai.shipped): fresh against the sources, the same results as
kernels compiled here, and never used where they might not apply (another numba release, a changed
source, an unreadable file): there the kernels compile as without them."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from uavai import shipped
from uavai.experiments import ship_kernels

SRC = str(Path(__file__).resolve().parents[1] / "src")

#: Solves with the exact solver, ils (closed tour and open path, 150 hotspots) and ils under a budget
#: (the prize search); prints the routes, the lengths' bits and the uavai kernels numba compiled.
RUN = """
import json, sys
import numpy as np
compiled = []
from numba.core import event
class Recorder(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Recorder())
if len(sys.argv) > 1:
    import uavai.shipped
    from pathlib import Path
    uavai.shipped.FOLDER = Path(sys.argv[1])
from uavai.params import TSPWPParams
from uavai.routing import Problem, solve
rng = np.random.default_rng(7)
out = {}
for name, n, start, budget in (("exact", 9, None, None), ("tour", 150, None, None),
                               ("path", 150, [0.0, 0.0], None), ("prize", 60, None, 900.0)):
    if name == "exact" or len(sys.argv) <= 2:
        p = Problem([500.0, 500.0], rng.uniform(0, 1000, (n, 2)), rng.uniform(1, 60, n),
                    rng.uniform(0, 50, n), start=start, weights=TSPWPParams(budget_s=budget))
        s = solve(p, "default", seed=3)
        out[name] = [s.route.tolist(), float(s.metrics.completion_time_s).hex()]
print(json.dumps({"solved": out, "compiled": compiled}))
"""


def _solve(cache: Path, *extra: str, **env_extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_") or k in shipped.HARMLESS}
    env.pop(shipped.VARIABLE, None)
    env.update(PYTHONPATH=SRC, NUMBA_CACHE_DIR=str(cache), UAVAI_KERNELS="compile", **env_extra)
    done = subprocess.run([sys.executable, "-c", RUN, *extra], capture_output=True, text=True, env=env,
                          timeout=900)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def _usable() -> str | None:
    """Why the shipped kernels cannot be tested here (None: they can)."""
    problems = ship_kernels.check()
    return "; ".join(problems[:2]) if problems else None


def test_the_shipped_kernels_are_fresh() -> None:
    problems = ship_kernels.check()
    if problems == [f"no kernels shipped for {shipped.tag()}"] and any(shipped.FOLDER.glob("numba-*")):
        pytest.skip(f"no kernels shipped for this platform ({shipped.tag()}): they compile here")
    assert not problems, ("the shipped kernels are stale (" + "; ".join(problems[:5])
                          + f"): rebuild them with `{ship_kernels.REBUILD}`")


def test_the_shipped_kernels_are_small() -> None:
    """They are committed: a rebuild costs the repository about their compressed size (12.5 MB with
    the crossover of ils at 1000-1100 hotspots, 1.4 MB of them; the cap was 12 MB before it)."""
    manifest = shipped.read_manifest(shipped.FOLDER / shipped.tag())
    if manifest is None:
        pytest.skip(f"no kernels shipped for this platform ({shipped.tag()})")
    assert manifest["bytes"] < 13e6 and manifest["signatures"] >= 60


def test_shipped_kernels_load_without_compiling_and_give_what_compiled_kernels_give(tmp_path) -> None:
    reason = _usable()
    if reason is not None:
        pytest.skip(f"the shipped kernels do not apply here ({reason}): the freshness test says why")
    loaded = _solve(tmp_path / "loaded")
    assert loaded["compiled"] == []                               # every kernel came from the shipped ones
    assert list((tmp_path / "loaded").rglob("*.nbi"))              # and was written into numba's cache
    again = _solve(tmp_path / "loaded")                            # which the next process reads
    compiled = _solve(tmp_path / "compiled", **{shipped.VARIABLE: "off"})   # this machine's own code
    assert compiled["compiled"]
    assert loaded["solved"] == again["solved"] == compiled["solved"]


def test_an_unreadable_shipped_file_means_compiling(tmp_path) -> None:
    reason = _usable()
    if reason is not None:
        pytest.skip(f"the shipped kernels do not apply here ({reason})")
    copy = tmp_path / "shipped"
    shutil.copytree(shipped.FOLDER / shipped.tag(), copy / shipped.tag())
    broken = list((copy / shipped.tag() / "routing" / "kernels").glob("held_karp.*.nbc"))
    assert broken
    for f in broken:
        f.write_bytes(f.read_bytes()[:100])                        # truncated
    out = _solve(tmp_path / "numba", str(copy), "exact only")
    assert any("held_karp" in c for c in out["compiled"])
    reference = _solve(tmp_path / "reference", str(tmp_path / "none"), "exact only")
    assert out["solved"] == reference["solved"]


def test_another_numba_release_or_a_changed_source_uses_nothing_shipped(monkeypatch) -> None:
    import numba

    monkeypatch.setattr(shipped, "_state", [])
    monkeypatch.setattr(numba, "__version__", "0.99.0")
    assert "none shipped for numba-0.99.0-" in shipped.why_not()
    assert shipped._shipped() is None
    assert shipped.load(object(), None, None, None) is None       # looked up no further
    monkeypatch.setattr(shipped, "_state", [])
    monkeypatch.undo()
    manifest = {"sources": {"jit.py": "0" * 64, "no/such/file.py": "0" * 64}}
    assert shipped.stale_sources(manifest) == ["jit.py", "no/such/file.py"]


def test_numba_settings_that_change_the_code_turn_the_shipped_kernels_off(monkeypatch) -> None:
    monkeypatch.setenv("NUMBA_OPT", "0")
    assert "NUMBA_OPT" in shipped.why_not()
    monkeypatch.delenv("NUMBA_OPT")
    monkeypatch.setenv(shipped.VARIABLE, "off")
    assert shipped.why_not() == f"{shipped.VARIABLE}=off"


def test_the_check_names_a_kernel_module_not_shipped(monkeypatch, tmp_path) -> None:
    manifest = shipped.read_manifest(shipped.FOLDER / shipped.tag())
    if manifest is None:
        pytest.skip(f"no kernels shipped for this platform ({shipped.tag()})")
    folder = tmp_path / shipped.tag()
    folder.mkdir()
    fewer = {**manifest, "kernel_modules": [m for m in manifest["kernel_modules"] if "held_karp" not in m]}
    (folder / "manifest.json").write_text(json.dumps(fewer), encoding="utf-8")
    monkeypatch.setattr(shipped, "FOLDER", tmp_path)
    assert any("routing/kernels/held_karp.py defines kernels" in p for p in ship_kernels.check())
