"""A step of every joint of any registry robot under computed torque.

Computed torque ``tau = M(q) v + C(q, qd) + G(q)`` (Guechi et al., Eq. 8) with
the analytic-MPC outer loop (``w0 = 3.5 rad/s``, ``zeta = 0.9``, Eqs. 15-26) or
the LQ one (``R = 1/150``, Eqs. 29-37) moves the robot from its default
configuration through the registry's default step (``twolink_pin.models.robots``).
With an exact model every joint follows ``e'' + k2 e' + k1 e = 0``: the same
settling time on every joint, whatever the arm.

Prints the per-joint step metrics (torques [N m], settling time [s] with the
0.05 rad band, overshoot [rad], peak torque as a fraction of the URDF effort
limit) and the end-effector displacement [m]. ``--html OUT.html`` also writes
a self-contained Meshcat replay; no browser is ever opened.
``ur5_step.py`` and ``panda_step.py`` are this script for one robot.

    python examples/arm_step.py --robot ur10 [--duration 4] [--controller lq] [--html ur10.html]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from twolink_pin.controllers import AnalyticMPC, ComputedTorque, ControllerError, LQRegulator

from twolink_pin import SimulationOptions, TwoLinkPinError, simulate, step_metrics
from twolink_pin.models.robots import default_q0, default_qref, load_robot, robot_spec
from twolink_pin.simulation.metrics import metrics_table


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options shared by the arm examples."""
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time [s]")
    parser.add_argument("--controller", choices=("mpc", "lq"), default="mpc")
    parser.add_argument("--w0", type=float, default=3.5, help="MPC natural frequency [rad/s]")
    parser.add_argument("--zeta", type=float, default=0.9, help="MPC damping [-]")
    parser.add_argument("--R", type=float, default=1 / 150, help="LQ control weight")
    parser.add_argument("--saturate", action="store_true", help="clip torques to URDF limits")
    parser.add_argument("--lock", nargs="+", default=[], metavar="JOINT", help="lock more joints")
    parser.add_argument("--html", metavar="OUT.html", help="write a Meshcat replay")
    parser.add_argument("--headless", action="store_true", help="accepted; no browser is opened")


def run(name: str, args: argparse.Namespace) -> int:
    """Simulate the step of robot ``name`` and print its metrics; the exit status."""
    try:
        spec = robot_spec(name)
        robot = load_robot(name, locked_joints=(*spec.locked_joints, *args.lock))
        q0 = default_q0(spec, robot)
        q_ref = default_qref(spec, robot, q0)
        if args.controller == "mpc":
            outer = AnalyticMPC.from_damping(zeta=args.zeta, w0=args.w0)
        else:
            outer = LQRegulator(args.R)
        limits = robot.torque_limits if args.saturate else None
        options = SimulationOptions(duration=args.duration, torque_limits=limits)
        controller = ComputedTorque(robot, outer)
        traj = simulate(robot, controller, q_ref, q0, options=options, label=args.controller)
        metrics = step_metrics(traj, torque_limits=robot.torque_limits)
        print(f"{name}: {robot.nv} joints, end effector {robot.ee_frame}, {args.controller}")
        print(metrics_table(metrics, robot.joint_names))
        move = traj.ee[-1] - traj.ee[0]
        print(f"end effector moved by {np.round(move, 4).tolist()} m")
        print(f"max |final error| = {np.max(np.abs(traj.error[-1])):.2e} rad")
        if args.html:
            from twolink_pin.visualization.replay import replay_html

            print(f"wrote {replay_html([traj], args.html, robot=robot)}")
    except (TwoLinkPinError, ControllerError) as error:
        print(f"{name}_step: error: {error}", file=sys.stderr)
        return 2
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="ur5", help="a name of twolink_pin.ROBOTS")
    add_arguments(parser)
    args = parser.parse_args(argv)
    return run(args.robot, args)


if __name__ == "__main__":
    sys.exit(main())
