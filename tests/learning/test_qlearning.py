"""Modified Q-learning (docs/model.md §5): hand-worked updates, the kernel against a plain-Python
transcription, determinism, the softmax table and the ``qtable`` section's round trip and broken sections."""

from __future__ import annotations

import io
import itertools

import numpy as np
import pytest

from uavai.errors import ModelFileError, ParameterError
from uavai.learning.qlearning import (
    CURVE_COLUMNS,
    QLearningParams,
    QTable,
    _train_kernel,
    encode_words,
    epsilon_schedule,
    qlearning_generator,
    train_qtable,
)
from uavai.network.scenario import DEPOT_ID

#: Every 2- and 3-letter subset of a..e, visited in alphabetical order: a consistent "optimizer".
ALPHA_WORDS = [w for k in (2, 3) for w in itertools.combinations("abcde", k)]

#: A dictionary a letter-state Q-table can represent: every letter has one successor in every word
#: that holds both, and the depot always starts with the same letter when it is there.
CHAIN_WORDS = [tuple("abcde"[:k]) for k in range(1, 6)] + [("d", "e"), ("f", "e"), ("f", "c", "d")]


def reference_training(q, words, lengths, order, eps, u_explore, u_choice, lr, gamma, depot, both):
    """Plain-Python transcription of the algorithm in the module docstring (no numba, lists)."""
    q = q.copy()
    for e, m in enumerate(order):
        word = [int(x) for x in words[m, : lengths[m]]]
        tour = [depot, *word, depot]
        optimizer_edges = set(itertools.pairwise(tour))
        if both:
            optimizer_edges |= set(itertools.pairwise(tour[::-1]))
        avail = list(word)
        s = depot
        for t in range(len(word) + 1):
            if not avail:
                a, j = depot, None
            elif u_explore[e, t] < eps[e]:
                j = int(u_choice[e, t] * len(avail))
                a = avail[j]
            else:
                best = max(q[s, x] for x in avail)
                ties = [i for i, x in enumerate(avail) if q[s, x] == best]
                j = ties[int(u_choice[e, t] * len(ties))]
                a = avail[j]
            r = 1.0 if (s, a) in optimizer_edges else -1.0
            if j is not None:
                avail[j] = avail[-1]
                avail.pop()
            if a == depot:
                target = r
            elif not avail:
                target = r + gamma * q[a, depot]
            else:
                target = r + gamma * max(q[a, x] for x in avail)
            q[s, a] += lr * (target - q[s, a])
            s = a
    return q


def test_single_letter_word_by_hand() -> None:
    # Letters depot, a; word (a,). Every action is forced, so the numbers are fixed:
    # episode 1: Q(d,a) = 0.1 * (1 + 0.9 * 0) = 0.1; Q(a,d) = 0.1 * 1 = 0.1
    # episode 2: Q(d,a) = 0.1 + 0.1 * (1 + 0.9 * 0.1 - 0.1) = 0.199; Q(a,d) = 0.1 + 0.1 * 0.9 = 0.19
    table = train_qtable([("a",), ("a",)], np.random.default_rng(0))
    assert table.letters == (DEPOT_ID, "a")
    assert table.q[0, 1] == pytest.approx(0.199)
    assert table.q[1, 0] == pytest.approx(0.19)
    assert table.q[0, 0] == 0.0 and table.q[1, 1] == 0.0
    np.testing.assert_allclose(table.curve, [[1.0, 1.0, 1.0], [0.0, 1.0, 1.0]])


def _reversed_episode(both: bool) -> tuple[np.ndarray, np.ndarray]:
    """Word (a, b); epsilon 0 and Q(d, b) primed above Q(d, a): the greedy agent flies d, b, a, d."""
    letters = (DEPOT_ID, "a", "b")
    words, lengths = encode_words([("a", "b")], letters)
    q = np.zeros((3, 3))
    q[0, 2] = 2.0
    curve = np.zeros((1, 3))
    _train_kernel(q, words, lengths, np.array([0]), np.array([0.0]), np.full((1, 3), 0.5),
                  np.full((1, 3), 0.5), 0.1, 0.9, 0, both, curve)
    return q, curve


def test_wrong_action_gets_minus_one_by_hand() -> None:
    # orientation "canonical": the reversed tour d, b, a, d earns -1 on every step
    # step 1: Q(d,b) = 2 + 0.1 * (-1 + 0.9 * Q(b,a) - 2) = 1.7
    # step 2: Q(b,a) = 0.1 * (-1 + 0.9 * Q(a,d)) = -0.1
    # step 3: Q(a,d) = 0.1 * (-1) = -0.1  (terminal, no bootstrap)
    q, curve = _reversed_episode(both=False)
    assert q[0, 2] == pytest.approx(1.7)
    assert q[2, 1] == pytest.approx(-0.1)
    assert q[1, 0] == pytest.approx(-0.1)
    np.testing.assert_allclose(curve, [[0.0, -1.0, 0.0]])


def test_reversed_tour_earns_plus_one_by_default() -> None:
    # orientation "both": d, b, a, d is the optimizer's tour reversed, +1 on every step
    # Q(d,b) = 2 + 0.1 * (1 + 0 - 2) = 1.9; Q(b,a) = 0.1 * 1 = 0.1; Q(a,d) = 0.1
    q, curve = _reversed_episode(both=True)
    assert q[0, 2] == pytest.approx(1.9)
    assert q[2, 1] == pytest.approx(0.1)
    assert q[1, 0] == pytest.approx(0.1)
    np.testing.assert_allclose(curve, [[0.0, 1.0, 1.0]])
    assert QLearningParams().orientation == "both"


@pytest.mark.parametrize("both", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_matches_python_transcription(seed: int, both: bool) -> None:
    rng = np.random.default_rng(seed)
    letters = (DEPOT_ID, *[f"h{i}" for i in range(8)])
    words = [tuple(rng.choice(letters[1:], size=rng.integers(1, 6), replace=False)) for _ in range(60)]
    enc, lengths = encode_words(words, letters)
    order = np.concatenate([rng.permutation(len(words)) for _ in range(3)])
    eps = epsilon_schedule(len(order), 1.0, 0.0)
    u_explore = rng.random((len(order), enc.shape[1] + 1))
    u_choice = rng.random((len(order), enc.shape[1] + 1))
    q0 = rng.normal(0.0, 0.01, (len(letters), len(letters)))
    q = q0.copy()
    curve = np.zeros((len(order), 3))
    _train_kernel(q, enc, lengths, order, eps, u_explore, u_choice, 0.1, 0.9, 0, both, curve)
    expected = reference_training(q0, enc, lengths, order, eps, u_explore, u_choice, 0.1, 0.9, 0, both)
    np.testing.assert_allclose(q, expected, rtol=0, atol=1e-12)
    assert not np.allclose(q, q0)


def test_same_seed_same_table_and_different_seed_differs() -> None:
    a = train_qtable(ALPHA_WORDS * 5, np.random.default_rng(11))
    b = train_qtable(ALPHA_WORDS * 5, np.random.default_rng(11))
    c = train_qtable(ALPHA_WORDS * 5, np.random.default_rng(12))
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.curve, b.curve)
    assert not np.array_equal(a.q, c.q)


def test_q_bounded_by_discounted_reward() -> None:
    table = train_qtable(ALPHA_WORDS * 20, np.random.default_rng(3), QLearningParams(epochs=3))
    assert np.abs(table.q).max() <= 1.0 / (1.0 - 0.9) + 1e-9


@pytest.mark.parametrize("orientation", ["both", "canonical"])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_greedy_policy_reproduces_tiny_dictionary(seed: int, orientation: str) -> None:
    params = QLearningParams(epochs=20, orientation=orientation)
    table = train_qtable(CHAIN_WORDS, np.random.default_rng(seed), params)
    for word in CHAIN_WORDS:
        greedy = table.greedy_word(sorted(word, reverse=True))
        assert greedy == word or (orientation == "both" and greedy == word[::-1])
    assert table.curve[-1, 0] == 0.0 and table.curve[0, 0] == 1.0
    first, last = table.curve[: len(CHAIN_WORDS), 2].mean(), table.curve[-len(CHAIN_WORDS):, 2].mean()
    assert last > first


def test_learning_curve_rises_on_a_consistent_dictionary() -> None:
    params = QLearningParams(epochs=40, orientation="canonical")
    table = train_qtable(ALPHA_WORDS, np.random.default_rng(5), params)
    assert table.curve.shape == (40 * len(ALPHA_WORDS), len(CURVE_COLUMNS))
    blocks = table.curve_blocks(len(ALPHA_WORDS) * 10)
    assert blocks.shape == (4, 1 + len(CURVE_COLUMNS))
    assert blocks[-1, 0] == len(table.curve)
    assert np.all(np.diff(blocks[:, 3]) > 0)  # match share improves as epsilon decays
    # mean reward and match share are the same information: reward = 2 * share - 1
    np.testing.assert_allclose(table.curve[:, 1], 2 * table.curve[:, 2] - 1)


def test_epsilon_schedule_is_linear() -> None:
    np.testing.assert_allclose(epsilon_schedule(5, 1.0, 0.0), [1.0, 0.75, 0.5, 0.25, 0.0])
    np.testing.assert_allclose(epsilon_schedule(1, 0.7, 0.0), [0.7])
    assert epsilon_schedule(0, 1.0, 0.0).size == 0


def test_softmax_rows_sum_to_one_and_match_hand_computation() -> None:
    table = train_qtable(ALPHA_WORDS, np.random.default_rng(0), QLearningParams(epochs=5))
    policy = table.policy()
    np.testing.assert_allclose(policy.sum(axis=1), 1.0)
    np.testing.assert_array_equal(np.diag(policy), 0.0)
    allowed = np.array([1, 3, 4])
    for temperature in (0.25, 1.0, 4.0):
        p = table.probabilities(0, allowed, temperature)
        w = [np.exp(table.q[0, a] / temperature) for a in allowed]
        np.testing.assert_allclose(p, np.array(w) / sum(w))
        assert p.sum() == pytest.approx(1.0)
    # a very hot table is uniform, a very cold one puts everything on the best action
    np.testing.assert_allclose(table.probabilities(0, allowed, 1e6), 1 / 3, atol=1e-5)
    cold = table.probabilities(0, allowed, 1e-6)
    assert cold[np.argmax(table.q[0, allowed])] == pytest.approx(1.0)
    assert table.probabilities(0, [], 1.0).size == 0
    with pytest.raises(ParameterError, match="temperature"):
        table.probabilities(0, allowed, 0.0)


def test_round_trip_of_the_section_through_a_file() -> None:
    table = train_qtable(ALPHA_WORDS, np.random.default_rng(9), QLearningParams(epochs=2, temperature=0.5))
    buf = io.BytesIO()
    np.savez(buf, **table.to_arrays())
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as data:
        back = QTable.from_arrays({k: data[k] for k in data.files})
    assert back.letters == table.letters
    assert back.params == table.params
    np.testing.assert_array_equal(back.q, table.q)
    np.testing.assert_array_equal(back.curve, table.curve)


def _broken(**changes) -> dict:
    arrays = train_qtable(ALPHA_WORDS, np.random.default_rng(0)).to_arrays()
    for key, value in changes.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    return arrays


@pytest.mark.parametrize(("changes", "message"), [
    ({"q": None}, "missing array"),
    ({"kind": np.array("uavai-world")}, "not a Q-table"),
    ({"version": np.array(99)}, "version 99"),
    ({"version": np.array("one")}, "version"),
    ({"letters": np.array([1, 2, 3])}, "letters must be"),
    ({"letters": np.array(["a", "b", "c", "d", "e", "f"])}, "include 'depot'"),
    ({"q": np.zeros((3, 3))}, "q must be"),
    ({"q": np.full((6, 6), np.nan)}, "q must be"),
    ({"curve": np.zeros((4, 2))}, "curve must be"),
    ({"params": np.array("{not json")}, "bad params"),
    ({"params": np.array('{"learning_rate": 7}')}, "bad params"),
    ({"params": np.array('{"colour": 1}')}, "bad params"),
])
def test_broken_sections_give_one_clear_error(changes: dict, message: str) -> None:
    with pytest.raises(ModelFileError, match=message) as info:
        QTable.from_arrays(_broken(**changes))
    assert "\n" not in str(info.value)
    assert str(info.value).startswith("model file: qtable section")


def test_from_arrays_rejects_a_non_mapping() -> None:
    with pytest.raises(ModelFileError, match="expected named arrays"):
        QTable.from_arrays(np.zeros(3))  # type: ignore[arg-type]


@pytest.mark.parametrize(("words", "message"), [
    ([("a", DEPOT_ID)], "contains the depot"),
    ([("a", "b", "a")], "repeated"),
    ([("a", "zz")], "'zz' is not in the letters"),
])
def test_bad_words_are_rejected(words, message) -> None:
    with pytest.raises(ParameterError, match=message):
        train_qtable(words, np.random.default_rng(0), letters=(DEPOT_ID, "a", "b"))


def test_given_letters_fix_the_table_and_empty_words_are_skipped() -> None:
    letters = ("a", "b", "c")
    table = train_qtable([("b", "a"), ()], np.random.default_rng(0), letters=letters)
    assert table.letters == (DEPOT_ID, "a", "b", "c")
    assert len(table.curve) == 1
    assert np.all(table.q[3] == 0.0) and np.all(table.q[:, 3] == 0.0)  # "c" never seen
    empty = train_qtable([], np.random.default_rng(0))
    assert empty.letters == (DEPOT_ID,) and empty.curve.shape == (0, 3)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"learning_rate": 0.0}, r"QLearningParams.learning_rate: expected a finite number in \(0, 1\]"),
    ({"discount": 1.0}, r"QLearningParams.discount"),
    ({"epsilon_start": 1.5}, "epsilon_start"),
    ({"epsilon_end": -0.1}, "epsilon_end"),
    ({"epochs": 0}, "epochs"),
    ({"epochs": 2.5}, "epochs"),
    ({"shuffle": "yes"}, "shuffle"),
    ({"temperature": 0.0}, "temperature"),
    ({"initial_q": float("nan")}, "initial_q"),
    ({"orientation": "forward"}, "orientation: expected one of both, canonical"),
])
def test_params_are_validated(kwargs: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        QLearningParams(**kwargs)


def test_rng_must_be_a_generator() -> None:
    with pytest.raises(ParameterError, match="Generator"):
        train_qtable(ALPHA_WORDS, 3)  # type: ignore[arg-type]


def test_qlearning_generator_is_seeded_and_apart_from_the_demonstration_streams() -> None:
    a = qlearning_generator(3).random(8)
    np.testing.assert_array_equal(a, qlearning_generator(3).random(8))
    assert not np.array_equal(a, qlearning_generator(4).random(8))
    # the demonstrations draw chunk c from SeedSequence(seed).spawn(...)[c]: never the same stream
    for child in [np.random.SeedSequence(3), *np.random.SeedSequence(3).spawn(40)]:
        assert not np.array_equal(a, np.random.default_rng(child).random(8))
    with pytest.raises(ParameterError, match="seed"):
        qlearning_generator(-1)
