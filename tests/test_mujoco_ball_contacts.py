"""The ball's contacts read out of MuJoCo: the touches with their depth, and the look-ahead that
sees an impact coming (or a rest) from the ball's and the paddle's velocities."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from experiments.mujoco.ball_contacts import (
    LOOKAHEAD_GAP,
    LOOKAHEAD_SLACK,
    REST_DEPTH,
    REST_SPEED,
    ContactPhase,
)
from experiments.mujoco.world import MujocoWorld
from experiments.setter.physics.ball import BallState, BallWorld

HORIZON = 0.002


@pytest.fixture(scope="module")
def world(dual_panda) -> MujocoWorld:
    return MujocoWorld(dual_panda, BallWorld(gravity=9.81, restitution=0.8), 0.002)


def _place(world: MujocoWorld, q, gap: float, speed: float, arm_velocity=None) -> None:
    """The ball ``gap`` m in front of the paddle's face, moving at ``speed`` m/s along the
    normal (negative: towards it); the arms at ``q`` with ``arm_velocity`` (14,) rad/s."""
    world.reset(q, BallState(np.zeros(3), np.zeros(3)))
    center, normal = world.paddle_pose()
    world.reset(q, BallState(center + gap * normal, speed * normal))
    if arm_velocity is not None:
        world.data.qvel[world.index.qvel] = arm_velocity
    mujoco.mj_forward(world.model, world.data)


FREE, RESTING, IMPACT = ContactPhase.FREE, ContactPhase.RESTING, ContactPhase.IMPACT
LOOK_AHEAD_IDS = ("closing", "closing-too-far", "leaving", "within-slack", "closing-slowly",
                  "at-rest", "beyond-gap")  # fmt: skip


@pytest.mark.parametrize(
    ("gap", "speed", "phase"),
    [
        (0.005, -3.0, IMPACT),  # closes 6 mm in the 2 ms
        (0.008, -3.0, FREE),
        (0.005, 3.0, FREE),  # leaving
        (0.5 * LOOKAHEAD_SLACK, 0.0, RESTING),  # within the slack, at rest
        (1.05 * LOOKAHEAD_SLACK, -0.5 * REST_SPEED, RESTING),  # closing, slowly
        (0.005, 0.0, FREE),
        (2.0 * LOOKAHEAD_GAP, -50.0, FREE),  # beyond the gap: not reported at all
    ],
    ids=LOOK_AHEAD_IDS,
)
def test_the_look_ahead_follows_the_balls_speed(world, dual_panda, gap, speed, phase):
    _place(world, dual_panda.q_home, gap, speed)
    assert world.contacts.phase(world.model, world.data, HORIZON) is phase
    touches = world.contacts.touches(world.data)
    assert touches.paddle_depth is None and not touches.elsewhere  # in gap: no force


@pytest.mark.parametrize(
    ("depth", "speed", "phase"),
    [
        (1e-6, 0.0, RESTING),  # about where the contact's spring holds a resting ball
        (2.0 * REST_DEPTH, 0.0, IMPACT),  # at an impact's deepest
        (1e-6, -2.0 * REST_SPEED, IMPACT),  # just touching, fast
        (1e-6, 2.0 * REST_SPEED, IMPACT),  # just leaving, fast
    ],
    ids=["resting", "deep", "entering", "leaving"],
)
def test_a_touch_is_an_impact_when_fast_or_deep(world, dual_panda, depth, speed, phase):
    _place(world, dual_panda.q_home, -depth, speed)
    assert world.contacts.touches(world.data).paddle_depth == pytest.approx(depth, abs=1e-9)
    assert world.contacts.phase(world.model, world.data, HORIZON) is phase


def test_the_look_ahead_follows_the_paddles_speed(world, dual_panda, rng):
    q = dual_panda.q_home
    _place(world, q, 0.0025, 0.0)
    normal = world.paddle_pose()[1]
    arm = np.zeros(14)
    arm[7:] = rng.normal(size=7)  # the right arm, which holds the paddle
    world.data.qvel[world.index.qvel] = arm
    mujoco.mj_forward(world.model, world.data)
    twist = np.zeros(6)
    mujoco.mj_objectVelocity(world.model, world.data, mujoco.mjtObj.mjOBJ_SITE,
                             world.index.paddle_site, twist, 0)  # fmt: skip
    towards = arm / float(twist[3:] @ normal)  # the paddle's centre at 1 m/s towards the ball
    _place(world, q, 0.0025, 0.0, towards)  # closes 2 mm in the 2 ms, and the 1 mm slack
    assert world.contacts.phase(world.model, world.data, HORIZON) is IMPACT
    _place(world, q, 0.0025, 0.0, -towards)
    assert world.contacts.phase(world.model, world.data, HORIZON) is FREE


def test_a_touch_reports_the_depth(world, dual_panda):
    _place(world, dual_panda.q_home, -0.0012, 0.0)
    touches = world.contacts.touches(world.data)
    assert touches.paddle_depth == pytest.approx(0.0012, abs=1e-9)
    assert not touches.elsewhere


def test_a_ball_on_the_table_touches_elsewhere(world, dual_panda):
    world.reset(dual_panda.q_home, BallState(np.array([0.0, 0.0, 3.0]), np.zeros(3)))
    table = world.model.geom("table")
    top = float(table.pos[2] + table.size[2])
    xy = table.pos[:2] + 0.3 * table.size[:2]  # away from the arms' bases
    world.reset(dual_panda.q_home, BallState(np.array([*xy, top + 0.019]), np.zeros(3)))
    touches = world.contacts.touches(world.data)
    assert touches.paddle_depth is None and touches.elsewhere
