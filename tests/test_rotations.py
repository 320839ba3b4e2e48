"""Tests of the compiled rotation logarithm and its Jacobian (wbc/tasks/rotations.py), against
Pinocchio's ``log3``/``Jlog3`` and the exponential map."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.tasks.rotations import SERIES_ANGLE, log3, log3_jacobian

#: Angles (rad) where the formulas change or lose accuracy: zero, tiny, the series' edge, the
#: switch from the skew to the symmetric part (90 degrees), close to and at a half turn.
ANGLES = [
    0.0, 1e-12, 1e-6, 1e-3, SERIES_ANGLE * 0.999, SERIES_ANGLE * 1.001, 0.5, np.pi / 2 - 1e-9,
    np.pi / 2 + 1e-9, 2.0, 3.0, np.pi - 1e-3, np.pi - 1e-7, np.pi,
]  # fmt: skip


def _axes(rng, count=40):
    axes = rng.normal(size=(count, 3))
    axes[:3] = np.eye(3)  # the coordinate axes, where one symmetric column is exactly zero
    return axes / np.linalg.norm(axes, axis=1, keepdims=True)


@pytest.mark.parametrize("angle", ANGLES, ids=lambda a: f"theta={a:.9g}")
def test_log3_inverts_the_exponential_and_matches_pinocchio(rng, angle):
    for axis in _axes(rng):
        rotation = pin.exp3(axis * angle)
        w = log3(rotation)
        assert np.linalg.norm(w) <= np.pi + 1e-15
        np.testing.assert_allclose(pin.exp3(w), rotation, atol=4e-15)
        if angle < np.pi:  # at a half turn w and -w are the same rotation
            np.testing.assert_allclose(w, axis * angle, atol=2e-15)
            np.testing.assert_allclose(w, pin.log3(rotation), atol=5e-15)


@pytest.mark.parametrize("angle", ANGLES, ids=lambda a: f"theta={a:.9g}")
def test_log3_jacobian_is_pinocchios_jlog3(rng, angle):
    # Pinocchio's Jlog3 cancels two terms near 1e-3 rad (its series stops far lower): there it
    # is accurate to ~1e-10, and this series is the reference.
    atol = 1e-9 if 1e-4 < angle < SERIES_ANGLE else 2e-15
    for axis in _axes(rng):
        rotation = pin.exp3(axis * angle)
        np.testing.assert_allclose(log3_jacobian(log3(rotation)), pin.Jlog3(rotation), atol=atol)


def test_log3_jacobian_is_the_rate_of_log3(rng):
    """``log3(R exp([d]_x)) - log3(R) ~ Jlog3 d`` (central differences)."""
    step = 1e-6
    for _ in range(50):
        rotation = pin.exp3(rng.normal(size=3) * rng.uniform(0.0, 3.0) / np.sqrt(3.0))
        jacobian = log3_jacobian(log3(rotation))
        for k in range(3):
            d = np.zeros(3)
            d[k] = step
            rate = (log3(rotation @ pin.exp3(d)) - log3(rotation @ pin.exp3(-d))) / (2 * step)
            np.testing.assert_allclose(rate, jacobian[:, k], atol=1e-8)


def test_the_jacobian_at_zero_is_the_identity():
    np.testing.assert_array_equal(log3_jacobian(np.zeros(3)), np.eye(3))


def test_a_matrix_without_an_axis_gives_nan():
    assert np.isnan(log3(-np.eye(3))).all()
