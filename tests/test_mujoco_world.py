"""The MuJoCo world: a ball dropped on the resting paddle bounces with the restitution asked for,
in a contact of at most 3 ms and 3 mm resolved in fine physics steps; the arms hold still under
the servo; the world keeps the World protocol."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.mujoco.ball_contacts import ContactPhase
from experiments.mujoco.world import SIGNALS, MujocoWorld
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState, BallWorld

DT = 0.002


@pytest.fixture(scope="module")
def world(dual_panda) -> MujocoWorld:
    return MujocoWorld(dual_panda, BallWorld(gravity=9.81, restitution=0.8), DT)


def _drop(world: MujocoWorld, q, height: float, seconds: float = 1.0):
    center, normal = world.paddle_pose()
    world.reset(q, BallState(center + height * normal, np.zeros(3)))
    impacts, steps = [], []
    for k in range(round(seconds / DT)):
        step = world.step(k * DT, np.zeros(14))
        impacts += step.impacts
        steps.append(step)
        if impacts:
            break
    return impacts, steps, normal


@pytest.mark.parametrize("height", [0.2, 0.4, 0.6, 0.8, 1.0], ids=lambda h: f"drop={h}m")
def test_a_drop_on_the_resting_paddle_bounces_with_the_restitution(world, dual_panda, height):
    impacts, steps, normal = _drop(world, dual_panda.q_home, height)
    assert len(impacts) == 1
    impact = impacts[0]
    speed = np.sqrt(2 * 9.81 * height)
    assert float(impact.velocity_before @ normal) == pytest.approx(-speed, rel=0.02)
    restitution = -float(impact.velocity_after @ normal) / float(impact.velocity_before @ normal)
    assert restitution == pytest.approx(0.8, abs=0.03)
    assert impact.offset < 0.01  # dropped on the centre
    assert float(np.linalg.norm(impact.paddle_velocity)) < 0.05  # the paddle barely moves
    assert impact.contact_duration is not None and impact.contact_depth is not None
    assert 0.0 < impact.contact_duration <= 3e-3
    assert 0.0 < impact.contact_depth <= 3e-3
    counts = {name: sum(float(step.signals[name][0]) for step in steps)
              for name in ("physics_steps", "extra_physics_steps", "coarse_contact")}  # fmt: skip
    assert counts["coarse_contact"] == 0  # the whole contact in fine steps
    assert counts["physics_steps"] == len(steps) * world.substeps + counts["extra_physics_steps"]
    # a few servo periods in fine steps: the one the contact starts in, the contact's own
    fine_periods = counts["extra_physics_steps"] / (world.steps[ContactPhase.IMPACT][1] - 1)
    assert 2 <= fine_periods <= 5


def test_the_arms_hold_still_at_home(world, dual_panda):
    _, steps, _ = _drop(world, dual_panda.q_home, 0.5, seconds=0.2)
    assert set(steps[-1].signals) == set(SIGNALS)
    np.testing.assert_allclose(world.joint_positions(), dual_panda.q_home, atol=1e-4)
    ratios = np.array([step.signals["torque_ratio"] for step in steps])
    assert 0.0 < ratios.max() <= 1.0  # the gravity load, within tau_max
    assert np.all(np.isfinite([step.signals["weld_force"] for step in steps]))


def test_the_control_period_must_be_whole_physics_steps(dual_panda):
    with pytest.raises(ScenarioError, match="whole number of physics steps"):
        MujocoWorld(dual_panda, BallWorld(gravity=9.81), 0.0025)


@pytest.mark.parametrize(
    ("steps", "message"),
    [({"contact_step": 3e-4}, "contact steps"), ({"rest_step": 3e-4}, "rest steps")],
    ids=["contact-step", "rest-step"],
)
def test_the_physics_step_must_be_whole_finer_steps(dual_panda, steps, message):
    with pytest.raises(ScenarioError, match=f"whole number of {message}"):
        MujocoWorld(dual_panda, BallWorld(gravity=9.81), 0.002, **steps)


def test_a_ball_at_rest_on_the_floor_stays_there_in_rest_steps(world, dual_panda):
    world.reset(dual_panda.q_home, BallState(np.array([1.2, 0.0, 0.025]), np.zeros(3)))
    steps = [world.step(k * DT, np.zeros(14)) for k in range(250)]  # 0.5 s
    ball = world.ball()
    assert ball.position[2] == pytest.approx(0.02, abs=1e-5)  # on the floor, a radius up
    assert float(np.linalg.norm(ball.velocity)) < 1e-3
    # 5 mm of fall and a few slow bounces, then resting: 10 steps per servo period, not 100
    late = [float(step.signals["physics_steps"][0]) for step in steps[-50:]]
    assert late == [2 * world.steps[ContactPhase.RESTING][1]] * 50


def test_a_contact_the_look_ahead_misses_is_counted(world, dual_panda):
    """A ball at 40 m/s crosses the 3 cm look-ahead gap within one 1 ms step: it enters the
    paddle in a normal-size step, which the ``coarse_contact`` signal counts."""
    center, normal = world.paddle_pose()
    world.reset(dual_panda.q_home, BallState(center + 0.035 * normal, -40.0 * normal))
    coarse = sum(float(world.step(k * DT, np.zeros(14)).signals["coarse_contact"][0])
                 for k in range(3))  # fmt: skip
    assert coarse > 0


def test_a_pickled_world_goes_on_as_the_original(dual_panda):
    """MuJoCo pickles its model and data; the world rebuilds its views on their buffers, so the
    copy's servo reads and writes its own data: the same commands give the same steps."""
    import io
    import pickle

    world = MujocoWorld(dual_panda, BallWorld(gravity=9.81, restitution=0.8), DT)
    world.reset(dual_panda.q_home, BallState(np.array([0.45, 0.0, 1.2]), np.zeros(3)))
    command = np.tile([0.2, -0.1, 0.1, 0.1, -0.2, 0.1, 0.3], 2)
    for k in range(50):
        world.step(k * DT, command)

    class SharedRobot(pickle.Pickler):  # the robot is shared, as a checkpoint names it
        def persistent_id(self, obj):
            return "robot" if obj is dual_panda else None

    class Loader(pickle.Unpickler):
        def persistent_load(self, pid):
            return dual_panda

    buffer = io.BytesIO()
    SharedRobot(buffer).dump(world)
    copy = Loader(io.BytesIO(buffer.getvalue())).load()
    assert copy.robot is dual_panda
    for k in range(50, 120):
        step, copy_step = world.step(k * DT, -command), copy.step(k * DT, -command)
        assert np.array_equal(world.joint_positions(), copy.joint_positions()), k
        assert np.array_equal(step.signals["weld_force"], copy_step.signals["weld_force"]), k
    assert np.array_equal(world.ball().position, copy.ball().position)
