"""A scenario made concrete: what :func:`twolink_pin.studies.runner.prepare` returns.

It holds the controller's model, the plant that is integrated, the reference,
the initial configuration and the simulator's options; every controller of
the scenario is then built on ``model`` and simulated on ``plant``
(:func:`twolink_pin.studies.runner.run_controller`). A
:class:`~twolink_pin.studies.comparison.Comparison` keeps it beside its runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from twolink_pin.controllers import Reference

from ..models.robot_model import RobotModel
from ..simulation.plant import Plant
from ..simulation.simulator import SimulationOptions
from .controller_spec import ControllerSpec
from .scenario import Scenario

Vector = NDArray[np.float64]

#: How a scenario key is named in messages: the key itself for a file, the flag the
#: user typed for ``simulate`` (``"simulation.duration"`` -> ``"--duration"``).
Names = Callable[[str], str]


def key_names(key: str) -> str:
    """The names of a scenario file: each key as itself."""
    return key


@dataclass(frozen=True, eq=False)
class Prepared:
    """A scenario made concrete: models, plant, reference, initial state and options.

    Attributes:
        scenario: what it was made from.
        model: the controller's model.
        plant: what is integrated.
        reference: what the controllers track, with its feed-forward terms
            (:meth:`reference_for` removes them for a controller that asks).
        q0: initial configuration [rad] (``model.nq`` values).
        options: the simulator's options (duration, rate, limits, tolerances).
        torque_limits: the applied-torque limits [N m], or ``None``.
        metric_limits: limits for the metrics' ``peak_torque_fraction``
            (the clipping limits, else the URDF's effort limits).
        names: how the scenario's keys are named in the run's messages.
    """

    scenario: Scenario
    model: RobotModel
    plant: Plant
    reference: Reference
    q0: Vector
    options: SimulationOptions
    torque_limits: Vector | None
    metric_limits: Vector | None
    names: Names = key_names

    @property
    def moving_reference(self) -> bool:
        return self.scenario.reference.kind != "step"

    def reference_for(self, spec: ControllerSpec) -> Reference:
        """The reference as ``spec`` sees it: without feed-forward when it (or the file) says so."""
        feedforward = spec.feedforward
        if feedforward is None:
            feedforward = self.scenario.reference.feedforward
        if feedforward:
            return self.reference
        from twolink_pin.controllers import WithoutFeedforward

        return WithoutFeedforward(self.reference)


__all__ = ["Names", "Prepared", "key_names"]
