"""StepLog: one row a control step in arrays that grow by doubling."""

from __future__ import annotations

import numpy as np
from twolink_pin.controllers.step_log import INITIAL_ROWS, StepLog


def test_rows_past_the_first_allocation_are_kept_in_order():
    log = StepLog(3)
    count = 2 * INITIAL_ROWS + 5
    for k in range(count):
        log.append(k * 1e-3, [k, -k, 0.5 * k] if k % 2 else float(k))  # a scalar fills the row
    assert log.count == count
    np.testing.assert_array_equal(log.times, np.arange(count) * 1e-3)
    expected = np.array([[k, -k, 0.5 * k] if k % 2 else [k, k, k] for k in range(count)])
    np.testing.assert_array_equal(log.rows, expected)


def test_reads_are_copies_and_clear_forgets():
    log = StepLog(2)
    row = np.array([1.0, 2.0])
    log.append(0.0, row)
    row[0] = 9.0  # the log holds the values appended, not the array
    rows = log.rows
    rows[0, 1] = 7.0
    np.testing.assert_array_equal(log.rows, [[1.0, 2.0]])
    log.clear()
    assert log.count == 0 and log.rows.shape == (0, 2) and log.times.shape == (0,)
