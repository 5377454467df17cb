"""The laws' constants that the declarations of the controller kinds need.

A kind's declaration (its keys, bounds, flags and help, read by ``simulate
--help`` and by every scenario file) must not import its law: the law modules
of :mod:`twolink_pin.controllers` (the QP of the constrained MPC, the integral
action, the adaptive law's regressor) are imported only when a law is checked
or built. The few constants of those laws that a declaration states (a bound,
a list of choices, a default quoted in a help line) are written here, and
``tests/test_registry.py`` checks that each equals the law's own.
"""

from __future__ import annotations

#: The most QP unknowns (``horizon x joints``) of the constrained MPC
#: (``twolink_pin.controllers.constrained_mpc_settings.MAX_QP_UNKNOWNS``).
MAX_QP_UNKNOWNS: int = 1000
#: The anti-windup schemes of the integral action
#: (``twolink_pin.controllers.integral_computed_torque.ANTI_WINDUP``).
ANTI_WINDUP: tuple[str, ...] = ("clamping", "none")
#: The control rate [Hz] of a law with integral action when none is given
#: (``twolink_pin.controllers.integral_computed_torque.DEFAULT_CONTROL_RATE``).
DEFAULT_CONTROL_RATE: float = 1000.0
#: The PID's integral pole ratio ``a`` [-] by default (``twolink_pin.controllers.pid``).
DEFAULT_INTEGRAL_RATIO: float = 1.0
#: The adaptive law's control period [s] by default (``twolink_pin.controllers.adaptive``).
DEFAULT_ADAPTIVE_DT: float = 1e-3

#: Each constant and where the law defines it: ``(name here, module, name there)``.
LAW_SOURCES: tuple[tuple[str, str, str], ...] = (
    ("MAX_QP_UNKNOWNS", "twolink_pin.controllers.constrained_mpc_settings", "MAX_QP_UNKNOWNS"),
    ("ANTI_WINDUP", "twolink_pin.controllers.integral_computed_torque", "ANTI_WINDUP"),
    ("DEFAULT_CONTROL_RATE", "twolink_pin.controllers.integral_computed_torque",
     "DEFAULT_CONTROL_RATE"),
    ("DEFAULT_INTEGRAL_RATIO", "twolink_pin.controllers.pid", "DEFAULT_INTEGRAL_RATIO"),
    ("DEFAULT_ADAPTIVE_DT", "twolink_pin.controllers.adaptive", "DEFAULT_DT"),
)  # fmt: skip

__all__ = [
    "ANTI_WINDUP",
    "DEFAULT_ADAPTIVE_DT",
    "DEFAULT_CONTROL_RATE",
    "DEFAULT_INTEGRAL_RATIO",
    "LAW_SOURCES",
    "MAX_QP_UNKNOWNS",
]
