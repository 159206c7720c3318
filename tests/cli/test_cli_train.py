"""``uavai train``: what it says about the model it wrote is what the model holds."""

from __future__ import annotations

import re

from uavai.learning.model_io import load_model


def test_the_summary_counts_the_letters_of_the_dictionary(tmp_path, capsys) -> None:
    from uavai.cli import main

    model = tmp_path / "m.npz"
    # 2 examples of 5 hotspots: at most 10 of the 50 training hotspots are letters of the dictionary
    assert main(["train", "--examples", "2", "--workers", "1", "--no-progress", "--no-ql",
                 "--out", str(model)]) == 0
    out = capsys.readouterr().out
    world = load_model(model).world
    letters = int((world.letter_n[1:] > 0).sum())
    assert letters <= 10
    assert re.search(rf"world model: {letters} letters, {len(world.words)} distinct words, "
                     rf"{len(world.generalized_letters)} generalized letters from 2 demonstrations", out)


def test_demonstrator_and_quantile_are_recorded(tmp_path, capsys) -> None:
    from uavai.cli import main

    model = tmp_path / "m.npz"
    assert main(["train", "--examples", "30", "--workers", "1", "--no-progress", "--no-ql",
                 "--demonstrator", "two-opt", "--abnormality-quantile", "0.9", "--out", str(model)]) == 0
    assert "(two-opt, seed 0)" in capsys.readouterr().out
    bundle = load_model(model)
    assert bundle.meta["demonstrator"] == "two-opt"
    assert bundle.world.meta["demonstrations"]["solver"] == "two-opt"
    assert float(bundle.extra["filter"]["quantile"]) == 0.9
    assert main(["train", "--examples", "3", "--demonstrator", "lkh", "--out", str(model)]) == 2
