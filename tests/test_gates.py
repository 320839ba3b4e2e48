"""The controller's band gate (wbc/gates.py): a level's band opens only while its demand stalls
short of being met, gradually, and closes when it makes progress or on a reset."""

from __future__ import annotations

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest

from wbc import Configuration, Controller, FrameTask, InvalidArgumentError, PostureTask
from wbc.gates import GATE_OPEN_TIME, BandGate
from wbc.limits import PANDA
from wbc.solver import Box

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
    _run(gate, [demand] * 2, np.ones(4))  # two shortfalls: not catching up
    third = gate.bands(demand, STARTS, DT)
    assert third[0] == pytest.approx(0.1 * DT / GATE_OPEN_TIME)  # one tick's opening
    _run(gate, [demand] * 200, np.ones(4))
    assert gate.bands(demand, STARTS, DT)[0] == pytest.approx(0.1)
    gate.reset()
    np.testing.assert_array_equal(gate.bands(demand, STARTS, DT), 0.0)


def test_record_refuses_residuals_of_another_shape():
    gate = BandGate(0.1)
    gate.bands(np.ones(7), STARTS, DT)
    with pytest.raises(InvalidArgumentError, match=r"residuals must have shape \(4,\)"):
        gate.record(np.zeros(3))
    gate.record(np.zeros(4))


def test_a_level_held_back_by_the_box_catches_up_and_keeps_its_band_closed():
    gate = BandGate(0.1)
    demand = np.ones(7)
    # the box lets the command ramp up: each tick the level misses 1% less of its demand
    for tick in range(round(GATE_OPEN_TIME / DT)):
        gate.bands(demand, STARTS, DT)
        gate.record(max(1.0 - 0.01 * tick, 0.0) * np.sqrt(np.array([3.0, 0.0, 2.0, 2.0])))
    np.testing.assert_array_equal(gate.openings, 0.0)


def _panda(limit_box=None):
    panda = example_robot_data.load("panda")
    fingers = [panda.model.getJointId(f"panda_finger_joint{i}") for i in (1, 2)]
    model = pin.buildReducedModel(panda.model, fingers, panda.q0)
    config = Configuration(model, panda.q0[:7])
    hand = FrameTask(config, "panda_hand_tcp")
    limits = [PANDA.motion_limit(model)] + ([limit_box] if limit_box is not None else [])
    controller = Controller(config, [hand, PostureTask(config, gain=1.0)], limits=limits)
    hand.set_target(pin.SE3(np.eye(3), np.array([0.1, 0.0, -0.1])) * hand.target)
    return config, controller


def test_from_rest_under_the_motion_limit_a_reachable_target_keeps_the_band_closed():
    config, controller = _panda()  # the README's stack
    for _ in range(100):  # 0.2 s at 500 Hz: the command ramps up under the jerk limit
        tick = controller.compute_velocity(config, 0.002)
        config.update(config.integrate(tick.q_dot, 0.002))
        assert controller.band_gate is not None
        assert controller.band_gate.openings[0] == 0.0  # the hand level: held back, not stalled


class _Switch:
    """A limit of the user's that returns an empty box once ``empty`` is set."""

    name = "switch"

    def __init__(self, nv):
        self.nv = nv
        self.empty = False

    def bounds(self, config, dt, history):
        side = 1.0 if self.empty else np.inf
        return Box(np.full(self.nv, side), np.full(self.nv, -side if self.empty else np.inf))


def test_a_tick_whose_solve_raises_leaves_the_gate_as_it_was():
    switch = _Switch(7)
    config, controller = _panda(switch)
    for _ in range(20):
        tick = controller.compute_velocity(config, 0.002)
        config.update(config.integrate(tick.q_dot, 0.002))
    gate = controller.band_gate
    assert gate is not None
    before = gate.state
    switch.empty = True
    with pytest.raises(InvalidArgumentError, match="the box is empty"):
        controller.compute_velocity(config, 0.002)
    np.testing.assert_array_equal(gate.state, before)
