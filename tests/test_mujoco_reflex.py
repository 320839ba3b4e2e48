"""The Panda's collision reflex in MuJoCo: on a scripted squeeze (the two arms' setpoints pushed
apart through the welded paddle) the external torques are the servo's pushing torques, and the
reflex fires at its threshold and not below it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from experiments.mujoco.options import COMPONENTS, CollisionThresholds, SimOptions
from experiments.mujoco.reflex import ESTIMATE_FILTER_TIME, ReflexMonitor
from experiments.mujoco.world import MujocoWorld
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState, BallWorld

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


def _reference_torques(model, data) -> np.ndarray:
    """``J^T f`` on the 14 arm joints of the weld's and the contacts' ``efc_force`` rows through
    MuJoCo's Jacobian, every other row (joint limits, dof friction) masked out."""
    n = data.nefc
    kinds = data.efc_type[:n]
    keep = (kinds == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)) | (
        kinds >= int(mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS)
    )
    forces = np.zeros(model.nv)
    mujoco.mj_mulJacTVec(model, data, forces, data.efc_force[:n] * keep)
    return forces[:14]


class _RecordingMonitor(ReflexMonitor):
    """The monitor, with the per-step reference beside it: after every physics step, ``J^T f``
    of the weld's and the contacts' ``efc_force`` rows through MuJoCo's Jacobian (the joint
    limit and friction rows masked out), filtered on that step; at each servo period's end, the
    reference's 13 components per arm (the hand wrench by ``pinv(J^T)``) beside the monitor's."""

    def __init__(self, model, index, thresholds):
        super().__init__(model, index, thresholds)
        self.data = None
        self.reference = np.zeros(14)
        self.steps = 0
        self.pairs: list[tuple[np.ndarray, np.ndarray]] = []
        self.clock, self.largest = 0.0, 0.0
        #: Per physics step: its length (s) and the reference's largest ratio after it.
        self.history: list[tuple[float, float]] = []
        self.crossing: tuple[float, str, str] | None = None

    def advance(self, data, step):
        super().advance(data, step)
        gain = step / (step + ESTIMATE_FILTER_TIME)
        self.reference += gain * (_reference_torques(self.model, data) - self.reference)
        self.data, self.steps, self.clock = data, self.steps + 1, self.clock + step
        ratios = np.abs(self._reference_components()) / self._limits
        self.largest = max(self.largest, float(ratios.max()))
        self.history.append((step, float(ratios.max())))
        if self.crossing is None and ratios.max() >= 1.0:  # the first, on this physics step
            arm, i = np.argwhere(ratios >= 1.0)[0]
            self.crossing = (self.clock, ("left", "right")[arm], COMPONENTS[i])

    def _reference_components(self):
        torques = self.reference.reshape(2, 7)
        wrenches = [self.maps[arm] @ torques[arm] for arm in range(2)]
        return np.hstack([torques, np.array(wrenches)])

    def update_jacobians(self, data):
        super().update_jacobians(data)
        self.maps = []
        for arm, site in enumerate(self._hands):
            jacobian = np.zeros((6, self.model.nv))
            mujoco.mj_jacSite(self.model, data, jacobian[:3], jacobian[3:], site)
            self.maps.append(np.linalg.pinv(jacobian[:, 7 * arm : 7 * arm + 7].T))

    def check(self, t, largest=None):
        reflex = super().check(t, largest)
        self.pairs.append((self._values.copy(), self._reference_components()))
        return reflex


def _drop_on_paddle(world: MujocoWorld, q_home: np.ndarray, monitor: ReflexMonitor):
    """The squeeze held while the ball drops 5 cm onto the paddle's centre: 0.2 s of steps."""
    world.reset(q_home, AWAY)
    centre, normal = world.paddle_pose()
    world.reset(q_home, BallState(centre + (0.05 + 0.02) * normal, -1.0 * normal))
    world.servo.setpoint[3] += PUSH
    world.reflex_monitor = monitor
    steps = []
    for k in range(100):
        steps.append(world.step(k * DT, np.zeros(14)))
        if steps[-1].reflex is not None:
            break
    return steps


def test_the_per_period_check_reads_the_per_step_reference_through_an_impact(world, dual_panda):
    monitor = _RecordingMonitor(world.model, world.index, _scaled(1e6))
    steps = _drop_on_paddle(world, dual_panda.q_home, monitor)
    fine = sum(float(step.signals["extra_physics_steps"][0]) for step in steps)
    assert sum(len(step.impacts) for step in steps) >= 1 and fine > 100  # 10 us steps were taken
    assert monitor.steps == 100 * world.substeps + fine
    peak = max(np.abs(reference).max() for _, reference in monitor.pairs)
    assert peak > 3.0  # the squeeze and the ball's push
    for period, (values, reference) in enumerate(monitor.pairs):
        np.testing.assert_allclose(
            values, reference, rtol=0, atol=1e-9 * peak, err_msg=f"servo period {period}"
        )


def test_the_reflex_is_read_at_the_end_of_the_servo_period_of_the_reference_crossing(
    world, dual_panda
):
    probe = _RecordingMonitor(world.model, world.index, _scaled(1.0))
    _drop_on_paddle(world, dual_panda.q_home, probe)
    # the first 10 us step (in the ball's impact) whose ratio is above all before it: a
    # threshold between the two is first crossed on that step, inside a servo period
    ratios = np.array([ratio for _, ratio in probe.history])
    before = np.maximum.accumulate(np.concatenate([[0.0], ratios[:-1]]))
    fine = np.array([step < world.physics_step for step, _ in probe.history])
    first = int(np.flatnonzero(fine & (ratios > before + 1e-9))[0])
    scale = 0.5 * (before[first] + ratios[first])
    monitor = _RecordingMonitor(world.model, world.index, _scaled(scale))
    steps = _drop_on_paddle(world, dual_panda.q_home, monitor)
    reflex = steps[-1].reflex
    assert monitor.crossing is not None and reflex is not None
    crossed, arm, component = monitor.crossing
    assert (reflex.arm, reflex.component) == (arm, component)
    servo_period = world.physics_step
    assert crossed == pytest.approx(sum(step for step, _ in probe.history[: first + 1]))
    assert abs(crossed / servo_period - round(crossed / servo_period)) > 1e-3  # inside a period
    assert crossed - 1e-9 <= reflex.t < crossed + servo_period - 1e-9  # that period's end
    assert reflex.t / servo_period == pytest.approx(round(reflex.t / servo_period), abs=1e-6)


def test_the_filter_s_step_response_is_first_order_with_its_time_constant(world, dual_panda):
    _squeeze(world, dual_panda.q_home, _scaled(1e6))
    monitor = ReflexMonitor(world.model, world.index, _scaled(1e6))
    held = world.data.qfrc_constraint[world.index.qvel].copy()  # the same input every step
    assert np.abs(held).max() > 3.0
    step = 1e-5
    for k in range(1, 1001):
        monitor.advance(world.data, step)
        if k in (1, 500, 1000):  # backward Euler: 1 - (1 + h / T)^-k
            expected = 1.0 - (1.0 + step / ESTIMATE_FILTER_TIME) ** -k
            np.testing.assert_allclose(monitor.filtered, expected * held, rtol=1e-12, atol=1e-12)
    # after one and two time constants, the continuous response 1 - e^-t/T to 1e-3
    gained = monitor.filtered[np.argmax(np.abs(held))] / held[np.argmax(np.abs(held))]
    assert gained == pytest.approx(1.0 - np.exp(-2.0), abs=1e-3)
    monitor.reset()
    assert not monitor.filtered.any()


@pytest.mark.parametrize("arm", [0, 1], ids=["left", "right"])
@pytest.mark.parametrize("component", ["joint4", "joint6", "fx", "fy", "tz"])
def test_a_crossing_is_named_by_its_arm_and_component(world, dual_panda, arm, component):
    _squeeze(world, dual_panda.q_home, _scaled(1e6))
    monitor = world.reflex_monitor
    monitor.update_jacobians(world.data)
    i = COMPONENTS.index(component)
    value = float(
        np.hstack([monitor.filtered.reshape(2, 7), monitor.wrenches(monitor.filtered)])[arm, i]
    )
    assert abs(value) > 1e-3
    limits = 1e6 * np.ones(13)
    limits[i] = abs(value)  # reached, not exceeded: a reflex
    monitor.set_arm_thresholds(arm, CollisionThresholds.of(limits))
    reflex = monitor.check(1.25)
    assert reflex is not None
    assert (reflex.arm, reflex.component, reflex.t) == (("left", "right")[arm], component, 1.25)
    assert reflex.value == pytest.approx(value, rel=1e-12) and reflex.threshold == abs(value)
    monitor.set_arm_thresholds(arm, CollisionThresholds.of(1.000001 * limits))
    assert monitor.check(1.25) is None


def test_a_joint_at_its_limit_is_left_out_of_the_external_torques(world, dual_panda):
    model, joint = world.model, world.model.dof_jntid[6]  # the left arm's joint 7
    assert model.jnt_limited[joint]
    upper = model.jnt_range[joint, 1]
    model.jnt_range[joint, 1] = dual_panda.q_home[6] - 0.001  # home is 1 mm rad past it
    try:
        world.reset(dual_panda.q_home, AWAY)
        data = world.data
        data.qfrc_applied[6] = 5.0  # N.m, into the limit
        mujoco.mj_forward(model, data)  # the constraint forces of that state
        data.qfrc_applied[6] = 0.0
        assert data.nl == 1  # a limit row is active
        limit = data.efc_type[: data.nefc] == int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT)
        assert abs(float(data.efc_force[: data.nefc][limit][0])) > 1.0
        torques = ReflexMonitor(model, world.index, _scaled(1.0)).external_torques(data)
        np.testing.assert_allclose(torques, _reference_torques(model, data), atol=1e-9)
        assert not np.allclose(torques, data.qfrc_constraint[:14], atol=1e-3)
    finally:
        model.jnt_range[joint, 1] = upper
