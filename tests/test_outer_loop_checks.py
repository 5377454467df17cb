"""The outer loop's parameter check: one float takes Python's comparisons, with the same
verdict and value as the array checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from twolink_pin.controllers.exceptions import InvalidParameterError
from twolink_pin.controllers.outer_loop import RANGE_RTOL, positive_array

LOW, HIGH = 0.01, 100.0

VALUES = [
    3.5, 1, 0, 0.0, -0.0, -1.0, 5e-324, 1e308, math.inf, -math.inf, math.nan,
    LOW, HIGH, LOW * (1 - RANGE_RTOL), HIGH * (1 + RANGE_RTOL),
    LOW * (1 - 2 * RANGE_RTOL), HIGH * (1 + 2 * RANGE_RTOL), 2**53, 2**53 + 1, 10**400,
    True, np.float64(2.5), np.float32(2.5), np.float64("nan"),
]  # fmt: skip


def _verdict(value, **bounds):
    try:
        return "ok", positive_array("w0", value, "rad/s", **bounds)
    except InvalidParameterError as error:
        return type(error).__name__, str(error)


@pytest.mark.parametrize("bounds", [{}, {"allow_zero": True}, {"low": LOW, "high": HIGH}])
@pytest.mark.parametrize("value", VALUES, ids=repr)
def test_one_number_gives_what_the_array_checks_give(value, bounds):
    """The 0-d array of the same number never takes the float checks; a refusal is made
    by the array checks in both cases (the message names the parameter)."""
    fast, plain = _verdict(value, **bounds), _verdict(np.asarray(value, dtype=object), **bounds)
    assert fast[0] == plain[0]
    if fast[0] == "ok":
        assert type(fast[1]) is np.ndarray and fast[1].shape == () and fast[1].dtype == float
        assert fast[1].tobytes() == plain[1].tobytes()
    else:
        assert fast[1].startswith("w0 = "), fast[1]
