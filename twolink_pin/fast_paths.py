"""The one switch for every fast path, and the measured costs that choose between paths.

A *fast path* computes exactly what a plain path computes, with fewer Python
calls. They are:

- the fused closed loop of a linear computed-torque law, its law in plain floats
  for a constant reference, and the held-torque loop of sampled control
  (:mod:`twolink_pin.simulation.closed_loop`, :mod:`~twolink_pin.simulation.intervals`),
  whose periods run in C compiled for the plant's model where a compiler is found
  (:mod:`~twolink_pin.simulation.held_kernel`, with the Karnopp friction law of
  :mod:`~twolink_pin.simulation.friction_kernel`; :mod:`twolink_pin.native`; the
  numbers to rounding, not to the bit), and a continuous run of a linear
  computed-torque law with a constant reference, compiled whole
  (:mod:`~twolink_pin.simulation.loop_kernel`);
- the traced RNEA over a batch of states (:mod:`twolink_pin.models.batch_forms`);
- the lock-step batch of a sweep (:mod:`twolink_pin.simulation.batch`,
  :mod:`~twolink_pin.simulation.batch_support`);
- the Karnopp friction law on plain floats for two joints
  (:mod:`twolink_pin.simulation.friction_dynamics`);
- the direct Pinocchio calls of the constrained MPC's prediction and disturbance
  observer (:mod:`twolink_pin.models.stage_dynamics`);
- the adaptive law's projection of every link's inertial parameters in one
  eigendecomposition, and the payload clip on one number
  (:mod:`twolink_pin.models.regressor`);
- the stored minimum-time solutions (:mod:`twolink_pin.studies.min_time_cache`).

Each is chosen by a declared capability (a type or a protocol), never by
comparing methods, and each one checks :func:`enabled` before it is taken.

Turn them all off to debug, or to check that a result does not depend on
them (results then equal the plain path's to the integrator's tolerance):

- for a process: ``TWOLINK_PIN_FAST_PATHS=0`` in the environment;
- for a block of code: ``with fast_paths.disabled(): ...``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

#: The environment variable that turns every fast path off (``0``, ``false``, ``no``, ``off``).
ENVIRONMENT_VARIABLE: str = "TWOLINK_PIN_FAST_PATHS"
_OFF_WORDS = frozenset({"0", "false", "no", "off"})

_forced_off: int = 0  # depth of nested ``disabled()`` blocks


def enabled() -> bool:
    """True unless the environment or an enclosing :func:`disabled` block turns fast paths off."""
    if _forced_off:
        return False
    return os.environ.get(ENVIRONMENT_VARIABLE, "1").strip().lower() not in _OFF_WORDS


@contextmanager
def disabled() -> Iterator[None]:
    """Run the block on the plain paths only (nests; restores the previous state on exit)."""
    global _forced_off
    _forced_off += 1
    try:
        yield
    finally:
        _forced_off -= 1


__all__ = ["ENVIRONMENT_VARIABLE", "disabled", "enabled"]
