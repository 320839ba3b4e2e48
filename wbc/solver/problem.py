"""The solver's validated inputs: the stacked levels, and the check of the box.

A level is ``(A_k, b_k)`` (minimise ``||A_k x - b_k||^2``) or ``(A_k, b_k, C_k, d_k)`` (also
minimise the violation of ``C_k x <= d_k``); either part may have zero rows. Validation happens
once, when one of these is built; the solver then trusts them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidArgumentError
from ..validation import (
    all_finite,
    as_matrix,
    as_vector,
    upper_rows_valid,
)
from .level_rules import Box, start_point


class LevelLayout:
    """How many equality and inequality rows each level has (and optional names), validated once.

    ``row_starts`` (p + 1,) int64: level k's rows of ``A``/``b`` are
    ``row_starts[k]:row_starts[k + 1]``; ``inequality_starts`` the same for ``C``/``d``.
    """

    def __init__(
        self,
        row_counts: Sequence[int],
        names: Sequence[str] | None = None,
        inequality_counts: Sequence[int] | None = None,
    ) -> None:
        self.row_counts = tuple(int(count) for count in row_counts)
        self.inequality_counts = (
            (0,) * len(self.row_counts)
            if inequality_counts is None
            else tuple(int(count) for count in inequality_counts)
        )
        if any(count < 0 for count in self.row_counts + self.inequality_counts):
            raise InvalidArgumentError(
                f"row counts must be >= 0, got {list(self.row_counts)} (equalities) and "
                f"{list(self.inequality_counts)} (inequalities)"
            )
        if len(self.inequality_counts) != len(self.row_counts):
            raise InvalidArgumentError(
                f"{len(self.inequality_counts)} inequality counts for {len(self.row_counts)} levels"
            )
        self.names = tuple(names) if names is not None else None
        if self.names is not None and len(self.names) != len(self.row_counts):
            raise InvalidArgumentError(
                f"{len(self.names)} names given for {len(self.row_counts)} levels"
            )
        self.rows = sum(self.row_counts)
        self.inequality_rows = sum(self.inequality_counts)
        self.row_starts = np.cumsum([0, *self.row_counts], dtype=np.int64)
        self.row_starts.setflags(write=False)
        #: Writable like the inequality starts compiled code writes (one compiled signature).
        self.inequality_starts = np.cumsum([0, *self.inequality_counts], dtype=np.int64)
        self._empty: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def __len__(self) -> int:
        return len(self.row_counts)

    def no_inequalities(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Empty ``C`` (0, n) and ``d`` (0,), shared by the problems of this layout (writable
        like the stacks with rows, so the compiled solver sees one array type: an empty
        array has no entry to write)."""
        empty = self._empty.get(n)
        if empty is None:
            empty = self._empty[n] = (np.empty((0, n)), np.empty(0))
        return empty

    def label(self, index: int) -> str:
        """``level k`` or ``level k ('name')`` for messages."""
        return f"level {index}" + (f" ({self.names[index]!r})" if self.names else "")


class StackedLevels:
    """Every level's ``(A_k, b_k)`` and ``(C_k, d_k)`` stacked in priority order, validated.

    Parameters
    ----------
    A:
        Every level's matrix stacked, shape ``(m, n)``, finite (copied to a C-contiguous float64
        array when it is not one already).
    b:
        Every level's target stacked, shape ``(m,)``, finite.
    layout:
        The rows of each level (:class:`LevelLayout`, ``layout.rows == m``), or the row counts.
    C, d:
        Every level's inequality rows ``C_k x <= d_k`` stacked, shapes ``(k, n)`` and ``(k,)``
        (``layout.inequality_rows == k``); none when omitted. ``d`` may hold ``inf`` (no bound).
    """

    def __init__(
        self,
        A: ArrayLike,
        b: ArrayLike,
        layout: LevelLayout | Sequence[int],
        C: ArrayLike | None = None,
        d: ArrayLike | None = None,
    ) -> None:
        self.A = np.ascontiguousarray(A, dtype=np.float64)
        self.b = np.ascontiguousarray(b, dtype=np.float64)
        self.layout = layout if isinstance(layout, LevelLayout) else LevelLayout(layout)
        rows = self.layout.rows
        if self.A.ndim != 2 or self.A.shape[0] != rows:
            raise InvalidArgumentError(
                f"A must have shape ({rows}, n) for levels of {list(self.layout.row_counts)} "
                f"rows, got {self.A.shape}"
            )
        if self.b.shape != (rows,):
            raise InvalidArgumentError(f"b must have shape ({rows},), got {self.b.shape}")
        n = self.A.shape[1]
        k = self.layout.inequality_rows
        if C is None and d is None and k == 0:
            self.C, self.d = self.layout.no_inequalities(n)
        else:
            self.C = np.ascontiguousarray(np.empty((0, n)) if C is None else C, dtype=np.float64)
            self.d = np.ascontiguousarray(np.empty(0) if d is None else d, dtype=np.float64)
        if self.C.shape != (k, n) or self.d.shape != (k,):
            raise InvalidArgumentError(
                f"C and d must have shapes ({k}, {n}) and ({k},) for levels of "
                f"{list(self.layout.inequality_counts)} inequality rows, got {self.C.shape} "
                f"and {self.d.shape}"
            )
        if not all_finite(self.A, self.b) or (k and not upper_rows_valid(self.C, self.d)):
            self._raise_non_finite()

    @classmethod
    def assembled(
        cls,
        A: NDArray[np.float64],
        b: NDArray[np.float64],
        layout: LevelLayout,
        C: NDArray[np.float64] | None = None,
        d: NDArray[np.float64] | None = None,
    ) -> StackedLevels:
        """Levels whose arrays the library allocated itself (the controller's assembly, once a
        tick): C-contiguous float64 ``A`` (m, n), ``b`` (m,), ``C`` (k, n), ``d`` (k,) of the
        shapes ``layout`` gives (these are not checked again; ``C``, ``d`` omitted: no
        inequality rows). Their *values* are checked as by the constructor (the tasks and the
        constraints computed them): a non-finite entry raises :class:`InvalidArgumentError`.
        """
        problem = cls.__new__(cls)
        problem.A = A
        problem.b = b
        problem.layout = layout
        if C is None or d is None:
            problem.C, problem.d = layout.no_inequalities(A.shape[1])
        else:
            problem.C, problem.d = C, d
        if not all_finite(A, b) or (
            layout.inequality_rows and not upper_rows_valid(problem.C, problem.d)
        ):
            problem._raise_non_finite()
        return problem

    @classmethod
    def filled(
        cls,
        A: NDArray[np.float64],
        b: NDArray[np.float64],
        layout: LevelLayout,
        C: NDArray[np.float64] | None = None,
        d: NDArray[np.float64] | None = None,
    ) -> StackedLevels:
        """Levels whose ``A`` (m, n) and ``b`` (m,) compiled code fills after this call (the
        controller's tick, :mod:`wbc.tasks.slots`), with ``C``, ``d`` as for :meth:`assembled`:
        nothing is checked here; the filler checks the values (see :meth:`check_values`)."""
        problem = cls.__new__(cls)
        problem.A = A
        problem.b = b
        problem.layout = layout
        if C is None or d is None:
            problem.C, problem.d = layout.no_inequalities(A.shape[1])
        else:
            problem.C, problem.d = C, d
        return problem

    def check_values(self) -> None:
        """Raise :class:`~wbc.exceptions.InvalidArgumentError` naming the level and the array
        of a non-finite value (``A``, ``b``, ``C``; ``d`` with NaN or ``-inf``), if any."""
        self._raise_non_finite()

    @classmethod
    def from_pairs(
        cls,
        levels: Sequence[tuple[ArrayLike, ArrayLike]],
        n: int | None = None,
        layouts: dict[tuple[tuple[int, ...], tuple[int, ...]], LevelLayout] | None = None,
    ) -> StackedLevels:
        """From ``(A_k, b_k)`` or ``(A_k, b_k, C_k, d_k)`` per level, each checked (the
        message names the level); ``d_k`` may hold ``inf``.

        ``n`` is the number of columns when known (needed when there are no levels);
        ``layouts``: a cache of the layouts already built, by row counts (a reused solver
        keeps one, so a problem of known shape builds none).
        """
        As: list[NDArray[np.float64]] = []
        bs: list[NDArray[np.float64]] = []
        Cs: list[NDArray[np.float64] | None] = []  # None: the level has no inequality rows
        ds: list[NDArray[np.float64] | None] = []
        for index, level in enumerate(levels):
            if len(level) not in (2, 4):
                raise InvalidArgumentError(
                    f"level {index} must be (A, b) or (A, b, C, d), got {len(level)} items"
                )
            A = as_matrix(level[0], n, f"A of level {index}")
            n = A.shape[1]
            b = as_vector(level[1], A.shape[0], f"b of level {index}")
            As.append(A)
            bs.append(b)
            if len(level) == 4:
                C = as_matrix(level[2], n, f"C of level {index}")
                d = np.asarray(level[3], dtype=float)
                if d.shape != (C.shape[0],):
                    raise InvalidArgumentError(
                        f"d of level {index} must have shape ({C.shape[0]},) without NaN or "
                        f"-inf, got shape {d.shape}"
                    )
                Cs.append(C)
                ds.append(d)
            else:
                Cs.append(None)
                ds.append(None)
        if n is None:
            raise InvalidArgumentError(
                "the problem size is unknown: give at least one level or bounds"
            )
        counts = tuple(A.shape[0] for A in As)
        inequality_counts = tuple(0 if C is None else C.shape[0] for C in Cs)
        key = (counts, inequality_counts)
        layout = None if layouts is None else layouts.get(key)
        if layout is None:
            layout = LevelLayout(counts, inequality_counts=inequality_counts)
            if layouts is not None:
                layouts[key] = layout
        A_all = np.concatenate(As) if As else np.empty((0, n))
        b_all = np.concatenate(bs) if bs else np.empty(0)
        if layout.inequality_rows:
            C_all = np.concatenate([np.empty((0, n)) if C is None else C for C in Cs])
            d_all = np.concatenate([np.empty(0) if d is None else d for d in ds])
            return cls.assembled(A_all, b_all, layout, C_all, d_all)
        return cls.assembled(A_all, b_all, layout)

    @property
    def n(self) -> int:
        """Number of variables (columns)."""
        return int(self.A.shape[1])

    @property
    def row_starts(self) -> NDArray[np.int64]:
        """(p + 1,): level k's rows are ``row_starts[k]:row_starts[k + 1]``."""
        return self.layout.row_starts

    @property
    def row_counts(self) -> tuple[int, ...]:
        """Rows per level."""
        return self.layout.row_counts

    def __len__(self) -> int:
        return len(self.layout)

    @property
    def has_inequalities(self) -> bool:
        """Whether any level has inequality rows."""
        return self.layout.inequality_rows > 0

    def level(self, index: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Views ``(A_k (m_k, n), b_k (m_k,))`` of level ``index``."""
        first, last = int(self.layout.row_starts[index]), int(self.layout.row_starts[index + 1])
        return self.A[first:last], self.b[first:last]

    def inequalities(self, index: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Views ``(C_k (k_k, n), d_k (k_k,))`` of level ``index``."""
        starts = self.layout.inequality_starts
        first, last = int(starts[index]), int(starts[index + 1])
        return self.C[first:last], self.d[first:last]

    def _raise_non_finite(self) -> None:
        for index in range(len(self.layout)):
            A, b = self.level(index)
            C, d = self.inequalities(index)
            label = self.layout.label(index)
            for name, value in (("A", A), ("b", b), ("C", C)):
                if not np.isfinite(value).all():
                    raise InvalidArgumentError(f"{name} of {label} must be finite")
            if np.isnan(d).any() or (d == -np.inf).any():
                raise InvalidArgumentError(f"d of {label} must not hold NaN or -inf")


def box_start(box: Box, n: int) -> tuple[Box, NDArray[np.float64], NDArray[np.bool_], int]:
    """Check ``box`` for ``n`` unknowns and return ``(box, start, bounded, bounded_count)``:
    the box as float arrays, the point of the box nearest to 0 (n,) (the solver's start), which
    entries have a finite bound (n,) and how many.

    Raises :class:`~wbc.exceptions.InvalidArgumentError` for a shape other than ``(n,)``, NaN or
    ``lower > upper`` (an empty box).
    """
    low, high = box
    if not (type(low) is np.ndarray and low.dtype == np.float64):
        low = np.asarray(low, dtype=np.float64)
    if not (type(high) is np.ndarray and high.dtype == np.float64):
        high = np.asarray(high, dtype=np.float64)
    if low.shape == high.shape == (n,):
        ordered, start, bounded, count = start_point(low, high)
        if ordered:  # the common case
            return Box(low, high), start, bounded, count
    for name, bound in (("lower", low), ("upper", high)):
        if bound.shape != (n,):
            raise InvalidArgumentError(f"{name} must have shape ({n},), got {bound.shape}")
    for name, bound in (("lower", low), ("upper", high)):
        if np.isnan(bound).any():
            raise InvalidArgumentError(f"{name} must not contain NaN")
    bad = np.flatnonzero(low > high)
    raise InvalidArgumentError(f"lower > upper at indices {bad.tolist()}: the box is empty")
