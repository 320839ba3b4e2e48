"""A single Panda reaches past an obstacle: collision avoidance > position > posture, under the
Panda's published limits. The avoidance is a level of inequality rows (velocity dampers on the
distances of the arm's links to a sphere) above every task: a hard constraint.

    python -m examples.panda_avoid [--duration 2.0]

Runs the reach twice, with and without the avoidance level, and prints the closest the arm came
to the sphere (distances recomputed from the logged configurations) and the final errors.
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
from wbc.limits import PANDA

DT = 0.002  # s, 500 Hz
LINKS = [f"panda_link{k}_0" for k in (4, 5, 6, 7)] + ["panda_hand_0"]


def build() -> tuple[pin.Model, pin.GeometryModel, np.ndarray]:
    """The Panda with its fingers locked (7 joints) and its convex collision model plus a
    sphere of radius 8 cm in front of it."""
    panda = example_robot_data.load("panda")
    fingers = [panda.model.getJointId(f"panda_finger_joint{i}") for i in (1, 2)]
    model, geometry = pin.buildReducedModel(panda.model, panda.collision_model, fingers, panda.q0)
    geometry = convex_geometry_model(geometry)
    geometry.removeAllCollisionPairs()
    sphere = pin.GeometryObject("obstacle", 0, pin.SE3(np.eye(3), np.array([0.5, 0.0, 0.45])),
                                coal.Sphere(0.08))  # fmt: skip
    geometry.addGeometryObject(sphere)
    return model, geometry, panda.q0[:7]


def reach(
    model: pin.Model, geometry: pin.GeometryModel, q0: np.ndarray, duration: float, avoid: bool
) -> tuple[np.ndarray, float]:
    """Drive the hand 35 cm forward through the sphere's side; returns (q log, position error)."""
    config = wbc.Configuration(model, q0)
    position = wbc.PositionTask(config, "panda_hand_tcp", gain=4.0)
    posture = wbc.PostureTask(config, gain=1.0)
    position.set_target(position.compute_position(config) + np.array([0.35, 0.0, -0.15]))
    stack: list[wbc.Task | CollisionAvoidance] = [position, posture]
    if avoid:  # the hard constraint: a level of inequality rows above every task
        stack.insert(0, CollisionAvoidance(model, geometry, [("obstacle", link) for link in LINKS]))
    motion = wbc.MotionLimit.from_limits(model, PANDA.limits(model))
    controller = wbc.Controller(config, stack, limits=[motion])
    log = [np.array(config.q)]
    for _ in range(round(duration / DT)):
        config.update(config.integrate(controller.compute_velocity(config, DT).q_dot, DT))
        log.append(np.array(config.q))
    return np.array(log), float(np.linalg.norm(position.compute_error(config)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0, help="reaching time (s)")
    args = parser.parse_args()
    model, geometry, q0 = build()
    pairs = [("obstacle", link) for link in LINKS]
    for avoid in (False, True):
        log, error = reach(model, geometry, q0, args.duration, avoid)
        closest = min(min_pair_distances(model, geometry, pairs, log), key=lambda p: p.distance)
        label = "with avoidance" if avoid else "without avoidance"
        print(
            f"{label}: closest {closest.distance * 1000:.1f} mm ({closest.first} to "
            f"{closest.second} at t = {closest.sample * DT:.2f} s), position error {error:.3f} m"
        )


if __name__ == "__main__":
    main()
