"""Vectorized metrics equal ``step_metrics`` run by run, on synthetic trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_pin import ParameterError, Trajectory, step_metrics
from twolink_pin.simulation.batch_metrics import BatchMetrics, batch_step_metrics

# Same formulas, other summation order: rounding only.
RTOL = 1e-12
ATOL = 1e-12


def synthetic_runs(seed: int = 3):
    """Runs that settle, overshoot, never settle, never leave the band, have a zero step."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 4.0, 801)
    errors, taus, vs = [], [], []
    for k in range(7):
        e0 = rng.uniform(-3, 3, size=2)
        rate, freq = rng.uniform(0.5, 4.0, size=2), rng.uniform(0.5, 3.0, size=2)
        e = e0 * np.exp(-rate * t[:, None]) * np.cos(freq * t[:, None])
        if k == 1:
            e[:, 0] = 0.2 * np.cos(t)  # never settles (outside the band at the end)
        if k == 2:
            e[:, 1] = 0.01 * np.sin(5 * t)  # never leaves the band
        if k == 3:
            e[:, 0] = 0.0  # zero step: no overshoot percentage
        errors.append(e)
        taus.append(rng.normal(scale=20.0, size=(t.size, 2)))
        vs.append(np.gradient(-e, t, axis=0))
    return t, np.array(errors), np.array(taus), np.array(vs)


def as_dict(m):
    return {k: v for k, v in m.as_dict().items() if isinstance(v, list)}


@pytest.mark.parametrize("limits", [None, [50.0, np.inf]], ids=["no-limits", "limits"])
def test_each_row_equals_step_metrics(limits):
    t, error, tau, v = synthetic_runs()
    batch = batch_step_metrics(t, error, tau, v, band=0.05, torque_limits=limits)
    assert len(batch) == len(error)
    seen_none = set()
    for i in range(len(error)):
        q = np.zeros((len(t), 2))
        traj = Trajectory(
            t=t,
            q=q,
            v=v[i],
            tau=tau[i],
            v_cmd=np.zeros_like(q),
            q_ref=error[i],
            ee=np.zeros((len(t), 3)),
        )
        want = as_dict(step_metrics(traj, band=0.05, torque_limits=limits))
        got = as_dict(batch.row(i))
        for key, values in want.items():
            for a, b in zip(got[key], values):
                if b is None:
                    seen_none.add(key)
                    assert a is None, (i, key)
                else:
                    np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL, err_msg=f"{i} {key}")
    assert {"settling_time", "overshoot_pct_of_step"} <= seen_none
    if limits is None:
        assert "peak_torque_fraction" in seen_none


def test_take_and_concatenate_keep_rows():
    t, error, tau, v = synthetic_runs()
    batch = batch_step_metrics(t, error, tau, v)
    parts = [batch.take(np.arange(0, 3)), batch.take(np.arange(3, len(error)))]
    joined = BatchMetrics.concatenate(parts)
    for name in BatchMetrics.names():
        np.testing.assert_array_equal(getattr(joined, name), getattr(batch, name))


def test_bad_band_is_refused():
    t, error, tau, v = synthetic_runs()
    with pytest.raises(ParameterError, match="settling_band"):
        batch_step_metrics(t, error, tau, v, band=0.0)
