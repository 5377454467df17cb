"""Franka Emika Panda of example-robot-data: the paper's controllers on a 7-DOF arm.

The Panda URDF has nine joints; its two finger joints are locked by default
(``pin.buildReducedModel``), so the controlled arm has 7 DOF. Its neutral
configuration violates joint 4's limits (-3.07, -0.07) rad, so the run starts
from the SRDF's "default" posture ``(0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4)`` and
steps by +0.3 rad on every joint (the registry's documented default step).

Computed torque ``tau = M(q) v + C(q, qd) + G(q)`` (Guechi et al., Eq. 8) with
the analytic-MPC outer loop (``w0 = 3.5 rad/s``, ``zeta = 0.9``) or the LQ one
(``R = 1/150``): with an exact model every joint follows
``e'' + k2 e' + k1 e = 0``. Prints the per-joint step metrics (torques [N m],
settling time [s], overshoot [rad], peak torque / URDF effort limit) and the
displacement of the end effector ("panda_hand_tcp") [m]. ``--lock JOINT ...``
locks more joints (held at their default-posture value); ``--html OUT.html``
writes a self-contained Meshcat replay; no browser is ever opened.

    python examples/panda_step.py [--duration 4] [--saturate] [--lock panda_joint7]
"""

from __future__ import annotations

import argparse
import sys

from arm_step import add_arguments, run  # examples/arm_step.py, beside this script


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run("panda", parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
