"""The package as a user meets it: the top-level API, ``python -m uavai``, short reprs, packaging files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import uavai
from uavai.errors import ParameterError

ROOT = Path(__file__).resolve().parents[1]


def test_top_level_api_is_enough_for_the_readme_example() -> None:
    scenario = uavai.random_scenario(8, seed=1)
    best = uavai.solve(uavai.Problem.from_scenario(scenario), "default", seed=0)
    assert sorted(best.route.tolist()) == list(range(8))
    assert set(uavai.__all__) <= set(dir(uavai))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = uavai.nope


def test_python_m_uavai_runs_the_cli() -> None:
    out = subprocess.run([sys.executable, "-m", "uavai", "--version"], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == f"uavai, version {uavai.__version__}"


def test_reprs_are_one_line_summaries(tmp_path: Path) -> None:
    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.world_model import learn_world_model

    scenario = uavai.random_scenario(20, seed=1)
    users = len(scenario.users.hotspot)
    assert repr(scenario) == (f"Scenario(20 hotspots, {users} users, area 2000 x 2000 m, depot (1000, 1000), "
                              "seed 1)")
    world = learn_world_model(make_demonstrations(30, seed=0, workers=1, cache_dir=None, progress=False))
    assert repr(world).startswith("WorldModel(") and "from 30 demonstrations" in repr(world)
    uavai.save_model(tmp_path / "m.npz", world, extra={"notes": {"n": np.arange(3)}})
    bundle = uavai.load_model(tmp_path / "m.npz")
    text = repr(bundle)
    assert "\n" not in text and len(text) < 300 and "extra sections: notes" in text


@pytest.mark.parametrize(("extra", "message"), [
    ({"qtable": {...}}, "extra section 'qtable' expected a dict of array name -> array, got set"),
    ([("qtable", {})], "extra expected a dict of section name -> dict of arrays, got list"),
    ({"a/b": {}}, "extra section name 'a/b'"),
    ({"s": {"": np.arange(2)}}, "array name '' expected a non-empty string"),
    ({"s": {"x": np.array([object()])}}, "holds Python objects"),
])
def test_save_model_refuses_a_wrong_extra_with_one_clear_error(tmp_path: Path, extra, message) -> None:
    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.world_model import learn_world_model

    world = learn_world_model(make_demonstrations(5, seed=0, workers=1, cache_dir=None, progress=False))
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")):
        uavai.save_model(tmp_path / "m.npz", world, extra=extra)
    assert not (tmp_path / "m.npz").exists()


def test_packaging_files_agree() -> None:
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert 'license = "MIT"' in pyproject
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    cff = (ROOT / "CITATION.cff").read_text()
    assert "preferred-citation:" in cff and "Krayani" in cff and "license: MIT" in cff
    assert (ROOT / "src" / "uavai" / "py.typed").exists()


def test_no_citation_of_documents_outside_the_repository() -> None:
    out = subprocess.run(["git", "grep", "-n", "-I", "-E", r"\bSPEC\b|\bSTYLE\b|[Ii]ssue [0-9]"],
                         cwd=ROOT, capture_output=True, text=True)
    if out.returncode not in (0, 1):
        pytest.skip("not a git checkout")
    assert out.stdout == ""


def test_readme_python_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = (ROOT / "README.md").read_text()
    block = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert "import uavai" in block
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("UAVAI_CACHE_DIR", str(tmp_path / "cache"))
    # the same code on fewer demonstrations, so that the test stays fast
    namespace: dict = {}
    exec(compile(block.replace("examples=5000", "examples=100"), "README.md", "exec"), namespace)
    assert sorted(namespace["route"].tolist()) == list(range(50))
    assert namespace["result"].completion_time_s > 0
