"""The word rows of a model file are checked all at once with the same verdicts and messages as one
word at a time (the first bad word's first broken rule)."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.learning.model_checks import _check_word_rows


def one_at_a_time(words: np.ndarray) -> str | None:
    """The rules word by word (an independent statement of them); the error message or None."""
    for k, row in enumerate(words):
        pad = np.flatnonzero(row < 0)
        length = int(pad[0]) if len(pad) else len(row)
        body = row[:length]
        if np.any(row[length:] >= 0):
            return f"word {k}: padding (-1) inside the word"
        if length < 2 or body[0] != 0 or body[-1] != 0:
            return f"word {k}: must start and end at the depot (letter 0)"
        inner = body[1:-1]
        if np.any(inner == 0) or len(np.unique(inner)) != len(inner):
            return f"word {k}: the depot or a letter repeated inside the word"
    return None


def _words(rng: np.random.Generator, n_words: int, width: int) -> np.ndarray:
    out = np.full((n_words, width), -1, dtype=np.int64)
    for k in range(n_words):
        m = int(rng.integers(0, width - 1))
        out[k, 1:m + 1] = rng.choice(np.arange(1, 30), size=m, replace=False)
        out[k, 0] = out[k, m + 1] = 0
    return out


def test_same_verdicts_as_one_word_at_a_time() -> None:
    rng = np.random.default_rng(11)
    seen = set()
    for trial in range(400):
        words = _words(rng, int(rng.integers(1, 8)), int(rng.integers(2, 9)))
        if trial % 4:                              # break one entry (or two) somewhere
            for _ in range(int(rng.integers(1, 3))):
                k, j = int(rng.integers(len(words))), int(rng.integers(words.shape[1]))
                words[k, j] = int(rng.choice([-1, 0, 1, 2, int(words[k].max()), 5]))
        expect = one_at_a_time(words)
        seen.add(None if expect is None else expect.split(": ", 1)[1])
        if expect is None:
            _check_word_rows(words)
        else:
            with pytest.raises(ValueError) as err:
                _check_word_rows(words)
            assert str(err.value) == expect
    assert len(seen) == 4                          # valid rows and each of the three messages occurred
