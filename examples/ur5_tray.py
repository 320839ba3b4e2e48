"""Two UR5s carry a tray (fixed to arm a's flange, held by arm b's) along a horizontal circle:
collision avoidance > closed chain > tray pose > posture, under the models' joint limits.

    python -m examples.ur5_tray [--duration 3.0]

Prints the largest closed-chain and tray errors, the joint-limit margin and the closest pair.
"""

from __future__ import annotations

import argparse

import coal
import example_robot_data
import numpy as np
import pinocchio as pin

import wbc
from wbc.checks import min_pair_distances
from wbc.constraints import CollisionAvoidance, convex_geometry_model
from wbc.models import Arm, DualArm, HeldObject, ObjectShape, compose_dual_arm

DT, HALF_GAP = 0.004, 0.15  # s; m from each flange to the tray's centre
RADIUS, PERIOD = 0.08, 3.0  # the tray's circle (m) and its period (s)
Q_START = np.array([0.0, -np.pi / 2, np.pi / 2, 0.0, np.pi / 2, 0.0])  # tool0 points along +x


def build() -> DualArm:
    """Arm b is arm a turned by pi about the world z axis; at ``Q_START`` each flange is
    ``HALF_GAP`` from the origin, facing the other, so the chain closes there."""
    robot, _, _, srdf = example_robot_data.load_full("ur5")
    pin.framesForwardKinematics(robot.model, robot.data, Q_START)
    flange = robot.data.oMf[robot.model.getFrameId("tool0")].translation  # at (x, y, z), facing +x
    base = pin.SE3(np.eye(3), np.array([-HALF_GAP - flange[0], -flange[1], 0.0]))
    turn = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, np.pi), np.zeros(3))
    arms = [Arm(robot.model, robot.collision_model, prefix, placement, robot.visual_model, srdf)
            for prefix, placement in (("a_", base), ("b_", turn * base))]  # fmt: skip
    level = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # tray axes in tool0's
    facing = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # b's tool0 in tray's
    tray = HeldObject(
        "tray", fixed_to="a_tool0", held_by="b_tool0",
        placement=pin.SE3(level, np.array([0.0, 0.0, HALF_GAP])),
        grip=pin.SE3(facing, np.array([HALF_GAP, 0.0, 0.0])),
        shapes=(ObjectShape("tray_plate", coal.Box(2.0 * HALF_GAP - 0.01, 0.25, 0.015)),),
    )  # fmt: skip
    return compose_dual_arm(arms[0], arms[1], tray)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time (s)")
    args = parser.parse_args()
    robot = build()  # below: all of its pairs, each arm's own (SRDF), between them, the tray's
    geometry = convex_geometry_model(robot.collision_model)
    config = wbc.Configuration(robot.model, robot.configuration(Q_START, Q_START))
    chain = robot.closed_chain_task(config)
    carry = wbc.FrameTask(config, "tray", gain=10.0)
    avoid = CollisionAvoidance(robot.model, geometry)  # 1 cm safety distance
    controller = wbc.Controller(config, [avoid, chain, carry, wbc.PostureTask(config, gain=1.0)])
    start, omega = carry.compute_placement(config), 2.0 * np.pi / PERIOD
    log, chain_errors, tray_errors = [np.array(config.q)], [], []
    for tick in range(round(args.duration / DT)):
        angle = omega * tick * DT  # now; the circle starts at the tray's start
        offset = RADIUS * np.array([np.cos(angle) - 1.0, np.sin(angle), 0.0])
        velocity = RADIUS * omega * np.array([-np.sin(angle), np.cos(angle), 0, 0, 0, 0])
        carry.set_target(pin.SE3(start.rotation, start.translation + offset), velocity)
        chain_errors.append(np.linalg.norm(chain.compute_error(config)[:3]))
        tray_errors.append(np.linalg.norm(carry.compute_error(config)[:3]))
        config.update(config.integrate(controller.compute_velocity(config, DT).q_dot, DT))
        log.append(np.array(config.q))
    chain_errors.append(np.linalg.norm(chain.compute_error(config)[:3]))
    q, model = np.array(log), robot.model
    margin = min((q - model.lowerPositionLimit).min(), (model.upperPositionLimit - q).min())
    speed = (np.abs(np.diff(q, axis=0)) / DT / model.velocityLimit).max()
    closest = min(min_pair_distances(model, geometry, None, q), key=lambda p: p.distance)
    print(f"{len(log) - 1} ticks over {args.duration} s, tray circle radius {RADIUS} m")
    print(f"closed-chain error: max {max(chain_errors):.2e} m, tray {max(tray_errors):.2e} m")
    print(f"joint-limit margin: min {margin:.3f} rad, peak speed {speed:.2f} of the limit")
    print(f"closest pair: {closest.distance * 1000:.1f} mm ({closest.first} to {closest.second}), "
          f"{len(geometry.collisionPairs)} pairs")  # fmt: skip


if __name__ == "__main__":
    main()
