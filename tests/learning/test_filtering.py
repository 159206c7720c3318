"""In-flight filtering (paper eqs. 3c-3d, 7): the fast kernel equals the Kalman/Bhattacharyya code, the
threshold is the quantile of the training surprises, abnormal demand is flagged, old files need a retrain."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import ModelFileError, ParameterError
from uavai.learning import kalman
from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.filtering import (
    InFlightFilter,
    calibrate_threshold,
    event_surprises,
    model_threshold,
    observation_surprise,
)
from uavai.learning.model_io import ModelBundle, load_model, save_model
from uavai.learning.world_model import learn_world_model


@pytest.fixture(scope="module")
def demos():
    return make_demonstrations(200, 3, workers=1, progress=False)


@pytest.fixture(scope="module")
def world(demos):
    return learn_world_model(demos)


def test_kernel_equals_the_kalman_filter_and_eq7(world):
    f = InFlightFilter(world)
    mean, cov = world.letter_mean[1], world.letter_cov[1]
    belief, observed, r = kalman.initial_state(), np.zeros(2), f.obs_var
    for k in range(6):
        flight, rate, serv = 20.0 + k, 45.0 + 3 * k, 190.0 * (1 + 0.2 * k)
        ev = f.observe(f"h{k}", mean, cov, flight, rate, serv)
        prior = kalman.predict(belief, np.array([mean[0], mean[1] + flight / world.scale[1]]), cov)
        inc = np.array([rate, flight + serv]) / world.scale
        observed = observed + inc
        z = np.concatenate([observed, inc])
        ups = observation_surprise(kalman.expected_observation(prior, r), z, r)
        belief = kalman.update(prior, z, r)
        assert ev.surprise == pytest.approx(float(ups), rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(f.belief.mean, belief.mean, atol=1e-12)
        np.testing.assert_allclose(f.belief.cov, belief.cov, atol=1e-15)
    # the filtered clock follows the measured one
    assert f.time_s == pytest.approx(observed[1] * world.scale[1], rel=1e-2)


def test_batched_filter_equals_the_one_in_flight(world, demos):
    letters = np.array([[world.letter_index[h] for h in w] + [-1] * (5 - len(w)) for w in demos.words[:4]])
    ups = event_surprises(world, letters, demos.rate_mbps[:4], demos.service_s[:4], demos.lengths[:4])
    mine = []
    for m in range(4):
        f = InFlightFilter(world)
        prev = world.centres[0]
        for t in range(demos.lengths[m]):
            li = letters[m, t]
            flight = float(np.linalg.norm(world.centres[li] - prev)) / world.speed_mps
            mine.append(f.observe("x", world.letter_mean[li], world.letter_cov[li], flight,
                                  demos.rate_mbps[m, t], demos.service_s[m, t]).surprise)
            prev = world.centres[li]
    np.testing.assert_allclose(ups, mine, rtol=1e-9)


def test_threshold_is_the_quantile_and_flags_doubled_demand(world, demos):
    sec = calibrate_threshold(world, demos, 0.95)
    letters = np.array([[world.letter_index[h] for h in w] + [-1] * (5 - len(w)) for w in demos.words])
    ups = event_surprises(world, letters, demos.rate_mbps, demos.service_s, demos.lengths)
    assert float(sec["threshold"]) == pytest.approx(np.quantile(ups, 0.95))
    assert int(sec["samples"]) == len(ups) == int(demos.lengths.sum())
    assert np.mean(ups > float(sec["threshold"])) == pytest.approx(0.05, abs=0.01)
    for factor in (2.0, 0.5):   # every hotspot's demand (hence service time) off by the factor
        off = event_surprises(world, letters, demos.rate_mbps, demos.service_s * factor, demos.lengths)
        assert np.mean(off > float(sec["threshold"])) > 0.95
    with pytest.raises(ParameterError):
        calibrate_threshold(world, demos, 1.0)


def test_open_loop_predicts_only(world):
    f = InFlightFilter(world, threshold=1.0, filtering=False)
    mean, cov = world.letter_mean[2], world.letter_cov[2]
    ev = f.observe("h", mean, cov, 30.0, 80.0, 900.0)
    assert np.isnan(ev.surprise) and ev.abnormal is None
    assert f.time_s == pytest.approx(30.0 + mean[1] * world.scale[1])


def test_old_model_files_need_a_retrain(tmp_path, world, demos):
    path = tmp_path / "old.npz"
    save_model(path, world)                      # no filter section, as before filtering existed
    bundle = load_model(path)                    # still loads
    with pytest.raises(ModelFileError, match="retrain"):
        model_threshold(bundle, str(path))
    ok = ModelBundle(world, {"filter": calibrate_threshold(world, demos)})
    assert np.isfinite(model_threshold(ok))
