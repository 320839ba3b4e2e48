"""Tests for experiments.setter.physics.contact: swept paddle contact, reflection, resolution."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState, ballistic_state
from experiments.setter.physics.contact import (
    PaddleContact,
    detect_paddle_contact,
    reflect_velocity,
    resolve_paddle_contact,
)

UP = np.array([0.0, 0.0, 1.0])
CENTER = np.array([0.0, 0.0, 1.5])
DT = 0.002
G = 1.0


def unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def brute_force_contact(ball, c0, n0, c1, n1, radius, samples=20001):
    """First sampled fraction where the signed distance goes from > 0 to <= 0 within the radius."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    normals = (1 - s) * n0 + s * n1
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    centers = (1 - s) * c0 + s * c1
    t = s * DT
    points = ball.position + ball.velocity * t - 0.5 * G * t**2 * np.array([0.0, 0.0, 1.0])
    distance = np.einsum("ij,ij->i", normals, points - centers)
    offsets = np.linalg.norm(points - centers, axis=1)
    crossings = (distance[:-1] > 0.0) & (distance[1:] <= 0.0) & (offsets[1:] <= radius)
    indices = np.flatnonzero(crossings)
    return float(s[indices[0] + 1, 0]) if indices.size else None


def test_fast_ball_crossing_the_plane_within_one_tick_is_caught() -> None:
    # 100 m/s: 0.1 m above the plane before the tick, 0.1 m below after it. A per-tick plane
    # test with a 1e-2 tolerance sees neither position as "in the plane".
    ball = BallState(CENTER + np.array([0.05, 0.0, 0.1]), [0.0, 0.0, -100.0])
    after = ballistic_state(ball, DT, G)
    assert ball.position[2] - CENTER[2] > 1e-2 and CENTER[2] - after.position[2] > 1e-2
    contact = detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, UP, 0.25)
    assert contact is not None
    t_c = contact.fraction * DT
    assert 0.1 - 100.0 * t_c - 0.5 * G * t_c**2 == pytest.approx(0.0, abs=1e-12)
    assert contact.fraction == pytest.approx(0.5, abs=1e-3)
    np.testing.assert_allclose(contact.point, CENTER + np.array([0.05, 0.0, 0.0]), atol=1e-12)
    np.testing.assert_allclose(contact.normal, UP, atol=1e-15)
    np.testing.assert_allclose(contact.paddle_velocity, np.zeros(3), atol=1e-15)
    assert contact.offset == pytest.approx(0.05, abs=1e-12)


def test_ball_crossing_outside_the_radius_is_ignored() -> None:
    ball = BallState(CENTER + np.array([0.3, 0.0, 0.1]), [0.0, 0.0, -100.0])
    assert detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, UP, 0.25) is None
    assert detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, UP, 0.35) is not None


@pytest.mark.parametrize("speed", [0.5, 100.0])
def test_ball_moving_through_from_behind_is_ignored(speed: float) -> None:
    # Just behind the face (inside the original 1e-2 one-sided tolerance) and moving up through it.
    ball = BallState(CENTER + np.array([0.0, 0.0, -5e-4]), [0.0, 0.0, speed])
    assert ballistic_state(ball, DT, G).position[2] > CENTER[2]
    assert detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, UP, 0.25) is None


def test_ball_staying_in_front_is_ignored() -> None:
    ball = BallState(CENTER + np.array([0.0, 0.0, 0.2]), [0.0, 0.0, -1.0])
    assert detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, UP, 0.25) is None


def test_rising_paddle_catches_a_hovering_ball() -> None:
    ball = BallState(CENTER + np.array([0.0, 0.1, 0.01]), [0.0, 0.0, 0.0])
    center_after = CENTER + np.array([0.0, 0.0, 0.03])  # 15 m/s up
    contact = detect_paddle_contact(ball, DT, G, CENTER, UP, center_after, UP, 0.25)
    assert contact is not None
    assert contact.fraction == pytest.approx(1.0 / 3.0, abs=1e-4)
    np.testing.assert_allclose(contact.paddle_velocity, [0.0, 0.0, 15.0], atol=1e-9)
    assert contact.offset == pytest.approx(0.1, abs=1e-9)


def test_tilting_paddle_sweeps_into_a_resting_ball() -> None:
    # The normal turns 0.02 rad about x: the rim at y = 0.2 rises by ~4 mm, into the ball.
    ball = BallState(CENTER + np.array([0.0, 0.2, 0.002]), [0.0, 0.0, 0.0])
    normal_after = np.array([0.0, -np.sin(0.02), np.cos(0.02)])
    contact = detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, normal_after, 0.25)
    expected = brute_force_contact(ball, CENTER, UP, CENTER, normal_after, 0.25)
    assert contact is not None and expected is not None
    assert contact.fraction == pytest.approx(expected, abs=1e-4)
    assert float(contact.normal @ (contact.point - CENTER)) == pytest.approx(0.0, abs=1e-12)
    # Tilting the other way moves the rim away: no contact.
    normal_away = np.array([0.0, np.sin(0.02), np.cos(0.02)])
    assert detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, normal_away, 0.25) is None


def test_random_moving_tilting_paddles_match_brute_force() -> None:
    rng = np.random.default_rng(7)
    hits = misses = 0
    for _ in range(400):
        c0 = rng.uniform(-1, 1, 3)
        c1 = c0 + rng.uniform(-0.05, 0.05, 3)
        n0 = unit(rng.normal(size=3))
        n1 = unit(n0 + rng.normal(scale=0.1, size=3))
        offset = rng.uniform(-0.06, 0.06, 3)
        ball = BallState(c0 + offset, rng.uniform(-30, 30, 3))
        found = detect_paddle_contact(ball, DT, G, c0, n0, c1, n1, 0.05)
        expected = brute_force_contact(ball, c0, n0, c1, n1, 0.05, samples=20001)
        if expected is None:
            misses += 1
            assert found is None
        else:
            hits += 1
            assert found is not None
            assert found.fraction == pytest.approx(expected, abs=1e-4)
    assert hits > 10 and misses > 10


def test_grazing_ball_does_not_fire() -> None:
    # The ball's apex touches the plane at mid-tick: relative normal velocity zero there.
    vz = G * DT / 2.0
    apex_height = vz**2 / (2 * G)
    ball = BallState(CENTER + np.array([0.0, 0.0, -apex_height]), [0.0, 0.0, vz])
    assert detect_paddle_contact(ball, DT, G, CENTER, -UP, CENTER, -UP, 0.25) is None


def test_rejects_normals_turning_more_than_ninety_degrees_and_bad_input() -> None:
    ball = BallState(CENTER + np.array([0.0, 0.0, 0.1]), [0.0, 0.0, -1.0])
    with pytest.raises(ScenarioError, match="90 degrees"):
        detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, -UP, 0.25)
    with pytest.raises(ScenarioError, match="unit"):
        detect_paddle_contact(ball, DT, G, CENTER, 2 * UP, CENTER, UP, 0.25)
    with pytest.raises(ScenarioError):
        detect_paddle_contact(ball, DT, G, CENTER, UP, CENTER, UP, 0.0)


def test_static_reflection_preserves_speed_and_mirrors_normal_component() -> None:
    rng = np.random.default_rng(3)
    for _ in range(100):
        v = rng.normal(size=3) * 3
        n = unit(rng.normal(size=3))
        reflected = reflect_velocity(v, n)
        assert np.linalg.norm(reflected) == pytest.approx(np.linalg.norm(v), rel=1e-12)
        assert reflected @ n == pytest.approx(-(v @ n), abs=1e-12)
        np.testing.assert_allclose(reflected - (reflected @ n) * n, v - (v @ n) * n, atol=1e-12)
    np.testing.assert_allclose(reflect_velocity([1.0, 0.0, -2.0], UP), [1.0, 0.0, 2.0])


def test_relative_reflection_in_the_paddle_frame() -> None:
    rng = np.random.default_rng(4)
    for _ in range(100):
        v, v_p = rng.normal(size=3), rng.normal(size=3)
        n = unit(rng.normal(size=3))
        out = reflect_velocity(v, n, paddle_velocity=v_p)
        relative_in, relative_out = v - v_p, out - v_p
        assert np.linalg.norm(relative_out) == pytest.approx(np.linalg.norm(relative_in))
        assert relative_out @ n == pytest.approx(-(relative_in @ n), abs=1e-12)
    # A paddle rising at 1 m/s under a ball falling at 2 m/s sends it up at 4 m/s.
    np.testing.assert_allclose(reflect_velocity([0, 0, -2.0], UP, [0, 0, 1.0]), [0, 0, 4.0])


def test_restitution_scales_the_normal_component() -> None:
    out = reflect_velocity([0.5, 0.0, -2.0], UP, restitution=0.25)
    np.testing.assert_allclose(out, [0.5, 0.0, 0.5])
    with pytest.raises(ScenarioError, match="restitution"):
        reflect_velocity([0.0, 0.0, -1.0], UP, restitution=1.5)
    with pytest.raises(ScenarioError, match="unit"):
        reflect_velocity([0.0, 0.0, -1.0], [0.0, 0.0, 0.9])


@pytest.mark.parametrize("aware", [False, True])
def test_resolve_flies_to_contact_reflects_and_flies_on(aware: bool) -> None:
    ball = BallState(CENTER + np.array([0.05, 0.0, 0.1]), [0.3, 0.0, -100.0])
    center_after = CENTER + np.array([0.0, 0.0, 0.004])  # paddle rising at 2 m/s
    contact = detect_paddle_contact(ball, DT, G, CENTER, UP, center_after, UP, 0.25)
    assert contact is not None
    after = resolve_paddle_contact(ball, DT, G, contact, paddle_velocity_aware=aware)
    t_c = contact.fraction * DT
    at_contact = ballistic_state(ball, t_c, G)
    paddle_vz = 2.0 if aware else 0.0
    vz_out = -at_contact.velocity[2] + 2 * paddle_vz
    rest = DT - t_c
    expected_z = at_contact.position[2] + vz_out * rest - 0.5 * G * rest**2
    assert after.position[2] == pytest.approx(expected_z, abs=1e-12)
    assert after.velocity[2] == pytest.approx(vz_out - G * rest, abs=1e-12)
    assert after.velocity[0] == pytest.approx(0.3)
    assert after.position[2] > center_after[2]  # in front of the paddle again


def test_paddle_contact_validates_fields() -> None:
    with pytest.raises(ScenarioError, match="fraction"):
        PaddleContact(1.5, np.zeros(3), UP, np.zeros(3), 0.0)
    with pytest.raises(ScenarioError, match="offset"):
        PaddleContact(0.5, np.zeros(3), UP, np.zeros(3), -1.0)


def test_no_root_bound_never_hides_a_root_in_the_tick(rng):
    """Whenever the early exit says "no root", the exact root search finds none in the tick."""
    from experiments.setter.physics.contact import _no_root_near_the_tick, _real_roots_in_tick

    exits = 0
    for _ in range(3000):
        cubic = rng.normal(size=4) * 10.0 ** rng.uniform(-6, 2, size=4)
        if _no_root_near_the_tick(cubic):
            exits += 1
            assert _real_roots_in_tick(cubic) == []
    assert exits > 300  # the bound is not vacuous
