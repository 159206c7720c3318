"""The least Levenshtein distance of words to the world model's dictionary (paper eq. 6).

A word is compared with every word of the dictionary in either orientation; the least distance is
what the reference word of §3.2 minimises. Words are strings of one character per letter
(:func:`~uavai.learning.dictionary.letters_to_string`). Compiled: Myers' bit-parallel Levenshtein
distance with a lower bound that skips most dictionary words (exact); interpreted, or for words of
more than 64 letters, rapidfuzz's batched ``cdist``. Distances are remembered per world model.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from typing import Any

import numpy as np
from rapidfuzz import process
from rapidfuzz.distance import Levenshtein

from uavai.errors import ParameterError
from uavai.jit import borrow, interpreting, njit
from uavai.learning.dictionary import CHAR_BASE, letters_to_string
from uavai.learning.world_model import WorldModel

#: Whether this module's kernels are compiled.
COMPILED = not interpreting()

#: Most distances to the dictionary remembered per world model (then the memory starts afresh).
LEVENSHTEIN_CACHE_SIZE = 200_000

_levenshtein_cache: weakref.WeakKeyDictionary[WorldModel, dict[str, int]] = weakref.WeakKeyDictionary()


def levenshtein_to_dictionary(world: WorldModel, candidates: Sequence[Sequence[str]]) -> np.ndarray:
    """min over the dictionary of D_lev(candidate, word), for each candidate (either orientation).

    Words are compared as strings of one character per letter with rapidfuzz's batched ``cdist``
    (measured faster than comparing tuples of ids). A candidate may hold ids the model never saw: they
    are all one character outside the dictionary's, which gives the same distances (a distance only
    compares a candidate's letters with a word's).
    """
    if not candidates:
        return np.zeros(0, dtype=np.int64)
    index = world.letter_index
    unseen = world.n_letters
    return least_distances(world, [letters_to_string([index.get(h, unseen) for h in c]) for c in candidates])


def least_distances(world: WorldModel, fwd: list[str]) -> np.ndarray:
    """:func:`levenshtein_to_dictionary` of words given as strings (:func:`letters_to_string`).

    Each orientation's least distance is remembered per world model, so a word drawn again (by another
    planner with the same seed, or in the same batch) is not compared with the dictionary again; the
    distances are the same either way."""
    both = fwd + [s[::-1] for s in fwd]
    known = _levenshtein_cache.setdefault(world, {})
    todo = list(dict.fromkeys(s for s in both if s not in known))
    if todo:
        if len(known) + len(todo) > LEVENSHTEIN_CACHE_SIZE:
            known.clear()
            todo = list(dict.fromkeys(both))
        words = world.dictionary_strings
        if not words:
            dist: Any = [len(s) for s in todo]
        elif COMPILED and max(map(len, todo)) <= 64:
            codes = _codes(todo)
            if codes[0].size and not 0 <= codes[0].min() <= codes[0].max() <= world.n_letters:
                raise ParameterError("word distance: a letter outside the model's")   # not expected
            dist = _least_distances_pruned(_dictionary_codes(world), codes, world.n_letters + 1)
        else:
            dist = process.cdist(todo, words, scorer=Levenshtein.distance, dtype=np.int32).min(axis=1)
        known.update(zip(todo, map(int, dist), strict=True))
    best = np.array([known[s] for s in both], dtype=np.int64)
    n = len(fwd)
    return np.minimum(best[:n], best[n:])


_dictionary_code_cache: weakref.WeakKeyDictionary[WorldModel, tuple[np.ndarray, ...]] = (
    weakref.WeakKeyDictionary())


def _codes(strings: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """(S, width) letter indices of words written by :func:`letters_to_string` (padded), and lengths."""
    lengths = np.array([len(x) for x in strings], dtype=np.int64)
    out = np.zeros((len(strings), max(int(lengths.max(initial=0)), 1)), dtype=np.int64)
    for i, x in enumerate(strings):
        out[i, :len(x)] = np.frombuffer(x.encode("utf-32-le"), dtype="<u4").astype(np.int64) - CHAR_BASE
    return out, lengths


def _dictionary_codes(world: WorldModel) -> tuple[np.ndarray, ...]:
    """The dictionary's words as letter indices and lengths (:func:`_codes`), and each word's set of
    letters as bits (64 letters per uint64), for :func:`_least_distances_pruned`; once per model."""
    if world not in _dictionary_code_cache:
        words, lengths = _codes(world.dictionary_strings)
        chunks = (world.n_letters + 1 + 63) // 64
        bits = np.zeros((len(words), chunks), dtype=np.uint64)
        for j in range(words.shape[1]):
            live = j < lengths
            np.bitwise_or.at(bits, (np.flatnonzero(live), words[live, j] // 64),
                             np.left_shift(np.uint64(1), (words[live, j] % 64).astype(np.uint64)))
        _dictionary_code_cache[world] = (words, lengths, bits)
    return _dictionary_code_cache[world]


@njit(cache=True, inline="always")
def _popcount(x: np.uint64) -> int:
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return int((x * np.uint64(0x0101010101010101)) >> np.uint64(56))


@njit(cache=True)
def _levenshtein_bits(peq: np.ndarray, m: int, text: np.ndarray, n: int) -> int:
    """D_lev(pattern, text) for a pattern of 1 <= m <= 64 letters given by its match masks ``peq``
    (bit i of peq[c] set when pattern[i] == c): Myers' bit-parallel algorithm (Hyyro's form)."""
    one = np.uint64(1)
    top = one << np.uint64(m - 1)
    pv = ~np.uint64(0)
    mv = np.uint64(0)
    score = m
    for j in range(n):
        eq = peq[text[j]]
        xv = eq | mv
        xh = (((eq & pv) + pv) ^ pv) | eq
        ph = mv | ~(xh | pv)
        mh = pv & xh
        if ph & top:
            score += 1
        elif mh & top:
            score -= 1
        ph = (ph << one) | one
        mh = mh << one
        pv = mh | ~(xv | ph)
        mv = ph & xv
    return score


@njit(cache=True)
def _least_distances_pruned(dictionary: tuple[np.ndarray, np.ndarray, np.ndarray],
                            candidates: tuple[np.ndarray, np.ndarray], n_symbols: int) -> np.ndarray:
    """min over the dictionary words of D_lev(candidate, word) for each candidate (<= 64 letters).

    A word is compared only when its lower bound max(|c|, |w|) - (letters of w found in c) is below
    the least distance so far: a match pairs equal letters and a word's letters are distinct, so an
    alignment has at most that many matches and costs at least the longer length minus them. The
    scan stops once the least distance is ||c| - |w|| for the word lengths of the dictionary, which
    no word can beat. The minimum is exact; most words are never compared. The work is
    :func:`_least_distances_run`'s, on the arrays allocated here."""
    words, wlen, bits = dictionary
    cands, clen = candidates
    out = np.empty(len(clen), dtype=np.int64)
    peq = np.zeros(n_symbols, dtype=np.uint64)
    mask = np.zeros(bits.shape[1], dtype=np.uint64)
    _least_distances_run(words, wlen, bits, cands, clen, out, peq, mask)
    return out


@njit(cache=True)
def _least_distances_run(words: np.ndarray, wlen: np.ndarray, bits: np.ndarray, cands: np.ndarray,
                         clen: np.ndarray, out: np.ndarray, peq: np.ndarray, mask: np.ndarray) -> None:
    """:func:`_least_distances_pruned` into ``out`` with its scratch ``peq`` (zero) and ``mask`` (zero),
    every array borrowed (:func:`uavai.jit.borrow`: the caller holds them for the whole call), so that
    the views ``words[w]`` and the calls of :func:`_levenshtein_bits` count no references."""
    words, wlen, bits, cands, clen = borrow(words), borrow(wlen), borrow(bits), borrow(cands), borrow(clen)
    out, peq, mask = borrow(out), borrow(peq), borrow(mask)
    chunks = bits.shape[1]
    lo_len, hi_len = wlen.min(), wlen.max()
    for s in range(len(clen)):
        m = clen[s]
        for t in range(m):
            c = cands[s, t]
            peq[c] |= np.uint64(1) << np.uint64(t)
            mask[c // 64] |= np.uint64(1) << np.uint64(c % 64)
        floor = lo_len - m if m < lo_len else (m - hi_len if m > hi_len else 0)
        best = 1 << 62
        for w in range(len(wlen)):
            n = wlen[w]
            found = 0
            for q in range(chunks):
                found += _popcount(bits[w, q] & mask[q])
            if max(m, n) - found >= best:
                continue
            d = n if m == 0 else _levenshtein_bits(peq, m, words[w], n)
            if d < best:
                best = d
                if best <= floor:
                    break
        out[s] = best
        for t in range(m):
            peq[cands[s, t]] = np.uint64(0)
        mask[:] = np.uint64(0)


def warm_up() -> None:
    """Load this module's compiled kernels on a tiny dictionary (nothing to do when interpreted)."""
    if COMPILED:
        words = _codes([letters_to_string([1, 2])])
        _least_distances_pruned((*words, np.full((1, 1), 6, dtype=np.uint64)),
                                _codes([letters_to_string([2, 1])]), 3)


__all__ = ["LEVENSHTEIN_CACHE_SIZE", "least_distances", "levenshtein_to_dictionary", "warm_up"]
