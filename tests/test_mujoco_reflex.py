"""The Panda's collision reflex in MuJoCo: on a scripted squeeze (the two arms' setpoints pushed
apart through the welded paddle) the external torques are the servo's pushing torques, and the
reflex fires at its threshold and not below it."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.mujoco.options import COMPONENTS, CollisionThresholds, SimOptions
from experiments.mujoco.reflex import ReflexMonitor
from experiments.mujoco.world import MujocoWorld
from experiments.setter.ball import BallState, BallWorld
from experiments.setter.errors import ScenarioError

DT = 0.002
#: The ball rests on the floor, far from the arms.
AWAY = BallState(np.array([3.0, 3.0, 0.02]), np.zeros(3))
#: The squeeze: left joint 4's setpoint moved by this (rad).
PUSH = 0.004


@pytest.fixture(scope="module")
def world(dual_panda) -> MujocoWorld:
    return MujocoWorld(dual_panda, BallWorld(gravity=9.81, restitution=0.8), DT,
                       options=SimOptions(thresholds=None))  # fmt: skip


def _scaled(scale: float) -> CollisionThresholds:
    """libfranka's example thresholds times ``scale``."""
    default = CollisionThresholds()
    return CollisionThresholds(
        tuple(scale * v for v in default.joint), tuple(scale * v for v in default.cartesian)
    )


def _squeeze(world: MujocoWorld, q_home: np.ndarray, thresholds: CollisionThresholds):
    """Hold still with the left arm's joint 4 setpoint pushed by :data:`PUSH` for 0.4 s (until a
    reflex); the steps."""
    world.reset(q_home, AWAY)
    world.servo.setpoint[3] += PUSH
    world.reflex_monitor = ReflexMonitor(world.model, world.index, thresholds)
    steps = []
    for k in range(200):
        steps.append(world.step(k * DT, np.zeros(14)))
        if steps[-1].reflex is not None:
            break
    return steps


def test_the_external_torques_are_what_the_servo_pushes_with(world, dual_panda):
    _squeeze(world, dual_panda.q_home, _scaled(1e6))
    torques = world.reflex_monitor.external_torques(world.data)
    # at rest and gravity-compensated, the weld holds against the impedance torque
    np.testing.assert_allclose(torques, -world.servo.torque, atol=0.02 * np.abs(torques).max())
    assert abs(torques[3]) > 3.0  # the pushed joint feels the squeeze


def test_the_reflex_fires_at_its_threshold_and_not_below(world, dual_panda):
    measured = _squeeze(world, dual_panda.q_home, _scaled(1e6))
    assert all(step.reflex is None for step in measured)
    # the squeeze's largest component over libfranka's thresholds, on any physics step
    peak = 1e6 * max(float(step.signals["reflex_ratio"][0]) for step in measured)
    assert 0.1 < peak < 10.0
    below = _squeeze(world, dual_panda.q_home, _scaled(1.001 * peak))
    assert all(step.reflex is None for step in below) and len(below) == 200
    fired = _squeeze(world, dual_panda.q_home, _scaled(0.98 * peak))
    reflex = fired[-1].reflex
    assert reflex is not None and len(fired) < 200
    assert reflex.component in COMPONENTS and reflex.arm in ("left", "right")
    assert abs(reflex.value) >= reflex.threshold
    assert reflex.t == pytest.approx(len(fired) * DT, abs=DT)
    assert set(reflex.as_dict()) == {"time", "arm", "component", "value", "threshold"}


def test_default_thresholds_are_libfranka_s_examples():
    thresholds = CollisionThresholds()
    assert thresholds.joint == (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
    assert thresholds.cartesian == (20.0, 20.0, 20.0, 25.0, 25.0, 25.0)


@pytest.mark.parametrize(
    "values", [[20.0] * 12, [20.0] * 12 + [0.0], [20.0] * 12 + [float("nan")]],
    ids=["twelve", "zero", "nan"],
)  # fmt: skip
def test_bad_thresholds_are_refused(values):
    with pytest.raises(ScenarioError, match="collision thresholds"):
        CollisionThresholds.of(values)
