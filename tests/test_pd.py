"""PD outer loop (Eqs. 11-12) and gain validation shared by all outer loops."""

from __future__ import annotations

import numpy as np
import pytest
from twolink_pin.controllers import PD, DimensionError, InvalidParameterError


def test_law_with_reference_velocity_and_feedforward():
    pd = PD(kp=[4.0, 9.0], kd=[1.0, 2.0])
    e, de, a = np.array([0.1, -0.2]), np.array([0.5, 0.5]), np.array([1.0, -1.0])
    np.testing.assert_allclose(
        pd.synthetic_control(e, de, a), a + [0.4, -1.8] + [0.5, 1.0], rtol=1e-15
    )


def test_from_natural_frequency():
    pd = PD.from_natural_frequency(w0=2.0, zeta=0.5)
    np.testing.assert_allclose([pd.kp, pd.kd], [4.0, 2.0], rtol=1e-15)


def test_batch_rows():
    pd = PD(kp=[1.0, 2.0], kd=0.5)
    e = np.arange(6.0).reshape(3, 2)
    v = pd.synthetic_control(e, np.zeros((3, 2)), np.zeros((3, 2)))
    np.testing.assert_allclose(v, e * [1.0, 2.0], rtol=1e-15)


def test_per_joint_size_must_match():
    with pytest.raises(DimensionError, match="k1 has 3 values, expected 2"):
        PD(kp=[1.0, 2.0, 3.0], kd=1.0).gains(2)


@pytest.mark.parametrize("kp", [0.0, -1.0, float("inf"), [1.0, float("nan")], "abc", [[1.0]]])
def test_bad_gains(kp):
    with pytest.raises(InvalidParameterError, match="kp"):
        PD(kp=kp, kd=1.0)


def test_labels_and_gain_ranges():
    assert PD(kp=12.25, kd=6.3).label == "PD (kp = 12.25, kd = 6.3)"
    assert PD.from_natural_frequency(3.5).label == "PD (w0 = 3.5, \u03b6 = 1)"
    with pytest.raises(InvalidParameterError, match=r"^kd = .*\(0, 20000\]"):
        PD(kp=1.0, kd=1e5)
    with pytest.raises(InvalidParameterError, match=r"^zeta, w0 = .*k2 = 2e\+05"):
        PD.from_natural_frequency(1e4, zeta=10.0)
