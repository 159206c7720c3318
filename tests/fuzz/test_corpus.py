"""Regression cases kept from the adversarial runs and the fuzz suite (``corpus/*.json``): each is a
scenario mutation, a model-file damage or a command line, with the outcome it must have."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from fuzz_harness import apply, base_document, dumps, plain, problems, run_case
from strategies import damage_model

CORPUS = sorted((Path(__file__).parent / "corpus").glob("*.json"))


@pytest.mark.parametrize("path", CORPUS, ids=[p.stem for p in CORPUS])
def test_corpus_case(path, tmp_path, fuzz_model):
    case = json.loads(path.read_text(encoding="utf-8"))
    doc = plain(base_document())
    for mutation in case.get("scenario") or []:
        apply(doc, tuple(mutation))
    scenario = tmp_path / "s.json"
    scenario.write_text(dumps(doc), encoding="utf-8", errors="surrogatepass")
    bad = tmp_path / "bad.npz"
    if case.get("model_damage"):
        damage_model(str(fuzz_model), str(bad), tuple(case["model_damage"]))
    (tmp_path / "d").mkdir()
    subst = {"{s}": str(scenario), "{m}": str(fuzz_model), "{bad}": str(bad), "{dir}": str(tmp_path / "d")}
    argv = [a for a in case["argv"]]
    for k, v in subst.items():
        argv = [a.replace(k, v) for a in argv]
    outcome = run_case(argv)
    assert not problems(outcome, plain(doc), as_json="--json" in argv, mission=argv[0] == "mission"), outcome
    if case["expect"] == "ok":
        assert outcome.code == 0, outcome
    else:
        assert outcome.code == 2, outcome
        if case.get("match"):
            assert re.search(case["match"], outcome.err), outcome.err
