"""References."""

from __future__ import annotations

import numpy as np
import pytest

from controllers import ConstantReference, InvalidParameterError, QuinticReference


def test_constant_reference():
    ref = ConstantReference([1.0, 2.0])
    s = ref.sample(3.0)
    np.testing.assert_array_equal(s.q, [1.0, 2.0])
    np.testing.assert_array_equal(s.v, [0.0, 0.0])
    q, v, a = ref.sample_batch(np.linspace(0, 1, 4))
    assert q.shape == v.shape == a.shape == (4, 2)


def test_quintic_reference_derivatives_by_finite_differences():
    ref = QuinticReference([0.0, 1.0], [1.0, -1.0], duration=2.0)
    eps = 1e-6
    for t in (0.3, 1.0, 1.7):
        s = ref.sample(t)
        np.testing.assert_allclose(
            s.v, (ref.sample(t + eps).q - ref.sample(t - eps).q) / (2 * eps), atol=1e-7
        )
        np.testing.assert_allclose(
            s.a, (ref.sample(t + eps).v - ref.sample(t - eps).v) / (2 * eps), atol=1e-6
        )
    np.testing.assert_allclose(ref.sample(5.0).q, [1.0, -1.0])
    np.testing.assert_allclose(ref.sample(0.0).v, 0.0)


@pytest.mark.parametrize("q", [[], [np.nan], [1.0, np.inf]])
def test_bad_constant_reference(q):
    with pytest.raises(InvalidParameterError, match="q_ref"):
        ConstantReference(q)
