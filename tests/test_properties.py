"""Property-based tests (hypothesis) of the controller on the dual Panda.

Random configurations inside the limits and random (also unreachable or conflicting) targets:
the command is finite, keeps q + q_dot dt inside the joint limits, no lower level raises a higher
level's residual, and the same input gives the same output.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wbc import (
    Configuration,
    Controller,
    Fallback,
    NormalTask,
    PositionLimit,
    PositionTask,
    PostureTask,
    VelocityLimit,
)

DT = 0.002
PROPERTY_SETTINGS = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,  # reproducible: the same examples on every run
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def stack(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    chain = dual_panda.make_closed_chain_task(config)
    normal = NormalTask(config, dual_panda.paddle_frame)
    position = PositionTask(config, dual_panda.paddle_frame)
    posture = PostureTask(config)
    tasks = [chain, normal, position, posture]
    return config, tasks, _Limits(dual_panda.model)


class _Limits:
    """The model's velocity limit and position-limit violation, as the tests read them."""

    def __init__(self, model):
        self.velocity_limit = VelocityLimit(model).velocity_limit
        self.violation = PositionLimit(model).violation


fractions = st.lists(st.floats(0.0, 1.0), min_size=14, max_size=14)
vectors = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)


def _apply(dual_panda, stack, q_fraction, point, direction):
    config, tasks, limits = stack
    low, high = dual_panda.model.lowerPositionLimit, dual_panda.model.upperPositionLimit
    q = low + np.array(q_fraction) * (high - low)
    config.update(q)
    _, normal, position, posture = tasks
    # targets anywhere within 3 m (mostly unreachable), any direction (also pointing down)
    position.set_target(position.compute_position(config) + np.array(point))
    direction = np.array(direction)
    normal.set_target(direction if np.linalg.norm(direction) > 1e-3 else [0.0, 0.0, 1.0])
    posture.set_target(pin.randomConfiguration(dual_panda.model))
    return config, tasks, limits, q


@PROPERTY_SETTINGS
@given(q_fraction=fractions, point=vectors, direction=vectors)
def test_command_is_finite_and_inside_the_limits(dual_panda, stack, q_fraction, point, direction):
    config, tasks, limits, q = _apply(dual_panda, stack, q_fraction, point, direction)
    tick = Controller(config, tasks).compute_velocity(config, DT)
    assert np.all(np.isfinite(tick.q_dot))
    assert tick.fallback is Fallback.NONE, tick.solution.status
    q_next = q + tick.q_dot * DT
    assert np.all(q_next >= dual_panda.model.lowerPositionLimit - 1e-9)
    assert np.all(q_next <= dual_panda.model.upperPositionLimit + 1e-9)
    assert np.all(np.abs(tick.q_dot) <= limits.velocity_limit + 1e-9)


@PROPERTY_SETTINGS
@given(q_fraction=fractions, point=vectors, direction=vectors)
def test_lower_levels_never_raise_higher_residuals(dual_panda, stack, q_fraction, point, direction):
    config, tasks, _, _ = _apply(dual_panda, stack, q_fraction, point, direction)
    full = Controller(config, tasks).compute_velocity(config, DT).residuals
    for k in range(1, len(tasks)):
        partial = Controller(config, tasks[:k]).compute_velocity(config, DT).residuals
        assert np.all(full[:k] <= partial * (1.0 + 1e-9) + 1e-8), (k, full, partial)


@PROPERTY_SETTINGS
@given(q_fraction=fractions, point=vectors, direction=vectors)
def test_same_input_same_output(dual_panda, stack, q_fraction, point, direction):
    config, tasks, _, _ = _apply(dual_panda, stack, q_fraction, point, direction)
    first = Controller(config, tasks).compute_velocity(config, DT).q_dot
    second = Controller(config, tasks).compute_velocity(config, DT).q_dot
    # ProxQP agrees with itself to round-off, not bit for bit (memory-alignment-dependent kernels)
    np.testing.assert_allclose(first, second, rtol=0, atol=1e-9)


SINGULAR_ARM = (0.0, 0.0, 0.0, -0.0698, 0.0, -0.0175, 0.0)  # stretched up, wrist aligned


@pytest.mark.parametrize("solver", ["qp", "nullspace"])
def test_singular_stretched_arms_with_unreachable_targets(dual_panda, stack, solver):
    """Both arms stretched straight up (elbow and wrist at their limits, axes aligned) and a
    target 3 m away, pointing down: finite, inside the limits (qp), priorities kept (qp)."""
    config, tasks, limits = stack
    q = np.clip(np.array(SINGULAR_ARM * 2), dual_panda.model.lowerPositionLimit,
                dual_panda.model.upperPositionLimit)  # fmt: skip
    config.update(q)
    singular_values = np.linalg.svd(
        config.get_frame_jacobian(dual_panda.paddle_frame), compute_uv=False
    )
    # joint axes 1, 3, 5 and 7 nearly collinear: as singular as the joint limits allow
    assert singular_values[0] / singular_values[-1] > 40  # vs ~10 at q_home
    _, normal, position, posture = tasks
    position.set_target(position.compute_position(config) + np.array([3.0, 0.0, -2.0]))
    normal.set_target([0.0, 0.0, -1.0])
    posture.set_target(dual_panda.q_home)
    for _ in range(200):  # keep going through the singularity
        tick = Controller(config, tasks, solver=solver).compute_velocity(config, DT)
        assert np.all(np.isfinite(tick.q_dot))
        if solver == "qp":
            assert tick.fallback is Fallback.NONE
            assert np.all(np.abs(tick.q_dot) <= limits.velocity_limit + 1e-9)
            partial = Controller(config, tasks[:2]).compute_velocity(config, DT).residuals
            assert np.all(tick.residuals[:2] <= partial + 1e-8)
        q = config.q + tick.q_dot * DT
        if solver == "qp":
            assert limits.violation(q) <= 1e-9
        config.update(q)
