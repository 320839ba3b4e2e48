"""Every bad input raises a specific error of the one hierarchy rooted at WbcError, before any
solve, with a message that says what was wrong (and lists the valid names where there are some)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from experiments.setter.act.setter import SetterSettings
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallWorld
from robots import load_dual_panda
from wbc import (
    Configuration,
    Controller,
    InvalidArgumentError,
    NormalTask,
    PositionLimit,
    PositionTask,
    PostureTask,
    RelativePoseTask,
    UnknownNameError,
    VelocityLimit,
    WbcError,
    solve_lexicographic,
)
from wbc.exceptions import plural


@pytest.fixture(scope="module")
def config(dual_panda):
    return Configuration(dual_panda.model, dual_panda.q_home)


def cases(dual_panda, config):
    """(description, callable, expected exception type, text the message must contain)."""
    position = PositionTask(config, dual_panda.paddle_frame)
    normal = NormalTask(config, dual_panda.paddle_frame)
    chain = dual_panda.make_closed_chain_task(config)
    posture = PostureTask(config)
    nan_se3 = pin.SE3(np.eye(3), np.array([np.nan, 0.0, 0.0]))
    return [
        ("q with NaN", lambda: config.update(np.full(14, np.nan)), InvalidArgumentError, "finite"),
        ("q of the wrong size", lambda: config.update(np.zeros(9)), InvalidArgumentError, "(14,)"),
        ("position target NaN", lambda: position.set_target([np.nan, 0, 0]), InvalidArgumentError, "finite"),
        ("position target shape", lambda: position.set_target([0, 0]), InvalidArgumentError, "(3,)"),
        ("normal target zero", lambda: normal.set_target([0, 0, 0]), InvalidArgumentError, "non-zero"),
        ("normal feed-forward inf", lambda: normal.set_target([0, 0, 1], [np.inf, 0, 0]), InvalidArgumentError, "finite"),
        ("chain target NaN", lambda: chain.set_target(nan_se3), InvalidArgumentError, "finite"),
        ("posture target shape", lambda: posture.set_target(np.zeros(3)), InvalidArgumentError, "(14,)"),
        ("negative gain", lambda: PositionTask(config, dual_panda.paddle_frame, gain=-1), InvalidArgumentError, "gain"),
        ("NaN gain", lambda: PostureTask(config, gain=np.nan), InvalidArgumentError, "gain"),
        ("unknown frame", lambda: PositionTask(config, "padle"), UnknownNameError, "paddle"),
        ("unknown reference frame", lambda: RelativePoseTask(config, "paddle", "left_panda_hand_tc"), UnknownNameError, "closest are: left_panda_hand_tcp"),
        ("dt = 0", lambda: Controller(config, [position]).compute_velocity(config, 0.0), InvalidArgumentError, "dt"),
        ("dt < 0", lambda: Controller(config, [position]).compute_velocity(config, -0.1), InvalidArgumentError, "dt"),
        ("negative damping", lambda: Controller(config, [position], damping=-0.1), InvalidArgumentError, "damping"),
        ("unknown solver", lambda: Controller(config, [position], solver="magic"), UnknownNameError, "nullspace"),
        ("unknown qp backend", lambda: Controller(config, [position], backend="no-such-solver"), UnknownNameError, "proxqp"),
        ("bounds crossed", lambda: solve_lexicographic([(np.eye(2), np.zeros(2))], [1, 1], [0, 0]), InvalidArgumentError, "empty"),
        ("bounds with NaN", lambda: solve_lexicographic([(np.eye(2), np.zeros(2))], [np.nan, 0], [1, 1]), InvalidArgumentError, "NaN"),
        ("velocity limit negative", lambda: VelocityLimit(dual_panda.model, velocity_limit=-np.ones(14)), InvalidArgumentError, "velocity_limit"),
        ("position margin too large", lambda: PositionLimit(dual_panda.model, margin=2.0), InvalidArgumentError, "margin"),
        ("not a limit", lambda: Controller(config, [position], limits=[object()]), InvalidArgumentError, "Limit"),
        ("paddle radius 0", lambda: load_dual_panda(paddle_radius=0.0), InvalidArgumentError, "paddle_radius"),
        ("unknown hand frame", lambda: load_dual_panda(hand_frame="palm"), UnknownNameError, "panda_hand_tcp"),
        ("unknown ordering", lambda: SetterSettings(ordering="random"), ScenarioError, "normal-first"),
        ("unknown setter solver", lambda: SetterSettings(solver="magic"), ScenarioError, "qp"),
        ("negative setter gain", lambda: SetterSettings(task_gain=-20.0), ScenarioError, "task_gain"),
        ("negative gravity", lambda: BallWorld(gravity=-9.81), ScenarioError, "gravity"),
    ]  # fmt: skip


def test_every_bad_input_raises_a_specific_wbc_error(dual_panda, config):
    problems = []
    for description, call, expected, text in cases(dual_panda, config):
        try:
            call()
        except expected as error:
            if not isinstance(error, WbcError) or text not in str(error):
                problems.append(f"{description}: {type(error).__name__}: {error}")
        else:
            problems.append(f"{description}: did not raise {expected.__name__}")
    assert not problems, "\n".join(problems)
    config.update(dual_panda.q_home)


def test_a_failed_update_keeps_the_previous_configuration(dual_panda, config):
    before = np.array(config.q)
    with pytest.raises(InvalidArgumentError):
        config.update(np.full(14, np.inf))
    np.testing.assert_array_equal(config.q, before)


@pytest.mark.parametrize(
    ("noun", "expected"),
    [("frame", "frames"), ("geometry", "geometries"), ("key", "keys"), ("box", "boxes"),
     ("qpsolvers solver", "qpsolvers solvers"), ("Panda joint", "Panda joints")],
)  # fmt: skip
def test_names_are_pluralised_in_messages(noun, expected):
    assert plural(noun) == expected
    error = UnknownNameError(noun, "nope", ["a", "b"])
    assert f"valid {expected} are: a, b" in str(error)
