"""A law registered once reaches every study: simulate, scenario files, compare, sweeps, reports.

The toy law below is a PD written another way: one bandwidth ``b`` [rad/s] per
joint, critically damped, ``v = a_d + b^2 e + 2 b de``. It is defined here and
registered by one line (:func:`register_kind`); no other file knows it. Every
study that runs it must give exactly the run of the registered ``pd`` kind with
``kp = b^2``, ``kd = 2 b`` (the same law), which is the independent check.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from _cli import assert_user_error, run
from twolink_pin.controllers import ConstrainedMPC, ConstrainedMPCSettings, LinearOuterLoop

from twolink_pin.exceptions import ScenarioError
from twolink_pin.studies import law_constants
from twolink_pin.studies.controller_spec import ControllerSpec, Setting, format_tuning
from twolink_pin.studies.controller_specs import CONTROLLER_KINDS, register_kind, unregister_kind
from twolink_pin.studies.runner import prepare, run_controller, run_scenario
from twolink_pin.studies.scenario import load_scenario, scenario_from_dict
from twolink_pin.studies.sweep import sweep

#: The same law through the same runner: identical floating-point work.
SAME_LAW_RTOL = 1e-12
#: A sweep row (no end-effector recording, maybe batched) against a single run.
SAME_RUN_RTOL = 1e-6
BANDWIDTH = 3.0
EXAMPLES_DIR = Path(__file__).resolve().parent.parent / "examples" / "scenarios"


class CriticalPD(LinearOuterLoop):
    """``v = a_d + b^2 e + 2 b de``: a PD whose two poles sit at ``-b`` [rad/s]."""

    def __init__(self, bandwidth) -> None:
        b = np.asarray(bandwidth, dtype=float)
        super().__init__(b**2, 2.0 * b)


@dataclass(frozen=True)
class CriticalPDSpec(ControllerSpec):
    """``kind = "toy"``: :class:`CriticalPD` with ``bandwidth`` [rad/s] (default 3)."""

    bandwidth: float | tuple[float, ...] | None = None
    kind: ClassVar[str] = "toy"
    summary: ClassVar[str] = "critically damped PD (default bandwidth = 3)"
    schema: ClassVar[tuple[Setting, ...]] = (
        Setting("bandwidth", "pole of both loops [rad/s]", "--bandwidth", above=0.0, maximum=1e3),
    )

    def outer_loop(self) -> CriticalPD:
        return CriticalPD(BANDWIDTH if self.bandwidth is None else self.bandwidth)

    def default_label(self) -> str:
        b = BANDWIDTH if self.bandwidth is None else self.bandwidth
        return f"TOY (bandwidth = {format_tuning(b)})"


@pytest.fixture
def toy():
    register_kind(CriticalPDSpec)  # the one line that adds a law
    yield
    unregister_kind("toy")


def _simulate_json(capsys, *argv) -> dict:
    status, out, err = run(capsys, "simulate", "--duration", "4", "--format", "json", *argv)
    assert status == 0, err
    return json.loads(out)


def test_simulate_runs_the_registered_law(toy, capsys):
    toy_run = _simulate_json(capsys, "--controller", "toy", "--bandwidth", "3")
    pd_run = _simulate_json(capsys, "--controller", "pd", "--kp", "9", "--kd", "6")
    assert toy_run["controller"]["name"] == "toy"
    np.testing.assert_allclose(toy_run["controller"]["k1"], [9.0, 9.0], rtol=SAME_LAW_RTOL)
    np.testing.assert_allclose(toy_run["controller"]["k2"], [6.0, 6.0], rtol=SAME_LAW_RTOL)
    for key in ("tau_min", "tau_max", "settling_time", "iae", "effort"):
        np.testing.assert_allclose(toy_run["metrics"][key], pd_run["metrics"][key],
                                   rtol=SAME_LAW_RTOL)  # fmt: skip


def test_simulate_help_and_errors_name_the_registered_flags(toy, capsys):
    with pytest.raises(SystemExit):
        run(capsys, "simulate", "--help")
    text = capsys.readouterr().out
    assert "toy" in text and "--bandwidth" in text
    status, _, err = run(capsys, "simulate", "--bandwidth", "2")
    assert_user_error(status, err, "--bandwidth does not apply to --controller mpc")
    status, _, err = run(capsys, "simulate", "--controller", "toy", "--bandwidth", "-1")
    assert_user_error(status, err, "--bandwidth", "> 0")
    status, _, err = run(capsys, "simulate", "--controller", "toy", "--w0", "2")
    assert_user_error(status, err, "--w0 does not apply to --controller toy", "--bandwidth")


def test_a_scenario_table_of_the_kind_is_read_checked_and_run(toy):
    base = {"simulation": {"duration": 4.0}}
    scenario = scenario_from_dict({**base, "controllers": [{"kind": "toy", "bandwidth": 3}]})
    assert isinstance(scenario.controllers[0], CriticalPDSpec)
    assert scenario.controllers[0].label == "TOY (bandwidth = 3)"
    assert scenario.to_dict()["controllers"] == [{"kind": "toy", "bandwidth": 3.0}]
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict({**base, "controllers": [{"kind": "toy", "bandwidth": -1}]})
    assert caught.value.key == "controllers[0].bandwidth"
    with pytest.raises(ScenarioError, match="did you mean 'bandwidth'"):
        scenario_from_dict({**base, "controllers": [{"kind": "toy", "bandwith": 3}]})
    toy_run = run_scenario(scenario).runs[0]
    pd = scenario_from_dict({**base, "controllers": [{"kind": "pd", "kp": 9, "kd": 6}]})
    pd_run = run_scenario(pd).runs[0]
    assert toy_run.ok and toy_run.report["k1"] == pytest.approx(9.0, rel=SAME_LAW_RTOL)
    np.testing.assert_allclose(toy_run.trajectory.tau, pd_run.trajectory.tau, rtol=SAME_LAW_RTOL)


def test_compare_reports_the_registered_law(toy, capsys, tmp_path):
    path = tmp_path / "toy.toml"
    path.write_text(
        "[simulation]\nduration = 4.0\n"
        '[[controllers]]\nkind = "toy"\nbandwidth = 3\n'
        '[[controllers]]\nkind = "pd"\nkp = 9\nkd = 6\n'
    )
    out_dir = tmp_path / "report"
    status, out, err = run(capsys, "compare", str(path), "--format", "json", "--out",
                           str(out_dir), "--no-replay")  # fmt: skip
    assert status == 0, err
    toy_run, pd_run = json.loads(out)["runs"]
    assert toy_run["kind"] == "toy" and toy_run["label"] == "TOY (bandwidth = 3)"
    for key in ("tau_max", "settling_time", "effort"):
        np.testing.assert_allclose(toy_run["metrics"][key], pd_run["metrics"][key],
                                   rtol=SAME_LAW_RTOL)  # fmt: skip
    assert (out_dir / "toy_bandwidth_3.csv").is_file()
    assert "\nTOY (bandwidth = 3),toy,ok,joint1," in (out_dir / "metrics.csv").read_text()


def test_a_sweep_varies_the_registered_law(toy):
    base = scenario_from_dict(
        {"simulation": {"duration": 4.0}, "controllers": [{"kind": "toy", "label": "T"}]}
    )
    assert "controllers.toy.bandwidth" in base.numeric_paths()
    result = sweep(base, ["controllers.toy.bandwidth=2,3"], jobs=1)
    assert [r.status for r in result.rows] == ["ok", "ok"]
    for row, b in zip(result.rows, (2.0, 3.0)):
        single = run_scenario(base.replace("controllers.T.bandwidth", b)).runs[0].metrics
        np.testing.assert_allclose(
            [row["tau_max_1"], row["settling_time_2"]],
            [single.tau_max[0], single.settling_time[1]],
            rtol=SAME_RUN_RTOL,
        )


def test_registering_a_taken_kind_is_refused(toy):
    @dataclass(frozen=True)
    class Other(ControllerSpec):
        kind: ClassVar[str] = "toy"

    with pytest.raises(ValueError, match="already registered"):
        register_kind(Other)
    assert CONTROLLER_KINDS["toy"] is CriticalPDSpec
    assert list(CONTROLLER_KINDS)[:4] == ["mpc", "lq", "pd", "cmpc"]


# ------------------------------------------------------------------ a boolean setting
#: The steady-state error an offset-free law must reach on a 50 % heavier second link.
OFFSET_ATOL = 1e-4
#: The same QP solved twice may differ in its last bits (measured 1e-14 rad over the run);
#: far below the solver's own tolerance (eps_abs = 1e-9).
SAME_QP_ATOL = 1e-10
SAME_QP_RTOL = 1e-8
HEAVY_PLANT = EXAMPLES_DIR / "two_link_m2_1.5.urdf"
OFFSET_FREE_FILE = f"""
[robot]
name = "two_link"
gravity = 10.0

[plant]
urdf = "{HEAVY_PLANT.as_posix()}"

[reference]
q0 = [-1.5707963267948966, 1.5707963267948966]
target = [0.7853981633974483, -0.7853981633974483]

[simulation]
duration = 4.0

[[controllers]]
kind = "cmpc"
offset_free = {{value}}
"""


def test_a_boolean_setting_reads_true_from_a_file_and_builds_the_law_as_python_does(tmp_path):
    path = tmp_path / "offset_free.toml"
    path.write_text(OFFSET_FREE_FILE.format(value="true"))
    scenario = load_scenario(path)
    spec = scenario.controllers[0]
    assert spec.offset_free is True and spec.label == "CMPC (offset-free)"
    assert scenario.to_dict()["controllers"] == [{"kind": "cmpc", "offset_free": True}]
    assert "controllers.cmpc.offset_free" not in scenario.numeric_paths()
    prepared = prepare(scenario)
    from_file = run_controller(prepared, spec)
    in_python = ConstrainedMPC(
        prepared.model, ConstrainedMPCSettings(offset_free=True, tau_max=100.0)
    )
    by_hand = run_controller(prepared, spec, in_python)
    assert from_file.report["offset_free"] is True
    np.testing.assert_allclose(
        from_file.trajectory.q, by_hand.trajectory.q, rtol=0, atol=SAME_QP_ATOL
    )
    np.testing.assert_allclose(from_file.trajectory.tau, by_hand.trajectory.tau, rtol=SAME_QP_RTOL)
    np.testing.assert_allclose(from_file.trajectory.error[-1], 0.0, atol=OFFSET_ATOL)


@pytest.mark.parametrize("value", ['"yes"', "1", "[true]"])
def test_a_boolean_setting_refuses_any_other_value_naming_file_key_and_type(tmp_path, value):
    path = tmp_path / "offset_free.toml"
    path.write_text(OFFSET_FREE_FILE.format(value=value))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert caught.value.key == "controllers[0].offset_free"
    message = str(caught.value)
    assert "offset_free.toml" in message and "expected true or false" in message


def test_a_boolean_setting_is_a_flag_without_a_value(capsys):
    with pytest.raises(SystemExit):
        run(capsys, "simulate", "--help")
    assert "--offset-free" in capsys.readouterr().out
    on = _simulate_json(capsys, "--controller", "cmpc", "--offset-free",
                        "--disturbance-time-constant", "0.1", "--duration", "1")  # fmt: skip
    off = _simulate_json(capsys, "--controller", "cmpc", "--duration", "1")
    assert on["controller"]["offset_free"] is True
    assert on["controller"]["disturbance_time_constant"] == pytest.approx(0.1)
    assert off["controller"]["offset_free"] is False
    status, _, err = run(capsys, "simulate", "--offset-free")
    assert_user_error(status, err, "--offset-free does not apply to --controller mpc")
    status, _, err = run(capsys, "simulate", "--controller", "cmpc", "--offset-free", "yes")
    assert status == 2 and "unrecognized arguments: yes" in err


# ------------------------------------------------------------------ declarations without laws
def test_the_constants_declarations_state_are_the_laws():
    for name, module, law_name in law_constants.LAW_SOURCES:
        assert getattr(law_constants, name) == getattr(importlib.import_module(module), law_name)


#: What declaring every kind may import of the laws: the package (lazy) and its errors.
DECLARATION_IMPORTS = {"twolink_pin.controllers", "twolink_pin.controllers.exceptions"}
LOADED_LAWS = """
import runpy, sys
sys.argv = ["twolink-pin", *sys.argv[1:]]
try:
    runpy.run_module("twolink_pin.cli", run_name="__main__")
except SystemExit:
    pass
print(" ".join(sorted(m for m in sys.modules if m.startswith("twolink_pin.controllers"))))
"""


def _laws_loaded(*argv: str) -> set[str]:
    done = subprocess.run(
        [sys.executable, "-c", LOADED_LAWS, *argv], capture_output=True, text=True, check=True
    )
    return set(done.stdout.splitlines()[-1].split())


def test_the_parser_declares_every_kind_without_importing_a_law():
    assert _laws_loaded("simulate", "--help") <= DECLARATION_IMPORTS
    one_law = _laws_loaded("simulate", "--controller", "lq", "--duration", "0.01")
    assert "twolink_pin.controllers.lq_regulator" in one_law
    for other in ("constrained_mpc", "qp", "integral_computed_torque", "pid", "adaptive"):
        assert f"twolink_pin.controllers.{other}" not in one_law
