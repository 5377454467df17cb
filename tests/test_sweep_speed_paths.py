"""What makes a sweep fast computes what the plain paths compute.

- The lock-step batch's output torques come from the traced RNEA on column
  layouts (:meth:`BatchInverseDynamics.columns`): the numbers of its row form and
  of ``pin.rnea``, state by state (bit for bit on the paper's arm).
- A batch without samples keeps each variant's metrics and final error, equal to
  those of the batch with samples and of the plain path (fast paths off).
- Variants are post-processed a few at a time: the chunk changes no number.
- Chunks are handed out longest first (zero-order-hold rows before batched ones),
  and the order changes no result.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from twolink_pin import SimulationOptions, fast_paths, load_robot, load_two_link
from twolink_pin.models.batch_dynamics import BatchInverseDynamics
from twolink_pin.simulation.batch import BatchResult, simulate_batch
from twolink_pin.simulation.batch_metrics import BatchMetrics
from twolink_pin.studies.controller_specs import MPCSpec
from twolink_pin.studies.grid import Grid
from twolink_pin.studies.scenario import ReferenceSection, RobotSection, Scenario, SimulationSection
from twolink_pin.studies.specs_robust import PIDSpec
from twolink_pin.studies.sweep import ChunkTask, chunk_rows, sweep, validate_values
from twolink_pin.studies.sweep_results import metric_columns
from twolink_pin.studies.sweep_schedule import chunk_seconds, longest_first

#: The traced RNEA against Pinocchio on a 6-joint arm (products in another order).
RNEA_RTOL = 1e-12
Q0 = np.array([-np.pi / 2, np.pi / 2])
Q_REF = np.array([np.pi / 2, -np.pi / 2])
OPTIONS = SimulationOptions(duration=1.0, output_dt=1e-3, record_ee=False)


def random_states(robot, n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    q = np.array([pin.randomConfiguration(robot.model) for _ in range(n)])
    return q, rng.normal(size=(n, robot.nv)), rng.normal(size=(n, robot.nv))


@pytest.mark.parametrize("name", ["two_link", "ur5"])
def test_traced_rnea_on_columns_equals_its_row_form_bit_for_bit(name):
    robot = load_robot(name)
    traced = BatchInverseDynamics(robot.model)
    q, v, a = random_states(robot, 3 * traced.chunk + 7)  # several passes and a remainder
    by_columns = traced.columns(np.ascontiguousarray(q.T), np.ascontiguousarray(v.T),
                                np.ascontiguousarray(a.T))  # fmt: skip
    np.testing.assert_array_equal(by_columns, traced(q, v, a).T)
    data = robot.model.createData()
    expected = np.array([pin.rnea(robot.model, data, *s) for s in zip(q, v, a)])
    scale = np.abs(expected).max()
    np.testing.assert_allclose(by_columns.T, expected, rtol=0, atol=RNEA_RTOL * scale)


def gains(n: int):
    w0 = np.linspace(1.0, 8.0, n)
    return np.repeat((w0**2)[:, None], 2, 1), np.repeat((1.8 * w0)[:, None], 2, 1)


def test_batch_output_torques_equal_pin_rnea_at_the_samples_bit_for_bit():
    robot = load_two_link(gravity=10.0)
    k1, k2 = gains(4)
    result = simulate_batch(robot, (k1, k2), Q_REF, Q0, options=OPTIONS, torque_limits=1e6)
    data = robot.model.createData()
    for i in range(len(result)):
        v_cmd = result.v_cmd[i]
        expected = np.array(
            [
                pin.rnea(robot.model, data, q, v, a)
                for q, v, a in zip(result.q[i], result.v[i], v_cmd)
            ]
        )
        np.testing.assert_array_equal(result.tau[i], expected)


def assert_same_metrics(a: BatchMetrics, b: BatchMetrics, **tolerance) -> None:
    for name in BatchMetrics.names():
        if tolerance:
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), **tolerance)
        else:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_a_batch_without_samples_keeps_metrics_and_final_error():
    robot = load_two_link(gravity=10.0)
    k1, k2 = gains(5)
    k1[2], k2[2] = -400.0, -40.0  # an unstable variant: diverges, NaN rows
    full = simulate_batch(robot, (k1, k2), Q_REF, Q0, options=OPTIONS)
    bare = simulate_batch(robot, (k1, k2), Q_REF, Q0, options=OPTIONS, samples=False)
    assert bare.q is None and bare.tau is None and bare.law is None
    assert full.status == bare.status and "diverged" in full.status
    assert_same_metrics(full.metrics, bare.metrics)
    np.testing.assert_array_equal(bare.final_error, full.final_error)
    ok = np.array(full.ok)
    np.testing.assert_array_equal(full.final_error[ok], full.error[ok, -1])
    assert np.isnan(full.final_error[~ok]).all()


@pytest.mark.parametrize("chunk", [1, 3, 64])
def test_the_post_processing_chunk_changes_no_number(monkeypatch, chunk):
    """Variants are post-processed a few at a time (for the cache); each one's
    samples, torques and metrics are the same bits whatever the chunk."""
    from twolink_pin.simulation import batch

    robot = load_two_link(gravity=10.0)
    k1, k2 = gains(7)
    reference = simulate_batch(robot, (k1, k2), Q_REF, Q0, options=OPTIONS, torque_limits=100.0)
    monkeypatch.setattr(batch, "CHUNK_VARIANTS", chunk)
    other = simulate_batch(robot, (k1, k2), Q_REF, Q0, options=OPTIONS, torque_limits=100.0)
    assert_same_metrics(reference.metrics, other.metrics)
    for name in ("q", "v", "tau", "final_error"):
        np.testing.assert_array_equal(getattr(other, name), getattr(reference, name))


def test_the_plain_path_gives_the_same_final_error():
    robot = load_two_link(gravity=10.0)
    k1, k2 = gains(3)
    fast = simulate_batch(robot, (k1, k2), Q_REF, Q0, options=OPTIONS, samples=False)
    with fast_paths.disabled():
        plain = simulate_batch(robot, (k1, k2), Q_REF, Q0, options=OPTIONS, samples=False)
    assert isinstance(plain, BatchResult)
    np.testing.assert_allclose(plain.final_error, fast.final_error, rtol=0, atol=1e-6)
    assert_same_metrics(plain.metrics, fast.metrics, rtol=1e-4, atol=1e-6)


def mixed_scenario(duration: float = 0.3) -> Scenario:
    return Scenario(
        robot=RobotSection(name="two_link", gravity=10.0),
        reference=ReferenceSection(q0=tuple(Q0), target=tuple(Q_REF)),
        simulation=SimulationSection(duration=duration),
        controllers=(MPCSpec(label="MPC"), PIDSpec(label="PID", w0=2.0, zeta=0.9)),
    )


def tasks_of(scenario: Scenario, axes: list[str]) -> list[ChunkTask]:
    grid = Grid.parse(axes)
    checked = validate_values(scenario, grid)
    return [
        ChunkTask(scenario, c, tuple({k: checked[k] for r in c for k in r.values}.items()),
                  metric_columns(2))
        for c in chunk_rows(grid.plan(scenario, yes=False))
    ]  # fmt: skip


def test_zero_order_hold_chunks_are_handed_out_first():
    tasks = tasks_of(mixed_scenario(5.0), ["controllers.MPC.w0=1:8:0.1"])
    order = longest_first(tasks)
    assert tasks[order[0]].rows[0].controller == "PID"  # 5000 periods of 1 ms, alone
    assert [tasks[k].rows[0].controller for k in order[1:]] == ["MPC"] * (len(tasks) - 1)
    costs = [chunk_seconds(tasks[k]) for k in order]
    assert costs == sorted(costs, reverse=True)
    assert sorted(order) == list(range(len(tasks)))  # every chunk, once


def test_the_order_changes_no_result(tmp_path):
    scenario = mixed_scenario()
    axes = ["controllers.MPC.w0=1:8:0.1"]  # 71 MPC rows in 3 chunks, the PID last in the grid
    one = sweep(scenario, axes, jobs=1, out=tmp_path / "one", progress=False)
    two = sweep(scenario, axes, jobs=2, out=tmp_path / "two", progress=False)
    assert (tmp_path / "one" / "results.csv").read_bytes() == (
        tmp_path / "two" / "results.csv"
    ).read_bytes()
    assert [r.id for r in one.rows] == [r.id for r in two.rows] == list(range(len(one.rows)))


def test_values_are_checked_where_rows_use_them_with_the_same_outcome():
    """The parent checks an axis only until one value holds; a row's values are checked
    where it is made, to the typed value or the reason the eager check gives."""
    from twolink_pin.studies.sweep_variants import (
        Invalid,
        Unchecked,
        check_axes,
        checked_value,
        resolve,
    )

    scenario = mixed_scenario()
    grid = Grid.parse(["controllers.MPC.w0=-1,2,3", "controllers.MPC.zeta=0.9,0.5"])
    values = validate_values(scenario, grid)
    check_axes(scenario, grid, values)
    w0 = [values[("controllers.MPC.w0", v)][1] for v in (-1, 2, 3)]
    assert isinstance(w0[0], Invalid) and w0[1] == 2.0 and isinstance(w0[2], Unchecked)
    assert isinstance(values[("controllers.MPC.zeta", 0.5)][1], Unchecked)
    for key in values:
        path, typed = resolve(scenario, values, key)
        assert typed == checked_value(scenario, key[0], path, key[1])  # Invalid compares by reason
    assert isinstance(values[("controllers.MPC.zeta", 0.5)][1], Invalid)  # kept once checked
    rows = sweep(scenario, grid, jobs=1, progress=False).rows
    reasons = {r.values: r.reason for r in rows if r.controller == "MPC"}
    assert reasons[(("controllers.MPC.w0", 3), ("controllers.MPC.zeta", 0.5))] == (
        values[("controllers.MPC.zeta", 0.5)][1].reason
    )


def test_an_axis_of_refused_values_is_still_refused_up_front():
    from twolink_pin.exceptions import ParameterError
    from twolink_pin.studies.sweep_variants import check_axes

    scenario = mixed_scenario()
    grid = Grid.parse(["controllers.MPC.w0=-1,-2"])
    with pytest.raises(ParameterError, match="controllers.MPC.w0"):
        check_axes(scenario, grid, validate_values(scenario, grid))
