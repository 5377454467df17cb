"""What a prepared run will cost, refused before anything of it is allocated.

:func:`check_run_costs` is the one place where a scenario's run is bounded
(:func:`twolink_pin.studies.runner.prepare` calls it, for ``simulate``,
``compare``, ``reproduce`` and every sweep row alike):

- per-joint tunings: one value (every joint) or one per joint of the model;
- the samples (and the file a caller makes of them in memory): at most
  :data:`~twolink_pin.limits.MAX_SAMPLE_BYTES` (:func:`~twolink_pin.limits.check_sample_memory`);
- zero-order-hold control: at least one and at most
  :data:`~twolink_pin.limits.MAX_CONTROL_PERIODS` periods, a controller that keeps
  state running every ``dt`` of its own when the scenario gives no rate;
- measurement noise: at most that many draws (``duration x rate``);
- a law evaluated continuously: the integrator steps its fastest closed-loop pole
  asks for (:func:`~twolink_pin.limits.check_integration_steps`), and those of a
  sine reference (:func:`~twolink_pin.limits.check_reference_steps`);
- what a controller kind bounds of its own for a number of control periods
  (:meth:`~twolink_pin.studies.controller_spec.ControllerSpec.check_run_cost`: the
  constrained MPC's QP size and time).

Messages name what the user typed through ``names`` (a file's keys, or the flags
of ``simulate``); a refusal that comes from a parameter error keeps it as its
``__cause__`` (name, value, expected).
"""

from __future__ import annotations

import math

from twolink_pin.controllers import LinearOuterLoop

from ..exceptions import ParameterError, ScenarioError
from ..limits import (
    MAX_CONTROL_PERIODS,
    check_control_periods,
    check_integration_steps,
    check_reference_steps,
    check_sample_memory,
    fastest_pole,
)
from ..models.robot_model import RobotModel
from .prepared import Names
from .scenario import Scenario


def reason(error: Exception) -> str:
    """``expected ..., got ...`` of a parameter error, else its text."""
    expected = getattr(error, "expected", None)
    value = getattr(error, "value", None)
    if expected is not None:
        return f"expected {expected}, got {value}"
    return str(error)


def check_tuning_sizes(scenario: Scenario, model: RobotModel) -> None:
    """Every per-joint tuning has 1 value (every joint) or one per joint of the model."""
    for i, spec in enumerate(scenario.controllers):
        for key in spec.numeric_keys():
            value = getattr(spec, key)
            if isinstance(value, tuple) and len(value) not in (1, model.nv):
                raise ScenarioError(
                    scenario.name,
                    f"controllers[{i}].{key}",
                    f"expected 1 value (every joint) or {model.nv}, one per joint "
                    f"({', '.join(model.joint_names)}), got {len(value)}",
                )


def check_run_costs(
    scenario: Scenario, model: RobotModel, names: Names, file_suffix: str | None = None
) -> None:
    """Refuse, before anything is built, a run whose memory or time the limits bound.

    Args:
        scenario: the study (its sections already checked).
        model: the controller's model (its joint counts size the samples and the QP).
        names: how the keys are named in the messages.
        file_suffix: the file (``.csv``, ``.npz``) the caller makes of a trajectory
            in memory, counted with the samples.

    Raises:
        ScenarioError: at the key to change, saying what the run would cost and what fits.
    """
    sim = scenario.simulation
    duration, rate = sim.duration, (sim.control_rate if sim.control_rate > 0 else None)
    duration_key, rate_key = "simulation.duration", "simulation.control_rate"

    def refuse(key: str, check, *args, **kwargs):
        try:
            return check(*args, **kwargs)
        except ParameterError as error:
            raise ScenarioError(scenario.name, key, reason(error)) from error

    check_tuning_sizes(scenario, model)
    refuse(
        duration_key, check_sample_memory, duration, sim.output_dt, model.nq, model.nv,
        file_suffix=file_suffix, duration_name=names(duration_key),
        step_name=names("simulation.output_dt"),
    )  # fmt: skip
    if rate is not None:
        refuse(
            rate_key, check_control_periods, duration, rate, rate_name=names(rate_key),
            duration_name=names(duration_key),
        )  # fmt: skip
    noise = scenario.plant.noise
    if noise.active and duration * noise.rate > MAX_CONTROL_PERIODS:
        raise ScenarioError(
            scenario.name,
            "plant.noise.rate",
            f"expected at most {MAX_CONTROL_PERIODS / duration:.3g} Hz for a {duration:g}-s run "
            f"(at most {MAX_CONTROL_PERIODS:.0e} noise draws), got {noise.rate:g}",
        )
    if scenario.reference.kind == "sine" and rate is None:
        refuse(
            "reference.frequency", check_reference_steps, duration,
            scenario.reference.frequency, sim.rtol,
            frequency_name=names("reference.frequency"),
        )  # fmt: skip
    for i, spec in enumerate(scenario.controllers):
        where = f"controllers[{i}]"
        own_rate = rate
        own = spec.own_period()
        if own_rate is None and own is not None:
            _check_own_period(scenario, f"{where}.{own[0]}", own[1], names)
            own_rate = 1.0 / own[1]
        if own_rate is not None:
            periods = max(1, math.ceil(duration * own_rate - 1e-9))
            faster = rate is not None and own is not None and rate * own[1] > 1.0
            _check_sampled_cost(spec, periods, model.nv, scenario.name, where, names,
                                (rate_key, rate) if faster else None)  # fmt: skip
            continue
        try:
            outer = spec.outer_loop()
        except NotImplementedError:  # a controller of its own form: no outer loop to bound
            continue
        if isinstance(outer, LinearOuterLoop):
            given = [names(f"{where}.{k}") for k in spec.keys() if getattr(spec, k) is not None]
            refuse(
                duration_key, check_integration_steps, duration,
                fastest_pole(*outer.gains(model.nv)), duration_name=names(duration_key),
                tuning=", ".join(given) or f"the tuning of {names(where)}",
            )  # fmt: skip


def _check_sampled_cost(spec, periods, nv, source, where, names, rate) -> None:
    """What a sampled controller's kind bounds of its own for ``periods`` control periods.

    ``rate``: ``(key, value [Hz])`` of the scenario's control rate when it is faster than
    the controller's own period (a constrained MPC re-planning every microsecond with a
    10-ms prediction step): a run refused then names that key and value, the one to lower,
    with the kind's reason.
    """
    try:
        spec.check_run_cost(periods, nv, source, where, names)
    except ScenarioError as error:
        if rate is None:
            raise
        key, value = rate
        expected = getattr(error.__cause__, "expected", None)
        if expected is None:
            expected = error.reason.removeprefix("expected ")
        refused = ParameterError(names(key), value, expected)
        refused.__cause__ = error
        raise ScenarioError(source, key, reason(refused)) from refused


def _check_own_period(scenario: Scenario, key: str, period: float, names: Names) -> None:
    """A controller that keeps state runs every ``period`` [s] of its own (the value at
    ``key``) when the scenario gives no control rate."""
    duration = scenario.simulation.duration
    periods = duration / period
    if periods > MAX_CONTROL_PERIODS:
        raise ScenarioError(
            scenario.name,
            key,
            f"the controller runs every dt ({names(key)} {period:g}, without "
            f"{names('simulation.control_rate')}): {periods:.3g} control periods in "
            f"{names('simulation.duration')} {duration:g} s, at most "
            f"{MAX_CONTROL_PERIODS:.0e} (each costs ~20 us of Python); expected dt >= "
            f"{duration / MAX_CONTROL_PERIODS:.3g} s",
        )


__all__ = ["check_run_costs", "check_tuning_sizes", "reason"]
