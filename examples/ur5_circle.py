"""A UR5 draws a horizontal circle with its tool: position (with the circle's velocity as
feed-forward) > posture, under the model's velocity and position limits.

    python -m examples.ur5_circle [--duration 4.0]

Prints the largest tracking error after the first half second and over the last lap.
"""

from __future__ import annotations

import argparse

import example_robot_data
import numpy as np

import wbc

DT = 0.002  # s
RADIUS = 0.1  # m
PERIOD = 2.0  # s per lap


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=4.0, help="simulated time (s)")
    args = parser.parse_args()

    model = example_robot_data.load("ur5").model
    # An elbow-up start away from the stretched-out (singular) zero configuration.
    config = wbc.Configuration(model, [0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    tool = wbc.PositionTask(config, "tool0", gain=20.0)
    posture = wbc.PostureTask(config, gain=1.0)  # keeps the redundant wrist near its start
    controller = wbc.Controller(config, [tool, posture])  # the model's own limits

    start = tool.compute_position(config)
    centre = start - np.array([RADIUS, 0.0, 0.0])  # the circle passes through the start
    omega = 2.0 * np.pi / PERIOD
    errors = []
    for tick in range(round(args.duration / DT)):
        angle = omega * tick * DT
        # Target on the circle and its velocity: the feed-forward makes tracking exact.
        point = centre + RADIUS * np.array([np.cos(angle), np.sin(angle), 0.0])
        velocity = RADIUS * omega * np.array([-np.sin(angle), np.cos(angle), 0.0])
        tool.set_target(point, velocity)
        errors.append(np.linalg.norm(tool.compute_error(config)))
        q_dot = controller.compute_velocity(config, DT).q_dot
        config.update(config.integrate(q_dot, DT))

    settled = np.array(errors[round(0.5 / DT) :])
    last_lap = np.array(errors[-round(PERIOD / DT) :])
    print(f"{len(errors)} ticks over {args.duration} s, circle radius {RADIUS} m")
    print(f"tracking error after 0.5 s: max {settled.max():.2e} m")
    print(f"tracking error over the last lap: max {last_lap.max():.2e} m")


if __name__ == "__main__":
    main()
