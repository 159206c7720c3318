"""Fuzz suite (hypothesis, derandomized so CI is deterministic; about a minute in all): hostile
scenario documents, damaged model files and hostile command lines. Every case ends in exit 0 with a
valid route or exit 2 with exactly one ``error:`` line; never a traceback, a stray warning, a hang or
a non-finite number (``fuzz_harness.problems``). Cases found are kept in ``corpus/`` (test_corpus.py).
"""

from __future__ import annotations

import os

import pytest
from fuzz_harness import apply, base_document, dumps, plain, problems, run_case
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from strategies import (
    CLI_COMMANDS,
    MODEL_COMMANDS,
    MODEL_DAMAGE,
    MUTATIONS,
    SCENARIO_COMMAND,
    cli_argv,
    damage_model,
)

#: Examples per fuzz test in CI (``UAVAI_FUZZ_EXAMPLES`` raises it for a longer local run).
EXAMPLES = int(os.environ.get("UAVAI_FUZZ_EXAMPLES", "60"))


def fuzz(examples: int) -> settings:
    return settings(derandomize=True, database=None, deadline=None, print_blob=True, max_examples=examples,
                    phases=[Phase.explicit, Phase.generate, Phase.shrink],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.data_too_large])
BASE = base_document()


def _fill(argv, s, m):
    return [a.replace("{s}", str(s)).replace("{m}", str(m)) for a in argv]


@fuzz(2 * EXAMPLES)
@given(mutations=MUTATIONS, command=SCENARIO_COMMAND)
def test_hostile_scenario_documents(fuzz_dir, fuzz_model, mutations, command):
    doc = plain(BASE)
    for m in mutations:
        apply(doc, m)
    path = fuzz_dir / "case.json"
    path.write_text(dumps(doc), encoding="utf-8", errors="surrogatepass")
    outcome = run_case(_fill(command, path, fuzz_model))
    found = problems(outcome, plain(doc), as_json="--json" in command, mission=command[0] == "mission")
    assert not found, (found, mutations, command, outcome)


@fuzz(EXAMPLES)
@given(damage=MODEL_DAMAGE, command=st.sampled_from(MODEL_COMMANDS))
def test_damaged_model_files(fuzz_dir, fuzz_model, damage, command):
    scenario = fuzz_dir / "model-case.json"
    if not scenario.exists():
        scenario.write_text(dumps(BASE), encoding="utf-8")
    bad = fuzz_dir / "bad-model.npz"
    damage_model(str(fuzz_model), str(bad), damage)
    outcome = run_case(_fill(command, scenario, bad))
    found = problems(outcome, BASE, as_json=True, mission=command[0] == "mission")
    assert not found, (found, damage, command, outcome)


@fuzz(EXAMPLES)
@given(case=CLI_COMMANDS)
def test_hostile_command_lines(fuzz_dir, fuzz_model, case):
    scenario = fuzz_dir / "cli-case.json"
    if not scenario.exists():
        scenario.write_text(dumps(BASE), encoding="utf-8")
    (fuzz_dir / "adir").mkdir(exist_ok=True)
    subst = {"{dir}": str(fuzz_dir / "adir"), "{missing}": str(fuzz_dir / "missing.json"),
             "{s}": str(scenario), "{m}": str(fuzz_model)}
    argv = cli_argv(case, subst)
    outcome = run_case(argv)
    found = problems(outcome, BASE if argv[0] == "solve" else None, as_json=False)
    assert not found, (found, argv, outcome)
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")


@pytest.mark.parametrize("damage", [("world", "words", ("pad", 3)), ("qtable", "q", ("scale", 1e308))])
def test_damage_helpers_really_damage(fuzz_dir, fuzz_model, damage):
    bad = fuzz_dir / "helper.npz"
    damage_model(str(fuzz_model), str(bad), damage)
    assert bad.read_bytes() != fuzz_model.read_bytes()


def test_the_checks_can_fail():
    """The harness flags each class (so a passing fuzz run means something)."""
    from fuzz_harness import Outcome

    doc = {"depot": {"x": 0.0, "y": 0.0}, "hotspots": [{"id": "a", "x": 3.0, "y": 4.0}]}
    ok = '{"route": ["a"], "skipped": [], "distance_m": 10.0, "n_hotspots": 1}'
    assert problems(Outcome(0, ok, ""), doc, as_json=True) == []
    assert problems(Outcome(0, ok.replace("10.0", "11.0"), ""), doc, as_json=True) == ["silent-wrong"]
    assert problems(Outcome(0, ok.replace('["a"], "skipped": []', '["a", "a"], "skipped": []'), ""), doc,
                    as_json=True) == ["silent-wrong"]
    assert problems(Outcome(0, ok.replace("10.0", "NaN"), ""), doc, as_json=True) == ["non-finite"]
    assert problems(Outcome(None, "", "", crashed="ValueError: x"), doc) == ["traceback"]
    assert problems(Outcome(None, "", "", hung=True), doc) == ["hang"]
    assert problems(Outcome(2, "", "error: a\nerror: b\n"), doc) == ["exit"]
    assert problems(Outcome(2, "", "Usage: uavai\nerror: a\n"), doc) == ["warning"]
    assert problems(Outcome(0, "x", "", warned=["RuntimeWarning: overflow"]), doc) == ["warning"]
    assert problems(Outcome(0, "total inf Mbit/s", ""), doc) == ["non-finite"]
