"""LockstepWorld (``--sim franka``): the setter through a real pair's arm cycles on the simulated
Pandas, end to end; the tracker keeps a step command within the Panda's rules; a squeeze past
the threshold is a reflex; a refused command stops both arms; the stop brakes to an exact zero."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.franka.backend import ArmConfiguration
from experiments.franka.errors import RobotStoppedError
from experiments.franka.lockstep_world import LockstepWorld
from experiments.franka.panda import CYCLE, FRANKA_STIFFNESS
from experiments.franka.sim_arms import SimulatedPair, rule_broken
from experiments.set_ball import main
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState

#: The ball rests on the floor, far from the arms.
AWAY = BallState(np.array([3.0, 3.0, 0.02]), np.zeros(3))


@pytest.fixture(scope="module")
def arms(simulated_arms) -> SimulatedPair:
    return simulated_arms


class Commands:
    """Every command the simulated arms receive (wraps each arm's writeOnce)."""

    def __init__(self, arms: SimulatedPair, monkeypatch) -> None:
        self.sent: list[list[np.ndarray]] = [[], []]
        for i, arm in enumerate(arms.arms):
            original = arm.writeOnce

            def write(command, i=i, original=original):
                self.sent[i].append(np.array(command.dq))
                original(command)

            monkeypatch.setattr(arm, "writeOnce", write)

    def broken(self) -> list[str]:
        """libfranka's rules each arm's stream broke, from rest."""
        found = []
        for stream in self.sent:
            history = np.zeros((3, 7))
            for command in stream:
                rule = rule_broken(history, command)
                if rule is not None:
                    found.append(rule)
                history = np.vstack([history[1:], command])
        return found


@pytest.mark.slow
@pytest.mark.parametrize("dt", ["0.001", "0.002"])
def test_a_franka_episode_runs_through_the_arm_cycles(tmp_path, dt):
    summary_path, log_path = tmp_path / "s.json", tmp_path / "e.npz"
    argv = ["--sim", "franka", "--dt", dt, "--gravity", "9.81", "--restitution", "0.8",
            "--set-height", "0.6", "--scenario", "random", "--seed", "3", "--duration", "1.2",
            "--json", str(summary_path), "--log", str(log_path)]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(summary_path.read_text())
    assert summary["sim"] == "franka" and summary["reflex"] is None
    assert summary["late_cycles"] == 0 and summary["cycle_period_max"] == pytest.approx(CYCLE)
    assert summary["executable"] and len(summary["impacts"]) >= 1
    with np.load(log_path) as log:
        periods = log["cycle_period"]
        assert periods.shape == (summary["ticks"] + summary["braking_ticks"], 1)


def test_a_step_command_is_played_within_the_panda_s_rules_then_braked_to_zero(
    arms, dual_panda, monkeypatch
):
    commands = Commands(arms, monkeypatch)
    numb = ArmConfiguration((1e4,) * 7, (1e4,) * 6, FRANKA_STIFFNESS)  # the squeeze is no reflex
    world = LockstepWorld(arms, 0.002, numb)
    world.reset(dual_panda.q_home, AWAY)
    step = np.zeros(14)
    step[[3, 10]] = 0.4  # both elbows at 0.4 rad/s at once: a step of 200 rad/s^2 at 2 ms
    for k in range(50):
        world.step(k * world.dt, step)
    world.finish()
    assert commands.broken() == []
    assert not any(arm.started for arm in arms.arms) and all(a.error is None for a in arms.arms)
    assert max(abs(c[3]) for c in commands.sent[0]) > 0.3  # it did follow the step
    assert [stream[-1].tolist() for stream in commands.sent] == [[0.0] * 7, [0.0] * 7]


def test_a_squeeze_past_the_threshold_is_a_reflex_that_ends_the_episode(arms, dual_panda):
    world = LockstepWorld(arms, CYCLE)
    world.reset(dual_panda.q_home, AWAY)
    push = np.zeros(14)
    push[3] = 0.005  # the left arm's joint 4 pushes against the paddle that the right one holds
    reflex = None
    for k in range(4000):
        step = world.step(k * CYCLE, push)
        if step.reflex is not None:
            reflex = step.reflex
            break
    assert reflex is not None and reflex.arm in ("left", "right")
    assert abs(reflex.value) >= reflex.threshold
    assert not any(arm.started for arm in arms.arms)  # the common stop
    world.finish()  # nothing left to stop


def test_a_refused_command_stops_both_arms(arms, dual_panda):
    world = LockstepWorld(arms, CYCLE)
    world.reset(dual_panda.q_home, AWAY)
    arms.arms[1].error = "joint_motion_generator_velocity_discontinuity"  # as a refused command
    with pytest.raises(RobotStoppedError) as stopped:
        world.step(0.0, np.zeros(14))
    assert stopped.value.arm == "right" and "velocity_discontinuity" in stopped.value.message
    assert not any(arm.started for arm in arms.arms)


@pytest.mark.parametrize("dt", [0.0, 0.0015, 0.0005])
def test_a_period_of_whole_cycles_only(arms, dt):
    with pytest.raises(ScenarioError, match="whole 1 ms cycles"):
        LockstepWorld(arms, dt)
