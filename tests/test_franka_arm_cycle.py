"""One arm's cycle on a scripted robot: the ramps followed within the FR3's limits (a late or
stalled setter included), the brake, the stop flag, the other arm's fault, the watchdog, the
low-pass against dq_d and the exact zero at the end. Limits are checked by finite differences
of the commands at the robot's 1 ms, as libfranka does."""

from __future__ import annotations

import multiprocessing
from types import SimpleNamespace

import numpy as np
import pytest

from experiments.franka.arm_cycle import (
    BRAKE_SHARE,
    GAIN,
    LEAD,
    LOG_WIDTH,
    TRACK_JERK_SHARE,
    TRACK_SHARE,
    WATCHDOG,
    ArmCycle,
    Brake,
    Tracker,
)
from experiments.franka.backend import RobotModel
from experiments.franka.limits import arm_limits
from experiments.franka.panda import CUTOFF, CYCLE, lowpass_gain
from experiments.franka.shared import (
    FLAG_SIZE,
    FLAG_STOP,
    ArmChannels,
    Setpoint,
    SetpointRing,
    state_field,
)

LIMITS = arm_limits(RobotModel.FR3)


def channels():
    context = multiprocessing.get_context("spawn")
    return ArmChannels.allocate(context, context.RawArray("d", FLAG_SIZE))


def state(t, dq_d, q_d=None, q=None):
    """A scripted robot's RobotState (libfranka's field names, lists as pylibfranka's)."""
    zeros = [0.0] * 7
    return SimpleNamespace(
        q=zeros if q is None else list(q),
        dq=zeros,
        q_d=zeros if q_d is None else list(q_d),
        dq_d=list(dq_d),
        tau_J=zeros,
        tau_ext_hat_filtered=zeros,
        O_F_ext_hat_K=[0.0] * 6,
        time=t,
        control_command_success_rate=1.0,
    )


class Run:
    """The arm cycle on a robot whose dq_d is the last command, a setter writing ramps."""

    def __init__(self, index=0):
        self.channels = channels()
        self.ring = SetpointRing(self.channels.setpoint_block())
        self.flags = self.channels.flag_view()
        self.log = np.full((20000, LOG_WIDTH), np.nan)
        self.cycle = ArmCycle(
            index, self.channels.setpoint_block(), self.channels.state_block(), self.flags,
            Brake(LIMITS.acceleration, LIMITS.jerk),
            Tracker(LIMITS.acceleration, LIMITS.jerk, LIMITS.envelope, LIMITS.velocity),
            self.log, 0,
        )  # fmt: skip
        self.t, self.commands, self.finished = 0.0, [np.zeros(7)], False

    def tick(self):
        robot = state(self.t, self.commands[-1])
        command, self.finished = self.cycle(robot, CYCLE)
        self.cycle.record(robot, CYCLE)
        self.commands.append(command.copy())
        self.t = round(self.t + CYCLE, 9)

    def accelerations(self):
        return np.diff(np.array(self.commands), axis=0) / CYCLE


def setter_commands(rng, n, dt):
    """A velocity stream within 0.95 of the FR3's acceleration and jerk at period ``dt``."""
    a_max, j_max = 0.95 * LIMITS.acceleration, 0.95 * LIMITS.jerk
    v, a, out = np.zeros(7), np.zeros(7), []
    for _ in range(n):
        a = np.clip(a + rng.uniform(-1, 1, 7) * j_max * dt, -a_max, a_max)
        v = np.clip(v + a * dt, -1.0, 1.0)
        out.append(v.copy())
    return out


def within_limits(run, share=1.0):
    commands = np.array(run.commands)
    acceleration = np.diff(commands, axis=0) / CYCLE
    jerk = np.diff(acceleration, axis=0) / CYCLE
    assert np.all(np.abs(acceleration) <= share * LIMITS.acceleration + 1e-9), np.abs(
        acceleration
    ).max()
    assert np.all(np.abs(jerk) <= share * LIMITS.jerk + 1e-6), np.abs(jerk).max()


def drive(run, commands, dt, stall_at=None, stall=0.0):
    """Write ramps from ``commands`` (one per dt of the arm's clock, late by ``stall`` s once)."""
    previous, k, t_setter, late = np.zeros(7), 0, 0.0, 0.0
    while k < len(commands):
        if run.t + 1e-12 >= t_setter + late:
            ramp = (commands[k] - previous) / dt
            run.ring.write(Setpoint(t_setter, previous, ramp))
            previous, k, t_setter = commands[k], k + 1, round(t_setter + dt, 9)
            late = stall if stall_at is not None and k == stall_at else 0.0
        run.tick()


@pytest.mark.parametrize("dt", [0.001, 0.002])
@pytest.mark.parametrize("stall", [0.0, 0.005, 0.02])
def test_a_setter_within_its_limits_stays_within_the_arms_limits_late_or_not(dt, stall):
    rng = np.random.default_rng(7)
    run = Run()
    drive(run, setter_commands(rng, int(0.6 / dt), dt), dt, stall_at=int(0.3 / dt), stall=stall)
    assert run.cycle.braking is None
    within_limits(run)


def test_a_replan_late_at_full_speed_never_takes_a_joint_past_its_velocity_limit():
    """Ramps accelerating at 0.95 of the limit up to 0.95 of joint 1's velocity limit, then an
    80 ms silence (a replan): extrapolated at constant acceleration the ramp would pass the
    robot's flat limit; the cycle's reference stays capped below it."""
    dt, limit = 0.002, LIMITS.velocity[0]
    a_up = 0.95 * LIMITS.acceleration[0]
    n = int(0.95 * limit / a_up / dt)
    commands = [np.array([a_up * dt * (k + 1), 0, 0, 0, 0, 0, 0]) for k in range(n)]
    run = Run()
    drive(run, commands, dt)
    for _ in range(80):  # the setter silent, the arm cycle on
        run.tick()
    fastest = np.max(np.abs(np.array(run.commands)[:, 0]))
    assert 0.9 * limit < fastest < limit, (fastest, limit)
    within_limits(run)


def test_on_time_ramps_are_followed_closely_lead_behind():
    rng = np.random.default_rng(3)
    dt = 0.002
    commands = setter_commands(rng, 300, dt)
    run = Run()
    drive(run, commands, dt)
    played = np.array(run.log[: run.cycle.row, -8:-1])  # the tracked velocity before the low-pass
    times = run.log[: run.cycle.row, 0]
    lead = round(LEAD / CYCLE)
    reference = np.interp(times - LEAD, np.arange(len(commands)) * dt + dt,
                          np.array(commands)[:, 0])  # fmt: skip
    error = np.abs(played[lead + 10 :, 0] - reference[lead + 10 :])
    assert error.max() < 0.02  # rad/s: a few cycles' lag at the setter's accelerations


def test_the_command_is_libfrankas_low_pass_against_the_last_command():
    assert pytest.approx(lowpass_gain(0.001, CUTOFF)) == GAIN
    run = Run()
    run.ring.write(Setpoint(0.0, np.full(7, 0.1), np.zeros(7)))
    for _ in range(int(LEAD / CYCLE) + 30):
        run.tick()
    velocity = run.log[run.cycle.row - 1, -8:-1]
    previous = run.commands[-2]
    assert np.allclose(run.commands[-1], previous + GAIN * (velocity - previous))
    # a robot that applied something else (a late command: dq_d extrapolated) changes nothing
    last = run.commands[-1]
    command, _ = run.cycle(state(run.t, last + 0.01), CYCLE)
    velocity = run.cycle.velocity
    assert np.allclose(command, last + GAIN * (velocity - last))


@pytest.mark.parametrize("cause", ["stop", "other", "watchdog"])
def test_every_stop_brakes_within_the_limits_to_an_exact_zero(cause):
    rng = np.random.default_rng(11)
    run = Run(index=0)
    drive(run, setter_commands(rng, 150, 0.002), 0.002)
    if cause == "stop":
        run.flags[FLAG_STOP] = 1.0
    elif cause == "other":
        run.flags[2] = 1.0  # the right arm's fault
    for _ in range(3000):
        run.tick()
        if run.finished:
            break
    assert run.finished and np.all(run.commands[-1] == 0.0)
    assert run.cycle.braking is not None
    expected = {"stop": "stop requested", "other": "the other arm stopped", "watchdog": "watchdog"}
    assert run.cycle.braking.startswith(expected[cause])
    assert (run.flags[1] == 1.0) == (cause == "watchdog")  # the watchdog raises its own flag
    within_limits(run)


def test_the_watchdog_waits_for_the_first_setpoint_and_then_counts():
    run = Run()
    for _ in range(int(2 * WATCHDOG / CYCLE)):
        run.tick()  # no setpoint yet: the arm holds still, no watchdog
    assert run.cycle.braking is None and np.all(np.array(run.commands) == 0.0)
    run.ring.write(Setpoint(run.t, np.zeros(7), np.zeros(7)))
    for _ in range(int((WATCHDOG + LEAD) / CYCLE) + 5):
        run.tick()
    assert run.cycle.braking is not None and run.cycle.braking.startswith("watchdog")


@pytest.mark.parametrize("seed", range(5))
def test_the_brake_lands_at_rest_within_its_share(seed):
    rng = np.random.default_rng(seed)
    brake = Brake(LIMITS.acceleration, LIMITS.jerk)
    v = rng.uniform(-1.5, 1.5, 7)
    a = rng.uniform(-1, 1, 7) * BRAKE_SHARE * LIMITS.acceleration
    velocities = [v]
    for _ in range(5000):
        v, a = brake.step(v, a)
        velocities.append(v)
        if not np.any(v):
            break
    assert not np.any(v)
    acceleration = np.diff(np.array(velocities), axis=0) / CYCLE
    assert np.all(np.abs(acceleration) <= BRAKE_SHARE * LIMITS.acceleration + 1e-9)


@pytest.mark.parametrize("model", ["fr3", "panda"])
def test_the_brake_stops_every_joint_from_2_6_rad_s_within_half_a_second(model):
    # 2.62 rad/s: the FR3's joints 1-4 at full speed, more than a set asks of any joint (an
    # FR3's joint 5 or 7 at its full 5.26 rad/s needs 0.53 s even at its whole 10 rad/s^2)
    limits = arm_limits(RobotModel(model))
    brake = Brake(limits.acceleration, limits.jerk)
    v, a = np.minimum(limits.velocity, 2.62), np.zeros(7)
    cycles = 0
    while np.any(v):
        v, a = brake.step(v, a)
        cycles += 1
    assert cycles * CYCLE <= 0.35, cycles


def test_the_tracker_never_passes_its_share_even_on_a_step():
    tracker = Tracker(LIMITS.acceleration, LIMITS.jerk)
    v, a, velocities = np.zeros(7), np.zeros(7), [np.zeros(7)]
    for _ in range(1000):
        v, a = tracker.step(v, a, np.full(7, 0.8), np.zeros(7))
        velocities.append(v)
    acceleration = np.diff(np.array(velocities), axis=0) / CYCLE
    jerk = np.diff(acceleration, axis=0) / CYCLE
    assert np.all(np.abs(acceleration) <= TRACK_SHARE * LIMITS.acceleration + 1e-9)
    assert np.all(np.abs(jerk) <= TRACK_JERK_SHARE * LIMITS.jerk + 1e-6)
    assert np.allclose(v, 0.8, atol=1e-3)


def test_near_a_joint_end_the_commands_keep_the_fr3_envelope_where_the_arm_goes():
    # joint 1 driven at 1.5 rad/s towards its upper end: the robot's q_d integrates the commands,
    # and every command stays inside the published envelope at that q_d (independent formula:
    # max(0, sqrt(2 d (q_upper - q)) - offset), libfranka's joint_velocity_limits.h)
    run = Run()
    q_d = np.zeros(7)
    q_d[0] = 1.6
    envelope = []
    for k in range(1500):
        if k % 2 == 0:  # a setter at 2 ms asking 1.5 rad/s all along
            run.ring.write(Setpoint(run.t, np.eye(7)[0] * 1.5, np.zeros(7)))
        command, _ = run.cycle(state(run.t, run.commands[-1], q_d), CYCLE)
        run.commands.append(command.copy())
        q_d = q_d + command * CYCLE
        run.t = round(run.t + CYCLE, 9)
        envelope.append(max(0.0, np.sqrt(2 * 6.0 * max(0.0, 2.7501 - q_d[0])) - 0.30))
    commands = np.array(run.commands[1:])[:, 0]
    assert commands.max() > 1.0  # it did go
    assert np.all(commands <= np.array(envelope) + 1e-9), (commands - envelope).max()
    assert q_d[0] < 2.7501
    within_limits(run)


def test_the_envelope_also_holds_where_the_measured_arm_is():
    # as above, but the measured q runs 0.05 rad ahead of q_d towards the joint's end (a robot,
    # or franka-sim, that judges the envelope at q): the commands keep the envelope at q
    run = Run()
    q_d = np.zeros(7)
    q_d[0] = 1.6
    envelope = []
    for k in range(1500):
        if k % 2 == 0:
            run.ring.write(Setpoint(run.t, np.eye(7)[0] * 1.5, np.zeros(7)))
        q = q_d + np.eye(7)[0] * 0.05
        command, _ = run.cycle(state(run.t, run.commands[-1], q_d, q), CYCLE)
        run.commands.append(command.copy())
        q_d = q_d + command * CYCLE
        run.t = round(run.t + CYCLE, 9)
        envelope.append(max(0.0, np.sqrt(2 * 6.0 * max(0.0, 2.7501 - q_d[0] - 0.05)) - 0.30))
    commands = np.array(run.commands[1:])[:, 0]
    assert commands.max() > 1.0
    assert np.all(commands <= np.array(envelope) + 1e-9), (commands - envelope).max()
    within_limits(run)


def test_the_published_state_and_log_row_hold_libfrankas_fields():
    run = Run()
    rng = np.random.default_rng(5)
    fields = {name: rng.normal(size=7).tolist() for name in ("q", "dq", "q_d", "tau_J")}
    fields |= {"tau_ext_hat_filtered": rng.normal(size=7).tolist()}
    robot = SimpleNamespace(
        **fields, dq_d=[0.0] * 7, O_F_ext_hat_K=rng.normal(size=6).tolist(), time=0.25,
        control_command_success_rate=0.97,
    )  # fmt: skip
    command, _ = run.cycle(robot, CYCLE)
    run.cycle.record(robot, CYCLE)
    published = run.channels.state_block().read_waiting()[1]
    published_names = {"tau_ext": "tau_ext_hat_filtered", "wrench_ext": "O_F_ext_hat_K"}
    for name in ("q", "dq", "q_d", "dq_d", "tau_J", "tau_ext", "wrench_ext"):
        expected = getattr(robot, published_names.get(name, name))
        assert np.array_equal(state_field(published, name), expected), name
        assert np.array_equal(state_field(run.log[0], name), expected), name
    assert state_field(published, "time")[0] == 0.25
    assert state_field(published, "success_rate")[0] == pytest.approx(0.97)
    assert np.array_equal(state_field(published, "command"), command)
    assert state_field(published, "compute")[0] > 0.0


@pytest.mark.parametrize("seed", range(4))
def test_a_setter_that_swings_its_acceleration_near_the_end_keeps_the_envelope(seed):
    # the setter's ramps swing at 0.95 of the acceleration limit every few ms with up to 0.95 of
    # the jerk (above the tracker's share), on average 1.35 rad/s towards every joint's lower end
    # (seen on an emulated pair: the tracked velocity overran its clipped reference and franka-sim
    # aborted on joint 2's envelope): every command stays inside the published envelope at the
    # robot's q_d (independent formula: max(0, sqrt(2 d (q - q_lower)) - offset))
    rng = np.random.default_rng(seed)
    run = Run()
    envelope = LIMITS.envelope
    q_d = envelope.q_lower + 0.9 * (envelope.q_upper - envelope.q_lower)
    a_max, j_max, dt = 0.95 * LIMITS.acceleration, 0.95 * LIMITS.jerk, 0.002
    v, a, previous, excess = np.full(7, -1.35), np.zeros(7), np.full(7, -1.35), []
    due = 0
    for k in range(2500):
        if k == due:  # a 2 ms setter, late by up to 6 ms a third of the time
            due = k + 2 + (int(rng.integers(1, 7)) if rng.uniform() < 0.33 else 0)
            flip = rng.uniform(0.0, 1.0, 7) < 0.25
            target = np.where(flip, -np.sign(a + 1e-9) * a_max, a)
            a = a + np.clip(target - a, -j_max * dt, j_max * dt)
            v = np.clip(v + a * dt, -2.0, -0.7)
            run.ring.write(Setpoint(run.t, previous, (v - previous) / dt))
            previous = v.copy()
        command, _ = run.cycle(state(run.t, run.commands[-1], q_d, q_d), CYCLE)
        run.commands.append(command.copy())
        q_d = q_d + command * CYCLE
        run.t = round(run.t + CYCLE, 9)
        room = np.sqrt(2 * envelope.deceleration * np.maximum(0.0, q_d - envelope.q_lower))
        excess.append(-np.maximum(0.0, room - envelope.offset) - command)
    assert np.min(np.array(run.commands)) < -1.0  # it went fast
    assert np.max(excess) <= 1e-9, np.max(excess)
    within_limits(run)
