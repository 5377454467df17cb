"""UR5 of example-robot-data: the paper's controllers on a 6-DOF arm.

Computed torque ``tau = M(q) v + C(q, qd) + G(q)`` (Guechi et al., Eq. 8) with
the analytic-MPC outer loop (``w0 = 3.5 rad/s``, ``zeta = 0.9``, Eqs. 15-26) or
the LQ one (``R = 1/150``, Eqs. 29-37) drives the UR5 from its neutral
configuration through the registry's default step, +0.5 rad on every joint.
With an exact model every joint follows ``e'' + k2 e' + k1 e = 0``: the same
settling time on every joint, whatever the arm.

Prints the per-joint step metrics (torques [N m], settling time [s] with the
0.05 rad band, overshoot [rad], peak torque as a fraction of the URDF effort
limit) and the end-effector ("tool0") displacement [m]. ``--html OUT.html``
also writes a self-contained Meshcat replay; no browser is ever opened.

    python examples/ur5_step.py [--duration 4] [--controller lq] [--html ur5.html]
"""

from __future__ import annotations

import argparse
import sys

from arm_step import add_arguments, run  # examples/arm_step.py, beside this script


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run("ur5", parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
