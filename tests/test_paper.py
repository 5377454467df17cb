"""Every entry of Tables 1 and 2 against the paper, and against closed forms.

Our runs are accurate (rtol = atol = 1e-6; a second integrator agrees to 1e-5,
see test_simulator.py), so the tolerances below measure the *paper's*
deviations. Each is the smallest round number that every entry of its column
meets, and the reason is written beside it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from twolink_pin.studies.paper import reproduce_table1, reproduce_table2

# Per-entry tolerances: (joint 1, joint 2) for each quantity of each row, the
# smallest of 0.005 / 0.01 / 0.02 / 0.05 / 0.1 / 0.2 / 0.3 / 0.5 / 1 that the
# entry meets. The paper prints 2 decimals, so 0.005 is its rounding. Larger ones:
#  - torques (N m): the paper's own integration (not stated). Our simulator,
#    scipy's DOP853 at 1e-11 on the closed-form model and RK4 at 1 kHz agree to
#    0.01 (test_simulator.py), so these are the paper's residues: LQ R = 1/150
#    max tau2 22.27 against 21.48 (3.7 %), R = 1/200 max tau2 25.72 against 25.03
#    (2.8 %), R = 1/100 max tau2 18.19 against 17.80 (2.2 %), R = 1 max tau2 1.82
#    against 1.76 (3.3 %), MPC w0 = 2 max tau2 5.74 against 5.64 (1.7 %); minima
#    up to 0.8 % (R = 1/200 min tau1 -49.59 against -49.19).
#  - max tau1 of w0 = 4 (0.05): the torque at t = 0 is exactly 2 pi k1 + 20 =
#    120.53, the paper prints 120.49.
#  - settling (s): w0 = 3.5 is printed "1.4" (one decimal) for 1.3855; w0 = 1 is
#    4.849 against 4.86.
TOLERANCES = {
    "MPC w0=1": {
        "tau_min": (0.005, 0.01),
        "tau_max": (0.005, 0.005),
        "settling_time": (0.02, 0.02),
    },
    "MPC w0=2": {"tau_min": (0.02, 0.05), "tau_max": (0.01, 0.1), "settling_time": (0.005, 0.005)},
    "MPC w0=3.5": {"tau_min": (0.2, 0.1), "tau_max": (0.005, 0.05), "settling_time": (0.02, 0.02)},
    "MPC w0=4": {"tau_min": (0.1, 0.05), "tau_max": (0.05, 0.05), "settling_time": (0.01, 0.01)},
    "LQ R=1": {"tau_min": (0.005, 0.02), "tau_max": (0.005, 0.1), "settling_time": (0.005, 0.005)},
    "LQ R=1/100": {
        "tau_min": (0.3, 0.05),
        "tau_max": (0.005, 0.5),
        "settling_time": (0.005, 0.005),
    },
    "LQ R=1/150": {"tau_min": (0.2, 0.3), "tau_max": (0.005, 1.0), "settling_time": (0.01, 0.01)},
    "LQ R=1/200": {"tau_min": (0.5, 0.3), "tau_max": (0.01, 1.0), "settling_time": (0.01, 0.01)},
}
# Overshoot [rad] = D / 100. MPC rows print "0.5" for 0.00479 (rounding: 0.0005);
# LQ rows print 13.56 for pi e^-pi = 0.13576 (the paper is 1.6e-4 low).
OVERSHOOT_ATOL = {"MPC": 5e-4, "LQ": 2e-4}
IDS = list(TOLERANCES)
EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
#: Section 5's PID: its torque at t = 0 is the MPC's (same kp); the peak of tau2 comes
#: later and differs by 1.5 N m (19.05 against 17.57), so only tau1 is equal.
PID_TORQUE_ATOL = 1e-6
#: Settling times are read from 1-ms output samples.
SETTLING_ATOL = 1e-3


@pytest.fixture(scope="module")
def rows():
    rows = reproduce_table1() + reproduce_table2()
    assert [r.trajectory.label for r in rows] == IDS  # the tolerance table's order
    return rows


@pytest.mark.parametrize("quantity", ["tau_min", "tau_max", "settling_time"])
@pytest.mark.parametrize("i", range(8), ids=IDS)
def test_entry_against_the_paper(rows, i, quantity):
    ours = getattr(rows[i].metrics, quantity)
    paper = getattr(rows[i].paper, quantity)
    for joint, tol in enumerate(TOLERANCES[IDS[i]][quantity]):
        np.testing.assert_allclose(ours[joint], paper[joint], rtol=0, atol=tol,
                                   err_msg=f"{IDS[i]} {quantity} joint {joint + 1}")  # fmt: skip


@pytest.mark.parametrize("i", range(8), ids=IDS)
def test_overshoots(rows, i):
    atol = OVERSHOOT_ATOL[IDS[i].split()[0]]
    np.testing.assert_allclose(
        rows[i].metrics.overshoot, rows[i].paper.overshoot, rtol=0, atol=atol
    )


# ------------------------------------------------------ against closed forms
# Our integration tolerance (rtol = atol = 1e-6) bounds these differences.
@pytest.mark.parametrize("i", range(8), ids=IDS)
def test_peak_torque_is_the_closed_form_torque_at_t0(rows, i):
    """At t = 0: tau1 = M11 v1 + M12 v2 + G1 = 3 k1 pi - k1 pi + 20 = 2 pi k1 + 20."""
    k1 = rows[i].parameters["k1"]
    np.testing.assert_allclose(rows[i].metrics.tau_max[0], 2 * np.pi * k1 + 20.0, atol=1e-9)


@pytest.mark.parametrize("i", range(8), ids=IDS)
def test_overshoot_and_settling_follow_the_second_order_error(rows, i):
    """e'' + k2 e' + k1 e = 0, e(0) = pi: overshoot pi exp(-pi zeta/sqrt(1-zeta^2)), and the
    last crossing of |e| = 0.05 found by root finding."""
    k1, k2 = rows[i].parameters["k1"], rows[i].parameters["k2"]
    zeta, w = k2 / (2 * np.sqrt(k1)), np.sqrt(k1)
    wd = w * np.sqrt(1 - zeta**2)

    def e(t):
        return (
            np.pi
            * np.exp(-zeta * w * t)
            * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
        )

    np.testing.assert_allclose(
        rows[i].metrics.overshoot, np.pi * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2)), atol=1e-6
    )
    t = np.linspace(0, 10, 100001)
    outside = np.nonzero(np.abs(e(t)) > 0.05)[0][-1]
    crossing = brentq(lambda s: abs(e(s)) - 0.05, t[outside], t[outside + 1])
    np.testing.assert_allclose(rows[i].metrics.settling_time, crossing, atol=1e-5)


def test_gains_are_printed_in_the_table_json(rows):
    doc = rows[2].as_dict()
    assert doc["w0"] == 3.5 and doc["paper"]["h"] == 0.1961
    np.testing.assert_allclose([doc["k1"], doc["k2"]], [12.25, 6.3], rtol=1e-12)
    assert set(doc) >= {
        "w0",
        "h",
        "rho",
        "k1",
        "k2",
        "tau_min",
        "tau_max",
        "settling_time",
        "overshoot",
        "paper",
    }
    lq = rows[6].as_dict()
    assert set(lq) >= {"R", "k1", "k2", "tau_min", "tau_max", "settling_time", "overshoot", "paper"}


# ------------------------------------------------------------------ Section 5's PID
def test_paper_file_is_the_paper_scenario():
    from twolink_pin.studies.paper import paper_scenario
    from twolink_pin.studies.scenario import load_scenario

    from_file = load_scenario(EXAMPLES / "paper.toml")
    assert from_file.to_dict() == paper_scenario().to_dict()
    assert from_file.controllers == paper_scenario().controllers


def test_section5_pid_has_the_mpc_torque_budget_and_settles_between_mpc_and_cmpc():
    """The PID of [24] with ``kp`` = the MPC's ``k1`` = 12.25: the same 96.97 N m at t = 0;
    measured: settled after 1.185 / 1.184 s (MPC 1.386, LQ 1.770, CMPC 0.499) with
    0.027 rad overshoot (MPC 0.0048, LQ 0.136), final error below 1e-8 rad."""
    from twolink_pin.studies.paper import SECTION5_PID, paper_scenario
    from twolink_pin.studies.runner import run_scenario

    runs = run_scenario(paper_scenario(paper_scenario().controllers[:1] + (SECTION5_PID,))).runs
    mpc, pid = (run.metrics for run in runs)
    np.testing.assert_allclose(runs[1].report["kp"], 12.25, rtol=1e-12)
    assert pid.tau_max[0] == pytest.approx(mpc.tau_max[0], abs=PID_TORQUE_ATOL)
    np.testing.assert_allclose(pid.settling_time, [1.185, 1.184], atol=SETTLING_ATOL)
    np.testing.assert_allclose(pid.overshoot, [0.0267, 0.0270], atol=1e-4)
    assert max(pid.settling_time) < min(mpc.settling_time)
    np.testing.assert_allclose(runs[1].trajectory.error[-1], 0.0, atol=1e-8)


def test_reproduce_out_over_a_report_is_refused_without_force(tmp_path, capsys):
    """As ``compare --out``: a folder holding metrics.json is kept unless --force
    (refused before anything runs, so this costs no simulation)."""
    from twolink_pin.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text("{}\n")
    (out / "fig5_torques.png").write_bytes(b"an earlier figure")
    status = main(["reproduce", "--out", str(out)])
    _, err = capsys.readouterr()
    assert status == 2
    assert len(err.strip().splitlines()) == 1 and "--force" in err and "metrics.json" in err
    assert (out / "metrics.json").read_text() == "{}\n"
    assert sorted(p.name for p in out.iterdir()) == ["fig5_torques.png", "metrics.json"]


def test_reproduce_progress_bar_only_on_a_terminal(capsys):
    from twolink_pin.cli.reproduce import STEPS, progress_bar

    assert progress_bar(len(STEPS)) is None  # stderr is not a terminal here
    bar = progress_bar(len(STEPS), enabled=True)
    bar.update(len(STEPS))
    bar.close()
    assert "reproduce" in capsys.readouterr().err
