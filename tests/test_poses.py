"""Tests of :mod:`wbc.viz.poses`."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import InvalidArgumentError
from wbc.viz.poses import as_matrix, translation


def test_as_matrix() -> None:
    T = pin.SE3.Random()
    np.testing.assert_allclose(as_matrix(T), T.homogeneous)
    with pytest.raises(InvalidArgumentError):
        as_matrix(np.eye(3))
    with pytest.raises(InvalidArgumentError):
        as_matrix(np.full((4, 4), np.nan))


def test_translation() -> None:
    np.testing.assert_allclose(translation([1.0, 2.0, 3.0])[:3, 3], [1.0, 2.0, 3.0])
    with pytest.raises(InvalidArgumentError):
        translation([1.0, 2.0])
