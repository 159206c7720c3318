"""The world model learned from the demonstrations: a multi-scale GDBN (paper §3.1, eqs. 3a-3d).

Four levels, top to bottom (each a function below):

1. words, eq. 3a (:func:`learn_words`): the dictionary of words and their prior;
2. generalized letters, eq. 3b (:func:`learn_transitions`): per-word A_m, D_m, Pi_m and the global Pi;
3. generalized states, eq. 3c (:func:`learn_increments`): the increment u = [dR, dT] that each
   generalized letter (letter i, outgoing edge i -> j) adds to the state [R_cum, T_cum, dR, dT], its
   mean and covariance over the demonstrations (the Kalman filter's control and process noise), plus a
   prior from geometry and the channel model for letters and edges never seen;
4. observations, eq. 3d: z = x + nu with a small noise (``obs_noise``, after scaling).

The increment of generalized letter (i, j) is serving letter i (rate R_i gained, service time tau_i)
and then flying the edge i -> j (c_ij / v): u = [R_i, tau_i + c_ij / v] / scale. Summed over a word,
the increments give the mission's total sum-rate and completion time. ``scale`` = [largest total
sum-rate, largest completion time] over the demonstrations, so that a training word's cumulated state
lies in [0, 1].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.learning.demonstrations import Demonstrations
from uavai.learning.dictionary import (
    adjacency_counts,
    distinct_words,
    letters_to_string,
    transition_matrix,
    word_letters,
    word_matrices,
    word_prior,
)
from uavai.learning.posterior import MIN_COV_SAMPLES
from uavai.network.scenario import DEPOT_ID
from uavai.params import ChannelParams, ScenarioParams, UAVParams, check_range

#: A hotspot is the letter of the same id only within this distance (m) of the letter's centre.
KNOWN_TOLERANCE_M = 1.0
#: Modes of predicting increments: the literal per-generalized-letter means, or pooled per letter.
MODES = ("generalized", "pooled")


@dataclass(frozen=True, eq=False)
class WorldModel:
    """Dictionary (letters, words, generalized letters), transition matrices and the lower level.

    Arrays over letters have the depot at index 0. Increments are in scaled units (see module doc).
    """

    letters: tuple[str, ...]
    centres: np.ndarray          # (L, 2) m
    words: np.ndarray            # (W, K + 2) distinct words, letter indices, depot at both ends, -1 pad
    word_counts: np.ndarray      # (W,)
    counts: np.ndarray           # (L, L) summed adjacency over all M words
    edge_n: np.ndarray           # (L, L) observations of each generalized letter
    edge_mean: np.ndarray        # (L, L, 2) mean increment u of generalized letter (i, j)
    edge_cov: np.ndarray         # (L, L, 2, 2) its covariance (MIN_COV_SAMPLES, else the letter's)
    letter_n: np.ndarray         # (L,)
    letter_mean: np.ndarray      # (L, 2) mean [R_i, tau_i] (scaled)
    letter_cov: np.ndarray       # (L, 2, 2)
    prior_mean: np.ndarray       # (2,) channel-model prior [R, tau] of a letter never seen (scaled)
    prior_cov: np.ndarray        # (2, 2)
    scale: np.ndarray            # (2,) [Mbit/s, s] per unit
    speed_mps: float
    obs_noise: float = 1e-2
    meta: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (f"WorldModel({self.n_letters - 1} letters and the depot, {len(self.words)} distinct words "
                f"from {int(self.word_counts.sum())} demonstrations, speed {self.speed_mps:g} m/s)")

    # ---- the dictionary -------------------------------------------------------------------
    @property
    def n_letters(self) -> int:
        return len(self.letters)

    @cached_property
    def letter_index(self) -> dict[str, int]:
        """Letter id -> index (the depot is 0)."""
        return {h: i for i, h in enumerate(self.letters)}

    @property
    def letter_centres(self) -> np.ndarray:
        """Centre (m) of every letter; row 0 is the depot."""
        return self.centres

    @cached_property
    def dictionary(self) -> list[tuple[str, ...]]:
        """The distinct words as hotspot ids (depot excluded), canonical orientation."""
        return [tuple(self.letters[i] for i in word_letters(row)[1:-1]) for row in self.words]

    @cached_property
    def dictionary_strings(self) -> list[str]:
        """The dictionary words as one character per letter (depot excluded), for rapidfuzz."""
        return [letters_to_string(word_letters(row)[1:-1]) for row in self.words]

    @cached_property
    def generalized_letters(self) -> np.ndarray:
        """(G, 2) the generalized letters seen in training: pairs (letter i, next letter j)."""
        return np.argwhere(self.edge_n > 0)

    @cached_property
    def pi(self) -> np.ndarray:
        """The global transition matrix Pi (eq. 3b); rows sum to 1."""
        return transition_matrix(self.counts)

    def pi_time(self, bins: int) -> np.ndarray:
        """Pi conditioned on the time left (paper §2, Pr(C(e+1) | C(e), tau)): (bins, L, L), each bin's
        rows normalised; the time left is the share of a word's events still ahead
        (:func:`uavai.learning.dictionary.time_binned_counts`). ``bins`` = 1 is the global Pi."""
        from uavai.learning.dictionary import time_binned_counts

        if bins == 1:
            return self.pi[None, :, :]
        counts = time_binned_counts(self.words, self.word_counts, self.n_letters, bins)
        return np.stack([transition_matrix(c) for c in counts])

    @cached_property
    def prior(self) -> np.ndarray:
        """Level 1 (eq. 3a): Pr(w) over the dictionary words."""
        return word_prior(self.word_counts)

    def word_matrices(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A_m, D_m, Pi_m of dictionary word ``k`` (over all letters)."""
        return word_matrices(self.words[k], self.n_letters)

    def letter_indices(self, ids: Sequence[str], centres: np.ndarray | None = None) -> np.ndarray:
        """Letter index of each id, -1 for a novel letter.

        A letter is a hotspot: an id that occurs in the dictionary's words, at (within
        KNOWN_TOLERANCE_M of) the place it had in training. With ``centres`` given, a known id placed
        elsewhere is a novel letter.
        """
        idx = np.array([self.letter_index.get(h, -1) if h != DEPOT_ID else -1 for h in ids], dtype=np.int64)
        idx[(idx >= 0) & (self.letter_n[np.maximum(idx, 0)] == 0)] = -1   # on the map, in no word
        if centres is not None and len(idx):
            xy = np.asarray(centres, dtype=float).reshape(-1, 2)
            ok = idx >= 0
            moved = np.linalg.norm(xy[ok] - self.centres[idx[ok]], axis=1) > KNOWN_TOLERANCE_M
            idx[np.flatnonzero(ok)[moved]] = -1
        return idx

    def known(self, ids: Sequence[str], centres: np.ndarray | None = None) -> np.ndarray:
        """Boolean mask: which hotspots are letters of the dictionary (normal letters)."""
        return self.letter_indices(ids, centres) >= 0

    def nearest_known_letter(self, xy: np.ndarray) -> np.ndarray:
        """Index of the known hotspot letter (never the depot) nearest to each point ``xy`` (..., 2)."""
        xy = np.asarray(xy, dtype=float)
        d = np.linalg.norm(xy[..., None, :] - self.centres[None, 1:, :], axis=-1)
        return np.argmin(d, axis=-1) + 1

    # ---- the lower level: predictions ------------------------------------------------------
    def _letter_parts(self, node_letter: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Letter part [R, tau] (scaled) and its covariance per node: learned for a letter index >= 0,
        the channel-model prior for -1 (novel), zero for -2 / -3 (the UAV's position, a foreign depot)."""
        n = len(node_letter)
        lm = np.tile(self.prior_mean, (n, 1))
        lc = np.tile(self.prior_cov, (n, 1, 1))
        known = node_letter >= 0
        lm[known] = self.letter_mean[node_letter[known]]
        lc[known] = self.letter_cov[node_letter[known]]
        nothing = node_letter <= -2
        lm[nothing] = 0.0
        lc[nothing] = 0.0
        return lm, lc

    def letter_predictions(self, ids: Sequence[str], centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted [R, tau] of each hotspot (scaled; (N, 2)) and its covariance ((N, 2, 2)): the
        letter's learned mean and covariance for a normal letter, the channel-model prior for a novel
        one (the world model's belief before the hotspot's users are seen)."""
        return self._letter_parts(self.letter_indices(ids, centres))

    def _node_letters(self, ids: Sequence[str], centres: np.ndarray, depot_xy: np.ndarray,
                      start_xy: np.ndarray | None) -> np.ndarray:
        """Letter of each node of :meth:`node_tables` (-1 novel, -2 the UAV's position, -3 a foreign
        depot)."""
        idx = self.letter_indices(ids, centres)
        depot = np.asarray(depot_xy, dtype=float).reshape(2)
        # a depot elsewhere than in training: nothing to serve, and its learned edges do not apply
        depot_letter = 0 if np.linalg.norm(depot - self.centres[0]) <= KNOWN_TOLERANCE_M else -3
        node_letter = np.concatenate([[depot_letter], idx]).astype(np.int64)
        if start_xy is not None:
            node_letter = np.concatenate([node_letter, [-2]])
        return node_letter

    @staticmethod
    def _node_points(centres: np.ndarray, depot_xy: np.ndarray, start_xy: np.ndarray | None) -> np.ndarray:
        pts = [np.asarray(depot_xy, dtype=float).reshape(1, 2), np.asarray(centres, float).reshape(-1, 2)]
        if start_xy is not None:
            pts.append(np.asarray(start_xy, dtype=float).reshape(1, 2))
        return np.vstack(pts)

    @property
    def flight_unit(self) -> float:
        """Metres per scaled time unit: an edge of c metres adds c / flight_unit to T (v times scale)."""
        return float(self.speed_mps * self.scale[1])

    def node_parts(self, ids: Sequence[str], centres: np.ndarray, depot_xy: np.ndarray, *,
                   start_xy: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pooled tables of :meth:`node_tables` in factored form: node points (n, 2), letter part
        [R, tau] (n, 2) and its covariance (n, 2, 2), same nodes. Pooled entry [a, b] is
        mean = [lm[a, 0], lm[a, 1] + |p_a - p_b| / flight_unit], cov = lc[a]: O(n) memory, not O(n^2).
        """
        lm, lc = self._letter_parts(self._node_letters(ids, centres, depot_xy, start_xy))
        return self._node_points(centres, depot_xy, start_xy), lm, lc

    def node_tables(self, ids: Sequence[str], centres: np.ndarray, depot_xy: np.ndarray, *,
                    mode: str = "generalized", start_xy: np.ndarray | None = None,
                    flight_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Predicted increment mean (n, n, 2) and covariance (n, n, 2, 2) of every edge of a scenario.

        Nodes: 0 the depot, 1..N the hotspots ``ids`` at ``centres``, and N + 1 the UAV's current
        position ``start_xy`` when given (nothing to serve there). Hotspots are matched to letters by
        id and place (:meth:`letter_indices`). Entry [a, b] is the generalized
        letter (node a, edge a -> b): u = [R_a, tau_a + c_ab / v] / scale.

        ``mode="generalized"`` (literal, docs/model.md §3): a generalized letter seen in training gets its
        learned mean (and its covariance from MIN_COV_SAMPLES observations on, else its letter's);
        any other edge gets the prior: its letter's learned [R, tau] (the channel-model prior for a
        novel letter) plus the geometric flight time. ``mode="pooled"``: every edge gets its letter's
        [R, tau] pooled over all its occurrences plus the flight time (the flight part of a learned
        edge equals c_ab / v exactly, so only the service part is estimated, from many more samples).

        ``flight_m`` (n, n), same nodes: the flight distances c_ab (m) when they are not straight lines
        (around no-fly zones, :func:`uavai.network.airspace.flight_table`); None: Euclidean.
        """
        if mode not in MODES:
            raise ParameterError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
        node_letter = self._node_letters(ids, centres, depot_xy, start_xy)
        pts_arr = self._node_points(centres, depot_xy, start_xy)
        n = len(pts_arr)
        if flight_m is None:
            x, y = pts_arr[:, 0], pts_arr[:, 1]
            flight = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :]) / self.flight_unit
        else:
            flight = np.asarray(flight_m, dtype=float).reshape(n, n) / self.flight_unit
        # per-node letter part [R, tau] and its covariance
        lm, lc = self._letter_parts(node_letter)
        known = node_letter >= 0
        mean = np.empty((n, n, 2))
        mean[:, :, 0] = lm[:, 0][:, None]
        mean[:, :, 1] = lm[:, 1][:, None] + flight
        cov = np.broadcast_to(lc[:, None, :, :], (n, n, 2, 2)).copy()
        if mode == "generalized":
            ka = np.flatnonzero(known)
            la = node_letter[ka]
            sub_n = self.edge_n[np.ix_(la, la)]
            seen = sub_n > 0
            ii, jj = np.nonzero(seen)
            a, b = ka[ii], ka[jj]
            mean[a, b] = self.edge_mean[la[ii], la[jj]]
            own = sub_n[ii, jj] >= MIN_COV_SAMPLES
            cov[a[own], b[own]] = self.edge_cov[la[ii][own], la[jj][own]]
        return mean, cov

    @property
    def obs_var(self) -> float:
        """Variance of the observation noise nu (eq. 3d), scaled units."""
        return self.obs_noise ** 2

    # ---- storage ---------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "letters": np.array(self.letters, dtype=str), "centres": self.centres,
            "words": self.words, "word_counts": self.word_counts, "counts": self.counts,
            "edge_n": self.edge_n, "edge_mean": self.edge_mean, "edge_cov": self.edge_cov,
            "letter_n": self.letter_n, "letter_mean": self.letter_mean, "letter_cov": self.letter_cov,
            "prior_mean": self.prior_mean, "prior_cov": self.prior_cov, "scale": self.scale,
            "speed_mps": np.array(self.speed_mps), "obs_noise": np.array(self.obs_noise),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> WorldModel:
        """Rebuild from :meth:`to_arrays` output; shapes are checked (ValueError when inconsistent)."""
        letters = tuple(str(h) for h in arrays["letters"])
        n = len(letters)
        if n < 1 or letters[0] != DEPOT_ID:
            raise ValueError("the first letter must be the depot")
        if len(set(letters)) != n:
            raise ValueError("letters must be unique")
        expect = {"centres": (n, 2), "counts": (n, n), "edge_n": (n, n), "edge_mean": (n, n, 2),
                  "edge_cov": (n, n, 2, 2), "letter_n": (n,), "letter_mean": (n, 2),
                  "letter_cov": (n, 2, 2), "prior_mean": (2,), "prior_cov": (2, 2), "scale": (2,)}
        for name, shape in expect.items():
            if arrays[name].shape != shape:
                raise ValueError(f"{name} has shape {arrays[name].shape}, expected {shape}")
        words = np.asarray(arrays["words"], dtype=np.int64)
        if words.ndim != 2 or (words.size and (words.max() >= n or words.min() < -1)):
            raise ValueError("words refer to unknown letters")
        if np.shape(arrays["word_counts"]) != (len(words),):
            raise ValueError(f"word_counts has shape {np.shape(arrays['word_counts'])}, "
                             f"expected {(len(words),)}")
        # values no learned model has (they would plan silently wrong, or crash the numba kernels)
        for name in ("centres", "counts", "edge_mean", "edge_cov", "letter_mean", "letter_cov",
                     "prior_mean", "prior_cov", "scale"):
            if not np.all(np.isfinite(np.asarray(arrays[name], dtype=float))):
                raise ValueError(f"{name} must be finite numbers")
        for name in ("counts", "edge_n", "letter_n", "word_counts"):
            if np.any(np.asarray(arrays[name], dtype=float) < 0):
                raise ValueError(f"{name} must be counts >= 0")
        for name in ("edge_cov", "letter_cov", "prior_cov"):
            cov = np.asarray(arrays[name], dtype=float)
            tol = 1e-9 * max(1.0, float(np.abs(cov).max(initial=0.0)))
            if (not np.allclose(cov, np.swapaxes(cov, -1, -2), rtol=0.0, atol=tol)
                    or np.linalg.eigvalsh(cov).min(initial=0.0) < -tol):
                raise ValueError(f"{name} must be covariance matrices (symmetric, positive semi-definite)")
        for name in ("scale", "speed_mps", "obs_noise"):
            value = np.asarray(arrays[name], dtype=float)
            if not np.all(value > 0) or not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be finite and > 0, got {value.tolist()}")
        return cls(letters, np.asarray(arrays["centres"], float), words,
                   np.asarray(arrays["word_counts"], dtype=np.int64), np.asarray(arrays["counts"], float),
                   np.asarray(arrays["edge_n"], dtype=np.int64), np.asarray(arrays["edge_mean"], float),
                   np.asarray(arrays["edge_cov"], float), np.asarray(arrays["letter_n"], dtype=np.int64),
                   np.asarray(arrays["letter_mean"], float), np.asarray(arrays["letter_cov"], float),
                   np.asarray(arrays["prior_mean"], float), np.asarray(arrays["prior_cov"], float),
                   np.asarray(arrays["scale"], float), float(arrays["speed_mps"]),
                   float(arrays["obs_noise"]), dict(meta))


# ---- learning, level by level ------------------------------------------------------------------
def learn_words(demos: Demonstrations, letter_index: dict[str, int]) -> tuple[np.ndarray, np.ndarray]:
    """Level 1 (eq. 3a): the dictionary's distinct words (letter rows, depot at both ends) and counts."""
    k = demos.routes.shape[1]
    map_to_letter = np.array([letter_index[h] for h in demos.map_ids], dtype=np.int64)
    rows = np.full((demos.m, k + 2), -1, dtype=np.int64)
    rows[:, 0] = 0
    lengths = demos.lengths
    for m in range(demos.m):
        n = lengths[m]
        rows[m, 1:n + 1] = map_to_letter[demos.routes[m, :n]]
        rows[m, n + 1] = 0
    return distinct_words(rows)


def learn_transitions(words: np.ndarray, counts: np.ndarray, n_letters: int) -> np.ndarray:
    """Level 2 (eq. 3b): the summed adjacency counts sum_m A_m (Pi is their row normalisation)."""
    return adjacency_counts(words, counts, n_letters)


def _mean_cov(samples: np.ndarray, group: np.ndarray, n_groups: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-group count, mean (G, 2) and covariance (G, 2, 2) (ddof 1; zero below two samples)."""
    n = np.bincount(group, minlength=n_groups)
    s = np.zeros((n_groups, 2))
    np.add.at(s, group, samples)
    mean = np.divide(s, n[:, None], out=np.zeros_like(s), where=n[:, None] > 0)
    dev = samples - mean[group]
    ss = np.zeros((n_groups, 2, 2))
    np.add.at(ss, group, dev[:, :, None] * dev[:, None, :])
    denom = np.maximum(n - 1, 1)[:, None, None]
    cov = np.where((n >= 2)[:, None, None], ss / denom, 0.0)
    return n, mean, cov


def learn_increments(demos: Demonstrations, letter_index: dict[str, int], centres: np.ndarray,
                     scale: np.ndarray, prior_mean: np.ndarray, prior_cov: np.ndarray,
                     flight_m: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Level 3 (eq. 3c): increments u = [R_i, tau_i + c_ij / v] / scale of every generalized letter.
    c_ij: the straight line, or ``flight_m[i, j]`` (letters' flight distances around a city's no-fly
    zones, :meth:`Demonstrations.flight_m`): the generalized letters then carry the detours.

    Returns the per-generalized-letter count, mean and covariance, and the per-letter count, mean and
    covariance of [R_i, tau_i] (the depot's increments are [0, c / v], its letter part is 0). A
    hotspot letter seen fewer than MIN_COV_SAMPLES times takes the prior's covariance (and, never
    seen, its mean); a generalized letter seen fewer times takes its letter's covariance.
    """
    n_letters = len(centres)
    speed = demos.uav.speed_mps
    map_to_letter = np.array([letter_index[h] for h in demos.map_ids], dtype=np.int64)
    lengths = demos.lengths
    kmax = demos.routes.shape[1]
    pos = np.arange(kmax + 1)
    # node sequence per example: depot, hotspots..., depot (letters), with rate/service per source
    src = np.zeros((demos.m, kmax + 1), dtype=np.int64)
    dst = np.zeros((demos.m, kmax + 1), dtype=np.int64)
    rate = np.zeros((demos.m, kmax + 1))
    serv = np.zeros((demos.m, kmax + 1))
    letters_seq = np.where(demos.routes >= 0, map_to_letter[np.maximum(demos.routes, 0)], 0)
    src[:, 1:] = letters_seq
    dst[:, :-1] = letters_seq
    rate[:, 1:] = demos.rate_mbps
    serv[:, 1:] = demos.service_s
    valid = pos[None, :] <= lengths[:, None]
    # the edge after the last hotspot goes to the depot
    dst[np.arange(demos.m), lengths] = 0
    src, dst, rate, serv = src[valid], dst[valid], rate[valid], serv[valid]
    if flight_m is None:
        flight = np.linalg.norm(centres[src] - centres[dst], axis=1) / speed
    else:
        flight = flight_m[src, dst] / speed
    u = np.column_stack([rate / scale[0], (serv + flight) / scale[1]])
    edge_n, edge_mean, edge_cov = _mean_cov(u, src * n_letters + dst, n_letters * n_letters)
    letter_part = np.column_stack([rate / scale[0], serv / scale[1]])
    letter_n, letter_mean, letter_cov = _mean_cov(letter_part, src, n_letters)
    rare = letter_n < MIN_COV_SAMPLES
    rare[0] = False
    letter_cov[rare] = prior_cov
    letter_mean[rare & (letter_n == 0)] = prior_mean
    thin = edge_n < MIN_COV_SAMPLES
    edge_cov[thin] = letter_cov[np.arange(n_letters * n_letters)[thin] // n_letters]
    return {"edge_n": edge_n.reshape(n_letters, n_letters),
            "edge_mean": edge_mean.reshape(n_letters, n_letters, 2),
            "edge_cov": edge_cov.reshape(n_letters, n_letters, 2, 2),
            "letter_n": letter_n, "letter_mean": letter_mean, "letter_cov": letter_cov}


def channel_prior(scenario: ScenarioParams, uav: UAVParams, channel: ChannelParams, scale: np.ndarray,
                  *, samples: int = 2000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Prior [R, tau] (scaled) of a hotspot never seen: mean and covariance of the channel model's
    sum-rate (eq. 1) and service time over ``samples`` hotspots with users drawn as in docs/model.md §1
    (with a demand intensity, docs/model.md §1b: each sample place's lambda drawn from the declared law,
    so the prior is the law over places, not any one place)."""
    from uavai.network.channel import hotspot_sum_rates, service_times_s
    from uavai.network.scenario import draw_users

    centres = np.zeros((samples, 2))
    rng = np.random.default_rng(seed)
    lam = None
    if scenario.demand_sigma > 0:
        sigma = scenario.demand_sigma
        lam = np.exp(sigma * np.random.default_rng([seed, 4]).standard_normal(samples) - 0.5 * sigma ** 2)
    users = draw_users(centres, rng, scenario, intensity=lam)
    if channel.los_source == "buildings":
        # a place never seen has no buildings to test: the law's mean over P_LoS is the prior (docs/city.md)
        import dataclasses

        channel = dataclasses.replace(channel, los_source="statistical")
    rate = hotspot_sum_rates(users.xy, users.hotspot, centres, uav.altitude_m, channel)
    demand = np.bincount(users.hotspot, weights=users.demand_mbit, minlength=samples)
    x = np.column_stack([rate / scale[0], service_times_s(demand, rate) / scale[1]])
    return x.mean(axis=0), np.cov(x, rowvar=False)


def demo_samples(demos: Demonstrations, letter_index: dict[str, int], scale: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(letter (S,), sample [R, tau] / scale (S, 2)) of every hotspot visit of the demonstrations."""
    map_to_letter = np.array([letter_index[h] for h in demos.map_ids], dtype=np.int64)
    ok = demos.routes >= 0
    letter = map_to_letter[demos.routes[ok]]
    x = np.column_stack([demos.rate_mbps[ok] / scale[0], demos.service_s[ok] / scale[1]])
    return letter, x


def apply_belief(world: WorldModel, belief: Any, flight_m: np.ndarray | None = None) -> WorldModel:
    """``world`` with the letters' predicted [R, tau] of ``belief``
    (:class:`uavai.learning.posterior.LetterBelief`) for every hotspot letter, and every seen
    generalized letter (i, j) of a hotspot i re-derived from it: mean [m_i, m_i,tau + c_ij / (v scale)],
    covariance the letter's (the flight time is geometry, not an estimate: the straight line, or
    ``flight_m`` (L, L), the letters' flights around a city's zones)."""
    import dataclasses

    letter_mean = world.letter_mean.copy()
    letter_cov = world.letter_cov.copy()
    letter_mean[1:] = belief.mean[1:]
    letter_cov[1:] = belief.cov[1:]
    edge_mean = world.edge_mean.copy()
    edge_cov = world.edge_cov.copy()
    ii, jj = np.nonzero(world.edge_n > 0)
    hot = ii > 0
    ii, jj = ii[hot], jj[hot]
    if flight_m is None:
        flight = np.linalg.norm(world.centres[ii] - world.centres[jj], axis=1) / world.flight_unit
    else:
        flight = flight_m[ii, jj] / world.flight_unit
    edge_mean[ii, jj, 0] = letter_mean[ii, 0]
    edge_mean[ii, jj, 1] = letter_mean[ii, 1] + flight
    edge_cov[ii, jj] = letter_cov[ii]
    meta = {**world.meta, "estimator": belief.estimator}
    return dataclasses.replace(world, letter_mean=letter_mean, letter_cov=letter_cov, edge_mean=edge_mean,
                               edge_cov=edge_cov, meta=meta)


def learn_world_model(demos: Demonstrations, *, obs_noise: float = 1e-2, prior_samples: int = 2000,
                      estimator: str = "mean") -> WorldModel:
    """Learn the M-GDBN world model (eqs. 3a-3d) from the demonstrations (paper §3.1).

    ``estimator``: how a letter's [R, tau] is estimated from its observations
    (:mod:`uavai.learning.posterior`): ``"mean"``, the sample mean (the paper's reading, the default),
    or ``"shrunk"``, the empirical-Bayes posterior that shrinks to the channel prior by the letter's
    count. The letters' sufficient statistics are :func:`world_letter_stats`."""
    from uavai.learning.posterior import check_estimator

    check_estimator(estimator)
    check_range("learn_world_model", "obs_noise", obs_noise, 0.0, None, lo_open=True)
    letters = (DEPOT_ID, *demos.map_ids)
    letter_index = {h: i for i, h in enumerate(letters)}
    depot = np.array([demos.scenario.depot_x, demos.scenario.depot_y])
    centres = np.vstack([depot[None, :], demos.map_centres])
    # scale: the largest total sum-rate and completion time of a training word
    lengths = demos.lengths
    flight_m = demos.flight_m()                   # a city map: the flights around its zones
    flights = np.zeros(demos.m)
    for m in range(demos.m):
        if flight_m is None:
            seq = np.vstack([depot, demos.map_centres[demos.routes[m, :lengths[m]]], depot])
            flights[m] = np.linalg.norm(np.diff(seq, axis=0), axis=1).sum()
        else:
            nodes = np.concatenate([[0], demos.routes[m, :lengths[m]] + 1, [0]])
            flights[m] = flight_m[nodes[:-1], nodes[1:]].sum()
    total_rate = demos.rate_mbps.sum(axis=1)
    total_time = flights / demos.uav.speed_mps + demos.service_s.sum(axis=1)
    scale = np.array([max(total_rate.max(), 1e-9), max(total_time.max(), 1e-9)])
    words, word_counts = learn_words(demos, letter_index)
    counts = learn_transitions(words, word_counts, len(letters))
    prior_mean, prior_cov = channel_prior(demos.scenario, demos.uav, demos.channel, scale,
                                          samples=prior_samples, seed=demos.seed)
    inc = learn_increments(demos, letter_index, centres, scale, prior_mean, prior_cov, flight_m)
    meta = {"demonstrations": demos.meta(), "prior_samples": prior_samples}
    world = WorldModel(letters, centres, words, word_counts, counts, inc["edge_n"], inc["edge_mean"],
                       inc["edge_cov"], inc["letter_n"], inc["letter_mean"], inc["letter_cov"],
                       prior_mean, prior_cov, scale, demos.uav.speed_mps, obs_noise, meta)
    if estimator == "mean":
        return world
    from uavai.learning.posterior import letter_belief

    stats = world_letter_stats(world, demos)
    return apply_belief(world, letter_belief(stats, prior_mean, prior_cov, estimator), flight_m)


def world_letter_stats(world: WorldModel, demos: Demonstrations) -> Any:
    """The sufficient statistics (:class:`uavai.learning.posterior.LetterStats`) of every letter's
    observations in the demonstrations, over the world model's letters."""
    from uavai.learning.posterior import LetterStats

    letter, x = demo_samples(demos, world.letter_index, world.scale)
    return LetterStats.from_samples(letter, x, world.n_letters)


def prior_only(world: WorldModel) -> WorldModel:
    """The same world model knowing no letter (every count 0): it predicts the channel prior for every
    hotspot and has no normal letter, so a planner on it is model-free (cheapest insertion and its
    local search, the deadline cut on the prior). The baseline every learned model is compared with."""
    import dataclasses

    zero = np.zeros_like(world.counts)
    return dataclasses.replace(world, counts=zero, edge_n=np.zeros_like(world.edge_n),
                               letter_n=np.zeros_like(world.letter_n),
                               meta={**world.meta, "prior_only": True})
