"""The strict hierarchy's solvers: the lexicographic QP sequence and the damped null-space method.

:class:`LexicographicSolver` (and :func:`solve_lexicographic`) solve levels ``(A_k, b_k)`` in
priority order under a box; :func:`solve_nullspace` is the damped null-space method, for
comparison. Both return a :class:`LexicographicResult` with one :class:`LevelReport` per level.
"""

from .backends import ProxQPBackend, QPBackend, QPOutcome, QpsolversBackend, make_backend
from .level_rules import Box
from .lexicographic import LexicographicSolver, solve_lexicographic
from .linalg import condition_number, condition_numbers, full_svd, singular_values
from .nullspace import (
    closed_form_result,
    damped_pseudo_inverse,
    solve_nullspace,
    solve_nullspace_stacked,
)
from .problem import LevelLayout, StackedLevels
from .results import LevelReport, LevelStatus, LexicographicResult

__all__ = [
    "Box",
    "LevelLayout",
    "LevelReport",
    "LevelStatus",
    "LexicographicResult",
    "LexicographicSolver",
    "ProxQPBackend",
    "QPBackend",
    "QPOutcome",
    "QpsolversBackend",
    "StackedLevels",
    "closed_form_result",
    "condition_number",
    "condition_numbers",
    "damped_pseudo_inverse",
    "full_svd",
    "make_backend",
    "singular_values",
    "solve_lexicographic",
    "solve_nullspace",
    "solve_nullspace_stacked",
]
