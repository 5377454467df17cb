"""Per-sample signals of a stateful law (an estimate, an integral state), for reports.

A controller's statistics object (``controller.stats``) that records such a
signal declares it by implementing :class:`RecordsSignals`: its
:meth:`~RecordsSignals.signals` returns one :class:`ControllerSignals` (the
control instants and one column per component, each with its unit), or
``None`` when the law has none to show. The runner of a study keeps them on the
run; a comparison report writes them as a CSV file and one figure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from .exceptions import DimensionError

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


@dataclass(frozen=True)
class ControllerSignals:
    """Components of one signal sampled at the control instants.

    Attributes:
        title: what the signal is (``"parameter estimate"``), for a figure.
        names: one name per component (``"payload.mass"``).
        units: one unit per component (``"kg"``, ``"rad s"``).
        t: the control instants [s], shape ``(n,)``.
        values: the signal in effect at each instant, shape ``(n, len(names))``.
    """

    title: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    t: Vector = field(repr=False)
    values: Matrix = field(repr=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).reshape(-1)
        values = np.asarray(self.values, dtype=float).reshape(len(t), -1)
        if len(self.units) != len(self.names) or values.shape[1] != len(self.names):
            raise DimensionError(
                f"signals '{self.title}': {len(self.names)} names, {len(self.units)} units "
                f"and {values.shape[1]} columns of values; expected one of each per component"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", values)

    @property
    def final(self) -> Vector:
        """The last sample, one value per component (empty before any step)."""
        return self.values[-1] if len(self.t) else np.zeros(0)

    def header(self) -> list[str]:
        """CSV column names with units: ``t [s]``, then ``name [unit]`` per component."""
        return ["t [s]", *(f"{n} [{u}]" for n, u in zip(self.names, self.units))]


@runtime_checkable
class RecordsSignals(Protocol):
    """A statistics object that records per-sample signals of its law."""

    def signals(self) -> ControllerSignals | None:
        """The recorded signal, or ``None`` when there is none."""
        ...


__all__ = ["ControllerSignals", "RecordsSignals"]
