"""Expected surprise: the Bhattacharyya distance between Gaussian predictions (paper eqs. 7-8).

For p = N(mu1, S1) and q = N(mu2, S2) in d dimensions,

    Upsilon = -ln int sqrt(p(x) q(x)) dx
            = 1/8 (mu1 - mu2)^T S^-1 (mu1 - mu2) + 1/2 ln( det S / sqrt(det S1 det S2) ),

with S = (S1 + S2) / 2 (closed form of eq. 7). The winning action is the argmin (eq. 8).
"""

from __future__ import annotations

import numpy as np


def bhattacharyya(mu1: np.ndarray, cov1: np.ndarray, mu2: np.ndarray, cov2: np.ndarray) -> np.ndarray:
    """Bhattacharyya distance between Gaussians (eq. 7), vectorised over leading axes.

    ``mu*`` (..., d), ``cov*`` (..., d, d), broadcast against each other. Covariances must be
    symmetric positive definite.
    """
    mu1, mu2 = np.asarray(mu1, dtype=float), np.asarray(mu2, dtype=float)
    cov1, cov2 = np.asarray(cov1, dtype=float), np.asarray(cov2, dtype=float)
    s = 0.5 * (cov1 + cov2)
    diff = mu1 - mu2
    sol = np.linalg.solve(s, diff[..., None])[..., 0]
    maha = np.einsum("...i,...i->...", diff, sol)
    _, logdet_s = np.linalg.slogdet(s)
    _, logdet1 = np.linalg.slogdet(cov1)
    _, logdet2 = np.linalg.slogdet(cov2)
    return 0.125 * maha + 0.5 * (logdet_s - 0.5 * (logdet1 + logdet2))


def bhattacharyya_2d(mu1: np.ndarray, cov1: np.ndarray, mu2: np.ndarray, cov2: np.ndarray) -> np.ndarray:
    """Eq. 7 for 2-D Gaussians with explicit 2 x 2 inverses and determinants (fast path).

    Same result as :func:`bhattacharyya` for d = 2; used by the planners on every candidate edge.
    """
    mu1, mu2 = np.asarray(mu1, dtype=float), np.asarray(mu2, dtype=float)
    cov1, cov2 = np.asarray(cov1, dtype=float), np.asarray(cov2, dtype=float)
    a = 0.5 * (cov1[..., 0, 0] + cov2[..., 0, 0])
    b = 0.5 * (cov1[..., 0, 1] + cov2[..., 0, 1])
    c = 0.5 * (cov1[..., 1, 0] + cov2[..., 1, 0])
    d = 0.5 * (cov1[..., 1, 1] + cov2[..., 1, 1])
    det = a * d - b * c
    dx = mu1[..., 0] - mu2[..., 0]
    dy = mu1[..., 1] - mu2[..., 1]
    maha = (d * dx * dx - (b + c) * dx * dy + a * dy * dy) / det
    det1 = cov1[..., 0, 0] * cov1[..., 1, 1] - cov1[..., 0, 1] * cov1[..., 1, 0]
    det2 = cov2[..., 0, 0] * cov2[..., 1, 1] - cov2[..., 0, 1] * cov2[..., 1, 0]
    return 0.125 * maha + 0.5 * (np.log(det) - 0.5 * (np.log(det1) + np.log(det2)))


def least_surprise(upsilon: np.ndarray) -> int:
    """Eq. 8: the index of the smallest expected surprise (first one on ties)."""
    return int(np.argmin(upsilon))
