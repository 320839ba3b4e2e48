"""What a task, a limit or an inequality constraint written in Python costs per tick, beside the
built-in ones: ``python bench/extensions.py [--blocks N]``.

On the dual Panda at its home configuration (``robots.dual_panda``), in one process, the
methods taking turns in blocks of 200 calls (a median per call over the blocks, us):

* ``compute_rows`` of the built-in position and orientation tasks (one compiled call each), of
  the same tasks written in Python (``examples/user_tasks.py``) and of a subclass of the
  built-in task that overrides nothing (``Task.compute_rows``: its Python methods);
* the whole tick (``Controller.compute_velocity``) with the built-in tasks and with the Python
  ones in their place (position + orientation > posture, the model's limits);
* ``bounds`` of the built-in velocity limit and of a user's velocity box in Python, and
  ``compute_inequalities`` of a user's one-row speed cap.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # ``python bench/extensions.py`` from the project root
    sys.path.insert(0, str(ROOT))

from examples.user_tasks import UserOrientationTask, UserPositionTask  # noqa: E402
from robots.dual_panda import load_dual_panda  # noqa: E402
from wbc import (  # noqa: E402
    Box,
    CommandHistory,
    Configuration,
    Controller,
    OrientationTask,
    PositionTask,
    PostureTask,
    VelocityLimit,
)

DT = 0.002
CALLS = 200


class SubclassPositionTask(PositionTask):
    """A subclass of the built-in task: ``Task.compute_rows``, its Python methods."""


# [start:limit]
class UserVelocityLimit:
    """A user's limit in Python: ``|q_dot| <= limit``."""

    def __init__(self, limit: np.ndarray) -> None:
        self.name, self.limit = "user_velocity", limit

    def bounds(self, config: Configuration, dt: float, history: CommandHistory) -> Box:
        return Box(-self.limit, self.limit.copy())


# [end:limit]
# [start:constraint]


class SpeedCap:
    """A user's inequality constraint in Python: joint 0's velocity <= 0.5 rad/s (one row)."""

    def __init__(self, nv: int) -> None:
        self.name, self.model, self.max_rows, self.nv = "speed_cap", None, 1, nv

    def compute_inequalities(
        self, config: Configuration, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        C = np.zeros((1, self.nv))
        C[0, 0] = 1.0
        return C, np.array([0.5])


# [end:constraint]


def per_call(methods: dict[str, Callable[[], object]], blocks: int) -> dict[str, float]:
    """Median time per call (us) of each method, the methods taking turns in blocks."""
    times: dict[str, list[float]] = {name: [] for name in methods}
    for _ in range(blocks):
        for name, method in methods.items():
            start = time.perf_counter()
            for _ in range(CALLS):
                method()
            times[name].append((time.perf_counter() - start) / CALLS * 1e6)
    return {name: float(np.median(values)) for name, values in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--blocks", type=int, default=40, help="blocks of 200 calls per method")
    args = parser.parse_args()
    robot = load_dual_panda()
    config = Configuration(robot.model, robot.q_home)
    frame = robot.paddle_frame
    point, velocity = config.get_frame_position(frame) + 0.05, np.array([0.1, 0.0, 0.0])
    turn, spin = pin.exp3(np.array([0.0, 0.2, 0.1])) @ config.get_frame_rotation(frame), np.ones(3)
    position, subclass = PositionTask(config, frame), SubclassPositionTask(config, frame)
    orientation = OrientationTask(config, frame)
    for task in (position, subclass):
        task.set_target(point, velocity)
    orientation.set_target(turn, spin)
    user_position = UserPositionTask(config, frame, point, velocity, position.gain)
    user_orientation = UserOrientationTask(config, frame, turn, spin, orientation.gain)
    built_in = Controller(config, [[position, orientation], PostureTask(config)])
    user = Controller(config, [[user_position, user_orientation], PostureTask(config)])
    history = CommandHistory(config.nv)
    velocity_limit = VelocityLimit(robot.model)
    user_limit = UserVelocityLimit(np.array(robot.model.velocityLimit))
    cap = SpeedCap(config.nv)
    times = per_call(
        {
            "position: built-in compute_rows": lambda: position.compute_rows(config),
            "position: Python (user) compute_rows": lambda: user_position.compute_rows(config),
            "position: subclass compute_rows": lambda: subclass.compute_rows(config),
            "orientation: built-in compute_rows": lambda: orientation.compute_rows(config),
            "orientation: Python (user) compute_rows": lambda: user_orientation.compute_rows(config),
            "tick, built-in position + orientation": lambda: built_in.compute_velocity(config, DT),
            "tick, Python position + orientation": lambda: user.compute_velocity(config, DT),
            "limit: built-in VelocityLimit.bounds": lambda: velocity_limit.bounds(config, DT, history),
            "limit: Python velocity box bounds": lambda: user_limit.bounds(config, DT, history),
            "constraint: Python speed cap rows": lambda: cap.compute_inequalities(config, DT),
        },
        args.blocks,
    )  # fmt: skip
    for name, value in times.items():
        print(f"{name:45s} {value:8.2f} us")
    for kind in ("position", "orientation"):
        ratio = (
            times[f"{kind}: Python (user) compute_rows"] / times[f"{kind}: built-in compute_rows"]
        )
        print(f"{kind}: Python / built-in {ratio:.2f}")
    python, compiled = (
        times[f"tick, {kind} position + orientation"] for kind in ("Python", "built-in")
    )
    print(f"tick: {(python - compiled) / 2:.2f} us more per Python task ({python / compiled:.3f}x)")


if __name__ == "__main__":
    main()
