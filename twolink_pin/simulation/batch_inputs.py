"""The inputs of :func:`~twolink_pin.simulation.batch.simulate_batch`, checked where they enter.

Per-variant inputs have a leading batch axis ``(B, n)``; shared ones are a
scalar or ``(n,)`` and broadcast to every variant. The reference is one shared
:class:`~twolink_pin.controllers.Reference` or constant targets per variant;
the plant contributes its viscous friction (a batch refuses noise and Coulomb
friction, which :func:`~twolink_pin.simulation.simulator.simulate` runs).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from twolink_pin.controllers import ConstantReference, Reference

from ..exceptions import ParameterError
from .plant import Plant

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]


def shared_reference(reference: object) -> tuple[Reference | None, ArrayLike | None]:
    """``(shared reference, None)`` or ``(None, constant targets)``."""
    if isinstance(reference, ConstantReference):
        return None, reference.q
    if isinstance(reference, Reference):
        return reference, None
    if isinstance(reference, Sequence) and reference and isinstance(reference[0], Reference):
        if all(isinstance(r, ConstantReference) for r in reference):
            return None, np.array([r.q for r in reference])
        if all(r is reference[0] for r in reference):
            return reference[0], None
        raise ParameterError(
            "reference",
            f"{len(reference)} different references",
            "one shared Reference, or constant targets (group variants by reference)",
        )
    return None, reference


def viscous_of(plant: Plant) -> Vector | None:
    """The plant's viscous coefficients; refuse what a batch cannot run."""
    if plant.noise is not None:
        raise ParameterError("plant.noise", plant.noise, "None in a batch (use simulate)")
    if plant.friction is None:
        return None
    b, tau_c = plant.friction.per_joint(plant.nv)
    if np.any(tau_c > 0.0):
        raise ParameterError(
            "plant.friction.coulomb", tau_c.tolist(), "0 in a batch (stick-slip: use simulate)"
        )
    return b if np.any(b > 0.0) else None


def per_variant(
    name: str, value: ArrayLike, size: int, *, positive: bool = False, nonnegative: bool = False
) -> Matrix:
    """A shared value (scalar or ``(size,)``) as ``(1, size)``, or per variant ``(B, size)``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ParameterError(name, value, f"numbers: scalar, ({size},) or (B, {size})") from error
    if arr.ndim == 0 or (arr.ndim == 1 and arr.size == 1):
        arr = np.full((1, size), float(arr.reshape(-1)[0]))
    elif arr.ndim == 1 and arr.size == size:
        arr = arr[None, :]
    elif arr.ndim == 2 and arr.shape[1] in (1, size) and arr.shape[0] >= 1:
        arr = np.broadcast_to(arr, (arr.shape[0], size))
    else:
        raise ParameterError(name, f"shape {arr.shape}", f"scalar, ({size},) or (B, {size})")
    if positive:
        if np.any(np.isnan(arr)) or np.any(arr <= 0.0):
            raise ParameterError(name, arr.tolist(), "numbers > 0 (inf = no limit)")
    elif not np.all(np.isfinite(arr)):
        raise ParameterError(name, arr.tolist(), "finite numbers (no NaN or inf)")
    if nonnegative and np.any(arr < 0.0):
        raise ParameterError(name, arr.tolist(), "numbers >= 0")
    return np.asarray(arr, dtype=float)


def batch_size(inputs: dict[str, Matrix], labels: Sequence[str]) -> int:
    sizes = {name: a.shape[0] for name, a in inputs.items() if a.shape[0] != 1}
    if labels:
        sizes["labels"] = len(labels)
    distinct = set(sizes.values())
    if len(distinct) > 1:
        raise ParameterError(
            "batch size", sizes, "the same number of variants in every per-variant input"
        )
    return distinct.pop() if distinct else 1
