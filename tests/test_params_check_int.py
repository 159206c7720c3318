"""check_int: the one integer check behind every count and seed argument."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import ParameterError, ScenarioError
from uavai.params import check_int


def test_check_int_accepts_and_returns_python_ints() -> None:
    assert check_int("seed:", 0) == 0
    assert check_int("examples:", 5, 1) == 5
    assert type(check_int("seed:", np.int64(3), numpy=True)) is int


@pytest.mark.parametrize("value", [-1, True, 2.0, "3", None, np.int64(3)])
def test_check_int_refuses_with_the_callers_prefix(value) -> None:
    with pytest.raises(ParameterError, match=r"^ain: max_kicks expected an integer >= 0, got "):
        check_int("ain: max_kicks", value)


def test_check_int_lower_bound_and_error_class() -> None:
    with pytest.raises(ScenarioError, match=r"^appear: expected an integer >= 1, got 0$"):
        check_int("appear:", 0, 1, error=ScenarioError, numpy=True)
