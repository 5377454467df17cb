"""The example scenarios of integral action: each loads, and the mismatch one says what the
README says (the paper's laws stop short, PID and LQI reach the target)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from twolink_pin.studies.runner import run_scenario
from twolink_pin.studies.scenario import load_scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
#: Where every law without integral action stops on a 50 % heavier second link (README).
SHORT_BY = np.array([-0.2010, 0.3453])
#: The steady-state error that integral action must reach there.
OFFSET_ATOL = 1e-4


@pytest.mark.parametrize(
    "name", ["robust_mismatch", "robust_payload", "robust_friction", "robust_robustness"]
)
def test_scenarios_hold_the_new_laws_beside_the_papers(name):
    scenario = load_scenario(EXAMPLES / f"{name}.toml")
    kinds = [spec.kind for spec in scenario.controllers]
    assert kinds[:2] == ["mpc", "lq"]
    assert {"pid", "lqi"} <= set(kinds)


def test_mismatch_integral_action_reaches_the_target_where_the_paper_stops_short():
    scenario = load_scenario(EXAMPLES / "robust_mismatch.toml")
    keep = tuple(s for s in scenario.controllers if s.kind in ("mpc", "pid"))
    shorter = scenario.replace("simulation.duration", 6.0)  # PID is within 1e-4 rad by 4.5 s
    runs = run_scenario(dataclasses.replace(shorter, controllers=keep)).runs
    final = {run.spec.kind: run.trajectory.error[-1] for run in runs}
    np.testing.assert_allclose(final["mpc"], SHORT_BY, atol=5e-5)
    np.testing.assert_allclose(final["pid"], 0.0, atol=OFFSET_ATOL)
