"""Double pendulum of example-robot-data: computed torque on the circle.

example-robot-data ships the same double pendulum twice: with revolute joints
(``double_pendulum``: ``nq = nv = 2``) and with continuous ones
(``double_pendulum_continuous``: each angle stored as ``(cos, sin)``, so
``nq = 4``, ``nv = 2``). Its URDF limits are all zero, which means "no limit".

The run goes from the joint angles ``q0 = (2.8, 0.5)`` rad to
``q_ref = (-2.8, -0.5)`` rad under computed torque with the analytic-MPC outer
loop (Guechi et al., Eqs. 15-26; ``w0 = 3.5 rad/s``, ``zeta = 0.9``). On the
continuous pendulum the error is taken on the circle with ``pin.difference``:
joint 1 goes the short way through +-pi, ``+0.683 rad``, and not ``-5.6 rad``
as on the revolute one, where -2.8 and 2.8 are 5.6 rad apart.

Prints the step metrics, how far each joint travelled [rad] and the final error
measured with ``pin.difference`` [rad]. ``--html OUT.html`` writes a Meshcat
replay; no browser is ever opened.

    python examples/double_pendulum.py [--revolute] [--duration 4] [--html pendulum.html]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pinocchio as pin
from twolink_pin.controllers import AnalyticMPC, ComputedTorque, ControllerError

from twolink_pin import SimulationOptions, TwoLinkPinError, simulate, step_metrics
from twolink_pin.models.robots import load_robot
from twolink_pin.simulation.metrics import metrics_table

#: Initial and reference joint angles [rad].
Q0_ANGLES = (2.8, 0.5)
QREF_ANGLES = (-2.8, -0.5)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--revolute", action="store_true", help="use the revolute pendulum (the long way round)"
    )
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time [s]")
    parser.add_argument("--w0", type=float, default=3.5, help="natural frequency [rad/s]")
    parser.add_argument("--zeta", type=float, default=0.9, help="damping [-]")
    parser.add_argument("--html", metavar="OUT.html", help="write a Meshcat replay")
    parser.add_argument("--headless", action="store_true", help="accepted; no browser is opened")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    name = "double_pendulum" if args.revolute else "double_pendulum_continuous"
    try:
        robot = load_robot(name)
        q0 = robot.configuration(Q0_ANGLES, "q0")
        q_ref = robot.configuration(QREF_ANGLES, "q_ref")
        outer = AnalyticMPC.from_damping(zeta=args.zeta, w0=args.w0)
        traj = simulate(
            robot,
            ComputedTorque(robot, outer),
            q_ref,
            q0,
            options=SimulationOptions(duration=args.duration),
            label="mpc",
        )
        metrics = step_metrics(traj, torque_limits=robot.torque_limits)
        print(f"{name}: nq = {robot.nq}, nv = {robot.nv}, end effector {robot.ee_frame}")
        print(metrics_table(metrics, robot.joint_names))
        # The integral of the joint velocity: how far each joint really went.
        travelled = np.sum(0.5 * (traj.v[1:] + traj.v[:-1]) * np.diff(traj.t)[:, None], axis=0)
        final = pin.difference(robot.model, traj.q[-1], q_ref)
        print(f"travelled {np.round(travelled, 4).tolist()} rad")
        print(f"final error (pin.difference) {final.tolist()} rad")
        if args.html:
            from twolink_pin.visualization.replay import replay_html

            print(f"wrote {replay_html([traj], args.html, robot=robot)}")
    except (TwoLinkPinError, ControllerError) as error:
        print(f"double_pendulum: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
