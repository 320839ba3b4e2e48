"""The FR3's position-based velocity envelope (wbc.limits.envelope): the curve against libfranka's
own formula, and a MotionLimit under it whose commands stay under it, at the position they are
issued from (libfranka's rate limiter) and at the one they lead to."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import CommandHistory, InvalidArgumentError
from wbc.limits import FR3, MotionLimit, VelocityEnvelope

#: libfranka ``rate_limiting.h`` (``computeUpperLimitsJointVelocity`` /
#: ``computeLowerLimitsJointVelocity``), written out as it is there, without its 1e-3 tolerance:
#: (flat limit, offset, 2 x deceleration, c_up, c_low) per joint: upper ``sqrt(2D (c_up - q))``,
#: lower ``sqrt(2D (c_low + q))``.
LIBFRANKA_ROWS = (
    (2.62, 0.30, 12.0, 2.75010, 2.750100),
    (2.62, 0.20, 5.17, 1.79180, 1.791800),
    (2.62, 0.20, 7.00, 2.90650, 2.906500),
    (2.62, 0.30, 8.00, -0.1458, 3.048100),
    (5.26, 0.35, 34.0, 2.81010, 2.810100),
    (4.18, 0.35, 11.0, 4.52050, -0.54092),
    (5.26, 0.35, 34.0, 3.01960, 3.019600),
)


def libfranka_bounds(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """libfranka's lower and upper joint velocity limits at ``q`` (7,), flat limit included."""
    upper, lower = np.empty(7), np.empty(7)
    for i, (v_max, offset, twice_d, q_up, q_low) in enumerate(LIBFRANKA_ROWS):
        upper[i] = min(v_max, max(0.0, -offset + np.sqrt(max(0.0, twice_d * (q_up - q[i])))))
        lower[i] = max(-v_max, min(0.0, offset - np.sqrt(max(0.0, twice_d * (q_low + q[i])))))
    return lower, upper


class State:
    """Stands in for a Configuration: the box only reads ``q``."""

    def __init__(self, q: np.ndarray) -> None:
        self.q = q


@pytest.fixture(scope="module")
def fr3_model():
    from tests.test_makers import revolute_chain

    return revolute_chain([f"fr3_joint{k}" for k in range(1, 8)])


@pytest.fixture(scope="module")
def envelope(fr3_model) -> VelocityEnvelope:
    found = FR3.velocity_envelope(fr3_model)
    assert found is not None
    return found


def test_the_envelope_is_libfrankas_at_sampled_positions(envelope, rng):
    v_max = np.array([row[0] for row in LIBFRANKA_ROWS])
    low_ref = -np.array([row[4] for row in LIBFRANKA_ROWS])
    high_ref = np.array([row[3] for row in LIBFRANKA_ROWS])
    for _ in range(2000):
        q = rng.uniform(low_ref - 0.05, high_ref + 0.05)
        lower, upper = envelope.bounds(q)
        expected_lower, expected_upper = libfranka_bounds(q)
        np.testing.assert_allclose(np.minimum(upper, v_max), expected_upper, atol=1e-12)
        np.testing.assert_allclose(np.maximum(lower, -v_max), expected_lower, atol=1e-12)


def test_the_envelope_closes_where_libfranka_says(envelope):
    # zero velocity towards an end from q_ref - offset^2 / (2 deceleration) on: joint 1 at 2.7426
    zero_up = envelope.q_upper - envelope.offset**2 / (2 * envelope.deceleration)
    _, upper = envelope.bounds(zero_up + 1e-9)
    assert np.all(upper == 0.0)
    _, upper = envelope.bounds(zero_up - 1e-3)
    assert np.all(upper > 0.0)
    assert zero_up[0] == pytest.approx(2.7501 - 0.09 / 12.0)


@pytest.fixture(scope="module")
def fr3_limit(fr3_model) -> MotionLimit:
    return FR3.motion_limit(fr3_model, rate_margin=0.05)


@pytest.mark.parametrize("dt", [0.001, 0.002])
def test_commands_in_the_box_obey_the_envelope(fr3_limit, rng, dt):
    # random walks pushed for long stretches to one end of the box, so that every joint drives
    # into both ends of its range at speed: every command obeys libfranka's envelope at the
    # position it is issued from and at the one it leads to, and the box is never empty
    lim = fr3_limit.limits
    q = 0.5 * (lim.q_min + lim.q_max)
    history = CommandHistory(7)
    push = np.ones(7)
    closest = np.full(7, np.inf)
    envelope_ratio = 0.0
    for k in range(40_000):
        if k % 600 == 0:
            push = rng.choice([-1.0, 1.0], size=7)
        bounds = fr3_limit.bounds(State(q), dt, history)
        assert np.all(bounds.lower <= bounds.upper), k
        u = np.where(push > 0, bounds.upper, bounds.lower)
        for position in (q, q + u * dt):
            lower, upper = libfranka_bounds(position)
            assert np.all(u <= upper) and np.all(u >= lower), (k, position, u, lower, upper)
        lower, upper = libfranka_bounds(q)
        moving = np.abs(u) > 1e-3
        ratio = np.where(u > 0, u / np.maximum(upper, 1e-9), u / np.minimum(lower, -1e-9))
        envelope_ratio = max(envelope_ratio, float(np.max(ratio[moving], initial=0.0)))
        closest = np.minimum(closest, np.minimum(q - lim.q_min, lim.q_max - q))
        history.record(u, dt)
        q = q + u * dt
    assert np.all(closest < 0.05)  # every joint went near an end
    assert envelope_ratio > 0.9  # and the walk used the envelope


def test_the_panda_has_no_envelope(dual_panda):
    from robots import panda_motion_limit

    assert panda_motion_limit(dual_panda.model).envelope is None


def test_bad_envelopes_are_rejected():
    with pytest.raises(InvalidArgumentError, match="q_lower < q_upper"):
        VelocityEnvelope.of([1.0], [0.0], [0.1], [1.0])
    with pytest.raises(InvalidArgumentError, match="decelerations"):
        VelocityEnvelope.of([0.0], [1.0], [0.1], [0.0])
    with pytest.raises(InvalidArgumentError, match="one shape"):
        VelocityEnvelope.of([0.0, 0.0], [1.0], [0.1], [1.0])


def test_from_admitted_states_near_the_ends_the_box_leads_to_admitted_states(fr3_limit, rng):
    lim = fr3_limit.admitted_limits
    dt = 0.001
    checked = 0
    for _ in range(6000):
        # near an end, moving towards it, at any acceleration
        q = np.where(rng.uniform(size=7) < 0.5, lim.q_min, lim.q_max)
        q = q + np.sign(0.5 * (lim.q_min + lim.q_max) - q) * rng.uniform(0.0, 0.4, 7)
        v = rng.uniform(-1.0, 1.0, 7) * lim.velocity
        a = rng.uniform(-1.0, 1.0, 7) * lim.acceleration
        if not fr3_limit.admits(q, v, a, dt):
            continue
        checked += 1
        history = CommandHistory(7)
        history.velocity, history.acceleration = v, a
        bounds = fr3_limit.bounds(State(q), dt, history)
        assert np.all(bounds.lower <= bounds.upper), (q, v, a)
        for u in (bounds.lower, bounds.upper):
            assert fr3_limit.admits(q + u * dt, u, (u - v) / dt, dt, tolerance=1e-9)
    assert checked > 300


def brute_force_excess(p, v, a, dt, a_max, c, q_ref, offset, deceleration):
    """The hardest braking walked tick by tick to rest: the largest v_k - envelope(p_k) over its
    ticks with v_k > 0 (the state itself first), with libfranka's curve written out."""

    def curve(x):
        return max(0.0, -offset + np.sqrt(max(0.0, 2.0 * deceleration * (q_ref - x))))

    worst, position, velocity, acceleration = v - curve(p), p, v, a
    for _ in range(100_000):
        if velocity <= 0.0 and acceleration <= -a_max:
            break
        acceleration = max(acceleration - c, -a_max)
        velocity += acceleration * dt
        position += velocity * dt
        if velocity > 0.0:
            worst = max(worst, velocity - curve(position))
    return worst


@pytest.mark.parametrize("joint", range(7))
def test_the_braking_excess_has_the_sign_of_a_tick_by_tick_walk(joint, rng):
    # the closed form over the constant deceleration (a quadratic in the tick) against walking
    # every tick, for the FR3's joints (decelerations below and above the 10 rad/s^2 braking)
    from wbc.limits.envelope_bounds import envelope_excess_up

    row = FR3.envelope[joint]
    a_max, dt = 10.0, 0.001
    c = 5000.0 * dt
    for _ in range(400):
        p = rng.uniform(row.q_upper - 1.5, row.q_upper + 0.01)
        v = rng.uniform(-0.5, 1.0) * FR3.joints[joint].velocity
        a = rng.uniform(-a_max, a_max)
        args = (p, v, a, dt, a_max, c, row.q_upper, row.velocity_offset, row.deceleration)
        ours, walked = envelope_excess_up(*args), brute_force_excess(*args)
        if abs(walked) > 1e-9:  # the sign, away from the boundary
            assert (ours > 0) == (walked > 0), (args, ours, walked)
        assert ours <= walked + 1e-12  # never above the true worst tick (it is one of them)


def test_the_checker_finds_commands_above_the_envelope(fr3_limit, envelope):
    # joint 1 issued at 2.70 rad (the curve allows 0.46 rad/s there): 0.45 passes, 0.5 does not
    q0 = 0.5 * (fr3_limit.limits.q_min + fr3_limit.limits.q_max)
    q0[0] = 2.70
    allowed = float(envelope.bounds(q0)[1][0])
    assert 0.45 < allowed < 0.5
    for speed, broken in ((0.45, False), (0.5, True)):
        commands = np.zeros((3, 7))
        commands[0, 0] = speed
        positions = np.vstack([q0, q0, q0])  # each command issued from 2.70 rad
        report = fr3_limit.check(commands, 1.0, positions)
        found = [v for v in report.violations if v.limit == "envelope"]
        assert bool(found) == broken, report.violations
        if broken:
            assert (found[0].tick, found[0].joint, found[0].value) == (0, 0, 0.5)
            assert found[0].bound == pytest.approx(allowed)


def test_braking_near_the_ends_reaches_exact_rest_under_the_envelope(fr3_limit, rng):
    # drive every joint towards an end at speed, then brake: the whole stream passes the
    # checker with the envelope (at every issuing position), and ends with exact zeros
    dt = 0.001
    lim = fr3_limit.limits
    for trial in range(6):
        q = 0.5 * (lim.q_min + lim.q_max)
        history = CommandHistory(7)
        direction = rng.choice([-1.0, 1.0], size=7)
        commands, positions = [], []
        for k in range(2500 + 150 * trial):
            bounds = fr3_limit.bounds(State(q), dt, history)
            u = np.where(direction > 0, bounds.upper, bounds.lower)
            if k >= 2000 + 150 * trial:
                u = fr3_limit.braking_command(State(q), dt, history)
            commands.append(u)
            positions.append(q)
            history.record(u, dt)
            q = q + u * dt
        for _ in range(2000):
            if not np.any(history.velocity) and not np.any(history.acceleration):
                break
            u = fr3_limit.braking_command(State(q), dt, history)
            commands.append(u)
            positions.append(q)
            history.record(u, dt)
            q = q + u * dt
        report = fr3_limit.check(np.array(commands), dt, np.array(positions))
        assert report.executable, report.violations[:3]
