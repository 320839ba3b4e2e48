"""QP backends for the lexicographic solver: ProxQP (dense, reused and warm-started) or qpsolvers.

Every level of :mod:`wbc.solver.lexicographic` reduces to one small QP in the level's free coordinates
``z`` (shape ``(r,)``)::

    minimise    1/2 z^T H z + g^T z
    subject to  lower <= C z <= upper          (C: (m, r); infinite entries mean no bound)

A backend solves it and reports a :class:`QPOutcome`. Backends never raise on a failed solve: the
outcome says whether it is usable, and the caller decides what to do with a failure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray
from proxsuite import proxqp

from ..exceptions import UnknownNameError
from .qp_refinement import interior_minimiser, polish_solution
from .tolerances import DEFAULT_EPS_ABS, DEFAULT_MAX_ITER, INFEASIBILITY_EPS, MAX_INNER_ITER


@dataclass(frozen=True)
class QPOutcome:
    """What one QP solve produced.

    Attributes
    ----------
    z:
        The primal solution, shape ``(r,)`` (meaningful only when ``solved``).
    duals:
        Multipliers of the inequality rows, shape ``(m,)`` (for warm starts), or None.
    solved:
        True only when the solver reported success and ``z`` is finite.
    status:
        The solver's own status name, e.g. ``"PROXQP_SOLVED"`` or ``"exception: ..."``.
    iterations:
        Iterations the solver reports (0 when it does not say).
    solve_time:
        Wall time of the solve call, seconds.
    interior:
        True when no bound is active and ``z`` is the unconstrained minimiser (closed form).
    """

    z: NDArray[np.float64]
    duals: NDArray[np.float64] | None
    solved: bool
    status: str
    iterations: int
    solve_time: float
    interior: bool = False


class QPBackend(Protocol):
    """Solves the per-level QP; ``slot`` identifies the level so state can be kept per level.

    A backend may also have ``accepts_closed_form``: True lets the solver skip :meth:`solve` for
    levels whose optimum is interior (exact, in closed form); without it, always called.
    """

    name: str

    def solve(
        self,
        slot: int,
        H: NDArray[np.float64],
        g: NDArray[np.float64],
        C: NDArray[np.float64],
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        z_guess: NDArray[np.float64] | None,
        duals_guess: NDArray[np.float64] | None,
    ) -> QPOutcome:
        """Solve one level's QP (see the module docstring for the problem)."""
        ...


class ProxQPBackend:
    """ProxQP dense backend: one QP object per level slot, re-initialised only when sizes change.

    When the unconstrained minimiser is feasible (no bound active, the common case in a
    control loop) it is the exact optimum and is returned directly (:func:`interior_minimiser`:
    ``interior=True`` and 0 iterations: it passes ProxQP's optimality test with zero
    multipliers); ProxQP, which would converge to the same point, and the polish are skipped.
    Otherwise, between ticks the object is updated in place and solved from a warm start (the caller's guess
    of the primal and the previous tick's inequality multipliers). A solve that ends in any status
    but solved (the iteration cap included) is retried once from a cold start with a looser
    tolerance (``retry_factor``) and counts as solved only if the retry reports solved (the
    status then names the first attempt's); ``iterations`` adds both attempts'. Every solved
    answer is then polished on its active set (:func:`polish_solution`).
    """

    name = "proxqp"

    @property
    def accepts_closed_form(self) -> bool:
        """True unless ``polish=False`` (then ProxQP's own answer is wanted on every level)."""
        return self.polish

    def __init__(
        self,
        eps_abs: float = DEFAULT_EPS_ABS,
        max_iter: int = DEFAULT_MAX_ITER,
        polish: bool = True,
        retry_factor: float = 100.0,
    ) -> None:
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.polish = polish
        self.retry_factor = float(retry_factor)
        self._qps: dict[tuple[int, int, int], proxqp.dense.QP] = {}  # (slot, n, n_in)

    def _new_qp(self, n: int, n_in: int, eps_abs: float) -> proxqp.dense.QP:
        qp = proxqp.dense.QP(n, 0, n_in)
        qp.settings.eps_abs = eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.max_iter
        qp.settings.max_iter_in = MAX_INNER_ITER
        qp.settings.initial_guess = proxqp.InitialGuess.WARM_START
        # The lexicographic levels are feasible by construction (z = 0 is feasible) and bounded
        # below (least squares). With degenerate active bounds ProxQP's default certificates
        # (1e-4) misfire and report PRIMAL_INFEASIBLE on a feasible level: demand real ones.
        qp.settings.eps_primal_inf = INFEASIBILITY_EPS
        qp.settings.eps_dual_inf = INFEASIBILITY_EPS
        qp.settings.verbose = False
        return qp

    def solve(
        self,
        slot: int,
        H: NDArray[np.float64],
        g: NDArray[np.float64],
        C: NDArray[np.float64],
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        z_guess: NDArray[np.float64] | None,
        duals_guess: NDArray[np.float64] | None,
    ) -> QPOutcome:
        """Solve with ProxQP; see :class:`QPBackend`."""
        n, n_in = H.shape[0], C.shape[0]
        start = time.perf_counter()
        iterations = 0
        if self.polish:  # without polish ProxQP's answer is only eps_abs-accurate: keep it so
            try:
                interior = interior_minimiser(H, g, C, lower, upper, self.eps_abs)
            except Exception:  # malformed input: let the ProxQP path report it as before
                interior = None
            if interior is not None:
                elapsed = time.perf_counter() - start
                return QPOutcome(interior, np.zeros(n_in), True, "", 0, elapsed, interior=True)
        try:
            # One QP object per slot and size: a level whose free dimension changes from tick
            # to tick (bounds binding and releasing) keeps each size's object, not re-created.
            key = (slot, n, n_in)
            qp = self._qps.get(key)
            if qp is not None:
                qp.update(H, g, None, None, C, lower, upper)
            else:
                qp = self._new_qp(n, n_in, self.eps_abs)
                qp.init(H, g, None, None, C, lower, upper)
                self._qps[key] = qp
            x0 = np.zeros(n) if z_guess is None else z_guess
            usable_duals = duals_guess is not None and duals_guess.shape[0] == n_in
            qp.solve(x0, np.zeros(0), duals_guess if usable_duals else np.zeros(n_in))
            iterations = int(qp.results.info.iter)
            first_status = qp.results.info.status
            if first_status != proxqp.QPSolverOutput.PROXQP_SOLVED:
                # Any other status (the iteration cap included) is not an answer: retried once
                # from a cold start at the looser tolerance; solved only if the retry says so.
                retry = self._new_qp(n, n_in, self.eps_abs * self.retry_factor)
                retry.init(H, g, None, None, C, lower, upper)
                retry.solve(np.zeros(n), np.zeros(0), np.zeros(n_in))
                iterations += int(retry.results.info.iter)
                qp = retry
        except Exception as error:  # a solver exception becomes a failed outcome, never a crash
            elapsed = time.perf_counter() - start
            return QPOutcome(np.zeros(n), None, False, f"exception: {error}", iterations, elapsed)
        status = qp.results.info.status
        z = np.array(qp.results.x)
        duals = np.array(qp.results.z)
        solved = status == proxqp.QPSolverOutput.PROXQP_SOLVED and bool(np.all(np.isfinite(z)))
        if solved and self.polish:
            polished = polish_solution(H, g, C, lower, upper, z, duals)
            if polished is not None:
                z = polished
        elapsed = time.perf_counter() - start
        name = status.name
        if first_status != proxqp.QPSolverOutput.PROXQP_SOLVED:
            name = f"{name} (retry at eps_abs {self.eps_abs * self.retry_factor:g} after "
            name += f"{first_status.name})"
        return QPOutcome(z, duals, solved, name, iterations, elapsed)


class QpsolversBackend:
    """Any solver known to ``qpsolvers`` (``clarabel``, ``daqp``, ``quadprog``, ``osqp``...).

    Stateless: no warm start. Useful to cross-check ProxQP or to use a solver with other
    numerical trade-offs.
    """

    accepts_closed_form = False

    def __init__(self, solver: str, **solver_options: Any) -> None:
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise UnknownNameError("qpsolvers solver", solver, qpsolvers.available_solvers)
        self.name = solver
        self._solve_qp = qpsolvers.solve_qp
        self._options: dict[str, Any] = solver_options

    def solve(
        self,
        slot: int,
        H: NDArray[np.float64],
        g: NDArray[np.float64],
        C: NDArray[np.float64],
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        z_guess: NDArray[np.float64] | None,
        duals_guess: NDArray[np.float64] | None,
    ) -> QPOutcome:
        """Solve with ``qpsolvers.solve_qp``; see :class:`QPBackend`."""
        n = H.shape[0]
        finite_upper = np.isfinite(upper)
        finite_lower = np.isfinite(lower)
        G = np.vstack([C[finite_upper], -C[finite_lower]])
        h = np.concatenate([upper[finite_upper], -lower[finite_lower]])
        start = time.perf_counter()
        try:
            z = self._solve_qp(
                H, g, G if G.shape[0] else None, h if h.shape[0] else None,
                solver=self.name, **self._options,
            )  # fmt: skip
        except Exception as error:
            return QPOutcome(
                np.zeros(n), None, False, f"exception: {error}", 0, time.perf_counter() - start
            )
        elapsed = time.perf_counter() - start
        if z is None or not np.all(np.isfinite(z)):
            return QPOutcome(np.zeros(n), None, False, "not solved", 0, elapsed)
        return QPOutcome(np.asarray(z, dtype=float), None, True, "solved", 0, elapsed)


def make_backend(name: str) -> QPBackend:
    """Backend by name: ``"proxqp"`` (the default, stateful) or any ``qpsolvers`` solver name."""
    if name == "proxqp":
        return ProxQPBackend()
    return QpsolversBackend(name)
