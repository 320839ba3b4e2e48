"""Tests of the kinematics cache."""

from __future__ import annotations

import pickle

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import random_configuration
from wbc import Configuration, InvalidArgumentError, UnknownNameError, WbcError
from wbc.placements import placement_copy


def test_q_is_read_only_and_copied(dual_panda):
    q = dual_panda.q_home.copy()
    config = Configuration(dual_panda.model, q)
    q[0] += 1.0
    assert config.q[0] == pytest.approx(dual_panda.q_home[0])
    with pytest.raises(ValueError):
        config.q[0] = 0.0


def test_placements_and_jacobians_match_pinocchio(dual_panda, rng):
    config = Configuration(dual_panda.model)
    data = dual_panda.model.createData()
    for _ in range(5):
        q = random_configuration(dual_panda, rng)
        config.update(q)
        frame_id = dual_panda.model.getFrameId("paddle")
        pin.framesForwardKinematics(dual_panda.model, data, q)
        expected = pin.computeFrameJacobian(
            dual_panda.model, data, q, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        np.testing.assert_allclose(config.get_frame_jacobian("paddle"), expected, atol=1e-12)
        np.testing.assert_allclose(
            config.get_transform_frame_to_world("paddle").homogeneous,
            data.oMf[frame_id].homogeneous,
            atol=1e-12,
        )


def test_jacobian_cache_is_refreshed_by_update(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    before = config.get_frame_jacobian("paddle").copy()
    config.update(random_configuration(dual_panda, rng))
    assert not np.allclose(before, config.get_frame_jacobian("paddle"))


def test_unknown_frame_names_the_close_matches(dual_panda):
    config = Configuration(dual_panda.model)
    with pytest.raises(UnknownNameError) as error:
        config.get_frame_id("paddel")
    assert "closest are: paddle" in str(error.value)
    assert "left_panda_hand_tcp" in error.value.valid
    assert isinstance(error.value, WbcError)


@pytest.mark.parametrize("bad_q", [np.zeros(13), np.full(14, np.nan), np.zeros((2, 7))])
def test_bad_configuration_is_rejected(dual_panda, bad_q):
    with pytest.raises(InvalidArgumentError):
        Configuration(dual_panda.model, bad_q)


def test_integrate_matches_pinocchio(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    velocity = rng.normal(size=14)
    np.testing.assert_allclose(
        config.integrate(velocity, 0.01),
        pin.integrate(dual_panda.model, dual_panda.q_home, 0.01 * velocity),
    )


@pytest.mark.parametrize("viewed", [True, False], ids=["view", "copy"])
def test_frame_placements_follow_every_update(dual_panda, rng, monkeypatch, viewed):
    """The frame rows, positions and rotations equal Pinocchio's oMf after each update, whether
    they view Pinocchio's storage or (another layout) are copied once per update; read-only."""
    if not viewed:
        monkeypatch.setattr("wbc.configuration.placement_view", lambda placements: None)
    config = Configuration(dual_panda.model)
    frame = config.get_frame_id(dual_panda.paddle_frame)
    for _ in range(3):
        config.update(random_configuration(dual_panda, rng))
        rows = config.frame_placements
        assert rows.shape == (dual_panda.model.nframes, 12) and not rows.flags.writeable
        placement = config.data.oMf[frame]
        np.testing.assert_array_equal(rows[frame, 9:], placement.translation)
        np.testing.assert_array_equal(config.get_frame_position(frame), placement.translation)
        np.testing.assert_array_equal(
            config.get_frame_rotation(dual_panda.paddle_frame), placement.rotation
        )
        with pytest.raises(ValueError):
            config.get_frame_position(frame)[0] = 0.0


@pytest.mark.parametrize("viewed", [True, False], ids=["view", "copy"])
def test_joint_placements_follow_every_update_and_pickling(dual_panda, rng, monkeypatch, viewed):
    """The joint rows equal Pinocchio's oMi after each update (and after a pickle round trip),
    viewed or copied; read-only."""
    if not viewed:
        monkeypatch.setattr("wbc.configuration.placement_view", lambda placements: None)
    config = Configuration(dual_panda.model)
    for _ in range(3):
        config.update(random_configuration(dual_panda, rng))
        rows = config.joint_placements
        assert rows.shape == (dual_panda.model.njoints, 12) and not rows.flags.writeable
        np.testing.assert_array_equal(rows, placement_copy(config.data.oMi))
    copy = pickle.loads(pickle.dumps(config))
    copy.update(random_configuration(dual_panda, rng))
    np.testing.assert_array_equal(copy.joint_placements, placement_copy(copy.data.oMi))


def test_data_cannot_be_replaced(dual_panda):
    """The frame rows view the configuration's own data: it is a read-only property."""
    config = Configuration(dual_panda.model)
    with pytest.raises(AttributeError):
        config.data = dual_panda.model.createData()  # type: ignore[misc]


def test_a_pickled_configuration_follows_its_own_updates(dual_panda, rng):
    """The frame placements are a view of Pinocchio's data: pickled as a copy they would stop
    following :meth:`update`; the loaded configuration views its own data again."""
    import pickle

    config = Configuration(dual_panda.model, dual_panda.q_home)
    copy = pickle.loads(pickle.dumps(config))
    assert np.array_equal(copy.frame_placements, config.frame_placements)
    q = random_configuration(dual_panda, rng)
    config.update(q)
    copy.update(q)
    assert np.array_equal(copy.frame_placements, config.frame_placements)
    assert np.array_equal(copy.joint_jacobians, config.joint_jacobians)  # a view of data.J too
    assert copy.revision == config.revision
    before = copy.joint_jacobians.copy()
    copy.update(random_configuration(dual_panda, rng))
    assert not np.array_equal(copy.joint_jacobians, before)  # it follows the loaded data
