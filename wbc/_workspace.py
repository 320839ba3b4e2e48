"""Arrays the lexicographic solver reuses from tick to tick, cached by problem shape."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

Key = TypeVar("Key")
Value = TypeVar("Value")


class Layout:
    """Where each level's rows sit in the stacked arrays, and the compiled descent's outputs.

    ``row_starts`` (p + 1,) int64: level k's rows are ``row_starts[k]:row_starts[k + 1]``;
    ``ranks``, ``frees``, ``kinds`` (p,) int64 and ``norms`` (p,) are written by
    :func:`~wbc._kernels.descend` and read right after each call.
    """

    def __init__(self, rows: tuple[int, ...]) -> None:
        self.row_starts = np.cumsum([0, *rows], dtype=np.int64)
        self.ranks = np.zeros(len(rows), dtype=np.int64)
        self.frees = np.zeros(len(rows), dtype=np.int64)
        self.kinds = np.zeros(len(rows), dtype=np.int64)
        self.norms = np.zeros(len(rows))


class Workspace:
    """Per-shape caches: identities, zero multipliers and the level layouts."""

    def __init__(self) -> None:
        self._identities: dict[int, NDArray[np.float64]] = {}
        self._kernel_identities: dict[int, NDArray[np.float64]] = {}
        self._zeros: dict[int, NDArray[np.float64]] = {}
        self._layouts: dict[tuple[int, ...], Layout] = {}

    def identity(self, n: int) -> NDArray[np.float64]:
        """``np.eye(n)``, read-only."""
        return _cached(self._identities, n, lambda: _read_only(np.eye(n)))

    def kernel_identity(self, n: int) -> NDArray[np.float64]:
        """``np.eye(n)`` for the compiled descent (writable, as numba expects; never written)."""
        return _cached(self._kernel_identities, n, lambda: np.eye(n))

    def zeros(self, n: int) -> NDArray[np.float64]:
        """``np.zeros(n)``, read-only: the multipliers of an interior optimum."""
        return _cached(self._zeros, n, lambda: _read_only(np.zeros(n)))

    def layout(self, rows: tuple[int, ...]) -> Layout:
        """The :class:`Layout` of levels with these row counts."""
        return _cached(self._layouts, rows, lambda: Layout(rows))


def _cached(cache: dict[Key, Value], key: Key, make: Callable[[], Value]) -> Value:
    value = cache.get(key)
    if value is None:
        value = cache[key] = make()
    return value


def _read_only(array: NDArray[np.float64]) -> NDArray[np.float64]:
    array.setflags(write=False)
    return array
