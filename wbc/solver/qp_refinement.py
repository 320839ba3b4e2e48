"""Exact refinements of a level's QP answer: the active-set polish and the interior minimiser.

Both take the QP of :mod:`wbc.solver.backends` (``min 1/2 z^T H z + g^T z`` subject to
``lower <= C z <= upper``) and return a better answer or None (keep the solver's).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from .tolerances import DUAL_ACTIVE_RTOL, POLISH_FEASIBILITY_TOL, POLISH_OBJECTIVE_RTOL


def polish_solution(
    H: NDArray[np.float64],
    g: NDArray[np.float64],
    C: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    z: NDArray[np.float64],
    duals: NDArray[np.float64],
    active_tolerance: float = POLISH_FEASIBILITY_TOL,
) -> NDArray[np.float64] | None:
    """Refine an approximate solution to machine precision on its active set, or return None.

    The rows with a non-zero multiplier ``duals`` are taken as equalities and the resulting
    equality-constrained QP is solved exactly (null-space method). The refined point is kept only
    if it is feasible (to ``active_tolerance``) and does not increase the objective. A strict hierarchy needs this: a level's optimum fixes the next level's feasible
    set, and an objective accurate to eps leaves the fixed task values accurate only to sqrt(eps).
    ``H`` must be positive definite on the null space of the active rows.
    """
    # Active rows by their multipliers (ProxQP: positive at the upper bound, negative at the
    # lower): a row touching its bound with a zero multiplier is weakly active and left free.
    threshold = DUAL_ACTIVE_RTOL * (1.0 + float(np.max(np.abs(duals), initial=0.0)))
    at_upper = (duals > threshold) & np.isfinite(upper)
    at_lower = (duals < -threshold) & np.isfinite(lower)
    active = at_upper | at_lower
    target = np.where(at_upper, upper, lower)[active]
    rows = C[active]
    # Move minimally from z: onto the active rows, then a Newton step within their null space.
    # Pseudo-inverses (not inverses) keep the step off the Hessian's flat directions, which the
    # QP answer already settled as well as the objective can tell.
    on_rows = z + np.linalg.pinv(rows, rcond=1e-10) @ (target - rows @ z) if rows.shape[0] else z
    if rows.shape[0]:
        _, singular_values, vh = np.linalg.svd(rows, full_matrices=True)
        rank = int(np.sum(singular_values > 1e-10 * max(1.0, float(np.max(singular_values)))))
        null = vh[rank:].T
    else:
        null = np.eye(z.shape[0])
    step = np.zeros(z.shape[0])
    if null.shape[1]:
        reduced = null.T @ H @ null
        step = -null @ (
            np.linalg.pinv(reduced, rcond=1e-9, hermitian=True) @ (null.T @ (H @ on_rows + g))
        )
    polished = on_rows + step
    polished_values = C @ polished
    if np.any(polished_values > upper + active_tolerance) or np.any(
        polished_values < lower - active_tolerance
    ):
        return None  # a row left out of the active set would be violated: keep the QP's answer

    def objective(point: NDArray[np.float64]) -> float:
        return float(0.5 * point @ H @ point + g @ point)

    # With the right active set the polished point is the exact optimum; with a wrong one it is
    # worse than the QP's answer, which this comparison rejects (to the QP's own accuracy).
    # A QP answer that breaks an active row by v can sit below the optimum by about |multiplier| v:
    # the polished point may exceed its objective by that much, and by the relative tolerance.
    values = C @ z
    violation = float(np.max(np.maximum(values - upper, lower - values), initial=0.0))
    reference = objective(z)
    allowance = POLISH_OBJECTIVE_RTOL * (1.0 + abs(reference))
    allowance += max(violation, 0.0) * (1.0 + float(np.abs(duals).sum()))
    if objective(polished) > reference + allowance:
        return None
    return polished


def interior_minimiser(
    H: NDArray[np.float64],
    g: NDArray[np.float64],
    C: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    stationarity_tolerance: float,
) -> NDArray[np.float64] | None:
    """The QP's solution when no bound is active: the unconstrained minimiser, if it is feasible.

    For ``H`` positive definite the QP is strictly convex, so ``z = -H^-1 g`` (Cholesky), when
    ``lower <= C z <= upper`` holds exactly, is *the* optimum: it satisfies the KKT conditions
    with every multiplier zero. It is accepted only if its stationarity residual
    ``||H z + g||_inf`` is within ``stationarity_tolerance`` (ProxQP's own dual-residual test);
    otherwise (``H`` not positive definite, non-finite data, a bound in the way) None.
    """
    _, z, info = lapack.dposv(H, -g)
    if info != 0:
        return None
    values = C @ z
    if not ((values >= lower).all() and (values <= upper).all()):
        return None  # NaN fails both comparisons too
    if not np.abs(H @ z + g).max(initial=0.0) <= stationarity_tolerance:
        return None
    return np.asarray(z)
