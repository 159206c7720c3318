"""Fixtures of the fuzz suite: the kernels loaded, one small trained model file and a folder."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """Load (on an empty numba cache: compile) the kernels of every command in this process before the
    first case: a case's time limit (``fuzz_harness.TIME_LIMIT_S``) is for the command, not for numba's
    once-per-install compiling, which a loaded machine can stretch past it (and an alarm raised inside
    numba's compiler leaves that kernel unusable for the next cases). Here, serially (one process)."""
    from uavai.experiments.reproduce import ReproduceConfig, load_kernels

    load_kernels(ReproduceConfig.quick(), workers=1)


@pytest.fixture(scope="session")
def fuzz_model(tmp_path_factory):
    """A model file (world model + Q-table) from 200 demonstrations, and its arrays."""
    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.model_io import save_model
    from uavai.learning.qlearning import train_qtable
    from uavai.learning.world_model import learn_world_model

    demos = make_demonstrations(200, 5, workers=1, progress=False)
    world = learn_world_model(demos)
    qtable = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    path = tmp_path_factory.mktemp("fuzz-model") / "model.npz"
    save_model(path, world, extra={"qtable": qtable.to_arrays()})
    return path


@pytest.fixture(scope="session")
def fuzz_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")
