"""Tests for experiments.setter.plan.trajectories: quintic position and normal splines."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.errors import ScenarioError
from experiments.setter.plan.trajectories import (
    NormalSpline,
    PositionSpline,
    QuinticMotion,
    cross3,
    rotate_about_axis,
)


def unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def test_position_spline_endpoints_and_hold() -> None:
    spline = PositionSpline([0.0, 0.0, 1.5], [0.3, -0.2, 1.7], 2.0)
    position, velocity = spline.evaluate(0.0)
    np.testing.assert_allclose(position, [0.0, 0.0, 1.5])
    np.testing.assert_allclose(velocity, np.zeros(3))
    for t in (2.0, 2.5, 100.0):
        position, velocity = spline.evaluate(t)
        np.testing.assert_array_equal(position, [0.3, -0.2, 1.7])
        np.testing.assert_array_equal(velocity, np.zeros(3))
    position, velocity = spline.evaluate(-1.0)
    np.testing.assert_allclose(position, [0.0, 0.0, 1.5])
    np.testing.assert_allclose(velocity, np.zeros(3))
    position, _ = spline.evaluate(1.0)  # symmetric profile: halfway at half time
    np.testing.assert_allclose(position, [0.15, -0.1, 1.6])


def test_position_spline_velocity_is_the_derivative_of_position() -> None:
    rng = np.random.default_rng(1)
    for _ in range(10):
        duration = rng.uniform(0.2, 5.0)
        spline = PositionSpline(rng.normal(size=3), rng.normal(size=3), duration)
        h = 1e-6 * duration
        for t in rng.uniform(h, duration - h, 20):
            ahead, _ = spline.evaluate(t + h)
            behind, _ = spline.evaluate(t - h)
            _, velocity = spline.evaluate(t)
            np.testing.assert_allclose(velocity, (ahead - behind) / (2 * h), atol=1e-6)


def test_position_spline_has_zero_end_acceleration() -> None:
    spline = PositionSpline([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.0)
    h = 1e-4
    for t in (h, 1.0 - h):
        _, v = spline.evaluate(t)
        assert abs(v[0]) < 1e-6  # v ~ 30 t^2 near the ends: zero slope and curvature


def check_normal_spline_derivative(spline: NormalSpline, rng: np.random.Generator) -> None:
    h = 1e-6 * spline.duration
    for t in rng.uniform(h, spline.duration - h, 20):
        normal, omega = spline.evaluate(t)
        ahead, _ = spline.evaluate(t + h)
        behind, _ = spline.evaluate(t - h)
        assert np.linalg.norm(normal) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(np.cross(omega, normal), (ahead - behind) / (2 * h), atol=1e-6)


def test_normal_spline_endpoints_hold_and_angular_velocity() -> None:
    rng = np.random.default_rng(2)
    for _ in range(20):
        n0, nf = unit(rng.normal(size=3)), unit(rng.normal(size=3))
        spline = NormalSpline(n0, nf, rng.uniform(0.3, 4.0))
        normal, omega = spline.evaluate(0.0)
        np.testing.assert_allclose(normal, n0, atol=1e-12)
        np.testing.assert_allclose(omega, np.zeros(3), atol=1e-12)
        # Just before the end the rotation already lands on nf (the formula, not the hold).
        normal, _ = spline.evaluate(spline.duration * (1 - 1e-12))
        np.testing.assert_allclose(normal, nf, atol=1e-9)
        for t in (spline.duration, spline.duration + 1.0):
            normal, omega = spline.evaluate(t)
            np.testing.assert_allclose(normal, nf, atol=1e-12)
            np.testing.assert_array_equal(omega, np.zeros(3))
        assert spline.angle == pytest.approx(np.arccos(np.clip(n0 @ nf, -1, 1)))
        np.testing.assert_allclose(spline.axis, unit(np.cross(n0, nf)), atol=1e-9)
        check_normal_spline_derivative(spline, rng)


def test_normal_spline_midpoint_bisects() -> None:
    spline = NormalSpline([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 1.0)
    normal, omega = spline.evaluate(0.5)
    np.testing.assert_allclose(normal, unit(np.array([1.0, 0.0, 1.0])), atol=1e-12)
    np.testing.assert_allclose(omega, [0.0, 1.875 * np.pi / 2, 0.0], atol=1e-12)


def test_normal_spline_without_motion() -> None:
    spline = NormalSpline([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], 1.0)
    assert spline.angle == 0.0
    for t in (0.0, 0.3, 1.0, 2.0):
        normal, omega = spline.evaluate(t)
        np.testing.assert_allclose(normal, [0.0, 0.0, 1.0], atol=1e-15)
        np.testing.assert_allclose(omega, np.zeros(3), atol=1e-15)


@pytest.mark.parametrize("n0", [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.6, -0.8, 0.0]])
def test_normal_spline_half_turn(n0: list[float]) -> None:
    start = np.array(n0)
    spline = NormalSpline(start, -start, 2.0)
    assert spline.angle == pytest.approx(np.pi)
    assert abs(float(spline.axis @ start)) < 1e-12
    assert np.linalg.norm(spline.axis) == pytest.approx(1.0)
    normal, _ = spline.evaluate(1.0)
    assert float(normal @ start) == pytest.approx(0.0, abs=1e-12)  # half time: turned by 90 degrees
    normal, _ = spline.evaluate(2.0 * (1 - 1e-12))
    np.testing.assert_allclose(normal, -start, atol=1e-9)
    check_normal_spline_derivative(spline, np.random.default_rng(3))


def test_rodrigues_rotation() -> None:
    rotated = rotate_about_axis(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), np.pi / 2)
    np.testing.assert_allclose(rotated, [0.0, 1.0, 0.0], atol=1e-15)


def test_splines_validate_inputs() -> None:
    with pytest.raises(ScenarioError, match="duration"):
        PositionSpline([0, 0, 0], [1, 0, 0], 0.0)
    with pytest.raises(ScenarioError, match="duration"):
        NormalSpline([0, 0, 1], [1, 0, 0], -1.0)
    with pytest.raises(ScenarioError, match="unit"):
        NormalSpline([0, 0, 2], [1, 0, 0], 1.0)
    with pytest.raises(ScenarioError, match="shape"):
        PositionSpline([0, 0], [1, 0, 0], 1.0)
    with pytest.raises(ScenarioError, match="NaN"):
        PositionSpline([0, 0, 0], [1, 0, 0], 1.0).evaluate(float("nan"))


def test_normal_spline_is_rodrigues_rotation_of_the_start(rng):
    """The spline's precomputed Rodrigues terms give rotate_about_axis at every time."""
    for _ in range(20):
        n0, nf = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        spline = NormalSpline(n0, nf, 0.7)
        for t in np.linspace(-0.1, 0.8, 19):
            normal, _ = spline.evaluate(t)
            progress = min(max(t / 0.7, 0.0), 1.0)
            progress = progress**3 * (10.0 + progress * (-15.0 + 6.0 * progress))
            expected = rotate_about_axis(spline.start, spline.axis, spline.angle * progress)
            np.testing.assert_allclose(normal, expected, atol=1e-14)


def test_splines_from_motion_start_at_the_current_velocity_and_end_at_rest():
    from experiments.setter.plan.trajectories import NormalSpline, PositionSpline

    rng = np.random.default_rng(3)
    duration, h = 0.7, 1e-6
    p0, pf, v0 = rng.normal(size=(3, 3))
    spline = PositionSpline(p0, pf, duration, v0)
    np.testing.assert_allclose(spline.evaluate(0.0)[1], v0)  # no velocity step
    np.testing.assert_allclose(spline.evaluate(duration - 1e-9)[0], pf, atol=1e-8)
    np.testing.assert_allclose(spline.evaluate(duration - 1e-9)[1], 0.0, atol=1e-6)
    t = 0.3
    slope = (spline.evaluate(t + h)[0] - spline.evaluate(t - h)[0]) / (2 * h)
    np.testing.assert_allclose(slope, spline.evaluate(t)[1], atol=1e-6)
    n0 = np.array([0.0, 0.0, 1.0])
    nf = np.array([0.3, 0.1, 1.0]) / np.linalg.norm([0.3, 0.1, 1.0])
    omega0 = np.array([0.5, -1.0, 0.2])
    turning = NormalSpline(n0, nf, duration, omega0)
    normal, omega = turning.evaluate(0.0)
    np.testing.assert_allclose(np.cross(omega, normal), np.cross(omega0, n0), atol=1e-12)
    normal, omega = turning.evaluate(t)
    rate = (turning.evaluate(t + h)[0] - turning.evaluate(t - h)[0]) / (2 * h)
    assert abs(np.linalg.norm(normal) - 1.0) < 1e-12
    np.testing.assert_allclose(rate, np.cross(omega, normal), atol=1e-6)
    np.testing.assert_allclose(turning.evaluate(duration)[0], nf)
    # from rest: exactly the rest-to-rest splines
    rest = PositionSpline(p0, pf, duration)
    assert np.array_equal(PositionSpline(p0, pf, duration, np.zeros(3)).evaluate(t)[0],
                          rest.evaluate(t)[0])  # fmt: skip


@pytest.mark.parametrize(
    "ends", ["rest-to-rest", "moving-start", "moving-end", "with-acceleration"]
)
def test_quintic_motion_meets_its_boundary_conditions(ends, rng):
    delta, v0, vf, a0 = (rng.normal(size=3) for _ in range(4))
    duration = 0.7
    velocity = np.zeros(3) if ends == "rest-to-rest" else v0
    end = vf if ends == "moving-end" else None
    acceleration = a0 if ends == "with-acceleration" else None
    motion = QuinticMotion(duration, delta, velocity, end, acceleration)
    start_offset, start_rate = motion.evaluate(0.0)
    end_offset, end_rate = motion.evaluate(duration)
    np.testing.assert_allclose(start_offset, 0.0, atol=1e-15)
    np.testing.assert_allclose(start_rate, velocity, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(end_offset, delta, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(end_rate, np.zeros(3) if end is None else end, atol=1e-12)
    step = 1e-6  # the velocity is the derivative of the displacement
    ahead, behind = motion.evaluate(0.3 + step)[0], motion.evaluate(0.3 - step)[0]
    np.testing.assert_allclose((ahead - behind) / (2 * step), motion.evaluate(0.3)[1], atol=1e-7)
    if acceleration is not None:  # the start acceleration, by a one-sided difference
        rate = motion.evaluate(step)[1]
        np.testing.assert_allclose((rate - start_rate) / step, acceleration, atol=1e-4)


def test_cross3_is_numpys_cross_to_the_bit(rng):
    for _ in range(200):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_array_equal(cross3(a, b), np.cross(a, b))
