"""A single Panda reaches a target pose: position > orientation > posture, under the Panda's
published position, velocity, acceleration and jerk limits (``wbc.limits.PANDA``).

    python -m examples.panda_reach [--duration 2.0]

Prints the final position and orientation errors and whether the command stream (ending with a
braking phase to rest) passes ``wbc.check_commands`` against the same limits.
"""

from __future__ import annotations

import argparse

import example_robot_data
import numpy as np
import pinocchio as pin

import wbc
from wbc.limits import PANDA

DT = 0.002  # s, 500 Hz


def build_reach() -> tuple[
    wbc.Configuration, wbc.PositionTask, wbc.OrientationTask, wbc.KinematicLimits,
    wbc.MotionLimit, wbc.Controller,
]:  # fmt: skip
    """The Panda, its stack, targets and limits (also timed by ``bench/dispatches.py``)."""
    # The Panda of example-robot-data with its two fingers locked: seven arm joints.
    panda = example_robot_data.load("panda")
    fingers = [panda.model.getJointId(f"panda_finger_joint{i}") for i in (1, 2)]
    model = pin.buildReducedModel(panda.model, fingers, panda.q0)
    config = wbc.Configuration(model, panda.q0[:7])

    # The stack, most important first; the targets: 20 cm forward and down, turned 30 degrees.
    position = wbc.PositionTask(config, "panda_hand_tcp", gain=5.0)
    orientation = wbc.OrientationTask(config, "panda_hand_tcp", gain=5.0)
    posture = wbc.PostureTask(config, gain=1.0)
    position.set_target(position.compute_position(config) + np.array([0.2, 0.1, -0.15]))
    orientation.set_target(pin.exp3(np.array([0.0, 0.0, np.pi / 6])) @ orientation.target)

    # The Panda's published limits as one viable box per tick (it replaces the model's limits).
    limits = PANDA.limits(model)
    motion = wbc.MotionLimit.from_limits(model, limits)
    controller = wbc.Controller(config, [position, orientation, posture], limits=[motion])
    return config, position, orientation, limits, motion, controller


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0, help="reaching time (s)")
    args = parser.parse_args()

    config, position, orientation, limits, motion, controller = build_reach()

    q_start = np.array(config.q)
    commands = []
    for _ in range(round(args.duration / DT)):
        q_dot = controller.compute_velocity(config, DT).q_dot
        commands.append(q_dot)
        config.update(config.integrate(q_dot, DT))
    # Brake to rest within the limits: the robot accepts a motion only if it ends at rest.
    while np.any(controller.history.velocity) or np.any(controller.history.acceleration):
        q_dot = motion.braking_command(config, DT, controller.history)
        controller.history.record(q_dot, DT)
        commands.append(q_dot)
        config.update(config.integrate(q_dot, DT))

    check = wbc.check_commands(np.array(commands), DT, limits, positions=q_start)
    print(f"position error:    {np.linalg.norm(position.compute_error(config)):.2e} m")
    print(f"orientation error: {np.linalg.norm(orientation.compute_error(config)):.2e} rad")
    print(
        f"{len(commands)} commands; check_commands: executable={check.executable}, "
        f"{check.violation_count} violations, peak acceleration "
        f"{check.acceleration_ratio_max:.0%} and jerk {check.jerk_ratio_max:.0%} of the limits"
    )
    raise SystemExit(0 if check.executable else 1)


if __name__ == "__main__":
    main()
