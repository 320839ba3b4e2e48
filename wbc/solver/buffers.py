"""The arrays the lexicographic solver's compiled tick (:func:`~wbc.solver.tick.solve_tick`)
works in, allocated once per problem shape and reused from tick to tick."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .level_rules import DescentOutputs, Held
from .small_svd import SMALL_SVD_MAX


class TickBuffers(NamedTuple):
    """Everything :func:`~wbc.solver.tick.solve_tick` writes but a tick's record and command.

    ``outputs`` (and the same arrays as the plain tuple ``kernel_outputs``): the descent's
    per-level scratch and memory (:class:`~wbc.solver.level_rules.DescentOutputs`); ``held`` (and
    ``kernel_held``, a plain tuple): room for every inequality row; ``start`` (n,) and ``bounded`` (n,) bool: the tick's start point
    and bounded rows; ``warm_x`` (p, n) and ``warm`` (p,) int8: each level's last solution and
    what its multipliers were (the backend's warm start, :mod:`wbc.solver.tick`);
    ``basis_out`` (n, n): the basis before a level handed back; ``identity``: ``I`` (n, n),
    the descent's first basis (never written); ``memory_tail``: the fixed part of the call's
    ``memory`` tuple."""

    outputs: DescentOutputs
    kernel_outputs: tuple[Any, ...]
    held: Held
    kernel_held: tuple[Any, ...]
    start: NDArray[np.float64]
    bounded: NDArray[np.bool_]
    warm_x: NDArray[np.float64]
    warm: NDArray[np.int8]
    basis_out: NDArray[np.float64]
    identity: NDArray[np.float64]
    memory_tail: tuple[Any, ...]


class TickBanks(NamedTuple):
    """The buffers of a tick whose inequality rows compiled code counts (at most ``R``): the
    ``kernel`` tuple ``(states (R + 1, p (n + R)) int8, rotations (R + 1, p, K, K),
    rotation_sizes (R + 1, p), held C (R, n), held d (R,), identity (n, n))``, from which the
    compiled call takes the views of its row count ``k`` (the states of width ``n + k``: rows
    ``[k, :p (n + k)]`` reshaped), and the descent's outputs (``kernel_outputs``) shared by
    every ``k`` (the :class:`TickBuffers` of each ``k`` are the same arrays)."""

    kernel: tuple[Any, ...]
    kernel_outputs: tuple[Any, ...]


class Workspace:
    """The solver's buffers by problem shape: ``(levels, n, inequality rows)``.

    The active sets and the small SVDs' rotations persist per ``(levels, n + inequality
    rows)`` (a level's rows keep their places in them), the warm starts per ``(levels, n)``
    (a level's warm start outlives a change in the number of inequality rows)."""

    def __init__(self) -> None:
        self._buffers: dict[tuple[int, int, int], TickBuffers] = {}
        self._banks: dict[tuple[int, int, int], TickBanks] = {}
        self._memory: dict[tuple[int, int], tuple[NDArray[Any], ...]] = {}
        self._warm: dict[tuple[int, int], tuple[NDArray[Any], ...]] = {}
        self._identities: dict[int, NDArray[np.float64]] = {}
        self._zeros: dict[int, NDArray[np.float64]] = {}

    def buffers(self, levels: int, n: int, inequalities: int) -> TickBuffers:
        """The buffers of a problem of ``levels`` levels, ``n`` variables and ``inequalities``
        inequality rows (allocated on the first call for that shape)."""
        key = (levels, n, inequalities)
        buffers = self._buffers.get(key)
        if buffers is None:
            buffers = self._buffers[key] = self._allocate(levels, n, inequalities)
        return buffers

    def banks(self, levels: int, n: int, most: int) -> TickBanks:
        """The buffers of every problem of ``levels`` levels, ``n`` variables and 0 to
        ``most`` inequality rows at once (:class:`TickBanks`), allocated on the first call;
        :meth:`buffers` of each of those shapes returns views of them. The memory of a shape
        used before is copied in."""
        key = (levels, n, most)
        banks = self._banks.get(key)
        if banks is not None:
            return banks
        width = n + most
        shared = self._allocate(levels, n, 0)
        banks = TickBanks(
            (
                np.zeros((most + 1, levels * width), dtype=np.int8),  # states
                np.zeros((most + 1, levels, SMALL_SVD_MAX, SMALL_SVD_MAX)),  # rotations
                np.zeros((most + 1, levels), dtype=np.int64),  # rotation sizes
                np.zeros((most, n)), np.zeros(most), shared.identity,  # held C, d; I
            ),
            shared.kernel_outputs,
        )  # fmt: skip
        self._banks[key] = banks
        self._register(key, banks, shared)
        return banks

    def _register(self, key: tuple[int, int, int], banks: TickBanks, shared: TickBuffers) -> None:
        """Each row count's memory and buffers as views of ``banks`` (``shared``: the arrays
        every count shares), the memory a count had before copied in."""
        levels, n, most = key
        states, rotations, sizes, held_C, held_d, _ = banks.kernel
        for k in range(most + 1):
            memory = (states[k, : levels * (n + k)].reshape(levels, n + k), rotations[k], sizes[k])
            for mine, old in zip(memory, self._memory.get((levels, n + k), ()), strict=False):
                if mine is not old:
                    mine[...] = old
            self._memory[levels, n + k] = memory
            outputs = shared.outputs._replace(
                states=memory[0], rotations=memory[1], rotation_sizes=memory[2]
            )
            held = Held(held_C[:k], held_d[:k])
            self._buffers[levels, n, k] = shared._replace(
                outputs=outputs, kernel_outputs=tuple(outputs), held=held, kernel_held=tuple(held)
            )

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the banked shapes' buffers and memory: views of the banks, which a
        pickle would copy apart from them (rebuilt on load)."""
        state = self.__dict__.copy()
        counts = {(levels, n, k) for levels, n, most in self._banks for k in range(most + 1)}
        widths = {(levels, n + k) for levels, n, k in counts}
        state["_memory"] = {key: m for key, m in self._memory.items() if key not in widths}
        state["_buffers"] = {key: b for key, b in self._buffers.items() if key not in counts}
        state["_shared"] = {key: self._buffers[key[0], key[1], 0] for key in self._banks}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The pickled state, each bank's views rebuilt."""
        shared = state.pop("_shared")
        self.__dict__.update(state)
        for key, banks in self._banks.items():
            self._register(key, banks, shared[key])

    def _allocate(self, levels: int, n: int, inequalities: int) -> TickBuffers:
        width = n + inequalities
        memory = self._memory.get((levels, width))
        if memory is None:
            memory = self._memory[levels, width] = (
                np.zeros((levels, width), dtype=np.int8),  # states
                np.zeros((levels, SMALL_SVD_MAX, SMALL_SVD_MAX)),  # rotations
                np.zeros(levels, dtype=np.int64),  # rotation_sizes (none yet)
            )
        warm = self._warm.get((levels, n))
        if warm is None:
            warm = self._warm[levels, n] = (
                np.zeros((levels, n)),
                np.zeros(levels, dtype=np.int8),
            )
        states, rotations, rotation_sizes = memory
        outputs = DescentOutputs(
            np.zeros((levels, n)),  # xs
            np.zeros(levels, dtype=np.int64),  # ranks
            np.zeros(levels, dtype=np.int64),  # frees
            np.zeros(levels, dtype=np.int64),  # kinds
            np.zeros(levels),  # norms
            np.zeros(levels, dtype=np.int64),  # iterations
            states,
            np.zeros(levels),  # violations
            rotations,
            rotation_sizes,
            np.zeros((n, n + 1)),  # carried
            np.zeros(1, dtype=np.int64),  # carried_count
        )
        held = Held(np.zeros((inequalities, n)), np.zeros(inequalities))
        start, bounded = np.zeros(n), np.zeros(n, dtype=np.bool_)
        basis_out = np.zeros((n, n))
        return TickBuffers(
            outputs, tuple(outputs), held, tuple(held), start, bounded, warm[0], warm[1],
            basis_out, np.eye(n), (start, bounded, warm[0], warm[1], basis_out),
        )  # fmt: skip

    def identity(self, n: int) -> NDArray[np.float64]:
        """``np.eye(n)``, read-only."""
        identity = self._identities.get(n)
        if identity is None:
            identity = self._identities[n] = _read_only(np.eye(n))
        return identity

    def zeros(self, n: int) -> NDArray[np.float64]:
        """``np.zeros(n)``, read-only: the multipliers of an interior optimum."""
        zeros = self._zeros.get(n)
        if zeros is None:
            zeros = self._zeros[n] = _read_only(np.zeros(n))
        return zeros


def _read_only(array: NDArray[np.float64]) -> NDArray[np.float64]:
    array.setflags(write=False)
    return array
