"""Expected surprise (eq. 7): the closed form against numerical integration."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate
from scipy.stats import multivariate_normal, norm

from uavai.learning.surprise import bhattacharyya, bhattacharyya_2d, least_surprise


def _numerical_1d(m1, s1, m2, s2) -> float:
    f = lambda x: np.sqrt(norm.pdf(x, m1, s1) * norm.pdf(x, m2, s2))  # noqa: E731
    bc, _ = integrate.quad(f, -50, 50, points=[m1, m2], limit=200)
    return -np.log(bc)


def _numerical_2d(mu1, c1, mu2, c2) -> float:
    p, q = multivariate_normal(mu1, c1), multivariate_normal(mu2, c2)
    # the Bhattacharyya coefficient on a fine grid covering both densities
    lo = np.minimum(mu1, mu2) - 8 * np.sqrt(np.maximum(np.diag(c1), np.diag(c2)))
    hi = np.maximum(mu1, mu2) + 8 * np.sqrt(np.maximum(np.diag(c1), np.diag(c2)))
    xs, ys = np.linspace(lo[0], hi[0], 801), np.linspace(lo[1], hi[1], 801)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([gx, gy], axis=-1)
    vals = np.sqrt(p.pdf(pts) * q.pdf(pts))
    bc = integrate.trapezoid(integrate.trapezoid(vals, ys, axis=1), xs)
    return -np.log(bc)


@pytest.mark.parametrize(("m1", "s1", "m2", "s2"), [(0.0, 1.0, 0.0, 1.0), (0.0, 1.0, 2.0, 1.0),
                                                  (1.0, 0.5, -1.0, 2.0), (3.0, 0.1, 3.2, 0.3)])
def test_1d_matches_integration(m1, s1, m2, s2):
    got = bhattacharyya(np.array([m1]), np.array([[s1 ** 2]]), np.array([m2]), np.array([[s2 ** 2]]))
    assert got == pytest.approx(_numerical_1d(m1, s1, m2, s2), abs=1e-7)


@pytest.mark.parametrize("case", range(3))
def test_2d_matches_integration(case):
    rng = np.random.default_rng(case)
    mu1, mu2 = rng.normal(size=2), rng.normal(size=2)
    a, b = rng.normal(size=(2, 2)), rng.normal(size=(2, 2))
    c1, c2 = a @ a.T + 0.3 * np.eye(2), b @ b.T + 0.3 * np.eye(2)
    exact = _numerical_2d(mu1, c1, mu2, c2)
    assert bhattacharyya(mu1, c1, mu2, c2) == pytest.approx(exact, abs=1e-5)
    assert bhattacharyya_2d(mu1, c1, mu2, c2) == pytest.approx(exact, abs=1e-5)


def test_properties_and_vectorisation():
    rng = np.random.default_rng(5)
    mu = rng.normal(size=(7, 2))
    a = rng.normal(size=(7, 2, 2))
    cov = a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(2)
    d = bhattacharyya_2d(mu[0], cov[0], mu, cov)
    assert d[0] == pytest.approx(0.0, abs=1e-12)              # identical Gaussians
    assert np.all(d[1:] > 0)
    assert np.allclose(d, bhattacharyya(mu[0], cov[0], mu, cov))
    assert np.allclose(d, bhattacharyya_2d(mu, cov, mu[0], cov[0]))  # symmetric
    assert least_surprise(np.array([3.0, 1.0, 1.0, 2.0])) == 1
