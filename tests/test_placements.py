"""wbc.placements: Pinocchio's placement vectors as rows of 12 numbers, viewed or copied."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robots.collision import setter_collision_model
from tests.helpers import random_configuration
from wbc.placements import placement_copy, placement_view, rotation_of


def _rows(placements) -> list[np.ndarray]:
    return [np.concatenate([m.rotation.ravel("F"), m.translation]) for m in placements]


def test_placement_view_follows_every_update(dual_panda):
    """Geometry placements (oMg) and frame placements (oMf) alike: the view is Pinocchio's own
    storage, so it shows every update; the copy equals it at the time it was made."""
    setter_model = setter_collision_model(dual_panda)
    data, geometry_data = dual_panda.model.createData(), pin.GeometryData(setter_model)
    view = placement_view(geometry_data.oMg)
    assert view is not None and view.shape == (len(setter_model.geometryObjects), 12)
    assert not view.flags.writeable
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = random_configuration(dual_panda, rng)
        pin.updateGeometryPlacements(dual_panda.model, data, setter_model, geometry_data, q)
        np.testing.assert_array_equal(view, _rows(geometry_data.oMg))
        np.testing.assert_array_equal(placement_copy(geometry_data.oMg), _rows(geometry_data.oMg))
        pin.framesForwardKinematics(dual_panda.model, data, q)
        frames = placement_view(data.oMf)
        assert frames is not None and frames.shape == (dual_panda.model.nframes, 12)
        np.testing.assert_array_equal(frames, _rows(data.oMf))


def test_rotation_of_a_row_is_the_placement_rotation(dual_panda):
    data = dual_panda.model.createData()
    pin.framesForwardKinematics(dual_panda.model, data, dual_panda.q_home)
    rows = placement_copy(data.oMf)
    for frame in (1, 20, dual_panda.model.nframes - 1):
        np.testing.assert_array_equal(rotation_of(rows[frame]), data.oMf[frame].rotation)
        np.testing.assert_array_equal(rows[frame, 9:], data.oMf[frame].translation)


def test_an_empty_vector_has_no_view():
    assert placement_view(pin.GeometryData(pin.GeometryModel()).oMg) is None
    assert placement_copy(pin.GeometryData(pin.GeometryModel()).oMg).shape == (0, 12)


@pytest.mark.parametrize("step", [1, 2], ids=["every-frame", "every-other-frame"])
def test_a_list_of_separate_se3_gets_no_view_but_a_copy(dual_panda, step):
    """SE3 objects built one by one are not one block of memory: no view, the copy still works."""
    data = dual_panda.model.createData()
    pin.framesForwardKinematics(dual_panda.model, data, dual_panda.q_home)
    scattered = [pin.SE3(m) for m in list(data.oMf)[::step]]
    assert placement_view(scattered) is None
    np.testing.assert_array_equal(placement_copy(scattered), _rows(scattered))
