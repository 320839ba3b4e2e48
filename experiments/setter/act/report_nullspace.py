"""The report's null-space construction, arm by arm (report III.B-C and IV.A).

wbc's ``"nullspace"`` solver gives every level its own velocity from the level's full 14-column
damped pseudo-inverse. The report builds the secondary and tertiary velocities differently: it
inverts only arm 2's columns of the task Jacobian (the paddle hangs on arm 2) and moves arm 1 so
that the closed chain is kept to first order::

    q_dot_k2 = (J_k2)^+ x_dot_k
    q_dot_k1 = -(J_p1)^+ J_p2 q_dot_k2

where ``J_p1``/``J_p2`` are arm 1's/arm 2's columns of the primary (closed-chain) Jacobian and
every ``^+`` is the damped inverse ``(J^T J + gamma^2 I)^-1 J^T``. The quaternary (posture)
velocity is ``lambda_q (q_d - q)`` as such. The four velocities are then combined with the same
successive projections as wbc's solver::

    q_dot = q_dot_p + (I - J_p^+ J_p) q_dot_s + (I - J_ps^+ J_ps) q_dot_t + (I - J_pst^+ J_pst) q_dot_q

This module is an experiment-side solver (``SetterSettings(solver="nullspace-arm-split")``); it
returns wbc's :class:`~wbc.TickResult` so the episode loop and its log are unchanged.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from experiments.setter.errors import ScenarioError
from wbc import Configuration, Fallback, Level, TickResult, TickTimings, damped_pseudo_inverse
from wbc.limits import CommandHistory
from wbc.solver import closed_form_result
from wbc.stack import StackAssembly
from wbc.tasks import PostureTask


def arm_split_velocity(
    primary: NDArray[np.float64],
    jacobian: NDArray[np.float64],
    target: NDArray[np.float64],
    arm1: slice,
    arm2: slice,
    damping: float,
) -> NDArray[np.float64]:
    """One level's own joint velocity, the report's way: arm 2 from its columns, arm 1 through
    the chain (``primary`` is the closed-chain Jacobian ``J_p``)."""
    if np.any(jacobian[:, arm1]):
        raise ScenarioError("the arm-split construction needs a task that depends on arm 2 only")
    q_dot = np.zeros(jacobian.shape[1])
    q_dot[arm2] = damped_pseudo_inverse(jacobian[:, arm2], damping) @ target
    q_dot[arm1] = -damped_pseudo_inverse(primary[:, arm1], damping) @ (
        primary[:, arm2] @ q_dot[arm2]
    )
    return q_dot


class ArmSplitNullspaceController:
    """A drop-in for :class:`wbc.Controller` (``compute_velocity``, ``levels``) that solves the
    stack with the report's arm-split construction; the first level must be the closed chain."""

    solver = "nullspace-arm-split"

    def __init__(
        self,
        config: Configuration,
        stack: Sequence[Level],
        arm1: slice,
        arm2: slice,
        damping: float = 0.1,
    ) -> None:
        self.levels = tuple(stack)
        if len(self.levels) < 2:
            raise ScenarioError("the arm-split construction needs a primary and a second level")
        self.nv = config.nv
        self.arm1, self.arm2 = arm1, arm2
        self.damping = float(damping)
        self.limits = None
        self._assembly = StackAssembly(self.levels, config)
        #: The commands issued (the robot's motion, e.g. for the splines' start and braking).
        self.history = CommandHistory(config.nv)

    def reset(self) -> None:
        """The robot is at rest: forget the previous commands."""
        self.history.reset()

    def compute_velocity(self, config: Configuration, dt: float) -> TickResult:
        """Joint velocity of one tick (no bounds: the report's method enforces none)."""
        start = time.perf_counter()
        problem = self._assembly.assemble(config, dt)
        jacobians = [problem.level(k)[0] for k in range(len(problem))]
        targets = [problem.level(k)[1] for k in range(len(problem))]
        assembled = time.perf_counter()
        gamma, n = self.damping, self.nv
        primary = jacobians[0]
        x = damped_pseudo_inverse(primary, gamma) @ targets[0]
        times = [time.perf_counter() - assembled]
        for index in range(1, len(self.levels)):
            level_start = time.perf_counter()
            level, jacobian, target = self.levels[index], jacobians[index], targets[index]
            if all(isinstance(task, PostureTask) for task in level.tasks):
                own = target.copy()  # lambda_q (q_d - q): the report uses it as a joint velocity
            else:
                own = arm_split_velocity(primary, jacobian, target, self.arm1, self.arm2, gamma)
            stacked = np.vstack(jacobians[:index])
            projector = np.eye(n) - damped_pseudo_inverse(stacked, gamma) @ stacked
            x = x + projector @ own
            times.append(time.perf_counter() - level_start)
        solved = time.perf_counter()
        solution = closed_form_result(x, list(zip(jacobians, targets, strict=True)), times)
        finite = solution.solved
        self.history.record(solution.x, dt)
        return TickResult(
            q_dot=solution.x,
            solution=solution,
            level_names=tuple(level.name for level in self.levels),
            problem=problem,
            bounds=None,
            fallback=Fallback.NONE if finite else Fallback.ZERO_VELOCITY,
            timings=TickTimings(
                assembly=assembled - start, solve=solved - assembled, solve_per_level=tuple(times)
            ),
        )
