"""Compiled (numba) arithmetic of the lexicographic solver, shared by its Python and compiled
paths: the rank rule, the snapped box, the start point and the residuals, and the argument
types of the compiled descent (:mod:`wbc.solver.descent`).

A level's optimum is *interior* when its regularised least-squares minimiser keeps every bounded
row strictly inside the level's (snapped) box: no bound is active, every multiplier is zero, and
the minimiser, which has a closed form in the singular directions of ``M = A Z``, *is* the QP's
optimum. :func:`~wbc.solver.descent.descend_levels` runs that closed form level after level; a level
whose step would leave the box is solved by the exact active-set method, and the descent stops
at a level only when that method gives up (the level then needs the QP backend). Compiled once
per machine (``cache=True``: numba keeps the machine code on disk; note that numba does not
notice when a *called* compiled function's module changes: after editing one of these modules
remove ``wbc/solver/__pycache__/*.nb[ic]``).
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from . import tolerances as tol

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
Mask = NDArray[np.bool_]
Counts = NDArray[np.int64]


class Outcome(IntEnum):
    """What the compiled solver did with a level: the one set of status codes of the compiled
    code, written by :func:`~wbc.solver.descent.descend_levels` into ``DescentOutputs.kinds`` and
    returned by the active-set method (:func:`~wbc.solver.active_set.project`). An
    :class:`~enum.IntEnum`, so numba compiles it and an ``int64`` array stores it; the first
    four have the names of the :class:`~wbc.solver.results.LevelStatus` they report."""

    #: Closed form: the level's optimum keeps every bound inactive.
    SOLVED_INTERIOR = 0
    #: The higher levels left no freedom.
    NO_FREE_DIRECTION = 1
    #: The level has no rows.
    EMPTY = 2
    #: A bound is active: solved exactly by the active-set method (KKT checked).
    SOLVED_ACTIVE_SET = 3
    #: A bound is active and the active-set method is off: the level goes to the QP backend.
    NEEDS_QP = 4
    #: The active-set method reached its iteration cap: the level goes to the QP backend.
    ITERATION_CAP = 5
    #: The active-set method's answer failed the KKT check: the level goes to the QP backend.
    KKT_FAILED = 6


class Tolerances(NamedTuple):
    """The solver's scalars, as one argument of the compiled descent."""

    damping_squared: float
    regularisation: float
    rank_rtol: float
    rank_atol: float
    snap: float
    #: The active-set method's iteration cap (0: bounded levels go to the QP backend), its
    #: feasibility tolerance (units of x), relative dual and stationarity tolerances and the
    #: relative pivot below which working rows count as dependent.
    active_set_iterations: int
    feasibility: float
    dual_rtol: float
    stationarity_rtol: float
    independence_rtol: float
    #: The KKT check's allowance for the working rows' conditioning (units of round-off times
    #: their condition number, see :func:`~wbc.solver.active_set.kkt_holds`).
    conditioning_factor: float
    #: Each level's singularity band (p,) (0: off), relative to the level's own size; empty:
    #: no level has one (see :func:`per_level`).
    singularity_bands: Vector


def make_tolerances(
    damping: float, active_set: bool = True, singularity_bands: Vector | None = None
) -> Tolerances:
    """The solver's :class:`Tolerances` (:mod:`wbc.solver.tolerances`) for ``damping``;
    ``active_set=False``: bounded levels are left to the QP backend; ``singularity_bands``: each
    level's band (p,), see :func:`hand_down` (None: none, every level exact)."""
    bands = np.zeros(0) if singularity_bands is None else singularity_bands
    return Tolerances(
        damping**2, tol.REGULARISATION, tol.RANK_RTOL, tol.RANK_ATOL, tol.BOUND_SNAP,
        tol.ACTIVE_SET_MAX_ITER if active_set else 0, tol.ACTIVE_SET_FEASIBILITY,
        tol.ACTIVE_SET_DUAL_RTOL, tol.ACTIVE_SET_STATIONARITY_RTOL,
        tol.ACTIVE_SET_INDEPENDENCE_RTOL, tol.ACTIVE_SET_CONDITIONING_FACTOR, bands,
    )  # fmt: skip


class Stack(NamedTuple):
    """The stacked levels: ``A`` (m, n), ``b`` (m,), ``row_starts`` (p + 1,) int64, and their
    inequality rows ``C`` (k, n), ``d`` (k,), ``inequality_starts`` (p + 1,) int64."""

    A: Matrix
    b: Vector
    row_starts: Counts
    C: Matrix
    d: Vector
    inequality_starts: Counts


class Held(NamedTuple):
    """The higher levels' inequality rows the next levels must keep, ``C x <= d``: rows
    ``[:count]`` of arrays with room for every inequality row of the stack."""

    C: Matrix
    d: Vector


class Box(NamedTuple):
    """The box ``lower <= x <= upper`` on the joint velocity, shape ``(n,)`` each (rad/s or m/s);
    infinite entries mean no bound.

    The one box type from the limits to the solver: every :class:`~wbc.limits.Limit` returns
    one, the controller's limits' table intersects them (:class:`~wbc.limits.LimitTable`, in the
    solver's compiled call), the solver checks the result once (:func:`~wbc.solver.problem.box_start`: shapes, NaN, ``lower <= upper``) and
    its compiled descent reads the same two arrays. An immutable named tuple: building one is
    cheap; see :meth:`of` to build one from array-likes.
    """

    lower: Vector
    upper: Vector

    @classmethod
    def of(cls, lower: ArrayLike | None, upper: ArrayLike | None, n: int) -> Box:
        """The box of ``n`` entries from array-likes (``None``: no bound on that side), as
        float arrays; not yet checked (the solver does that)."""
        low = np.full(n, -np.inf) if lower is None else np.asarray(lower, dtype=np.float64)
        high = np.full(n, np.inf) if upper is None else np.asarray(upper, dtype=np.float64)
        return cls(low, high)


class DescentOutputs(NamedTuple):
    """Written by :func:`~wbc.solver.descent.descend_levels`, one row/entry per level: the solution after the level
    (p, n), the rank it fixed, the free dimension it had, what happened (an :class:`Outcome`),
    the active-set iterations;
    ``norms`` and ``violations`` (p,): when every level is done, each level's residual and
    inequality violation at the final ``x``. ``states`` (p, n + k) int8 is read and written:
    each level's active rows (+1 upper, -1 lower; the box's n rows, then the inequality rows),
    last tick's on entry (the active-set method's warm start). ``rotations`` (p, K, K) and
    ``rotation_sizes`` (p,) are read and written too: each level's Jacobi rotations of its last
    small SVD (:func:`~wbc.solver.small_svd.level_svd`'s memory; ``K = 0``: none kept)."""

    xs: Matrix
    ranks: Counts
    frees: Counts
    kinds: Counts
    norms: Vector
    iterations: Counts
    states: NDArray[np.int8]
    violations: Vector
    rotations: NDArray[np.float64]
    rotation_sizes: Counts
    #: Rows ``[a | beta]`` (n, n + 1) that a level's singularity band hands to the next level
    #: (:func:`hand_down`), ``carried_count[0]`` of them; read and cleared by that level.
    carried: Matrix
    carried_count: Counts


@njit(cache=True)
def per_level(values: Vector, level: int, default: float) -> float:
    """``values[level]``, or ``default`` when ``values`` has no entry for ``level``."""
    return values[level] if level < values.shape[0] else default


@njit(cache=True)
def rank_of(singular_values: Vector, scale: float, rtol: float, atol: float) -> int:
    """The rank rule: how many singular values exceed ``rtol * scale + atol`` (``scale``: the
    largest singular value, or the norm of the matrix the rank is judged against)."""
    tolerance = rtol * scale + atol
    rank = 0
    for value in singular_values:
        if value > tolerance:
            rank += 1
    return rank


@njit(cache=True)
def snapped_slack(low: float, high: float, x: float, snap: float) -> tuple[float, float]:
    """The step a row may take, ``(low - x, high - x)``, with slacks closer to 0 than ``snap``
    set to 0: a higher level that stopped within the QP's tolerance of a bound leaves ~1e-9
    slivers that make the QP crawl; ``z = 0`` stays feasible."""
    slack_low = low - x
    if slack_low > -snap:
        slack_low = 0.0
    slack_high = high - x
    if slack_high < snap:
        slack_high = 0.0
    return slack_low, slack_high


@njit(cache=True)
def start_point(low: Vector, high: Vector) -> tuple[bool, Vector, Mask, int]:
    """Whether ``low <= high`` entrywise (NaN fails) and the descent's start: ``clip(0, low,
    high)`` (n,), which rows are bounded (n,), how many (meaningful only when ordered)."""
    n = low.shape[0]
    x = np.zeros(n)
    bounded = np.empty(n, dtype=np.bool_)
    count = 0
    ordered = True
    for i in range(n):
        if not low[i] <= high[i]:
            ordered = False
        x[i] = min(max(0.0, low[i]), high[i])
        bounded[i] = is_bounded(low[i], high[i])
        count += bounded[i]
    return ordered, x, bounded, count


@njit(cache=True)
def is_bounded(low: float, high: float) -> bool:
    """Whether a row of the box has a finite bound on either side."""
    return bool(np.isfinite(low) or np.isfinite(high))


@njit(cache=True)
def band_rank(singular_values: Vector, rank: int, band: float, scale: float, last: bool) -> int:
    """How many of a level's ``rank`` directions stay in it under the singularity band: those
    above ``band`` times ``scale``, the level's own size (the Frobenius norm of its own rows
    in the free directions, not counting rows handed down to it); all of them when ``band`` or
    ``scale`` is 0 or the level is the last."""
    if band <= 0.0 or scale <= 0.0 or last or rank == 0:
        return rank
    return min(rank, rank_of(singular_values, scale, band, 0.0))


@njit(cache=True)
def hand_down(
    u: Matrix, singular_values: Vector, directions: Matrix, target: Vector, x: Vector,
    strong: int, rank: int, band: float, scale: float, damping_squared: float, carried: Matrix,
) -> int:  # fmt: skip
    """Write the level's near-singular directions ``i = strong .. rank - 1`` as weighted rows
    ``e_i d_i^T x' = e_i (d_i^T x + w_i)`` of the next level into ``carried`` (``d_i`` the
    direction in x, column ``i`` of ``directions`` (n, >= rank); ``u`` (m, >= rank) and
    ``target`` (m,) the level's left singular vectors and residual at ``x``): the damped step
    ``w_i = s_i (u_i . c) / (s_i^2 + (SINGULARITY_FILTER S)^2 (1 - r^2) + damping^2)`` (the
    level's own step ``(u_i . c) / s_i`` at the band's edge ``r = 1``) and the weight
    ``e_i = S r^2 / (1 - r^2)``, ``r = s_i / (band S)``, capped at ``SINGULARITY_WEIGHT_CAP S``
    (``S = scale``, the level's own size, see :func:`band_rank`). Returns how many rows it
    wrote."""
    n = x.shape[0]
    largest = scale
    edge = band * largest
    for k in range(rank - strong):
        i = strong + k
        ratio = singular_values[i] / edge
        weight = largest * min(ratio * ratio / (1.0 - ratio * ratio), tol.SINGULARITY_WEIGHT_CAP)
        # the damping fades out toward the band's edge, where the step is the level's own
        filter_squared = (tol.SINGULARITY_FILTER * largest) ** 2 * (1.0 - ratio * ratio)
        filter_squared += damping_squared
        demand = 0.0
        for r in range(target.shape[0]):
            demand += u[r, i] * target[r]
        step = singular_values[i] * demand / (singular_values[i] ** 2 + filter_squared)
        along_x = 0.0
        for j in range(n):
            carried[k, j] = weight * directions[j, i]
            along_x += directions[j, i] * x[j]
        carried[k, n] = weight * (along_x + step)
    return rank - strong


@njit(cache=True)
def level_regularisation(damping_squared: float, scale: float, squares: float) -> float:
    """A level's Tikhonov term: ``damping**2``, or at least ``scale`` times the level's size
    ``squares`` (its singular values squared plus its inequality rows' squared norms in the
    free directions), or ``scale`` itself when that size is 0 (a level of rows that cannot
    move): it makes the level strictly convex and picks its smallest step."""
    return max(damping_squared, scale * squares if squares > 0.0 else scale)


@njit(cache=True)
def held_slack(row: Vector, bound: float, x: Vector, snap: float) -> float:
    """How far ``row . x`` may still grow under ``bound`` (0 within ``snap`` of it, never < 0):
    the higher levels' solution keeps their rows to within the QP's tolerance."""
    slack = bound - float(row @ x)
    return slack if slack >= snap else 0.0


@njit(cache=True)
def hold_rows(held: Held, held_count: int, own_C: Matrix, own_d: Vector, x: Vector) -> int:
    """Append a solved level's rows to ``held`` as ``C x <= d + w*`` with its optimal slack
    ``w* = max(C x - d, 0)`` at ``x``; returns the new count."""
    for r in range(own_C.shape[0]):
        held.C[held_count] = own_C[r]
        held.d[held_count] = max(own_d[r], own_C[r] @ x)
        held_count += 1
    return held_count


@njit(cache=True)
def violation_norms(stack: Stack, x: Vector) -> Vector:
    """``||max(C_k x - d_k, 0)||`` of every level (p,)."""
    levels = stack.inequality_starts.shape[0] - 1
    norms = np.zeros(levels)
    for level in range(levels):
        total = 0.0
        for row in range(stack.inequality_starts[level], stack.inequality_starts[level + 1]):
            excess = stack.C[row] @ x - stack.d[row]
            if excess > 0.0:
                total += excess * excess
        norms[level] = np.sqrt(total)
    return norms


@njit(cache=True)
def residual_norms(stack: Stack, x: Vector) -> Vector:
    """``||A_k x - b_k||`` of every level (p,)."""
    residual = stack.A @ x - stack.b
    levels = stack.row_starts.shape[0] - 1
    norms = np.empty(levels)
    for level in range(levels):
        total = 0.0
        for row in range(stack.row_starts[level], stack.row_starts[level + 1]):
            total += residual[row] * residual[row]
        norms[level] = np.sqrt(total)
    return norms
