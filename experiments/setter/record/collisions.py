"""How close the setter's collision pairs came during an episode, recomputed from the logged
configurations with the project's collision model (independent of the controller's rows)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robots import DualPanda, setter_collision_model
from robots.collision import setter_pairs
from wbc.checks import PairMinimum, closest_pair


def closest_approach(
    robot: DualPanda,
    q_log: np.ndarray,
    collision_model: pin.GeometryModel | None = None,
    every: int = 1,
) -> PairMinimum:
    """The pair of the setter's collision pairs that came closest over ``q_log`` (T, nq), with
    its signed distance (m) and sample; ``every`` > 1 checks every ``every``-th sample only."""
    model = setter_collision_model(robot) if collision_model is None else collision_model
    closest = closest_pair(robot.model, model, setter_pairs(model), q_log[::every])
    return PairMinimum(closest.first, closest.second, closest.distance, closest.sample * every)
