"""The controller's band gate (wbc/gates.py): a level's band opens only while its demand stalls
short of being met, gradually, and closes when it makes progress or on a reset."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.gates import GATE_OPEN_TIME, BandGate

DT = 0.002
STARTS = np.array([0, 3, 3, 5, 7])  # level 1 has no rows


def _run(gate, demands, shortfall):
    """Tick the gate on each demand (m,), the levels then missing ``shortfall`` (p,) of it."""
    bands = None
    for demand in demands:
        bands = gate.bands(demand, STARTS, DT)
        squares = np.concatenate(([0.0], np.cumsum(demand * demand)))
        gate.record(shortfall * np.sqrt(np.diff(squares[STARTS])))
    return bands


def test_a_stalled_unmet_level_opens_and_a_converging_or_met_one_stays_closed():
    gate = BandGate(0.1)
    ticks = round(2 * GATE_OPEN_TIME / DT)
    constant = np.array([1.0, 2.0, 0.5, 0.0, 0.0, 1.0, 1.0])  # levels 0 and 3 stall
    decay = [np.exp(-5.0 * DT * t) * np.array([0.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0])
             for t in range(ticks)]  # fmt: skip
    shortfall = np.array([0.9, 0.0, 0.9, 0.0])  # level 3 meets its (constant) demand
    bands = _run(gate, [constant + step for step in decay], shortfall)
    assert bands[0] == pytest.approx(0.1)  # stalled short of its demand: the full band
    assert bands[1] == 0.0  # no rows, no demand: at its target, exact
    assert bands[2] == 0.0  # its demand shrinks by 5/s: exact
    assert bands[3] == 0.0  # constant demand, but met: exact


def test_the_band_opens_gradually_and_a_reset_closes_it():
    gate = BandGate(0.1)
    demand = np.ones(7)
    _run(gate, [demand], np.ones(4))
    second = gate.bands(demand, STARTS, DT)
    assert second[0] == pytest.approx(0.1 * DT / GATE_OPEN_TIME)  # the first tick's shortfall
    _run(gate, [demand] * 200, np.ones(4))
    assert gate.bands(demand, STARTS, DT)[0] == pytest.approx(0.1)
    gate.reset()
    np.testing.assert_array_equal(gate.bands(demand, STARTS, DT), 0.0)
