"""Named throws: the report's, the near-singular one (Table I), the edge of reach, and seeded
random throws."""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from experiments.setter.errors import ScenarioError
from robots import DualPanda, add_obstacle, setter_collision_model

from .ball import as_vector3, check_positive

#: Scenario names accepted by :func:`make_throw`.
SCENARIOS = ("report", "singular", "edge", "random", "collision")
#: The ``edge`` throw: the report's p0 and v0_z with a slower v0_x, so the ball is met farther out.
#: Found by ``python -m experiments.edge_scan`` (scan of v0_x, i.e. of the impact distance): with
#: v0_x >= -0.43 the two-handed grip cannot put the paddle centre on the impact point while
#: facing the desired normal; at -0.40 the impact point (0.82, 0, 1.5), 0.96 m from the
#: midpoint of the arm bases, is 5.2 cm beyond reach (normal-first probe), about the
#: report's Table I position error. The setter attempts it only with
#: ``SetterSettings(attempt_unreachable=True)``.
EDGE_V0X = -0.40

#: Ranges of the random throws (see :func:`random_throw`).
RANDOM_START_LOW = (1.2, -0.4, 1.3)
RANDOM_START_HIGH = (1.8, 0.4, 1.7)
#: The aim point is drawn in a box around the paddle's home centre (m, world).
RANDOM_AIM_OFFSET_LOW = (-0.15, -0.15, -0.15)
RANDOM_AIM_OFFSET_HIGH = (0.15, 0.15, 0.05)
#: Flight time to the aim point, in units of 1/sqrt(g) (so ~2-3 s at g = 1).
RANDOM_FLIGHT_TIME = (2.0, 3.0)
DEFAULT_AIM_CENTER = (0.0, 0.0, 1.87)


@dataclass(frozen=True, eq=False)
class Throw:
    """Initial ball position ``p0`` (m) and velocity ``v0`` (m/s) in the world, and a label."""

    p0: np.ndarray
    v0: np.ndarray
    name: str = "custom"

    def __post_init__(self) -> None:
        object.__setattr__(self, "p0", as_vector3(self.p0, "p0"))
        object.__setattr__(self, "v0", as_vector3(self.v0, "v0"))

    def as_dict(self) -> dict[str, object]:
        """JSON-friendly form."""
        return {"name": self.name, "p0": self.p0.tolist(), "v0": self.v0.tolist()}


def random_throw(
    rng: np.random.Generator, gravity: float, aim_center: np.ndarray | None = None
) -> Throw:
    """A throw that passes through the workspace.

    The start is uniform in ``RANDOM_START_LOW..HIGH`` (in front of the table, shoulder height);
    an aim point is drawn uniformly in ``aim_center + RANDOM_AIM_OFFSET_LOW..HIGH`` and a flight
    time ``T`` uniformly in ``RANDOM_FLIGHT_TIME / sqrt(g)``; ``v0`` is the velocity that reaches
    the aim point after ``T``. (Drawing ``v0`` directly would send most throws nowhere near the
    arms.) The planner still chooses its own impact point, the closest approach to the paddle.
    """
    g = check_positive(gravity, "gravity")
    center = np.array(DEFAULT_AIM_CENTER if aim_center is None else aim_center, dtype=float)
    p0 = rng.uniform(RANDOM_START_LOW, RANDOM_START_HIGH)
    aim = center + rng.uniform(RANDOM_AIM_OFFSET_LOW, RANDOM_AIM_OFFSET_HIGH)
    flight_time = rng.uniform(*RANDOM_FLIGHT_TIME) / np.sqrt(g)
    v0 = (aim - p0 + 0.5 * np.array([0.0, 0.0, g]) * flight_time**2) / flight_time
    return Throw(p0, v0, "random")


def make_throw(
    scenario: str, gravity: float = 1.0, seed: int = 0, aim_center: np.ndarray | None = None
) -> Throw:
    """The throw of a named scenario (``report``, ``singular``, ``edge``, ``random`` with
    ``seed``, or ``collision``: the report throw, with :func:`pole_collision_model`'s pole).

    ``report`` and ``singular`` are the original program's throws for its g = 1 world; ``edge``
    is ours (see ``EDGE_V0X``).
    """
    if scenario in ("report", "collision"):  # collision: the same throw, a pole in the way
        return Throw(np.array([1.5, 0.0, 1.5]), np.array([-1.0, 0.0, 0.85]), scenario)
    if scenario == "singular":
        return Throw(np.array([1.5, 0.0, 1.5]), np.array([-0.55, 0.0, 0.85]), "singular")
    if scenario == "edge":
        return Throw(np.array([1.5, 0.0, 1.5]), np.array([EDGE_V0X, 0.0, 0.85]), "edge")
    if scenario == "random":
        return random_throw(np.random.default_rng(seed), gravity, aim_center)
    raise ScenarioError(
        f"unknown scenario {scenario!r}; valid scenarios are: {', '.join(SCENARIOS)}"
    )


#: The ``collision`` scenario: the report throw with a pole standing on the table at this (x, y)
#: (m, world), where without collision avoidance an arm comes within 5 mm of it (found by
#: ``python -m experiments.collision_scan``).
COLLISION_POLE = (0.10, -0.70)
#: The pole: a box of this width (m, square section) and height (m), standing on the table top
#: (z = 1 m), under the left arm's second link.
POLE_WIDTH = 0.05
POLE_HEIGHT = 0.35


def pole_collision_model(
    robot: DualPanda,
    where: tuple[float, float] = COLLISION_POLE,
    height: float = POLE_HEIGHT,
    visual: bool = False,
) -> pin.GeometryModel:
    """The setter's collision model with a pole (``obstacle_pole``) of ``height`` (m) at
    ``where`` (x, y, m); ``visual``: also add it to ``robot.visual_model`` (for the viewer;
    this changes the robot)."""
    model = setter_collision_model(robot)
    placement = pin.SE3(np.eye(3), np.array([where[0], where[1], 1.0 + height / 2]))
    visual_model = robot.visual_model if visual else robot.visual_model.copy()
    shape = coal.Box(POLE_WIDTH, POLE_WIDTH, height)
    add_obstacle(model, visual_model, "obstacle_pole", shape, placement)
    return model
