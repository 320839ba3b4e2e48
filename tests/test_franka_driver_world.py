"""DriverWorld: the setter through the Franka driver (``--sim franka``) end to end, every
cycle's Duration logged; real arms (no simulator) have no ball and must start at home."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.franka.driver import FrankaPair
from experiments.franka.driver_world import NO_BALL, DriverWorld
from experiments.franka.panda import CYCLE
from experiments.franka.sim_arms import SimulatedPair
from experiments.mujoco.options import SimOptions
from experiments.mujoco.servo import ServoSettings
from experiments.mujoco.world import MujocoWorld
from experiments.set_ball import main
from experiments.setter.ball import BallWorld
from experiments.setter.errors import ScenarioError


@pytest.mark.slow
def test_a_franka_episode_runs_through_the_driver_and_logs_every_cycle(tmp_path):
    summary_path, log_path = tmp_path / "s.json", tmp_path / "e.npz"
    argv = ["--sim", "franka", "--dt", "0.001", "--gravity", "9.81", "--restitution", "0.8",
            "--set-height", "0.6", "--scenario", "random", "--seed", "3", "--duration", "1.2",
            "--json", str(summary_path), "--log", str(log_path)]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(summary_path.read_text())
    assert summary["sim"] == "franka" and summary["reflex"] is None
    assert summary["late_cycles"] == 0 and summary["cycle_period_max"] == pytest.approx(CYCLE)
    assert summary["executable"]
    with np.load(log_path) as log:
        periods = log["cycle_period"]
        assert periods.shape == (summary["ticks"] + summary["braking_ticks"], 1)
        assert np.all(np.isfinite(periods))


def test_real_arms_have_no_ball_and_must_start_at_home(dual_panda):
    world = MujocoWorld(
        dual_panda, BallWorld(gravity=9.81, restitution=0.8), CYCLE, ServoSettings(cutoff=None),
        options=SimOptions(),
    )  # fmt: skip
    arms = SimulatedPair(world)
    arms.reset(dual_panda.q_home, NO_BALL)
    real = DriverWorld(FrankaPair.connect(("left", "right"), arms.bindings))  # as if real
    real.reset(dual_panda.q_home, NO_BALL)
    assert real.ball() is NO_BALL
    step = real.step(0.0, np.zeros(14))
    assert step.impacts == () and step.signals["cycle_period"][0] == pytest.approx(CYCLE)
    real.finish()
    away = DriverWorld(FrankaPair.connect(("left", "right"), arms.bindings))
    with pytest.raises(ScenarioError, match="move them there first"):
        away.reset(dual_panda.q_home + 0.1, NO_BALL)
