"""References."""

from __future__ import annotations

import numpy as np
import pytest
from twolink_pin.controllers import (
    ConstantReference,
    InvalidParameterError,
    QuinticReference,
    RampReference,
    SineReference,
    WithoutFeedforward,
)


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


# ------------------------------------------------------- moving references
FD_STEP = 1e-6
# Central differences with a 1e-6 s step on these smooth references.
FD_ATOL = 1e-6
TIMES = np.array([0.0, 0.13, 0.5, 1.0, 1.7, 2.0, 3.3])


def assert_batch_equals_samples(ref):
    q, v, a = ref.sample_batch(TIMES)
    for i, t in enumerate(TIMES):
        s = ref.sample(float(t))
        np.testing.assert_allclose(q[i], s.q, rtol=0, atol=1e-15)
        np.testing.assert_allclose(v[i], s.v, rtol=0, atol=1e-15)
        np.testing.assert_allclose(a[i], s.a, rtol=0, atol=1e-15)


def assert_derivatives(ref, times):
    for t in times:
        s, before, after = ref.sample(t), ref.sample(t - FD_STEP), ref.sample(t + FD_STEP)
        np.testing.assert_allclose(s.v, (after.q - before.q) / (2 * FD_STEP), atol=FD_ATOL)
        np.testing.assert_allclose(s.a, (after.v - before.v) / (2 * FD_STEP), atol=FD_ATOL)


def test_ramp_reference():
    ref = RampReference([0.1, -0.2], [0.5, -1.0], start_time=1.0)
    s = ref.sample(0.5)
    np.testing.assert_array_equal(s.q, [0.1, -0.2])
    np.testing.assert_array_equal(s.v, 0.0)
    s = ref.sample(3.0)
    np.testing.assert_allclose(s.q, [0.1 + 0.5 * 2.0, -0.2 - 1.0 * 2.0], atol=1e-15)
    np.testing.assert_array_equal(s.v, [0.5, -1.0])
    np.testing.assert_array_equal(s.a, 0.0)
    assert_derivatives(ref, [0.5, 1.7, 3.3])
    assert_batch_equals_samples(ref)
    # One velocity for every joint.
    np.testing.assert_array_equal(RampReference([0.0, 0.0], 2.0).sample(1.0).q, [2.0, 2.0])


def test_sine_reference():
    ref = SineReference([0.3, -0.2], [0.5, 0.4], [0.4, 0.7], phase=[0.0, 1.0])
    t = 0.8
    w = 2 * np.pi * np.array([0.4, 0.7])
    s = ref.sample(t)
    np.testing.assert_allclose(s.q, [0.3, -0.2] + np.array([0.5, 0.4]) * np.sin(w * t + [0, 1]))
    assert_derivatives(ref, [0.13, 0.8, 2.0])
    assert_batch_equals_samples(ref)
    np.testing.assert_array_equal(SineReference([1.0, 2.0], 0.0, 1.0).sample(0.3).q, [1.0, 2.0])


def test_without_feedforward_keeps_the_position_only():
    sine = SineReference([0.3, -0.2], 0.5, 0.4)
    ref = WithoutFeedforward(sine)
    for t in TIMES:
        s, inner = ref.sample(float(t)), sine.sample(float(t))
        np.testing.assert_array_equal(s.q, inner.q)
        np.testing.assert_array_equal(s.v, 0.0)
        np.testing.assert_array_equal(s.a, 0.0)
    assert_batch_equals_samples(ref)
    assert "SineReference" in repr(ref)


def test_quintic_batch_equals_samples():
    assert_batch_equals_samples(QuinticReference([0.0, 1.0], [1.0, -1.0], duration=2.0))


@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: RampReference([0.0, 0.0], [1.0, 2.0, 3.0]), "velocity"),
        (lambda: RampReference([0.0, np.nan], 1.0), "q_start"),
        (lambda: RampReference([0.0], 1.0, start_time=-1.0), "start_time"),
        (lambda: RampReference([0.0], np.inf), "velocity"),
        (lambda: SineReference([0.0, 0.0], 0.1, 0.0), "frequency"),
        (lambda: SineReference([0.0, 0.0], 0.1, -1.0), "frequency"),
        (lambda: SineReference([0.0, 0.0], [0.1, 0.2, 0.3], 1.0), "amplitude"),
        (lambda: SineReference([], 0.1, 1.0), "center"),
        (lambda: SineReference([0.0], 0.1, 1.0, phase=np.nan), "phase"),
        (lambda: WithoutFeedforward([0.0, 1.0]), "reference"),
    ],
)
def test_bad_moving_references(build, name):
    with pytest.raises(InvalidParameterError, match=name):
        build()
