"""The controller's default against the exact hierarchy near singular starts
(``python bench/reach.py [--targets 4] [--seconds 10]``).

Two figures for ``Controller(...)`` (its default singularity band, opened on stalled levels)
and ``Controller(..., singularity_band=0)`` (the exact hierarchy), 500 Hz:

* **out of reach**: a single Panda (fingers locked), a FrameTask (default gain) toward
  :data:`bench.bounded_cases.FAR_TARGET` with its start orientation, over a PostureTask, under
  the published Panda limits (MotionLimit, 5% margin), ``--seconds``: over the last second, the
  median ``|q_dot|`` (rad/s) and the largest share of ticks on which a joint's command changes
  sign (commands below 1e-6 rad/s count as 0);
* **reachable from a stretched start**: a UR5 from ``pin.neutral`` (arm straight, model
  limits) and the Panda with joint 4 at its upper limit (elbow straight, Panda limits), a
  FrameTask over a PostureTask toward the frame's placement at ``--targets`` seeded random
  configurations: the time (s) until the position error is below 1 mm, and its ratio default /
  exact (``inf``: not within ``--seconds``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

import wbc  # noqa: E402
from bench.bounded_cases import (  # noqa: E402
    FAR_TARGET,
    HAND,
    single_panda_model,
    single_panda_motion_limit,
)
from bench.settle import motion_figures  # noqa: E402

DT = 0.002
SEED = 3
#: How close (m) the frame must come for a reachable target to count as reached.
REACHED = 1e-3


def controller(
    config: wbc.Configuration, stack: list[wbc.Task], limits: list[wbc.Limit] | None, exact: bool
) -> wbc.Controller:
    """The controller with its defaults, or the exact hierarchy (``singularity_band=0``)."""
    if exact:
        return wbc.Controller(config, stack, limits=limits, singularity_band=0.0)
    return wbc.Controller(config, stack, limits=limits)


def out_of_reach(exact: bool, seconds: float) -> dict[str, float]:
    """Settling figures of the single Panda reaching for :data:`FAR_TARGET`."""
    model, q0, _ = single_panda_model()
    config = wbc.Configuration(model, q0)
    start = config.get_transform_frame_to_world(HAND)
    task = wbc.FrameTask(config, HAND, target=pin.SE3(start.rotation, FAR_TARGET))
    control = controller(
        config, [task, wbc.PostureTask(config)], [single_panda_motion_limit(model)], exact
    )
    commands = []
    for _ in range(round(seconds / DT)):
        q_dot = control.compute_velocity(config, DT).q_dot
        commands.append(q_dot)
        config.update(config.integrate(q_dot, DT))
    return motion_figures(np.array(commands), round(1.0 / DT))


def time_to_reach(
    model: pin.Model, frame: str, q0: NDArray[np.float64], q_target: NDArray[np.float64],
    limits: list[wbc.Limit] | None, exact: bool, seconds: float,
) -> float:  # fmt: skip
    """Seconds until ``frame`` is within :data:`REACHED` of its position at ``q_target``."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_target)
    target = pin.SE3(data.oMf[model.getFrameId(frame)])
    config = wbc.Configuration(model, q0)
    task = wbc.FrameTask(config, frame, target=target)
    control = controller(config, [task, wbc.PostureTask(config)], limits, exact)
    for tick in range(round(seconds / DT)):
        if np.linalg.norm(task.compute_error(config)[:3]) < REACHED:
            return tick * DT
        q_dot = control.compute_velocity(config, DT).q_dot
        config.update(config.integrate(q_dot, DT))
    return float("inf")


def stretched_cases(
    targets: int,
) -> list[tuple[str, pin.Model, str, NDArray[np.float64], NDArray[np.float64], list | None]]:
    """``(name, model, frame, q0, q_target, limits)`` for the UR5 and the Panda."""
    import example_robot_data

    rng = np.random.default_rng(SEED)
    ur5 = example_robot_data.load("ur5").model
    panda, panda_home, _ = single_panda_model()
    stretched = panda_home.copy()
    stretched[3] = panda.upperPositionLimit[3]
    cases = []
    for k in range(targets):
        low, high = ur5.lowerPositionLimit, ur5.upperPositionLimit
        q_ur5 = np.clip(rng.uniform(-1.5, 1.5, ur5.nq), low, high)
        cases.append((f"ur5 #{k}", ur5, "tool0", pin.neutral(ur5), q_ur5, None))
        q_panda = np.clip(panda_home + rng.uniform(-0.6, 0.6, panda.nq),
                          panda.lowerPositionLimit + 0.1, panda.upperPositionLimit - 0.1)  # fmt: skip
        limits = [single_panda_motion_limit(panda)]
        cases.append((f"panda #{k}", panda, HAND, stretched, q_panda, limits))
    return cases


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated time per run")
    parser.add_argument("--targets", type=int, default=4, help="reachable targets per robot")
    args = parser.parse_args(argv)
    for exact in (False, True):
        figures = out_of_reach(exact, args.seconds)
        parts = ", ".join(f"{key} {value:.3g}" for key, value in figures.items())
        print(f"out of reach, {'exact' if exact else 'default'}: {parts}")
    ratios = []
    for name, model, frame, q0, q_target, limits in stretched_cases(args.targets):
        times = [time_to_reach(model, frame, q0, q_target, limits, exact, args.seconds)
                 for exact in (False, True)]  # fmt: skip
        ratio = times[0] / times[1] if np.isfinite(times[1]) else float("nan")
        ratios.append(ratio)
        print(f"{name}: time to 1 mm default {times[0]:.3f} s, exact {times[1]:.3f} s, "
              f"default / exact {ratio:.3f}")  # fmt: skip
    print(f"largest default / exact: {np.nanmax(ratios):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
