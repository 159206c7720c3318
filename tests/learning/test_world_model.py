"""World model: dictionary and matrices (eqs. 3a-3b), learned increments (eq. 3c), determinism."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.dictionary import transition_matrix, word_matrices
from uavai.learning.world_model import MIN_COV_SAMPLES, learn_world_model
from uavai.network.scenario import DEPOT_ID


@pytest.fixture(scope="module")
def demos():
    return make_demonstrations(200, 5, workers=1, progress=False)


@pytest.fixture(scope="module")
def world(demos):
    return learn_world_model(demos)


def test_letters_and_dictionary(world, demos):
    assert world.letters[0] == DEPOT_ID and world.letter_index[DEPOT_ID] == 0
    assert world.letters[1:] == demos.map_ids
    assert np.allclose(world.centres[0], [1000, 1000])
    assert sorted(set(demos.words)) == sorted(set(world.dictionary))
    assert world.word_counts.sum() == demos.m
    assert world.prior.sum() == pytest.approx(1.0)
    for row in world.words:
        seq = row[row >= 0]
        assert seq[0] == 0 and seq[-1] == 0


def test_pi_rows_sum_to_one_and_match_per_word_matrices(world):
    assert np.allclose(world.pi.sum(axis=1), 1.0)
    # independent computation: sum the per-word adjacency matrices A_m (with multiplicity)
    total = np.zeros((world.n_letters, world.n_letters))
    for row, c in zip(world.words, world.word_counts, strict=True):
        adj, deg, pim = word_matrices(row, world.n_letters)
        assert np.allclose(np.diag(deg), adj.sum(axis=1))
        left = np.diag(deg) > 0
        assert np.allclose(pim[left].sum(axis=1), 1.0)
        total += c * adj
    assert np.array_equal(total, world.counts)
    assert all(np.array_equal(x, y) for x, y in zip(world.word_matrices(0), word_matrices(world.words[0],
                                                                                       world.n_letters),
                                                     strict=True))
    rows = total.sum(axis=1, keepdims=True)
    seen = rows[:, 0] > 0
    assert np.allclose(world.pi[seen], total[seen] / rows[seen])


def test_empty_rows_guarded():
    counts = np.array([[0.0, 2.0, 2.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    pi = transition_matrix(counts)
    assert np.allclose(pi, [[0, 0.5, 0.5], [0.5, 0, 0.5], [1, 0, 0]])


def test_increments_against_the_demonstrations(world, demos):
    # recompute one generalized letter's increments by hand from the raw examples
    i, j = (int(x) for x in np.unravel_index(np.argmax(world.edge_n), world.edge_n.shape))
    samples = []
    for m in range(demos.m):
        seq = [0, *(world.letter_index[h] for h in demos.words[m]), 0]
        for t in range(len(seq) - 1):
            if (seq[t], seq[t + 1]) == (i, j):
                rate = demos.rate_mbps[m, t - 1] if t > 0 else 0.0
                serv = demos.service_s[m, t - 1] if t > 0 else 0.0
                flight = np.linalg.norm(world.centres[i] - world.centres[j]) / demos.uav.speed_mps
                samples.append([rate / world.scale[0], (serv + flight) / world.scale[1]])
    samples = np.array(samples)
    assert world.edge_n[i, j] == len(samples) >= MIN_COV_SAMPLES
    assert np.allclose(world.edge_mean[i, j], samples.mean(axis=0))
    assert np.allclose(world.edge_cov[i, j], np.cov(samples, rowvar=False))
    # the depot's letter part is zero; a hotspot letter's is its mean [R, tau]
    assert np.allclose(world.letter_mean[0], 0.0)
    assert np.all(world.letter_mean[1:, 0] > 0)


def test_scale_puts_training_words_in_unit_box(world, demos):
    assert world.scale[0] == pytest.approx(demos.rate_mbps.sum(axis=1).max())
    totals = []
    for row in world.words:
        seq = row[row >= 0]
        totals.append(world.edge_mean[seq[:-1], seq[1:]].sum(axis=0))
    assert np.all(np.array(totals) <= 1.0 + 1e-9)


def test_channel_prior_agrees_with_learned_letters(world):
    # every hotspot's users follow the same law, so the learned letter means scatter around the prior
    learned = world.letter_mean[1:][world.letter_n[1:] >= 10]
    assert np.allclose(learned.mean(axis=0), world.prior_mean, rtol=0.05)
    assert np.all(np.linalg.eigvalsh(world.prior_cov) > 0)


def test_node_tables(world):
    ids = [world.letters[3], world.letters[7], "new-1"]
    centres = np.vstack([world.centres[3], world.centres[7], [100.0, 1900.0]])
    depot = world.centres[0]
    mean_g, _ = world.node_tables(ids, centres, depot, mode="generalized")
    mean_p, cov_p = world.node_tables(ids, centres, depot, mode="pooled", start_xy=[500.0, 500.0])
    assert mean_g.shape == (4, 4, 2) and cov_p.shape == (5, 5, 2, 2)
    flight = np.linalg.norm(centres[2] - depot) / world.speed_mps / world.scale[1]
    # the novel letter gets the channel prior plus the geometric flight time
    assert np.allclose(mean_p[3, 0], [world.prior_mean[0], world.prior_mean[1] + flight])
    assert np.allclose(mean_g[3, 0], mean_p[3, 0])
    # the start node has nothing to serve
    fl = np.linalg.norm(np.array([500.0, 500.0]) - centres[0]) / world.speed_mps / world.scale[1]
    assert np.allclose(mean_p[4, 1], [0.0, fl]) and np.allclose(cov_p[4, 1], 0.0)
    # a learned generalized letter: its learned mean in the literal mode
    gl = world.generalized_letters
    a, b = gl[(gl[:, 0] > 0) & (gl[:, 1] > 0)][0]
    mg, _ = world.node_tables([world.letters[a], world.letters[b]], world.centres[[a, b]], depot)
    assert np.allclose(mg[1, 2], world.edge_mean[a, b])
    if world.edge_n[b, a] == 0:   # the reverse generalized letter was never seen: prior
        back = np.linalg.norm(world.centres[a] - world.centres[b]) / world.speed_mps / world.scale[1]
        assert np.allclose(mg[2, 1], world.letter_mean[b] + [0.0, back])


def test_same_seed_same_model(world):
    again = learn_world_model(make_demonstrations(200, 5, workers=2, progress=False))
    a, b = world.to_arrays(), again.to_arrays()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    other = learn_world_model(make_demonstrations(200, 6, workers=1, progress=False))
    assert not np.array_equal(other.counts, world.counts)


def test_a_known_id_elsewhere_is_a_novel_letter(world):
    h = world.letters[4]
    here, there = world.centres[4], world.centres[4] + [250.0, 0.0]
    assert world.known([h, h, "zz"], np.vstack([here, there, here])).tolist() == [True, False, False]
    assert world.known([h]).tolist() == [True]                      # without places: by id only
    mean, _ = world.node_tables([h], [there], world.centres[0])
    assert np.allclose(mean[1, 0, 0], world.prior_mean[0])          # treated as never seen
    # a depot elsewhere: its edges are geometric, nothing served there
    depot = np.array([300.0, 300.0])
    mean, cov = world.node_tables([h], [here], depot)
    flight = np.linalg.norm(here - depot) / world.speed_mps / world.scale[1]
    assert np.allclose(mean[0, 1], [0.0, flight]) and np.allclose(cov[0, 1], 0.0)
