"""When the controller's singularity band acts: only on levels that have stopped making
progress (:class:`BandGate`).

The singularity band (:class:`~wbc.solver.LexicographicSolver`, docs/hierarchy.md) lets an arm
stretched toward an unreachable target settle, at the price of exactness near a singular
configuration; applied always, it also slows an arm that starts stretched toward a target it
*can* reach (the demoted direction is traded against the lower levels, which may hold the arm
at the stretch). The :class:`BandGate` opens each level's band only while that level stalls.

Per level ``k``, with ``n_k = ||b_k||`` the norm of its desired task velocity this tick (for a
feedback task, its gain times its error):

* ``m_k``, a first-order filter of ``n_k`` with time constant :data:`GATE_FILTER_TIME` (s);
* the level's progress ``(m_k - n_k) / (GATE_FILTER_TIME m_k)`` (1/s): the rate at which its
  demand shrinks relative to its recent average (0 when it is constant, as it is where a target
  is out of reach; ``1 / GATE_FILTER_TIME`` when the demand has vanished);
* the level's shortfall ``||A_k x - b_k|| / n_k`` at the previous tick's solution (what of its
  demand it could not meet; :meth:`BandGate.record`);
* the opening ``o_k`` in ``[0, 1]`` rises by ``dt / GATE_OPEN_TIME`` on a tick whose progress
  is below :data:`GATE_PROGRESS_RATE` while its shortfall is above :data:`GATE_SHORTFALL`, and
  falls by ``dt / GATE_CLOSE_TIME`` otherwise;
* the level's band is ``o_k`` times the controller's ``singularity_band``.

A level that converges keeps its band closed (exact), and so does one that meets its demand
(a closed kinematic chain holding a small constant error, a tracked target); one that stalls
short of its demand (a target out of reach) gets the full band within ``GATE_OPEN_TIME``. The band widens continuously, so the command stays continuous in time.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Time constant of the filter of each level's demand (s).
GATE_FILTER_TIME = 0.2
#: A level whose demand shrinks by less than this fraction per second has stalled (1/s).
GATE_PROGRESS_RATE = 0.2
#: Time for a stalled level's band to open fully (s), and for a progressing one's to close.
GATE_OPEN_TIME = 0.2
#: A level that met all but this fraction of its demand at the last tick is not stalled.
GATE_SHORTFALL = 0.1
GATE_CLOSE_TIME = 0.05


class BandGate:
    """Each level's singularity band, ``band`` (in ``[0, 1)``) times the level's opening.

    State: the filtered demand and the opening of every level, both cleared by :meth:`reset`
    (and when the number of levels changes).
    """

    def __init__(self, band: float) -> None:
        self.band = float(band)
        self._filtered = np.zeros(0)
        self._opening = np.zeros(0)
        self._demand = np.zeros(0)
        self._shortfall = np.zeros(0)

    def reset(self) -> None:
        """Forget the levels' history: every band closed, the filters restarted."""
        self._filtered = np.zeros(0)
        self._opening = np.zeros(0)
        self._demand = np.zeros(0)
        self._shortfall = np.zeros(0)

    def record(self, residuals: NDArray[np.float64]) -> None:
        """The levels' residuals ``||A_k x - b_k||`` (p,) at this tick's solution (the next
        tick's shortfall)."""
        if residuals.shape != self._demand.shape:
            return
        with np.errstate(divide="ignore", invalid="ignore"):
            self._shortfall = np.where(self._demand > 0.0, residuals / self._demand, 0.0)

    def bands(
        self, b: NDArray[np.float64], row_starts: NDArray[np.int64], dt: float
    ) -> NDArray[np.float64]:
        """This tick's band of every level (p,), from the stacked desired velocities ``b``
        (m,) whose level ``k`` is ``b[row_starts[k]:row_starts[k + 1]]`` and the step ``dt``
        (s)."""
        squares = np.concatenate(([0.0], np.cumsum(b * b)))
        demand = np.sqrt(np.maximum(np.diff(squares[row_starts]), 0.0))
        if self._filtered.shape != demand.shape:
            self._filtered = demand.copy()
            self._opening = np.zeros(demand.shape[0])
            self._shortfall = np.zeros(demand.shape[0])
        self._demand = demand
        filtered = self._filtered + min(dt / GATE_FILTER_TIME, 1.0) * (demand - self._filtered)
        with np.errstate(divide="ignore", invalid="ignore"):
            progress = np.where(
                filtered > 0.0, (filtered - demand) / (GATE_FILTER_TIME * filtered), np.inf
            )
        stalled = (progress < GATE_PROGRESS_RATE) & (self._shortfall > GATE_SHORTFALL)
        step = np.where(stalled, dt / GATE_OPEN_TIME, -dt / GATE_CLOSE_TIME)
        self._opening = np.clip(self._opening + step, 0.0, 1.0)
        self._filtered = filtered
        return self.band * self._opening
