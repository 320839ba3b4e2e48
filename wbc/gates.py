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
* the level's shortfall ``s_k = ||A_k x - b_k|| / n_k`` at the previous tick's solution (what
  of its demand it could not meet; :meth:`BandGate.record`);
* whether it is catching up: its shortfall shrank since the tick before by more than
  ``GATE_PROGRESS_RATE dt s_k`` (the same relative rate as the progress). A level held back by
  the box, not by the kinematics, does: from rest under a motion limit the command ramps up
  tick by tick and the shortfall shrinks with it, while the demand has not shrunk yet; a level
  stalled short of its demand keeps a steady shortfall (one with a single shortfall so far is
  not known to stall yet);
* the opening ``o_k`` in ``[0, 1]`` rises by ``dt / GATE_OPEN_TIME`` on a tick whose progress
  is below :data:`GATE_PROGRESS_RATE` while its shortfall is above :data:`GATE_SHORTFALL` and
  it is not catching up, holds on such a tick when it is catching up (a shortfall that only
  wavers, as a level's out of reach does tick to tick, still opens the band), and falls by
  ``dt / GATE_CLOSE_TIME`` otherwise;
* the level's band is ``o_k`` times the controller's ``singularity_band``.

A level that converges keeps its band closed (exact), and so does one that meets its demand
(a closed kinematic chain holding a small constant error, a tracked target), and one that
the box holds back while the command ramps up; one that stalls short of its demand (a target
out of reach) gets the full band within ``GATE_OPEN_TIME``. The band widens continuously, so
the command stays continuous in time.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .exceptions import InvalidArgumentError

#: Time constant of the filter of each level's demand (s).
GATE_FILTER_TIME = 0.2
#: A level whose demand shrinks by less than this fraction per second has stalled (1/s).
GATE_PROGRESS_RATE = 0.2
#: Time for a stalled level's band to open fully (s), and for a progressing one's to close.
GATE_OPEN_TIME = 0.2
#: A level that met all but this fraction of its demand at the last tick is not stalled.
GATE_SHORTFALL = 0.1
GATE_CLOSE_TIME = 0.05
#: Rows of the gate's state (see :func:`gate_step`).
STATE_ROWS = 5


class BandGate:
    """Each level's singularity band, ``band`` (in ``[0, 1)``) times the level's opening.

    State: the filtered demand, the opening, the last demand, the last residual and the
    shortfall before it of every level, cleared by :meth:`reset` (and when the number of levels changes). The controller
    steps it inside the solver's compiled tick (:meth:`prepare`,
    :meth:`~wbc.solver.LexicographicSolver.solve_gated`); :meth:`bands` and :meth:`record`
    step it on their own (one compiled call, :func:`gate_step`).
    """

    def __init__(self, band: float) -> None:
        self.band = float(band)
        self.reset()

    def reset(self) -> None:
        """Forget the levels' history: every band closed, the filters restarted."""
        self._state = np.zeros((0, 0))
        self._bands = np.zeros(0)

    def prepare(self, levels: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The state (4, p) for ``levels`` levels (restarted when their number changed) and the
        array (p,) this tick's bands go into; :func:`gate_step` updates both."""
        if self._state.shape[1] != levels:
            self._state = np.zeros((STATE_ROWS, levels))
            self._state[0] = -1.0  # no filtered demand yet
            self._state[4] = -1.0  # no shortfall yet
            self._bands = np.zeros(levels)
        return self._state, self._bands

    @property
    def openings(self) -> NDArray[np.float64]:
        """Every level's opening (p,) in ``[0, 1]`` (its band is this times :attr:`band`); a
        copy, empty before the first tick."""
        return self._state[1].copy() if self._state.shape[0] else np.zeros(0)

    @property
    def state(self) -> NDArray[np.float64]:
        """A copy of the whole state (5, p) (rows as in :func:`gate_step`), empty before the
        first tick."""
        return self._state.copy()

    def record(self, residuals: NDArray[np.float64]) -> None:
        """The levels' residuals ``||A_k x - b_k||`` (p,) at this tick's solution (the next
        tick's shortfall); :class:`~wbc.exceptions.InvalidArgumentError` unless there is one
        per level of the last tick."""
        levels = self._state.shape[1]
        if np.shape(residuals) != (levels,):
            raise InvalidArgumentError(
                f"residuals must have shape ({levels},), one per level of the last tick, got "
                f"{np.shape(residuals)}"
            )
        self._state[3] = residuals

    def bands(
        self, b: NDArray[np.float64], row_starts: NDArray[np.int64], dt: float
    ) -> NDArray[np.float64]:
        """This tick's band of every level (p,), from the stacked desired velocities ``b``
        (m,) whose level ``k`` is ``b[row_starts[k]:row_starts[k + 1]]`` and the step ``dt``
        (s)."""
        state, bands = self.prepare(row_starts.shape[0] - 1)
        gate_step(b, row_starts, dt, state, self.band, bands)
        return bands.copy()


@njit(cache=True)
def gate_step(
    b: NDArray[np.float64], row_starts: NDArray[np.int64], dt: float,
    state: NDArray[np.float64], band: float, bands: NDArray[np.float64],
) -> None:  # fmt: skip
    """One tick of the gate (module docstring) for every level: ``state`` (5, p) holds the
    filtered demands (-1: none yet), the openings, the last demands, the last residuals and the
    shortfalls before them (-1: none yet), and is updated; ``bands`` (p,) receives the bands."""
    gain = min(dt / GATE_FILTER_TIME, 1.0)
    for k in range(bands.shape[0]):
        demand = 0.0
        for row in range(row_starts[k], row_starts[k + 1]):
            demand += b[row] * b[row]
        demand = np.sqrt(demand)
        last = state[2, k]
        shortfall = state[3, k] / last if last > 0.0 else 0.0
        before = state[4, k]  # -1: no shortfall before this one, so not known to stall yet
        catching_up = before < 0.0 or before - shortfall > GATE_PROGRESS_RATE * dt * shortfall
        state[4, k] = shortfall if state[0, k] >= 0.0 else -1.0  # none on the first tick
        filtered = demand if state[0, k] < 0.0 else state[0, k] + gain * (demand - state[0, k])
        state[0, k] = filtered
        state[2, k] = demand
        progress = (filtered - demand) / (GATE_FILTER_TIME * filtered) if filtered > 0.0 else np.inf
        short = progress < GATE_PROGRESS_RATE and shortfall > GATE_SHORTFALL
        if short and not catching_up:
            state[1, k] = min(state[1, k] + dt / GATE_OPEN_TIME, 1.0)
        elif not short:
            state[1, k] = max(state[1, k] - dt / GATE_CLOSE_TIME, 0.0)
        # short of its demand but catching up: the opening holds (a ramp from rest keeps it
        # closed; a level whose shortfall only wavers, out of reach, still opens)
        bands[k] = band * state[1, k]
