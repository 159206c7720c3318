"""ain-paper: the literal steps (split, probable words, Levenshtein reference, surprise insertion)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavai.learning.demonstrations import Demonstrations, make_demonstrations
from uavai.learning.surprise import bhattacharyya
from uavai.learning.world_model import learn_world_model
from uavai.network.scenario import Scenario, draw_users, random_scenario
from uavai.planners import make_planner
from uavai.planners.active_inference import (
    insert_by_surprise,
    insertion_surprise,
    levenshtein_to_dictionary,
    probable_words,
    reference_word,
    split_letters,
)
from uavai.routing import validate_route


def tiny_world(words: list[tuple[str, ...]], ids=("a", "b", "c", "d", "e")):
    """A world model learned from hand-written words over five letters on a circle."""
    k = max(len(w) for w in words)
    index = {h: i for i, h in enumerate(ids)}
    routes = np.full((len(words), k), -1, dtype=np.int64)
    for m, w in enumerate(words):
        routes[m, :len(w)] = [index[h] for h in w]
    angle = np.linspace(0, 2 * np.pi, len(ids), endpoint=False)
    centres = 1000 + 600 * np.column_stack([np.cos(angle), np.sin(angle)])
    rate = np.where(routes >= 0, 50.0, 0.0)
    service = np.where(routes >= 0, 200.0, 0.0)
    demos = Demonstrations(list(words), routes, rate, service, np.maximum(routes, 0), tuple(ids), centres,
                           seed=0, hotspots=k)
    return learn_world_model(demos, prior_samples=200)


def levenshtein(a, b) -> int:
    """Textbook dynamic programme, independent of rapidfuzz."""
    d = np.arange(len(b) + 1)
    for i, x in enumerate(a, 1):
        prev, d[0] = d[0], i
        for j, y in enumerate(b, 1):
            prev, d[j] = d[j], min(d[j] + 1, d[j - 1] + 1, prev + (x != y))
    return int(d[-1])


@pytest.fixture(scope="module")
def world():
    return learn_world_model(make_demonstrations(200, 1, workers=1, progress=False))


def test_levenshtein_selection_on_tiny_dictionary():
    world = tiny_world([("a", "b", "c"), ("d", "e"), ("a", "b", "c")])
    cands = [("b", "a", "d", "c"), ("a", "b", "c", "d"), ("d", "c", "b", "a"), ("e", "d", "c")]
    got = levenshtein_to_dictionary(world, cands)
    expect = [min(levenshtein(o, w) for w in world.dictionary for o in (c, c[::-1])) for c in cands]
    assert got.tolist() == expect == [2, 1, 1, 1]
    assert reference_word(world, cands) == ("a", "b", "c", "d")   # least distance, first on ties
    # ids the model never saw are letters like any other for the distance
    assert levenshtein_to_dictionary(world, [("x", "y")]).tolist() == [2]


def test_levenshtein_memory_gives_the_same_distances(world, monkeypatch):
    """Remembered distances (repeated words, repeated calls, a full memory) equal fresh ones."""
    import uavai.learning.word_distance as wd
    rng = np.random.default_rng(3)
    known = list(world.letters[1:])
    words = world.dictionary

    def fresh(c):
        return min(levenshtein(o, w) for w in words for o in (c, c[::-1]))

    calls = []
    for _ in range(6):
        k = int(rng.integers(1, 12))
        batch = probable_words(world, list(rng.choice(known, size=k, replace=False)), 8, rng)
        batch += [*batch[:3], ("never-seen", *batch[0][1:]), ("x", "y")]
        calls.append(batch)
    expect = [[fresh(c) for c in batch] for batch in calls]
    wd._levenshtein_cache.pop(world, None)
    with monkeypatch.context() as m:
        m.setattr(wd, "LEVENSHTEIN_CACHE_SIZE", 10)                 # the memory overflows at every call
        assert [levenshtein_to_dictionary(world, b).tolist() for b in calls] == expect
        assert len(wd._levenshtein_cache[world]) <= 2 * max(len(b) for b in calls)
    wd._levenshtein_cache.pop(world, None)
    assert [levenshtein_to_dictionary(world, b).tolist() for b in calls] == expect
    assert [levenshtein_to_dictionary(world, b).tolist() for b in calls] == expect   # all remembered


def test_compiled_words_and_reference_equal_the_vectorised_ones(world, monkeypatch):
    """The compiled word drawing gives the vectorised version's words from the same generator (and
    leaves it in the same state); known_reference is reference_word of probable_words."""
    import uavai.planners.active_inference as ai
    rng = np.random.default_rng(8)
    letters = list(world.letters[1:])
    for k in [1, 2, 3, 7, 20, len(letters)]:
        known = list(rng.choice(letters, size=k, replace=False))
        for n in (1, 5, 50):
            a, b = np.random.default_rng(k * 100 + n), np.random.default_rng(k * 100 + n)
            compiled = ai.probable_rows(world, known, n, a)
            with monkeypatch.context() as m:
                m.setattr(ai, "COMPILED", False)
                vectorised = ai.probable_rows(world, known, n, b)
            assert compiled.dtype == vectorised.dtype and np.array_equal(compiled, vectorised)
            assert a.random() == b.random()
    # a row of Pi without mass left falls back to the free letters uniformly: same draws too
    tiny = tiny_world([("a", "b", "c", "d")] * 3)
    a, b = np.random.default_rng(1), np.random.default_rng(1)
    compiled = ai.probable_rows(tiny, ["a", "b", "c", "e"], 20, a)
    with monkeypatch.context() as m:
        m.setattr(ai, "COMPILED", False)
        assert np.array_equal(compiled, ai.probable_rows(tiny, ["a", "b", "c", "e"], 20, b))
    scen = random_scenario(30, 5, which="test")
    ref = ai.known_reference(world, scen, 50, np.random.default_rng(2))
    known_ids = [h for h, k in zip(scen.ids, split_letters(world, scen.ids, scen.centres), strict=True) if k]
    assert ref == reference_word(world, probable_words(world, known_ids, 50, np.random.default_rng(2)))


def test_pruned_dictionary_distances_equal_rapidfuzzs(world):
    """The compiled least distance (bit-parallel, pruned by letters in common) equals the minimum of
    rapidfuzz's distances to every dictionary word, for words of 0 to 64 letters, repeated letters
    and letters the model never saw; longer words take rapidfuzz's way."""
    from rapidfuzz import process
    from rapidfuzz.distance import Levenshtein

    import uavai.learning.word_distance as wd
    from uavai.learning.dictionary import letters_to_string

    rng = np.random.default_rng(21)
    n = world.n_letters
    for trial in range(60):
        k = [0, 1, 5, 20, 64][trial % 5] if trial < 10 else int(rng.integers(0, 65))
        draw = rng.integers(0, n + 1, k) if trial % 3 == 0 else rng.permutation(n + 1)[:k]
        words = [letters_to_string(np.resize(draw, k)) for _ in range(3)] + [
            letters_to_string(rng.permutation(n)[: min(k, n)])]
        expect = process.cdist(words, world.dictionary_strings, scorer=Levenshtein.distance).min(axis=1)
        got = wd._least_distances_pruned(wd._dictionary_codes(world), wd._codes(words), n + 1)
        assert got.tolist() == expect.tolist(), (trial, k)
    long = [tuple(rng.permutation(world.letters[1:]).tolist()) * 2]        # 2 x the letters > 64
    assert len(long[0]) > 64
    wd._levenshtein_cache.pop(world, None)
    expect = min(levenshtein(o, w) for w in world.dictionary for o in (long[0], long[0][::-1]))
    assert levenshtein_to_dictionary(world, long).tolist() == [expect]


def test_probable_words_follow_pi():
    world = tiny_world([("a", "b", "c", "d")] * 3)
    # Pi is a deterministic chain depot -> a -> b -> c -> d -> depot
    words = probable_words(world, ["d", "c", "b", "a"], 5, np.random.default_rng(0))
    assert words == [("a", "b", "c", "d")] * 5
    # without d the chain breaks at c (its row has mass only on d): the rest is drawn uniformly
    words = probable_words(world, ["a", "b", "c", "e"], 20, np.random.default_rng(1))
    assert all(w[:3] == ("a", "b", "c") and w[3] == "e" for w in words)
    assert probable_words(world, [], 3, np.random.default_rng(0)) == [(), (), ()]


def test_probable_words_are_permutations_and_seeded(world):
    known = list(world.letters[1:21])
    a = probable_words(world, known, 30, np.random.default_rng(4))
    b = probable_words(world, known, 30, np.random.default_rng(4))
    assert a == b
    assert all(sorted(w) == sorted(known) for w in a)
    assert len(set(a)) > 1
    # transitions never seen in training are only taken when no seen one is left
    for w in a:
        seq = [0, *(world.letter_index[h] for h in w)]
        for t in range(len(seq) - 1):
            if world.pi[seq[t], seq[t + 1]] == 0:
                rest = [world.letter_index[h] for h in w[t:]]
                assert world.pi[seq[t], rest].sum() == 0


def test_split_letters(world):
    mask = split_letters(world, [world.letters[1], "nope", world.letters[5], "depot-like"])
    assert mask.tolist() == [True, False, True, False]
    # a hotspot of the training map that no demonstration visited is not in the dictionary: novel
    tiny = tiny_world([("a", "b", "c"), ("b", "d")])
    assert split_letters(tiny, ["a", "b", "c", "d", "e"]).tolist() == [True, True, True, True, False]


def test_insertion_is_the_argmin_of_eq7(world):
    sc = random_scenario(12, 3)
    mean, cov = world.node_tables(sc.ids, sc.centres, sc.depot)
    seq = np.array([0, 3, 1, 7, 5, 0])
    ups = insertion_surprise(mean, cov, seq, 9, world.obs_var)
    # independent: predict each candidate word by summing its generalized letters, general eq. 7
    r = world.obs_var * np.eye(2)
    ref_mu = sum(mean[a, b] for a, b in itertools.pairwise(seq))
    ref_p = sum(cov[a, b] for a, b in itertools.pairwise(seq))
    for t in range(len(seq) - 1):
        cand = np.insert(seq, t + 1, 9)
        mu = sum(mean[a, b] for a, b in itertools.pairwise(cand))
        p = sum(cov[a, b] for a, b in itertools.pairwise(cand))
        assert ups[t] == pytest.approx(float(bhattacharyya(ref_mu, ref_p + r, mu, p + r)), rel=1e-9)
    out = insert_by_surprise(mean, cov, seq, [9], world.obs_var)
    assert out.tolist() == np.insert(seq, int(np.argmin(ups)) + 1, 9).tolist()


def test_pooled_insertion_is_cheapest_detour(world):
    sc = random_scenario(15, 8)
    mean, cov = world.node_tables(sc.ids, sc.centres, sc.depot, mode="pooled")
    seq = np.array([0, 2, 4, 6, 8, 10, 0])
    pts = np.vstack([sc.depot, sc.centres])
    for new in (1, 3, 12):
        ups = insertion_surprise(mean, cov, seq, new, world.obs_var)
        d = np.linalg.norm
        detour = [d(pts[a] - pts[new]) + d(pts[new] - pts[b]) - d(pts[a] - pts[b])
                  for a, b in itertools.pairwise(seq)]
        assert int(np.argmin(ups)) == int(np.argmin(detour))


def _custom_scenario(xy, ids, seed=0) -> Scenario:
    xy = np.asarray(xy, dtype=float)
    return Scenario(np.array([1000.0, 1000.0]), ids, xy, draw_users(xy, np.random.default_rng(seed)))


@pytest.mark.parametrize("method", ["ain-paper", "ain"])
def test_edge_cases(world, method):
    planner = make_planner(method, world, seed=3)
    cases = {
        "only novel": _custom_scenario([[200, 300], [1800, 1700], [400, 1500], [1500, 250]],
                                       ("my-a", "my-b", "my-c", "my-d")),
        "no novel": random_scenario(15, 4, which="train"),
        "single": _custom_scenario([[300, 300]], ("solo",)),
        "single known": random_scenario(1, 2, which="train"),
        "far": _custom_scenario([[1000, 1100], [1100, 1000], [1950, 1950]], ("n1", "n2", "corner")),
        "mixed": random_scenario(30, 5),
        "empty": _custom_scenario(np.zeros((0, 2)), ()),
    }
    for name, sc in cases.items():
        route = validate_route(planner.plan(sc), sc.n)
        assert sorted(route.tolist()) == list(range(sc.n)), name
    sc = cases["mixed"]
    route = planner.plan(sc)
    remaining, added = route[10:], route[3:6]
    rest = np.setdiff1d(remaining, added)
    new = validate_route(planner.replan(sc, sc.centres[route[9]], rest, added), sc.n)
    assert sorted(new.tolist()) == sorted(np.union1d(rest, added).tolist())
    assert planner.replan(sc, sc.centres[0], np.array([], dtype=np.int64), np.array([4])).tolist() == [4]
    assert planner.replan(sc, sc.centres[0], rest, np.array([], dtype=np.int64)).tolist() == rest.tolist()


def test_same_seed_same_plan(world):
    sc = random_scenario(40, 9)
    a = make_planner("ain-paper", world, seed=5).plan(sc)
    assert np.array_equal(a, make_planner("ain-paper", world, seed=5).plan(sc))
    assert np.array_equal(a, make_planner("ain-paper", world, seed=5).plan(sc))


def test_compiled_insertion_surprise_is_the_numpy_formula_bit_for_bit() -> None:
    """The compiled terms (and their interpreted form) give eq. 7's values of the NumPy form exactly,
    so the insertion chooses the same edges with or without compiled kernels."""
    from uavai.learning.surprise import bhattacharyya_2d
    from uavai.planners import active_inference as ai

    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(3, 40))
        mean = rng.uniform(0, 3, (n, n, 2))
        a = rng.normal(0, 0.05, (n, n, 2, 2))
        cov = a @ np.swapaxes(a, -1, -2) + 1e-4 * np.eye(2)
        k = int(rng.integers(2, n))
        seq = np.r_[0, rng.permutation(np.arange(1, n))[:k - 1], 0]
        new, obs = int(rng.integers(0, n)), float(rng.choice([1e-4, 1e-2, 0.3]))
        mu0, p0 = ai.word_prediction(mean, cov, seq)
        ea, eb = seq[:-1], seq[1:]
        mu = mu0 - mean[ea, eb] + mean[ea, new] + mean[new, eb]
        p = p0 - cov[ea, eb] + cov[ea, new] + cov[new, eb]
        r = obs * np.eye(2)
        expect = bhattacharyya_2d(mu0, p0 + r, mu, p + r)
        assert np.array_equal(ai.insertion_surprise(mean, cov, seq, new, obs), expect)
        assert np.array_equal(ai.insertion_surprise(mean, cov, seq, new, obs, ref=(mu0, p0)), expect)
        terms_py = getattr(ai._insertion_terms, "py_func", ai._insertion_terms)
        terms = terms_py(mean, cov, seq, new, mu0, p0, obs)
        interp = 0.125 * terms[0] + 0.5 * (np.log(terms[1]) - 0.5 * (np.log(terms[2]) + np.log(terms[3])))
        assert np.array_equal(interp, expect)
        s_mu, s_p = getattr(ai._word_sums, "py_func", ai._word_sums)(mean, cov, seq)
        assert np.array_equal(s_mu, mu0) and np.array_equal(s_p, p0)
