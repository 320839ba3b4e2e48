"""The controller's band gate (wbc/gates.py): a level's band opens only while its demand
stalls, gradually, and closes when it makes progress or on a reset."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.gates import GATE_OPEN_TIME, BandGate

DT = 0.002
STARTS = np.array([0, 3, 3, 5])  # level 1 has no rows


def _run(gate, demands):
    bands = None
    for demand in demands:
        bands = gate.bands(demand, STARTS, DT)
    return bands


def test_a_constant_demand_opens_the_band_and_a_decaying_one_keeps_it_closed():
    gate = BandGate(0.1)
    ticks = round(2 * GATE_OPEN_TIME / DT)
    constant = np.array([1.0, 2.0, 0.5, 0.0, 0.0])  # level 0 stalls; level 2 decays below
    decay = [np.exp(-5.0 * DT * t) * np.array([0.0, 0.0, 0.0, 1.0, -1.0]) for t in range(ticks)]
    bands = _run(gate, [constant + step for step in decay])
    assert bands[0] == pytest.approx(0.1)  # stalled: the full band
    assert bands[1] == 0.0  # no rows, no demand: at its target, exact
    assert bands[2] == 0.0  # its demand shrinks by 5/s: exact


def test_the_band_opens_gradually_and_a_reset_closes_it():
    gate = BandGate(0.1)
    demand = np.ones(5)
    first = gate.bands(demand, STARTS, DT)
    assert first[0] == pytest.approx(0.1 * DT / GATE_OPEN_TIME)
    _run(gate, [demand] * 200)
    gate.reset()
    np.testing.assert_array_equal(gate.bands(demand, STARTS, DT)[[0, 2]], 0.1 * DT / GATE_OPEN_TIME)
