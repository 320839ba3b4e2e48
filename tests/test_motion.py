"""MotionLimit: the box is never empty from an admitted state and leads to admitted states only
(viability), random walks inside the box respect every Panda limit, braking reaches rest."""

from __future__ import annotations

import numpy as np
import pytest

from robots import PANDA_RATE_MARGIN, panda_motion_limit
from wbc import CommandHistory, InvalidArgumentError, MotionLimit, check_commands
from wbc.limits.viability import excursion_up, ramp_sum

DTS = (0.001, 0.002, 0.01)
DT_IDS = [f"dt={dt}" for dt in DTS]


class State:
    """Stands in for a Configuration: the box only reads ``q`` (nq = nv = 14)."""

    def __init__(self, q: np.ndarray) -> None:
        self.q = q


@pytest.fixture(scope="module")
def limit(dual_panda) -> MotionLimit:
    return panda_motion_limit(dual_panda.model)


def box(limit, q, velocity, acceleration, dt):
    history = CommandHistory(q.shape[0])
    history.velocity, history.acceleration = velocity, acceleration
    return limit.bounds(State(q), dt, history)


def edge_or_uniform(rng, low, high, edge_probability=0.3):
    """Uniform in [low, high], or exactly one of the ends (each with edge_probability / 2)."""
    pick = rng.uniform()
    if pick < edge_probability / 2:
        return low
    if pick < edge_probability:
        return high
    return rng.uniform(low, high)


def admitted_state(limit, rng, dt):
    """A random admitted state (q, velocity, acceleration), often right at an edge."""
    lim = limit.admitted_limits
    n = lim.size
    q, v, a = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        big_a, c = lim.acceleration[i], lim.jerk[i] * dt
        a[i] = edge_or_uniform(rng, -big_a, big_a) if rng.uniform() > 0.1 else 0.0
        v_high = lim.velocity[i] - dt * ramp_sum(a[i], c)
        v_low = -lim.velocity[i] + dt * ramp_sum(-a[i], c)
        v[i] = edge_or_uniform(rng, v_low, v_high)
        q_low = lim.q_min[i] + excursion_up(-v[i], -a[i], dt, big_a, c)
        q_high = lim.q_max[i] - excursion_up(v[i], a[i], dt, big_a, c)
        q[i] = edge_or_uniform(rng, q_low, q_high, edge_probability=0.5)
    return q, v, a


@pytest.mark.parametrize("dt", DTS, ids=DT_IDS)
def test_the_box_is_never_empty_and_leads_to_admitted_states(limit, rng, dt):
    lim = limit.limits
    states = 3400  # x 3 dts: over 10^4 admitted states (x 14 joints)
    for _ in range(states):
        q, v, a = admitted_state(limit, rng, dt)
        assert limit.admits(q, v, a, dt)
        bounds = box(limit, q, v, a, dt)
        assert np.all(bounds.lower <= bounds.upper)
        for u in (bounds.lower, bounds.upper, rng.uniform(bounds.lower, bounds.upper)):
            a_next = (u - v) / dt
            assert limit.admits(q + u * dt, u, a_next, dt), limit.excess(q + u * dt, u, a_next, dt)
            assert np.all(np.abs(u) <= lim.velocity)
            assert np.all(np.abs(a_next) <= lim.acceleration * (1 + 1e-9))
            assert np.all(np.abs(a_next - a) / dt <= lim.jerk * (1 + 1e-9))


@pytest.mark.parametrize("dt", DTS, ids=DT_IDS)
def test_the_box_is_not_needlessly_small(limit, dt):
    # from rest in the middle of the range: the jerk limit alone; at full speed far from the
    # limits: the acceleration limit (braking) alone
    lim = limit.admitted_limits
    q = 0.5 * (lim.q_min + lim.q_max)
    rest = box(limit, q, np.zeros(14), np.zeros(14), dt)
    step = np.minimum(lim.jerk * dt**2, lim.acceleration * dt)
    np.testing.assert_allclose(rest.upper, step, rtol=1e-12)
    np.testing.assert_allclose(rest.lower, -step, rtol=1e-12)
    cruising = box(limit, q, lim.velocity, np.zeros(14), dt)
    np.testing.assert_allclose(cruising.upper, lim.velocity, rtol=1e-12)
    np.testing.assert_allclose(cruising.lower, lim.velocity - step, rtol=1e-12)


def random_walk(limit, rng, dt, q0, steps):
    """Commands drawn anywhere in the box, for long stretches pushed to one end per joint."""
    q = q0.copy()
    history = CommandHistory(14)
    commands, positions = np.empty((steps, 14)), np.empty((steps, 14))
    push = np.ones(14)
    for k in range(steps):
        if k % 400 == 0:
            push = rng.choice([-1.0, 1.0, 0.0], size=14, p=[0.45, 0.45, 0.1])
        bounds = limit.bounds(State(q), dt, history)
        assert np.all(bounds.lower <= bounds.upper)
        u = rng.uniform(bounds.lower, bounds.upper)
        u = np.where(push > 0, bounds.upper, np.where(push < 0, bounds.lower, u))
        commands[k], positions[k] = u, q
        history.record(u, dt)
        q = q + u * dt
    return q, history, commands, positions


def brake(limit, dt, q, history, max_steps):
    """Braking commands until exact rest; the commands and their positions."""
    commands, positions = [], []
    for _ in range(max_steps):
        if not np.any(history.velocity) and not np.any(history.acceleration):
            break
        u = limit.braking_command(State(q), dt, history)
        commands.append(u)
        positions.append(q)
        history.record(u, dt)
        q = q + u * dt
    return q, np.array(commands).reshape(-1, 14), np.array(positions).reshape(-1, 14)


@pytest.mark.slow
@pytest.mark.parametrize("dt", DTS, ids=DT_IDS)
def test_a_long_random_walk_in_the_box_respects_every_limit(dual_panda, limit, rng, dt):
    steps = 100_000 if dt < 0.01 else 30_000
    q, history, commands, positions = random_walk(limit, rng, dt, dual_panda.q_home, steps)
    q, brake_commands, brake_positions = brake(limit, dt, q, history, 5000)
    all_commands = np.vstack([commands, brake_commands])
    report = limit.check(all_commands, dt, np.vstack([positions, brake_positions]))
    assert report.executable, report.violations[:5]
    # the walk used the limits: every joint near its admitted speed (the published one less the
    # default margin) and both position ends reached
    used = 0.99 * (1.0 - PANDA_RATE_MARGIN)
    assert report.velocity_ratio_max > used and report.acceleration_ratio_max > used
    # (at dt = 0.01 the jerk limit cannot bind: -A to A in one tick is below J)
    lim = limit.limits
    assert report.jerk_ratio_max > used * min(1.0, np.min(2 * lim.acceleration / (lim.jerk * dt)))
    span = limit.limits.q_max - limit.limits.q_min
    assert np.all(positions.max(axis=0) > limit.limits.q_max - 0.05 * span)
    assert np.all(positions.min(axis=0) < limit.limits.q_min + 0.05 * span)


@pytest.mark.parametrize("dt", DTS, ids=DT_IDS)
def test_the_first_command_from_rest_obeys_the_jerk_limit(dual_panda, limit, dt):
    bounds = box(limit, dual_panda.q_home, np.zeros(14), np.zeros(14), dt)
    jerk_step = limit.limits.jerk * dt**2
    assert np.all(np.abs(bounds.lower) <= jerk_step) and np.all(bounds.upper <= jerk_step)


@pytest.mark.parametrize("dt", DTS, ids=DT_IDS)
def test_braking_reaches_exact_rest_from_every_admitted_state(limit, rng, dt):
    lim = limit.limits
    longest = 0
    for _ in range(300):
        q, v, a = admitted_state(limit, rng, dt)
        history = CommandHistory(14)
        history.velocity, history.acceleration = v.copy(), a.copy()
        ticks = int(2 * np.max(lim.velocity / (lim.acceleration * dt))) + 50
        _, commands, positions = brake(limit, dt, q, history, ticks)
        assert not np.any(history.velocity) and not np.any(history.acceleration)
        longest = max(longest, len(commands))
        report = check_commands(
            commands, dt, lim, positions, initial_velocity=v, initial_acceleration=a
        )
        assert report.executable, report.violations[:5]
    assert longest > 0.8 * np.max(lim.velocity / (lim.acceleration * dt))  # some were fast


def test_admits_is_the_set_the_box_protects(limit, dual_panda):
    lim = limit.admitted_limits
    dt = 0.001
    q = 0.5 * (lim.q_min + lim.q_max)
    zero = np.zeros(14)
    assert limit.admits(q, zero, zero, dt)
    assert not limit.admits(q, zero, lim.acceleration * 1.001, dt)  # acceleration
    assert not limit.admits(q, lim.velocity * 1.001, zero, dt)  # velocity
    # at full speed with the acceleration still pushing: the ramp-down overshoots
    assert not limit.admits(q, lim.velocity, lim.acceleration, dt)
    # at full speed towards a limit closer than the stopping distance
    near_top = lim.q_max - 0.01
    assert not limit.admits(np.where(np.arange(14) == 3, near_top, q), lim.velocity, zero, dt)
    assert limit.admits(np.where(np.arange(14) == 3, near_top, q), -lim.velocity, zero, dt)


def test_outside_the_admitted_set_the_box_is_still_a_box(limit, rng):
    lim = limit.limits
    for _ in range(200):
        q = rng.uniform(lim.q_min - 0.5, lim.q_max + 0.5)
        v = rng.uniform(-2, 2, 14) * lim.velocity
        a = rng.uniform(-3, 3, 14) * lim.acceleration
        bounds = box(limit, q, v, a, 0.001)
        assert np.all(np.isfinite(bounds.lower)) and np.all(bounds.lower <= bounds.upper)


def test_unbounded_coordinates(dual_panda):
    model = dual_panda.model
    inf = np.full(14, np.inf)
    free = MotionLimit(model, np.full(14, 10.0), np.full(14, 5000.0), inf, -inf, inf)
    bounds = box(free, np.zeros(14), np.full(14, 100.0), np.zeros(14), 0.001)
    np.testing.assert_allclose(bounds.upper, 100.0 + 5000.0 * 1e-6 * (1 - 1e-6), rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"acceleration_limit": np.full(13, 10.0)}, "acceleration_limit must have shape"),
        ({"acceleration_limit": np.full(14, -1.0)}, "acceleration_limit must have shape"),
        ({"acceleration_limit": np.full(14, np.inf)}, "finite and > 0"),
        ({"jerk_limit": np.full(14, np.nan)}, "jerk_limit must have shape"),
        ({"velocity_limit": np.zeros(14)}, "velocity_limit must have shape"),
        ({"velocity_limit": np.full(14, np.inf)}, "no velocity limit"),
        ({"velocity_limit": np.full(14, 0.01)}, r"acceleration\^2 / jerk"),
        ({"position_lower": np.full(14, np.nan)}, "position_lower must have shape"),
        ({"position_upper": np.zeros(3)}, "position_upper must have shape"),
        ({"position_lower": np.zeros(14), "position_upper": np.full(14, 0.2)}, "stopping"),
        ({"position_margin": -1.0}, "position_margin"),
        ({"rate_margin": 0.5}, "rate_margin"),
    ],
    ids=[
        "acceleration-shape", "acceleration-negative", "acceleration-inf", "jerk-nan",
        "velocity-zero", "velocity-inf-with-positions", "velocity-below-ramp", "lower-nan",
        "upper-shape", "range-below-stopping-distance", "negative-margin", "rate-margin",
    ],
)  # fmt: skip
def test_invalid_limits_are_rejected_with_a_clear_message(dual_panda, kwargs, message):
    arguments = {"acceleration_limit": np.full(14, 10.0), "jerk_limit": np.full(14, 5000.0)}
    with pytest.raises(InvalidArgumentError, match=message):
        MotionLimit(dual_panda.model, **{**arguments, **kwargs})
