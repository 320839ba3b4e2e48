"""The MuJoCo scene against the Pinocchio model: the same hands and paddle at every q."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from experiments.mujoco.contact import BALL_MASS, BALL_RADIUS, calibrate_contact
from experiments.mujoco.scene import build_scene, panda_urdf_text
from experiments.mujoco.servo import TAU_MAX
from tests.helpers import random_configuration


@pytest.fixture(scope="module")
def scene(dual_panda):
    contact = calibrate_contact(0.8)
    return build_scene(dual_panda, 9.81, contact, np.array(TAU_MAX))


def test_the_urdf_is_made_loadable():
    text = panda_urdf_text()
    assert "<visual>" not in text and "package://" not in text
    assert ".stl" in text


def test_hands_and_paddle_match_pinocchio_at_20_random_configurations(scene, dual_panda, rng):
    model, index = scene
    data = mujoco.MjData(model)
    robot = dual_panda
    pin_data = robot.model.createData()
    frames = (robot.left_hand_frame, robot.right_hand_frame, robot.paddle_frame)
    sites = (*index.hand_sites, index.paddle_site)
    worst_position = worst_rotation = 0.0
    for _ in range(20):
        q = random_configuration(robot, rng)
        data.qpos[index.qpos] = q
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(robot.model, pin_data, q)
        for site, frame in zip(sites, frames, strict=True):
            placement = pin_data.oMf[robot.model.getFrameId(frame)]
            worst_position = max(
                worst_position, np.max(np.abs(data.site_xpos[site] - placement.translation))
            )
            rotation = data.site_xmat[site].reshape(3, 3)
            worst_rotation = max(worst_rotation, np.max(np.abs(rotation - placement.rotation)))
    assert worst_position < 1e-6
    assert worst_rotation < 1e-6


def test_the_weld_closes_at_home(scene, dual_panda):
    model, index = scene
    data = mujoco.MjData(model)
    data.qpos[index.qpos] = dual_panda.q_home
    mujoco.mj_forward(model, data)
    rows = (data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (data.efc_id == index.weld)
    assert np.count_nonzero(rows) == 6
    assert np.max(np.abs(data.efc_pos[rows])) < 1e-8


def test_masses_inertias_limits_and_ball(scene):
    model, index = scene
    link1 = model.body("left_panda_link1").id
    assert model.body_mass[link1] == pytest.approx(4.970684)  # the URDF's
    assert model.body_mass[index.ball_body] == pytest.approx(BALL_MASS)
    assert model.geom_size[index.ball_geom][0] == pytest.approx(BALL_RADIUS)
    assert model.opt.gravity[2] == pytest.approx(-9.81)
    assert model.nu == 14
    limits = model.jnt_actfrcrange[model.dof_jntid[index.qvel]]
    np.testing.assert_allclose(limits[:, 1], np.tile(TAU_MAX, 2))
