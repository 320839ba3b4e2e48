"""Arrays the lexicographic solver reuses from tick to tick, cached by problem shape."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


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
        identity = self._identities.get(n)
        if identity is None:
            identity = np.eye(n)
            identity.setflags(write=False)
            self._identities[n] = identity
        return identity

    def kernel_identity(self, n: int) -> NDArray[np.float64]:
        """``np.eye(n)`` for the compiled descent (writable, as numba expects; never written)."""
        identity = self._kernel_identities.get(n)
        if identity is None:
            identity = self._kernel_identities[n] = np.eye(n)
        return identity

    def zeros(self, n: int) -> NDArray[np.float64]:
        """``np.zeros(n)``, read-only: the multipliers of an interior optimum."""
        zeros = self._zeros.get(n)
        if zeros is None:
            zeros = np.zeros(n)
            zeros.setflags(write=False)
            self._zeros[n] = zeros
        return zeros

    def layout(self, rows: tuple[int, ...]) -> Layout:
        """The :class:`Layout` of levels with these row counts."""
        layout = self._layouts.get(rows)
        if layout is None:
            layout = self._layouts[rows] = Layout(rows)
        return layout
