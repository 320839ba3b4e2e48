"""The Controller on the report's four-level stack: chain > normal > position > posture."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import random_configuration
from wbc import (
    Configuration,
    Controller,
    Fallback,
    InvalidArgumentError,
    LevelStatus,
    NormalTask,
    PositionTask,
    PostureTask,
    UnknownNameError,
    default_limits,
)
from wbc.solver.backends import ProxQPBackend, QPOutcome

DT = 0.002
TILT = np.deg2rad(20.0)  # the largest tilt of the normal in the tracking test


def make_stack(robot, config):
    chain = robot.make_closed_chain_task(config)
    normal = NormalTask(config, robot.paddle_frame)
    position = PositionTask(config, robot.paddle_frame)
    posture = PostureTask(config)
    return [chain, normal, position, posture]


def randomise(robot, config, tasks, rng):
    """A random configuration within the limits and random targets (some unreachable)."""
    config.update(random_configuration(robot, rng, margin=0.0))
    _, normal, position, posture = tasks
    if rng.random() < 0.3:  # far out of reach of both arms
        target = rng.uniform((-3.0, -3.0, 2.5), (3.0, 3.0, 4.0))
    else:
        target = rng.uniform((-0.5, -0.8, 1.0), (0.8, 0.8, 2.2))
    position.set_target(target, rng.normal(scale=0.3, size=3))
    normal.set_target(rng.normal(size=3), rng.normal(scale=0.5, size=3))
    posture.set_target(random_configuration(robot, rng, margin=0.0))


def perturb_home(robot, config, tasks, rng):
    """Near the closed chain with reachable targets: the regime where the bounds rarely bind."""
    config.update(robot.q_home + rng.normal(scale=0.001, size=14))
    _, normal, position, posture = tasks
    position.set_target(position.compute_position(config) + rng.normal(scale=0.002, size=3))
    normal.set_target(normal.compute_normal(config) + rng.normal(scale=0.01, size=3))
    posture.set_target(robot.q_home + rng.normal(scale=0.3, size=14))


def level_residuals(tick):
    return np.array(
        [
            np.linalg.norm(J @ tick.q_dot - b)
            for J, b in zip(tick.jacobians, tick.desired_velocities, strict=True)
        ]
    )


def assert_within_bounds(robot, q, q_dot, tolerance=1e-9):
    model = robot.model
    assert np.all(np.isfinite(q_dot))
    q_next = q + q_dot * DT
    assert np.all(q_next >= model.lowerPositionLimit - tolerance)
    assert np.all(q_next <= model.upperPositionLimit + tolerance)
    assert np.all(np.abs(q_dot) <= model.velocityLimit + tolerance)


@pytest.mark.parametrize("seed", range(12), ids=lambda seed: f"seed-{seed}")
def test_bounds_hold_on_random_configurations_and_targets(dual_panda, seed):
    rng = np.random.default_rng(seed)
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    controller = Controller(config, tasks, solver="qp")
    failed = 0
    for _ in range(100):
        randomise(dual_panda, config, tasks, rng)
        tick = controller.compute_velocity(config, DT)
        assert tick.q_dot.shape == (14,)
        assert_within_bounds(dual_panda, config.q, tick.q_dot)
        assert np.all(tick.q_dot >= tick.bounds.lower) and np.all(tick.q_dot <= tick.bounds.upper)
        assert np.all(np.isfinite(tick.residuals))
        assert np.all(np.isfinite(tick.solution.x))
        failed += bool(tick.fallback)
    # the hierarchy itself solves (almost) every tick; the bounds above hold either way
    assert failed <= 1


def test_outside_the_limits_every_joint_heads_back(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    controller = Controller(config, tasks)
    model = dual_panda.model
    for _ in range(50):
        randomise(dual_panda, config, tasks, rng)
        q = np.array(config.q)
        outside = rng.random(14) < 0.3
        q[outside] = np.where(
            rng.random(outside.sum()) < 0.5,
            model.upperPositionLimit[outside] + 0.01,
            model.lowerPositionLimit[outside] - 0.01,
        )
        config.update(q)
        tick = controller.compute_velocity(config, DT)
        assert np.all(np.isfinite(tick.q_dot))
        assert np.all(np.abs(tick.q_dot) <= model.velocityLimit + 1e-9)
        assert np.all(tick.q_dot[q > model.upperPositionLimit] < 0.0)
        assert np.all(tick.q_dot[q < model.lowerPositionLimit] > 0.0)


@pytest.mark.parametrize("solver", ["qp", "nullspace"])
def test_achieved_tasks_give_zero_velocity(dual_panda, solver):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    chain, _, _, posture = tasks
    posture.set_target(dual_panda.q_home)
    # q_home closes the nominal chain to 1e-9 (x gain 20 -> 2e-8 m/s): make it exact here
    chain.set_target(chain.compute_relative_transform(config))
    controller = Controller(config, tasks, solver=solver)
    for _ in range(3):  # and again with the warm start of the previous tick
        tick = controller.compute_velocity(config, DT)
        assert not tick.fallback
        np.testing.assert_allclose(tick.q_dot, 0.0, atol=1e-8)
    # the nominal grip: the velocity is of the order of the remaining error only
    nominal = make_stack(dual_panda, config)
    nominal[3].set_target(dual_panda.q_home)
    tick = Controller(config, nominal, solver=solver).compute_velocity(config, DT)
    error = np.max(np.abs(nominal[0].compute_error(config)))
    assert error < 1e-9
    assert np.max(np.abs(tick.q_dot)) < 1e3 * nominal[0].gain * error + 1e-12


def test_lower_levels_never_change_higher_residuals(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    controllers = [Controller(config, tasks[:k]) for k in range(1, 5)]
    changed_lower = 0
    for index in range(200):
        # at random configurations the open chain saturates most joints; near home it does not
        (randomise if index % 2 else perturb_home)(dual_panda, config, tasks, rng)
        ticks = [controller.compute_velocity(config, DT) for controller in controllers]
        full = ticks[-1]
        if any(tick.fallback for tick in ticks):
            continue
        for k, truncated in enumerate(ticks[:-1], start=1):
            np.testing.assert_allclose(
                level_residuals(full)[:k], level_residuals(truncated), rtol=1e-9, atol=1e-7
            )
            np.testing.assert_allclose(
                full.residuals[:k], truncated.residuals, rtol=1e-9, atol=1e-7
            )
        # (and the lower levels do act: the posture changes q_dot in the higher levels' null space)
        changed_lower += bool(np.linalg.norm(full.q_dot - ticks[2].q_dot) > 1e-6)
    assert changed_lower >= 90


def figure_eight(p0, n0, t, period=5.0, amplitude=0.1, tilt=TILT):
    """Position, velocity, normal and angular velocity of the reference at time t."""
    w = 2.0 * np.pi / period
    # a figure eight in the world's y-z plane through p0 (0.1 m half-width)
    position = p0 + amplitude * np.array([0.0, np.sin(w * t), 0.5 * np.sin(2.0 * w * t)])
    velocity = amplitude * w * np.array([0.0, np.cos(w * t), np.cos(2.0 * w * t)])
    # the normal tilts up to `tilt` about a fixed axis perpendicular to it, and back
    axis = np.cross(n0, (0.0, 1.0, 0.0))
    axis /= np.linalg.norm(axis)
    angle = tilt * np.sin(np.pi * t / period) ** 2
    rate = tilt * np.pi / period * np.sin(2.0 * np.pi * t / period)
    return position, velocity, pin.exp3(angle * axis) @ n0, rate * axis


@pytest.mark.slow
def test_closed_chain_holds_while_tracking(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    chain, normal, position, posture = tasks
    posture.set_target(dual_panda.q_home)
    controller = Controller(config, tasks, solver="qp")
    p0 = position.compute_position(config)
    n0 = normal.compute_normal(config)
    assert n0[2] > 0.99  # the paddle faces up at home
    chain_position = chain_rotation = tracking_position = tracking_normal = 0.0
    max_tilt = 0.0
    for step in range(round(5.0 / DT) + 1):
        t = step * DT
        target, velocity, target_normal, angular_velocity = figure_eight(p0, n0, t)
        position.set_target(target, velocity)
        normal.set_target(target_normal, angular_velocity)
        error = chain.compute_error(config)
        chain_position = max(chain_position, float(np.linalg.norm(error[:3])))
        chain_rotation = max(chain_rotation, float(np.linalg.norm(error[3:])))
        assert chain_position < 1e-4 and chain_rotation < 1e-4, f"chain opened at t = {t:.3f} s"
        if t >= 0.5:
            tracking_position = max(
                tracking_position, float(np.linalg.norm(position.compute_position(config) - target))
            )
            cosine = np.clip(normal.compute_normal(config) @ target_normal, -1.0, 1.0)
            tracking_normal = max(tracking_normal, float(np.arccos(cosine)))
        max_tilt = max(max_tilt, float(np.arccos(np.clip(target_normal @ n0, -1.0, 1.0))))
        tick = controller.compute_velocity(config, DT)
        assert not tick.fallback, f"t = {t:.3f} s: {tick.fallback}"
        assert_within_bounds(dual_panda, config.q, tick.q_dot)
        config.update(config.integrate(tick.q_dot, DT))
    assert max_tilt == pytest.approx(TILT, rel=1e-3)  # the reference did tilt
    assert tracking_position < 1e-2
    assert tracking_normal < 0.02


@pytest.mark.parametrize("solver", ["qp", "nullspace"])
def test_both_solvers_return_finite_velocities(dual_panda, rng, solver):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    controller = Controller(config, tasks, solver=solver)
    for _ in range(50):
        randomise(dual_panda, config, tasks, rng)
        tick = controller.compute_velocity(config, DT)
        assert tick.q_dot.shape == (14,)
        assert np.all(np.isfinite(tick.q_dot))
        assert tick.level_names == ("closed_chain", "normal", "position", "posture")
        assert [J.shape for J in tick.jacobians] == [(6, 14), (2, 14), (3, 14), (14, 14)]
        assert len(tick.timings.solve_per_level) == 4
        assert (tick.bounds is None) == (solver == "nullspace")


def test_unknown_solver_and_empty_stack(dual_panda):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    with pytest.raises(UnknownNameError) as caught:
        Controller(config, tasks, solver="pseudo-inverse")
    assert "qp" in str(caught.value) and "nullspace" in str(caught.value)
    assert "pseudo-inverse" in str(caught.value)
    with pytest.raises(InvalidArgumentError):
        Controller(config, [], solver="qp")
    with pytest.raises(InvalidArgumentError):
        Controller(config, [[]], solver="qp")  # an empty level
    with pytest.raises(InvalidArgumentError, match="dt"):
        Controller(config, tasks).compute_velocity(config, 0.0)


def test_nullspace_refuses_limits(dual_panda):
    """The null-space method has no bounds: limits given with it are refused, not ignored."""
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    limits = default_limits(dual_panda.model)
    with pytest.raises(InvalidArgumentError, match="limits") as caught:
        Controller(config, tasks, solver="nullspace", limits=limits)
    assert "solver='qp'" in str(caught.value)
    assert Controller(config, tasks, solver="qp", limits=limits).limits == tuple(limits)
    assert Controller(config, tasks, solver="nullspace").compute_velocity(config, DT).bounds is None


def test_the_singularity_band_is_a_qp_rule(dual_panda):
    """singularity_band reaches the qp hierarchy's solver; with the null-space method it is
    refused, not ignored."""
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    with pytest.raises(InvalidArgumentError, match="singularity_band"):
        Controller(config, tasks, solver="nullspace", singularity_band=0.1)
    controller = Controller(config, tasks, singularity_band=0.1)
    assert controller._qp is not None and controller._qp.singularity_band == 0.1
    assert controller.compute_velocity(config, DT).solution.solved


class FaultyBackend:
    """ProxQP, except at one level slot, where it fails in the chosen way (on every tick, or
    only on the first `ticks` solves of that slot)."""

    name = "faulty"

    def __init__(self, mode, slot=2, ticks=None):
        self.mode = mode
        self.slot = slot
        self.ticks = ticks
        self.faults = 0
        self.healthy = ProxQPBackend()

    def solve(self, slot, H, g, C, lower, upper, z_guess, duals_guess):
        if slot == self.slot and (self.ticks is None or self.faults < self.ticks):
            self.faults += 1
            n = H.shape[0]
            if self.mode == "fail":
                return QPOutcome(np.zeros(n), None, False, "INJECTED_FAILURE", 7, 0.0)
            if self.mode == "nan":
                return QPOutcome(np.full(n, np.nan), None, True, "PROXQP_SOLVED", 7, 0.0)
            if self.mode == "wrong shape":
                return QPOutcome(np.zeros(n + 1), None, True, "PROXQP_SOLVED", 7, 0.0)
            if self.mode == "raise":
                raise RuntimeError("injected crash")
        return self.healthy.solve(slot, H, g, C, lower, upper, z_guess, duals_guess)


@pytest.mark.parametrize(
    ("mode", "status"),
    [
        ("fail", "INJECTED_FAILURE"),
        ("nan", "non-finite z (PROXQP_SOLVED)"),
        ("wrong shape", "wrong shape ("),
        ("raise", "exception: injected crash"),
    ],
)
def test_a_failing_level_falls_back_to_the_higher_levels(dual_panda, rng, mode, status):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    faulty = Controller(config, tasks, backend=FaultyBackend(mode))
    healthy = Controller(config, tasks)
    higher_only = Controller(config, tasks[:2])
    for _ in range(20):
        randomise(dual_panda, config, tasks, rng)
        tick = faulty.compute_velocity(config, DT)
        reference = healthy.compute_velocity(config, DT)
        higher = higher_only.compute_velocity(config, DT)
        if reference.fallback:
            continue
        assert tick.fallback is Fallback.HIGHER_LEVELS
        assert tick.solution.status.startswith("failed at level 2: FAILED")
        assert tick.solution.statuses[2] is LevelStatus.FAILED
        assert tick.solution.levels[2].detail.startswith(status)
        assert tick.solution.statuses[3] is LevelStatus.NOT_ATTEMPTED
        assert [level.solved for level in tick.solution.levels] == [True, True, False, False]
        assert np.all(np.isfinite(tick.q_dot)) and np.all(np.isfinite(tick.solution.x))
        assert_within_bounds(dual_panda, config.q, tick.q_dot)
        # the applied command is the higher levels' solution: their residuals are untouched
        np.testing.assert_allclose(
            level_residuals(tick)[:2], level_residuals(reference)[:2], rtol=1e-9, atol=1e-7
        )
        np.testing.assert_allclose(tick.q_dot, higher.q_dot, atol=1e-7)


@pytest.mark.parametrize("mode", ["nan", "raise"])
def test_a_transient_fault_does_not_poison_the_next_ticks(dual_panda, rng, mode):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    posture = tasks[3]
    posture.set_target(dual_panda.q_home)
    faulty = Controller(config, tasks, backend=FaultyBackend(mode, slot=2, ticks=1))
    healthy = Controller(config, tasks)
    position = tasks[2]
    p0 = position.compute_position(config)
    for step in range(20):
        position.set_target(p0 + np.array([0.0, 0.002 * step, 0.0]), (0.0, 1.0, 0.0))
        tick = faulty.compute_velocity(config, DT)
        reference = healthy.compute_velocity(config, DT)
        assert bool(tick.fallback) == (step == 0)
        if step > 0:
            np.testing.assert_allclose(tick.q_dot, reference.q_dot, atol=1e-7)
        config.update(config.integrate(reference.q_dot, DT))


class BrokenTask(PositionTask):
    """A position task whose Jacobian or target turns non-finite or malformed on request."""

    fault = ""

    def compute_jacobian(self, config):
        jacobian = super().compute_jacobian(config)
        if self.fault == "nan jacobian":
            return np.full_like(jacobian, np.nan)
        if self.fault == "flat jacobian":
            return jacobian[0]
        return jacobian

    def compute_desired_velocity(self, config):
        target = super().compute_desired_velocity(config)
        return np.full(3, np.inf) if self.fault == "inf target" else target


@pytest.mark.parametrize("solver", ["qp", "nullspace"])
@pytest.mark.parametrize(
    ("fault", "message"),
    [
        ("nan jacobian", r"task 'position' \(level 2 \('position'\)\): its Jacobian"),
        ("inf target", r"task 'position' \(level 2 \('position'\)\): its desired velocity"),
        (
            "flat jacobian",
            r"task 'position': compute_jacobian must return an array of shape \(3, 14\)",
        ),
    ],
)
def test_a_misbehaving_task_raises_an_error_that_names_it(dual_panda, solver, fault, message):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    chain, normal, _, posture = make_stack(dual_panda, config)
    broken = BrokenTask(config, dual_panda.paddle_frame)
    controller = Controller(config, [chain, normal, broken, posture], solver=solver)
    controller.compute_velocity(config, DT)  # healthy
    broken.fault = fault
    with pytest.raises(InvalidArgumentError, match=message):
        controller.compute_velocity(config, DT)


def test_a_task_that_turns_nan_mid_run_raises_before_any_command(dual_panda):
    """A task whose desired velocity turns NaN after healthy ticks (a user task fed by a filter
    that diverged): NonFiniteTaskError (an InvalidArgumentError) names the task, its level and
    the quantity; no command is returned, and the history keeps the last one applied."""
    from wbc import NonFiniteTaskError

    config = Configuration(dual_panda.model, dual_panda.q_home)
    task = BrokenTask(config, dual_panda.paddle_frame, name="nan_later")
    controller = Controller(config, [task, PostureTask(config)])
    for _ in range(3):
        last = controller.compute_velocity(config, DT).q_dot
        config.update(config.integrate(last, DT))
    task.fault = "inf target"
    with pytest.raises(NonFiniteTaskError, match=r"task 'nan_later' \(level 0.*desired velocity"):
        controller.compute_velocity(config, DT)
    np.testing.assert_array_equal(controller.history.velocity, last)


def test_the_controllers_solve_equals_the_public_solver(dual_panda, rng):
    """The controller's trusted (unchecked) solve gives what solve_lexicographic gives."""
    from wbc import solve_lexicographic

    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    controller = Controller(config, tasks)
    for _ in range(30):
        randomise(dual_panda, config, tasks, rng)
        tick = controller.compute_velocity(config, DT)
        reference = solve_lexicographic(
            list(zip(tick.jacobians, tick.desired_velocities, strict=True)), tick.bounds.lower,
            tick.bounds.upper,
        )  # fmt: skip
        assert tick.solution.statuses == reference.statuses
        assert [level.rank for level in tick.solution.levels] == [
            level.rank for level in reference.levels
        ]
        np.testing.assert_allclose(tick.residuals, reference.residuals, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("dt", ["0.002", True, None, [0.002]], ids=["str", "bool", "none", "list"])
def test_dt_must_be_a_real_number(dual_panda, dt):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    controller = Controller(config, make_stack(dual_panda, config))
    with pytest.raises(InvalidArgumentError, match="dt must be a real number"):
        controller.compute_velocity(config, dt)


def test_strict_raises_instead_of_falling_back(dual_panda, rng):
    from wbc import SolverError

    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    strict = Controller(config, tasks, backend=FaultyBackend("fail"), strict=True)
    randomise(dual_panda, config, tasks, rng)
    with pytest.raises(SolverError, match="failed at level 2: FAILED"):
        for _ in range(20):  # some ticks may keep level 2 interior
            strict.compute_velocity(config, DT)
            randomise(dual_panda, config, tasks, rng)


def test_the_history_records_commands_and_reset_forgets_them(dual_panda, rng):
    config = Configuration(dual_panda.model, dual_panda.q_home)
    tasks = make_stack(dual_panda, config)
    controller = Controller(config, tasks)
    randomise(dual_panda, config, tasks, rng)
    first = controller.compute_velocity(config, DT).q_dot
    second = controller.compute_velocity(config, DT).q_dot
    assert controller.history.ticks == 2
    np.testing.assert_array_equal(controller.history.velocity, second)
    np.testing.assert_allclose(controller.history.acceleration, (second - first) / DT)
    controller.reset()
    assert controller.history.ticks == 0 and not controller.history.velocity.any()
