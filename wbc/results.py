"""Result dataclasses of the lexicographic solvers (QP hierarchy and null-space method)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class LevelReport:
    """Diagnostics of one level of a lexicographic solve.

    ``residual`` is ``||A x - b||`` at the *final* solution (task units); ``free_dimension`` the
    number of free directions the level could use; ``rank`` how many it then fixed;
    ``solve_time`` the level's wall time (s): levels solved in closed form in one compiled call
    (status ``SOLVED_INTERIOR``) share that call's time equally.
    """

    residual: float
    solved: bool
    status: str
    iterations: int
    solve_time: float
    free_dimension: int
    rank: int


@dataclass(frozen=True)
class LexicographicResult:
    """Result of :func:`solve_lexicographic`.

    Attributes
    ----------
    x:
        The solution, shape ``(n,)``: the last successfully solved level's optimum.
    levels:
        One :class:`LevelReport` per level, in priority order.
    """

    x: NDArray[np.float64]
    levels: tuple[LevelReport, ...]

    @property
    def residuals(self) -> NDArray[np.float64]:
        """``||A_k x - b_k||`` for every level, shape ``(p,)``."""
        return np.array([level.residual for level in self.levels])

    @property
    def solved(self) -> bool:
        """True when every level was solved."""
        return all(level.solved for level in self.levels)

    @property
    def status(self) -> str:
        """``"solved"``, or ``"failed at level k: <solver status>"`` (k counted from 0)."""
        for index, level in enumerate(self.levels):
            if not level.solved:
                return f"failed at level {index}: {level.status}"
        return "solved"

    @property
    def statuses(self) -> tuple[str, ...]:
        """The solver status of every level."""
        return tuple(level.status for level in self.levels)
