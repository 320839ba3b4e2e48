"""QP backends for the lexicographic solver: ProxQP (dense, reused and warm-started) or qpsolvers.

Every level of :mod:`wbc.lexicographic` reduces to one small QP in the level's free coordinates
``z`` (shape ``(r,)``)::

    minimise    1/2 z^T H z + g^T z
    subject to  lower <= C z <= upper          (C: (m, r); infinite entries mean no bound)

A backend solves it and reports a :class:`QPOutcome`. Backends never raise on a failed solve: the
outcome says whether it is usable, and the caller decides what to do with a failure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from proxsuite import proxqp

from .exceptions import UnknownNameError

#: ProxQP settings used by default: tight absolute accuracy (its default 1e-5 is too loose for
#: a hierarchy whose lower levels are fixed to the higher levels' optimum), no relative term.
DEFAULT_EPS_ABS = 1e-9
DEFAULT_MAX_ITER = 2000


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
    """

    z: NDArray[np.float64]
    duals: NDArray[np.float64] | None
    solved: bool
    status: str
    iterations: int
    solve_time: float


class QPBackend(Protocol):
    """Solves the per-level QP; ``slot`` identifies the level so state can be kept per level."""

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

    Between ticks the object is updated in place and solved from a warm start (the caller's guess
    of the primal and the previous tick's inequality multipliers).
    """

    name = "proxqp"

    def __init__(self, eps_abs: float = DEFAULT_EPS_ABS, max_iter: int = DEFAULT_MAX_ITER) -> None:
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self._qps: dict[int, proxqp.dense.QP] = {}

    def _get_qp(self, slot: int, n: int, n_in: int) -> tuple[proxqp.dense.QP, bool]:
        qp = self._qps.get(slot)
        if qp is not None and qp.model.dim == n and qp.model.n_in == n_in:
            return qp, False
        qp = proxqp.dense.QP(n, 0, n_in)
        qp.settings.eps_abs = self.eps_abs
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = self.max_iter
        qp.settings.initial_guess = proxqp.InitialGuess.WARM_START
        qp.settings.verbose = False
        self._qps[slot] = qp
        return qp, True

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
        try:
            qp, fresh = self._get_qp(slot, n, n_in)
            C_arg = C if n_in else None
            l_arg = lower if n_in else None
            u_arg = upper if n_in else None
            if fresh:
                qp.init(H, g, None, None, C_arg, l_arg, u_arg)
            else:
                qp.update(H, g, None, None, C_arg, l_arg, u_arg)
            x0 = np.zeros(n) if z_guess is None else z_guess
            y0 = (
                np.zeros(n_in)
                if duals_guess is None or duals_guess.shape[0] != n_in
                else duals_guess
            )
            qp.solve(x0, np.zeros(0), y0)
        except Exception as error:  # a solver exception becomes a failed outcome, never a crash
            return QPOutcome(
                np.zeros(n), None, False, f"exception: {error}", 0, time.perf_counter() - start
            )
        elapsed = time.perf_counter() - start
        status = qp.results.info.status
        z = np.array(qp.results.x)
        solved = status == proxqp.QPSolverOutput.PROXQP_SOLVED and bool(np.all(np.isfinite(z)))
        return QPOutcome(
            z, np.array(qp.results.z), solved, status.name, int(qp.results.info.iter), elapsed
        )


class QpsolversBackend:
    """Any solver known to ``qpsolvers`` (``clarabel``, ``daqp``, ``quadprog``, ``osqp``...).

    Stateless: no warm start. Useful to cross-check ProxQP or to use a solver with other
    numerical trade-offs.
    """

    def __init__(self, solver: str, **solver_options: float) -> None:
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise UnknownNameError("qpsolvers solver", solver, qpsolvers.available_solvers)
        self.name = solver
        self._solve_qp = qpsolvers.solve_qp
        self._options = solver_options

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
