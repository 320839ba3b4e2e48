"""Talos, a 38-velocity humanoid on a free-flying base, keeps both feet where they are, its
centre of mass over them and its posture, while its hands move.

    python -m examples.talos_balance [--duration 2.0]

Stack: both feet (FrameTask, 12 rows) > CoM over the feet (x, y) > both hands (position) >
posture. Prints the feet's drift, the CoM's horizontal error and the hands' errors.
"""

from __future__ import annotations

import argparse

import example_robot_data
import numpy as np

import wbc

DT = 0.005  # s, 200 Hz


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time (s)")
    args = parser.parse_args()

    talos = example_robot_data.load("talos")
    config = wbc.Configuration(talos.model, talos.q0)  # q = [base x y z quaternion; 32 joints]

    # Top priority, one level: both feet stay where they are (6 rows each, world axes).
    feet = [wbc.FrameTask(config, f"{side}_sole_link") for side in ("left", "right")]
    # Then the CoM's horizontal position over the middle of the feet (rows x, y of ComTask).
    com = wbc.ComTask(config)
    middle = 0.5 * (feet[0].target.translation + feet[1].target.translation)
    com.set_target([middle[0], middle[1], com.compute_com(config)[2]])
    # Then the hands: 15 cm forward and 10 cm up for the left one, 10 cm down for the right one.
    hands = [wbc.PositionTask(config, f"arm_{side}_7_link", gain=5.0) for side in ("left", "right")]
    hand_targets = [
        hands[0].compute_position(config) + np.array([0.15, 0.0, 0.1]),
        hands[1].compute_position(config) + np.array([0.0, 0.0, -0.1]),
    ]
    for hand, target in zip(hands, hand_targets, strict=True):
        hand.set_target(target)
    posture = wbc.PostureTask(config, gain=1.0)

    # The joints' limits; the base is left free: example-robot-data's free-flyer "limits" are a
    # sampling box of +-1 m, and Talos's base starts at z = 1.02 m, outside it.
    limits: list[wbc.Limit] = [
        wbc.VelocityLimit(talos.model),
        wbc.PositionLimit(talos.model, bound_translations=False),
    ]
    stack: list[wbc.Level | wbc.Task | wbc.TaskRows] = [
        wbc.Level.of(feet),
        wbc.TaskRows(com, [0, 1]),
        wbc.Level.of(hands),
        posture,
    ]
    controller = wbc.Controller(config, stack, limits=limits)

    for _ in range(round(args.duration / DT)):
        q_dot = controller.compute_velocity(config, DT).q_dot
        config.update(config.integrate(q_dot, DT))

    # The feet's targets are their start placements: their errors are the drift.
    drift = max(np.linalg.norm(foot.compute_error(config)[:3]) for foot in feet)
    turn = max(np.linalg.norm(foot.compute_error(config)[3:]) for foot in feet)
    print(f"feet drift: {drift:.2e} m, {turn:.2e} rad")
    print(f"CoM horizontal error: {np.linalg.norm(com.compute_error(config)[:2]):.2e} m")
    for side, hand in zip(("left", "right"), hands, strict=True):
        print(f"{side} hand error: {np.linalg.norm(hand.compute_error(config)):.2e} m")


if __name__ == "__main__":
    main()
