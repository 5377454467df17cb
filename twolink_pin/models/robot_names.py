"""The names of the known robots, without loading them (no numpy, no Pinocchio).

A parser names them in its help (``--robot NAME``) before anything is loaded;
:data:`twolink_pin.models.robots.ROBOTS` holds the robots themselves, under
exactly these names and in this order (``tests/test_startup_imports.py``).
"""

from __future__ import annotations

#: Names of :data:`twolink_pin.models.robots.ROBOTS`, in its order.
ROBOT_NAMES: tuple[str, ...] = (
    "two_link",
    "ur3",
    "ur5",
    "ur10",
    "panda",
    "z1",
    "double_pendulum",
    "double_pendulum_continuous",
)

__all__ = ["ROBOT_NAMES"]
