"""The solver's validated inputs: the stacked levels and the box.

Validation happens once, when one of these is built; the solver then trusts them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validation import all_finite, as_finite_matrix, as_finite_vector
from ..exceptions import InvalidArgumentError


class StackedLevels:
    """Every level's ``(A_k, b_k)`` stacked in priority order, validated.

    Parameters
    ----------
    A:
        Every level's matrix stacked, shape ``(m, n)``, finite (copied to a C-contiguous float64
        array when it is not one already).
    b:
        Every level's target stacked, shape ``(m,)``, finite.
    row_counts:
        Rows per level, ``sum(row_counts) == m``, each >= 0.
    names:
        Optional label per level, used in error messages.
    """

    def __init__(
        self,
        A: ArrayLike,
        b: ArrayLike,
        row_counts: Sequence[int],
        names: Sequence[str] | None = None,
    ) -> None:
        self.A = np.ascontiguousarray(A, dtype=np.float64)
        self.b = np.ascontiguousarray(b, dtype=np.float64)
        self.row_counts = tuple(int(count) for count in row_counts)
        self.names = tuple(names) if names is not None else None
        if self.A.ndim != 2:
            raise InvalidArgumentError(f"A must be a 2-D matrix (m, n), got shape {self.A.shape}")
        total = sum(self.row_counts)
        if any(count < 0 for count in self.row_counts) or total != self.A.shape[0]:
            raise InvalidArgumentError(
                f"row_counts {list(self.row_counts)} must be >= 0 and add up to the "
                f"{self.A.shape[0]} rows of A"
            )
        if self.b.shape != (total,):
            raise InvalidArgumentError(f"b must have shape ({total},), got {self.b.shape}")
        if self.names is not None and len(self.names) != len(self.row_counts):
            raise InvalidArgumentError(
                f"{len(self.names)} names given for {len(self.row_counts)} levels"
            )
        self.row_starts = np.cumsum([0, *self.row_counts], dtype=np.int64)
        if not all_finite(self.A, self.b):
            self._raise_non_finite()

    @classmethod
    def from_pairs(
        cls, levels: Sequence[tuple[ArrayLike, ArrayLike]], n: int | None = None
    ) -> StackedLevels:
        """From pairs ``(A_k, b_k)``, each checked (the message names the level).

        ``n`` is the number of columns when known (needed when there are no levels).
        """
        matrices = []
        targets = []
        for index, level in enumerate(levels):
            if len(level) != 2:
                raise InvalidArgumentError(
                    f"level {index} must be a pair (A, b), got {len(level)} items"
                )
            A = as_finite_matrix(level[0], n, f"A of level {index}")
            n = A.shape[1]
            matrices.append(A)
            targets.append(as_finite_vector(level[1], A.shape[0], f"b of level {index}"))
        if n is None:
            raise InvalidArgumentError(
                "the problem size is unknown: give at least one level or bounds"
            )
        return cls(
            np.concatenate(matrices) if matrices else np.empty((0, n)),
            np.concatenate(targets) if targets else np.empty(0),
            [A.shape[0] for A in matrices],
        )

    @property
    def n(self) -> int:
        """Number of variables (columns)."""
        return int(self.A.shape[1])

    def __len__(self) -> int:
        return len(self.row_counts)

    def level(self, index: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Views ``(A_k (m_k, n), b_k (m_k,))`` of level ``index``."""
        first, last = int(self.row_starts[index]), int(self.row_starts[index + 1])
        return self.A[first:last], self.b[first:last]

    def label(self, index: int) -> str:
        """``level k`` or ``level k ('name')`` for messages."""
        return f"level {index}" + (f" ({self.names[index]!r})" if self.names else "")

    def _raise_non_finite(self) -> None:
        for index in range(len(self.row_counts)):
            A, b = self.level(index)
            if not np.isfinite(A).all():
                raise InvalidArgumentError(f"A of {self.label(index)} must be finite")
            if not np.isfinite(b).all():
                raise InvalidArgumentError(f"b of {self.label(index)} must be finite")


class Box:
    """Bounds ``lower <= x <= upper``, shape ``(n,)`` each, validated.

    Infinite entries mean unbounded; NaN and ``lower > upper`` are refused.
    """

    def __init__(self, lower: ArrayLike | None, upper: ArrayLike | None, n: int) -> None:
        low = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=np.float64)
        high = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=np.float64)
        for name, bound in (("lower", low), ("upper", high)):
            if bound.shape != (n,):
                raise InvalidArgumentError(f"{name} must have shape ({n},), got {bound.shape}")
            if np.isnan(bound).any():
                raise InvalidArgumentError(f"{name} must not contain NaN")
        if (low > high).any():
            bad = np.flatnonzero(low > high)
            raise InvalidArgumentError(f"lower > upper at indices {bad.tolist()}: the box is empty")
        self.lower = low
        self.upper = high
