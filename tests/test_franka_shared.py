"""The shared blocks: a seqlock read is consistent or refused, the setpoint ring keeps the
newest RING ramps and finds the one an instant falls in."""

from __future__ import annotations

import multiprocessing

import numpy as np

from experiments.franka.shared import RING, SeqBlock, Setpoint, SetpointRing, ramp_at


def block(size):
    return SeqBlock(SeqBlock.allocate(multiprocessing.get_context("spawn"), size), size)


def test_a_read_during_a_write_is_refused_and_after_it_consistent():
    shared = block(4)
    shared.write(np.arange(4.0))
    sequence, values = shared.read()
    assert sequence == 2.0 and np.all(values == np.arange(4.0))
    raw = np.frombuffer(shared.raw, dtype=np.float64)
    raw[0] += 1.0  # a writer between its two counter steps
    assert shared.read() is None
    raw[0] += 1.0
    assert shared.read()[0] == 4.0


def test_the_ring_starts_empty_keeps_the_newest_and_finds_the_ramp():
    ring = SetpointRing(block(SetpointRing.SIZE))
    _, values = ring.block.read()
    assert np.all(np.isnan(values.reshape(RING, Setpoint.SIZE)[:, 0]))
    for k in range(RING + 5):
        ring.write(Setpoint(0.002 * k, np.full(7, k), np.zeros(7)))
    slots = ring.block.read()[1].reshape(RING, Setpoint.SIZE)
    assert sorted(slots[:, 1]) == list(range(5, RING + 5))  # the oldest five dropped
    slot = ramp_at(slots, 0.002 * 10 + 0.0005)
    assert slots[slot, 1] == 10
    assert ramp_at(slots, 0.0) == -1  # before the oldest kept: none


def test_a_ramp_asks_its_velocity_plus_its_acceleration_times_its_age_then_holds_its_end():
    from experiments.franka.arm_cycle import DECAY, HOLD, ramp_velocity

    ramp = Setpoint(1.0, np.full(7, 0.5), np.full(7, 2.0), 0.002)
    assert Setpoint.unpack(ramp.pack()).duration == 0.002
    np.testing.assert_allclose(ramp_velocity(ramp, 1.001), 0.502)
    np.testing.assert_allclose(ramp_velocity(Setpoint.unpack(ramp.pack()), 1.001), 0.502)
    np.testing.assert_allclose(ramp_velocity(ramp, 1.01), 0.504)  # past its end: held
    np.testing.assert_allclose(ramp_velocity(ramp, 1.002 + HOLD), 0.504)
    later = 1.002 + HOLD + DECAY
    np.testing.assert_allclose(ramp_velocity(ramp, later), 0.504 / np.e)  # then decays
