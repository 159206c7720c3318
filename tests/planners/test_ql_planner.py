"""Planner ``ql`` (docs/model.md §5): the ain-paper reference word, novel letters inserted by Q-probabilities
(checked against a brute force over positions), edge cases, replanning, the model file section."""

from __future__ import annotations

import itertools
import json
from types import SimpleNamespace

import numpy as np
import pytest

from uavai.errors import ModelFileError, UavaiError
from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.model_io import load_model, save_model
from uavai.learning.qlearning import QTable, train_qtable
from uavai.learning.world_model import WorldModel, learn_world_model
from uavai.network.scenario import Scenario, Users, draw_users, random_scenario
from uavai.planners import PLANNERS, PlannerError, make_planner
from uavai.planners.ain_paper import AInPaperPlanner
from uavai.planners.ql import QLPlanner, factory, insert_letters, mission_log_policy, nearest_letters
from uavai.routing import validate_route


@pytest.fixture(scope="module")
def world() -> WorldModel:
    demos = make_demonstrations(300, 0, workers=1, progress=False)
    return learn_world_model(demos, prior_samples=200)


@pytest.fixture(scope="module")
def qtable(world: WorldModel) -> QTable:
    demos = make_demonstrations(300, 0, workers=1, progress=False)
    return train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)


@pytest.fixture(scope="module")
def planner(world: WorldModel, qtable: QTable) -> QLPlanner:
    return QLPlanner(world, qtable, seed=3, n_words=20)


def custom_scenario(ids: list[str], centres: np.ndarray, seed: int = 0) -> Scenario:
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    return Scenario(np.array([1000.0, 1000.0]), tuple(ids), centres,
                    draw_users(centres, np.random.default_rng(seed)))


def assert_complete(route: np.ndarray, n: int) -> None:
    """A valid route that serves every hotspot once (ql never drops a hotspot)."""
    validate_route(route, n)
    assert sorted(route.tolist()) == list(range(n))


def test_registered_and_made_by_name(world: WorldModel, qtable: QTable) -> None:
    assert PLANNERS["ql"] == "uavai.planners.ql:factory"
    bundle = SimpleNamespace(world=world, extra={"qtable": qtable.to_arrays()}, path="m.npz")
    p = make_planner("ql", bundle, seed=1)
    assert p.name == "ql" and p.seed == 1


@pytest.mark.parametrize("n", [10, 20, 50, 100])
def test_plan_is_complete_and_keeps_the_ain_paper_reference(planner: QLPlanner, world: WorldModel,
                                                            n: int) -> None:
    scenario = random_scenario(n, seed=100 + n)
    route = planner.plan(scenario)
    assert_complete(route, n)
    ref = AInPaperPlanner(world, n_words=20).reference(scenario, np.random.default_rng(3))
    normal = [scenario.ids[i] for i in route if scenario.ids[i] in world.letter_index]
    assert tuple(normal) == ref  # inserting novel letters never reorders the reference word


def test_same_seed_same_route_and_sampling_is_seeded(world: WorldModel, qtable: QTable) -> None:
    scenario = random_scenario(40, seed=5)
    a = QLPlanner(world, qtable, seed=8).plan(scenario)
    b = QLPlanner(world, qtable, seed=8).plan(scenario)
    np.testing.assert_array_equal(a, b)
    s1 = QLPlanner(world, qtable, seed=8, insertion="sample").plan(scenario)
    s2 = QLPlanner(world, qtable, seed=8, insertion="sample").plan(scenario)
    np.testing.assert_array_equal(s1, s2)
    assert_complete(s1, 40)
    others = {tuple(QLPlanner(world, qtable, seed=s, insertion="sample").plan(scenario)) for s in range(6)}
    assert len(others) > 1


def test_one_novel_letter_goes_where_brute_force_puts_it(world: WorldModel, qtable: QTable) -> None:
    # normal letters h000..h004 plus one novel letter placed on top of h010 (not in the mission), so all
    # proxies differ and P(j | i) is exactly the Q-table's softmax over the other mission letters
    known = ["h000", "h001", "h002", "h003", "h004"]
    centres = np.vstack([world.letter_centres[[world.letter_index[h] for h in known]],
                         world.letter_centres[world.letter_index["h010"]] + 1.0])
    scenario = custom_scenario([*known, "new"], centres)
    p = QLPlanner(world, qtable, seed=0, n_words=10, temperature=0.7)
    route = p.plan(scenario)
    ref = [scenario.ids.index(h) for h in p_reference(world, scenario, 10, 0)]
    letters = [qtable.depot, *(qtable.index(known)), int(qtable.index(["h010"])[0])]  # node -> letter

    def prob(i: int, j: int) -> float:
        allowed = [letters[k] for k in range(len(letters)) if k != i]
        probs = qtable.probabilities(letters[i], allowed, 0.7)
        return float(probs[allowed.index(letters[j])])

    nodes = [0, *(np.array(ref) + 1), 0]
    scores = [prob(u, 6) * prob(6, v) for u, v in itertools.pairwise(nodes)]
    best = int(np.argmax(scores))
    expected = [*ref[:best], 5, *ref[best:]]
    assert route.tolist() == expected


def p_reference(world: WorldModel, scenario: Scenario, n_words: int, seed: int) -> tuple[str, ...]:
    return AInPaperPlanner(world, n_words=n_words).reference(scenario, np.random.default_rng(seed))


def test_only_novel_hotspots(planner: QLPlanner) -> None:
    rng = np.random.default_rng(1)
    centres = rng.uniform(0, 2000, (7, 2))
    scenario = custom_scenario([f"mine-{i}" for i in range(7)], centres)
    assert_complete(planner.plan(scenario), 7)


def test_single_hotspot_known_and_novel(planner: QLPlanner) -> None:
    known = random_scenario(1, seed=2, which="train")
    assert planner.plan(known).tolist() == [0]
    novel = custom_scenario(["far"], [[5.0, 1995.0]])
    assert planner.plan(novel).tolist() == [0]


def test_no_novel_hotspot_is_the_reference_word(planner: QLPlanner, world: WorldModel) -> None:
    scenario = random_scenario(12, seed=4, which="train")
    route = planner.plan(scenario)
    ref = p_reference(world, scenario, 20, 3)
    assert [scenario.ids[i] for i in route] == list(ref)


def test_empty_scenario(planner: QLPlanner) -> None:
    empty = Scenario(np.array([1000.0, 1000.0]), (), np.zeros((0, 2)), Users.empty())
    assert planner.plan(empty).size == 0


def test_nearest_letters_and_proxies(planner: QLPlanner, world: WorldModel, qtable: QTable) -> None:
    target = world.letter_centres[world.letter_index["h007"]]
    centres = np.vstack([world.letter_centres[world.letter_index["h001"]], target + np.array([3.0, -2.0]),
                         target + np.array([-1.0, 1.0])])
    scenario = custom_scenario(["h001", "x", "y"], centres)
    prox = planner._proxies(scenario, np.array([[1000.0, 1000.0]]))
    # depot, h001 itself, x and y borrow h007, the start (at the depot) is the depot letter
    expected = [qtable.depot, *qtable.index(["h001", "h007", "h007"]), qtable.depot]
    assert prox.tolist() == expected
    # the depot is never the proxy of a hotspot, even right on top of it
    on_depot = custom_scenario(["z"], [[1000.0, 1000.0]])
    assert planner._proxies(on_depot)[1] != qtable.depot
    with pytest.raises(PlannerError, match="no known letter"):
        nearest_letters(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(0, dtype=np.int64))


def test_a_known_id_elsewhere_is_novel_and_borrows_its_nearest_letter(planner: QLPlanner,
                                                                     world: WorldModel,
                                                                     qtable: QTable) -> None:
    # h001 placed on h007 (beyond KNOWN_TOLERANCE_M of its training place): a novel letter for the
    # world model (split_letters), so it borrows h007's Q-values, not those of h001's old place
    target = world.letter_centres[world.letter_index["h007"]] + np.array([3.0, -2.0])
    scenario = custom_scenario(["h001"], target[None, :])
    assert not world.known(scenario.ids, scenario.centres)[0]
    assert planner._proxies(scenario).tolist() == [qtable.depot, *qtable.index(["h007"])]


def test_a_letter_in_no_word_is_never_a_proxy() -> None:
    # 3 demonstrations cover at most 15 of the 50 training letters: the others are in the table
    # (the world model's letters) with untrained Q-values and must be neither known nor borrowed
    demos = make_demonstrations(3, 0, workers=1, progress=False)
    small = learn_world_model(demos, prior_samples=50)
    table = train_qtable(demos.words, np.random.default_rng(0), letters=small.letters)
    p = QLPlanner(small, table, seed=0, n_words=4)
    unseen = [h for h, n in zip(small.letters, small.letter_n, strict=True) if n == 0 and h != "depot"]
    assert unseen
    h = unseen[0]
    scenario = custom_scenario([h], small.letter_centres[small.letter_index[h]][None, :])
    prox = p._proxies(scenario)[1]
    assert small.letter_n[small.letter_index[table.letters[prox]]] > 0


def test_mission_log_policy_rows_and_shared_proxies() -> None:
    q = np.array([[0.0, 1.0, 2.0], [0.5, 0.0, -1.0], [3.0, 0.2, 0.0]])
    proxies = np.array([0, 1, 2, 2])  # nodes 2 and 3 share letter 2
    logp = mission_log_policy(q, proxies, 0.5)
    p = np.exp(logp)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    np.testing.assert_array_equal(np.diag(p), 0.0)
    # row 0 by hand: Q_m = [-, 1, 2, 2] / 0.5
    w = np.exp(np.array([1.0, 2.0, 2.0]) / 0.5)
    np.testing.assert_allclose(p[0, 1:], w / w.sum())
    # nodes 2 -> 3 share letter 2: scored by letter 2's best transition, max(3.0, 0.2) = 3.0
    w = np.exp(np.array([3.0, 0.2, 3.0]) / 0.5)
    np.testing.assert_allclose(p[2, [0, 1, 3]], w / w.sum())


def test_insert_letters_by_hand() -> None:
    p = np.array([
        [0.0, 0.2, 0.5, 0.3],
        [0.6, 0.0, 0.1, 0.3],
        [0.1, 0.8, 0.0, 0.1],
        [0.7, 0.1, 0.2, 0.0],
    ])
    logp = np.log(p, out=np.full_like(p, -np.inf), where=p > 0)
    # path 0 -> 1 -> 0, insert 3: edge (0,1) scores 0.3 * 0.1, edge (1,0) scores 0.3 * 0.7 -> after 1
    assert insert_letters(logp, [0, 1, 0], [3]) == [0, 1, 3, 0]
    # then 2: (0,1) .5*.8=.4, (1,3) .1*.1, (3,0) .2*.1 -> first edge
    assert insert_letters(logp, [0, 1, 0], [3, 2]) == [0, 2, 1, 3, 0]
    with pytest.raises(PlannerError, match="insertion"):
        insert_letters(logp, [0, 1, 0], [3], insertion="best")
    with pytest.raises(PlannerError, match="needs a generator"):
        insert_letters(logp, [0, 1, 0], [3], insertion="sample")
    # sampling with one edge of overwhelming score always takes it
    sharp = np.log(np.array([[1e-300, 1.0, 1e-300], [1e-300, 1e-300, 1.0], [1.0, 1e-300, 1e-300]]))
    rng = np.random.default_rng(0)
    assert all(insert_letters(sharp, [0, 0], [1, 2], insertion="sample", rng=rng) == [0, 1, 2, 0]
               for _ in range(20))


def test_replan_inserts_added_into_the_remaining_route(planner: QLPlanner) -> None:
    scenario = random_scenario(30, seed=9)
    remaining = np.array([4, 7, 1, 20, 11])
    added = np.array([25, 3, 7])  # 7 is already planned: ignored
    out = planner.replan(scenario, scenario.centres[2], remaining, added)
    validate_route(out, scenario.n)
    assert sorted(out.tolist()) == sorted([4, 7, 1, 20, 11, 25, 3])
    assert [x for x in out.tolist() if x in remaining] == remaining.tolist()
    again = planner.replan(scenario, scenario.centres[2], remaining, added)
    np.testing.assert_array_equal(out, again)
    assert planner.replan(scenario, scenario.centres[2], remaining, np.array([], dtype=int)).tolist() \
        == remaining.tolist()
    # an empty remaining route: the added letters go between the UAV and the depot
    alone = planner.replan(scenario, scenario.centres[0], np.array([], dtype=int), np.array([5, 6]))
    assert sorted(alone.tolist()) == [5, 6]


@pytest.mark.parametrize(("route", "added", "message"), [
    (np.array([1, 99]), np.array([2]), "route: hotspot indices must be in 0..29"),
    (np.array([1, 2]), np.array([-1]), "added: hotspot indices must be in"),
    (np.array([1.5]), np.array([2]), "integer hotspot indices"),
    (np.array([1, 1]), np.array([2]), "twice"),
])
def test_replan_rejects_bad_indices(planner: QLPlanner, route, added, message) -> None:
    scenario = random_scenario(30, seed=9)
    with pytest.raises(PlannerError, match=message):
        planner.replan(scenario, scenario.depot, route, added)


def test_replan_rejects_a_bad_start(planner: QLPlanner) -> None:
    scenario = random_scenario(30, seed=9)
    with pytest.raises(PlannerError, match="start_xy"):
        planner.replan(scenario, np.array([1.0, np.nan]), np.array([1]), np.array([2]))
    with pytest.raises(PlannerError, match="start_xy"):
        planner.replan(scenario, np.zeros(3), np.array([1]), np.array([2]))


def test_model_file_round_trip_and_missing_section(tmp_path, world: WorldModel, qtable: QTable) -> None:
    path = tmp_path / "model.npz"
    save_model(path, world, extra={"qtable": qtable.to_arrays()})
    bundle = load_model(path)
    scenario = random_scenario(25, seed=11)
    direct = QLPlanner(world, qtable, seed=2).plan(scenario)
    np.testing.assert_array_equal(factory(bundle, seed=2).plan(scenario), direct)
    bare = tmp_path / "bare.npz"
    save_model(bare, world)
    with pytest.raises(PlannerError, match=r"bare.npz has no Q-table \(qtable section\)"):
        make_planner("ql", load_model(bare))
    with pytest.raises(PlannerError, match="needs a model file"):
        make_planner("ql", None)


def test_broken_section_and_foreign_letters(tmp_path, world: WorldModel, qtable: QTable) -> None:
    arrays = qtable.to_arrays()
    arrays["version"] = np.array(7)
    path = tmp_path / "old.npz"
    save_model(path, world, extra={"qtable": arrays})
    with pytest.raises(ModelFileError, match=r"old.npz: qtable section: version 7") as info:
        make_planner("ql", load_model(path))
    assert "\n" not in str(info.value)
    foreign = train_qtable([("zz1", "zz2")], np.random.default_rng(0))
    with pytest.raises(PlannerError, match="disagree"):
        QLPlanner(world, foreign)


@pytest.mark.parametrize(("options", "message"), [
    ({"insertion": "best"}, "insertion"),
    ({"temperature": -1.0}, "temperature"),
    ({"colour": 1}, "colour"),
])
def test_bad_options(world: WorldModel, qtable: QTable, options: dict, message: str) -> None:
    bundle = SimpleNamespace(world=world, extra={"qtable": qtable.to_arrays()}, path=None)
    with pytest.raises((UavaiError, TypeError), match=message):
        factory(bundle, **options)


def test_cli_train_stores_the_qtable_and_plan_ql(tmp_path, capsys) -> None:
    from uavai.cli import main

    model, bare, scen = tmp_path / "m.npz", tmp_path / "bare.npz", tmp_path / "s.json"
    assert main(["train", "--examples", "60", "--workers", "1", "--no-progress", "--out", str(model)]) == 0
    assert "Q-table (modified QL): 60 episodes" in capsys.readouterr().out
    bundle = load_model(model)
    table = QTable.from_arrays(bundle.extra["qtable"])
    assert table.letters == bundle.world.letters and len(table.curve) == 60
    assert main(["train", "--examples", "60", "--workers", "1", "--no-progress", "--no-ql",
                 "--out", str(bare)]) == 0
    assert "qtable" not in load_model(bare).extra
    assert main(["scenario", "--hotspots", "15", "--seed", "2", "--out", str(scen)]) == 0
    capsys.readouterr()
    assert main(["plan", str(scen), "--model", str(model), "--method", "ql", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["route"]) == 15 and out["skipped"] == []
    assert main(["plan", str(scen), "--model", str(bare), "--method", "ql"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ql: ") and "no Q-table" in err and err.count("\n") == 1
