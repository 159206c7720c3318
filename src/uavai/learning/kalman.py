"""The lower level of the M-GDBN: a Kalman filter over the generalized state (paper eqs. 3c-3d).

The generalized state after event e is x = [R_cum, T_cum, dR, dT]: cumulated sum-rate and time, and the
last increment. With the increment u_{e+1} of the generalized letter l~_{e+1} as the control,

    x_{e+1} = A x_e + B u_{e+1} + eta,   A = [[I, 0], [0, 0]],  B = [[I], [I]],  eta ~ N(0, B Q B^T)
    z_{e+1} = H x_{e+1} + nu,            H = I,                 nu  ~ N(0, r I)

(docs/model.md §3): the increment is added to the cumulated part and becomes the derivative part. Q is the
empirical covariance of the generalized letter's increments, r a small observation noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

I2 = np.eye(2)
#: Transition: carry the cumulated part, forget the last increment.
A = np.block([[I2, np.zeros((2, 2))], [np.zeros((2, 2)), np.zeros((2, 2))]])
#: Control: the increment is added to the cumulated part and is the new derivative part.
B = np.vstack([I2, I2])
#: Observation of the whole generalized state.
H = np.eye(4)


@dataclass(frozen=True)
class Gaussian:
    """A belief N(mean, cov) over the generalized state (or an observation)."""

    mean: np.ndarray
    cov: np.ndarray


def initial_state(cov_scale: float = 0.0) -> Gaussian:
    """At the depot before the first event: nothing gained, no time spent (a point mass when 0)."""
    return Gaussian(np.zeros(4), cov_scale * np.eye(4))


def predict(belief: Gaussian, u: np.ndarray, q: np.ndarray) -> Gaussian:
    """Eq. 3c: Pr(x_{e+1} | x_e, l~_{e+1}) with control ``u`` (2,) and increment covariance ``q`` (2, 2).

    mean' = A mean + B u,  cov' = A cov A^T + B q B^T. Vectorised over leading axes (a batch of
    beliefs: mean (..., 4), cov (..., 4, 4), u (..., 2), q (..., 2, 2)).
    """
    mean = np.asarray(belief.mean, dtype=float) @ A.T + np.asarray(u, dtype=float) @ B.T
    cov = A @ np.asarray(belief.cov, dtype=float) @ A.T + B @ np.asarray(q, dtype=float) @ B.T
    return Gaussian(mean, cov)


def expected_observation(belief: Gaussian, obs_var: float) -> Gaussian:
    """Eq. 3d: Pr(z_{e+1} | x_{e+1}) marginalised over the predicted state: N(H mean, H cov H^T + r I)."""
    return Gaussian(np.asarray(belief.mean, dtype=float) @ H.T, H @ belief.cov @ H.T + obs_var * np.eye(4))


def update(belief: Gaussian, z: np.ndarray, obs_var: float) -> Gaussian:
    """The Kalman correction of the predicted ``belief`` by an observation ``z`` (4,) (vectorised over
    leading axes like :func:`predict`)."""
    cov = np.asarray(belief.cov, dtype=float)
    s = H @ cov @ H.T + obs_var * np.eye(4)
    # K = P H^T S^-1, so K^T = S^-1 H P (P and S symmetric)
    gain = np.swapaxes(np.linalg.solve(s, H @ cov), -1, -2)
    innovation = np.asarray(z, dtype=float) - np.asarray(belief.mean, dtype=float) @ H.T
    mean = belief.mean + (gain @ innovation[..., None])[..., 0]
    cov = (np.eye(4) - gain @ H) @ cov
    return Gaussian(mean, 0.5 * (cov + np.swapaxes(cov, -1, -2)))


def predict_sequence(us: np.ndarray, qs: np.ndarray, start: Gaussian | None = None) -> list[Gaussian]:
    """Predictions after each event of a word: ``us`` (E, 2) increments, ``qs`` (E, 2, 2) covariances.

    Without observations the cumulated part is the running sum of the increments and of their
    covariances; :func:`final_cumulated` gives the last one in closed form.
    """
    belief = start or initial_state()
    out = []
    for u, q in zip(us, qs, strict=True):
        belief = predict(belief, u, q)
        out.append(belief)
    return out


def final_cumulated(us: np.ndarray, qs: np.ndarray) -> Gaussian:
    """[R_cum, T_cum] after the last event, from the depot (closed form of :func:`predict_sequence`)."""
    return Gaussian(np.asarray(us, dtype=float).sum(axis=0), np.asarray(qs, dtype=float).sum(axis=0))
