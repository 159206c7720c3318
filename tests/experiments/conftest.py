"""Fixtures of the experiments' tests: one small finished reproduction that several tests read."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import pytest

from uavai.cli import main
from uavai.experiments.runner import PAPER_METHODS
from uavai.planners import PLANNERS

#: Every paper method registered in this version.
METHODS = [m for m in PAPER_METHODS if m in PLANNERS]


def run_tiny(folder: Path, *extra: str) -> int:
    """``uavai reproduce`` of a tiny configuration (every paper method, N = 4 and 7, 2 instances, 40
    demonstrations, seed 3) into ``folder/out``, its model cache in ``folder/cache``."""
    return main(["reproduce", "--out", str(folder / "out"), "--cache", str(folder / "cache"),
                 "--examples", "40", "--hotspots", "4,7", "--instances", "2", "--workers", "1", "--seed", "3",
                 "--methods", ",".join(METHODS), "--no-progress", *extra])


class TinyReproduction(NamedTuple):
    folder: Path                              #: one finished run of ``run``: ``out/``, ``cache/``
    run: Callable[..., int]                   #: :func:`run_tiny`


@pytest.fixture(scope="session")
def tiny_reproduction(tmp_path_factory: pytest.TempPathFactory) -> TinyReproduction:
    """One end-to-end reproduction shared by the tests that read one (smoke, parquet, rerun from
    run.json): they read ``folder`` and never write into it (a test that runs again copies it)."""
    folder = tmp_path_factory.mktemp("tiny-reproduction")
    assert run_tiny(folder) == 0
    return TinyReproduction(folder, run_tiny)
