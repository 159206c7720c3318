"""The lower level's Kalman filter (eqs. 3c-3d) against cases worked by hand."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.learning import kalman


def test_prediction_worked_by_hand():
    # x = [R_cum, T_cum, dR, dT] = [1, 2, 0.5, 0.5]; the last increment is forgotten, u is added
    belief = kalman.Gaussian(np.array([1.0, 2.0, 0.5, 0.5]),
                             np.array([[0.04, 0.01, 0.02, 0.0],
                                       [0.01, 0.09, 0.0, 0.03],
                                       [0.02, 0.0, 0.5, 0.0],
                                       [0.0, 0.03, 0.0, 0.5]]))
    u = np.array([0.1, 0.3])
    q = np.array([[0.01, 0.002], [0.002, 0.04]])
    out = kalman.predict(belief, u, q)
    assert np.allclose(out.mean, [1.1, 2.3, 0.1, 0.3])
    # A P A^T keeps only the cumulated block [[0.04, 0.01], [0.01, 0.09]]; B Q B^T puts Q in all 4 blocks
    expect = np.array([[0.05, 0.012, 0.01, 0.002],
                       [0.012, 0.13, 0.002, 0.04],
                       [0.01, 0.002, 0.01, 0.002],
                       [0.002, 0.04, 0.002, 0.04]])
    assert np.allclose(out.cov, expect)
    obs = kalman.expected_observation(out, 1e-4)
    assert np.allclose(obs.mean, out.mean)
    assert np.allclose(obs.cov, expect + 1e-4 * np.eye(4))


def test_update_worked_by_hand():
    # scalar-like case: diagonal P = I, r = 1 -> gain 1/2, posterior variance 1/2
    belief = kalman.Gaussian(np.zeros(4), np.eye(4))
    post = kalman.update(belief, np.array([2.0, 4.0, 0.0, -2.0]), 1.0)
    assert np.allclose(post.mean, [1.0, 2.0, 0.0, -1.0])
    assert np.allclose(post.cov, 0.5 * np.eye(4))


def test_sequence_equals_closed_form():
    rng = np.random.default_rng(1)
    us = rng.random((6, 2))
    a = rng.normal(size=(6, 2, 2))
    qs = a @ np.swapaxes(a, 1, 2)
    seq = kalman.predict_sequence(us, qs)
    last = kalman.final_cumulated(us, qs)
    assert np.allclose(seq[-1].mean[:2], last.mean)
    assert np.allclose(seq[-1].cov[:2, :2], last.cov)
    assert np.allclose(seq[-1].mean[2:], us[-1])          # the derivative part is the last increment
    assert np.allclose(seq[-1].cov[2:, 2:], qs[-1])
    assert seq[0].mean[:2] == pytest.approx(us[0])
