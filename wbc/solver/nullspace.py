"""The damped null-space method: damped pseudo-inverses and successive null-space projections.

With the damped inverse ``J^+ = (J^T J + gamma^2 I)^-1 J^T``, every level's own joint velocity
``q_dot_k = J_k^+ x_dot_k`` is projected into the null space of all higher levels::

    q_dot = q_dot_1 + (I - J_1^+ J_1) q_dot_2 + (I - J_12^+ J_12) q_dot_3 + ...

where ``J_12`` stacks ``J_1`` and ``J_2``. No bounds are enforced. With ``gamma > 0`` the projectors
are not exact, so lower levels leak into higher ones; that is the method's price for robustness
near singularities. Every level uses its full Jacobian (``docs/report.md`` compares this with the
seed report's two-arm construction).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..validation import as_nonnegative
from .problem import StackedLevels
from .results import LevelReport, LevelStatus, LexicographicResult


def damped_pseudo_inverse(jacobian: NDArray[np.float64], damping: float) -> NDArray[np.float64]:
    """``(J^T J + damping^2 I)^-1 J^T``, shape ``(n, m)`` for ``J`` of shape ``(m, n)``."""
    n = jacobian.shape[1]
    gram = jacobian.T @ jacobian + damping**2 * np.eye(n)
    if damping > 0.0:
        return np.asarray(np.linalg.solve(gram, jacobian.T))
    return np.asarray(np.linalg.pinv(jacobian))


def closed_form_result(
    x: NDArray[np.float64],
    levels: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
    solve_times: Sequence[float],
) -> LexicographicResult:
    """Package a closed-form solution ``x`` (n,) of the levels ``(J_k, x_dot_k)`` as a result.

    A non-finite ``x`` is replaced by zero velocity and every level reports
    :attr:`~LevelStatus.NON_FINITE`; otherwise :attr:`~LevelStatus.SOLVED_CLOSED_FORM`.
    """
    finite = bool(np.all(np.isfinite(x)))
    if not finite:
        x = np.zeros(x.shape[0])
    reports = tuple(
        LevelReport(
            residual=float(np.linalg.norm(jacobian @ x - target)),
            violation=0.0,
            status=LevelStatus.SOLVED_CLOSED_FORM if finite else LevelStatus.NON_FINITE,
            detail="",
            iterations=0,
            solve_time=elapsed,
            free_dimension=x.shape[0],
            rank=0,
        )
        for (jacobian, target), elapsed in zip(levels, solve_times, strict=True)
    )
    return LexicographicResult(x, reports)


def solve_nullspace(
    levels: Sequence[tuple[ArrayLike, ArrayLike]], damping: float = 0.1
) -> LexicographicResult:
    """Solve the levels ``(J_k, x_dot_k)`` with the report's damped null-space formula.

    ``damping`` is gamma (0 gives the exact Moore-Penrose pseudo-inverse). Returns the same
    :class:`~wbc.solver.results.LexicographicResult` as the QP solver.
    """
    return solve_nullspace_stacked(StackedLevels.from_pairs(levels), damping)


def solve_nullspace_stacked(problem: StackedLevels, damping: float = 0.1) -> LexicographicResult:
    """:func:`solve_nullspace` on validated levels."""
    gamma = as_nonnegative(damping, "damping")
    n = problem.n
    checked = [problem.level(index) for index in range(len(problem))]
    x = np.zeros(n)
    stacked = np.zeros((0, n))
    times = []
    for jacobian, target in checked:
        start = time.perf_counter()
        own_velocity = damped_pseudo_inverse(jacobian, gamma) @ target
        if stacked.shape[0]:
            projector = np.eye(n) - damped_pseudo_inverse(stacked, gamma) @ stacked
            own_velocity = projector @ own_velocity
        x = x + own_velocity
        stacked = np.vstack([stacked, jacobian])
        times.append(time.perf_counter() - start)
    return closed_form_result(x, checked, times)
