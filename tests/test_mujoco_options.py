"""The MuJoCo world apart from the setter's model: its options are checked, reach the world
unknown to the setter, and a short mismatch episode runs end to end and reports them."""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.mujoco.options import JointDynamics, SimOptions
from experiments.mujoco.world import MujocoWorld
from experiments.set_ball import main
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallWorld


@pytest.mark.parametrize(
    "make",
    [lambda: SimOptions(restitution=1.2), lambda: SimOptions(stiffness_scale=0.0),
     lambda: JointDynamics(armature=-0.1), lambda: JointDynamics(damping=float("nan"))],
    ids=["restitution", "stiffness", "armature", "damping"],
)  # fmt: skip
def test_bad_world_values_are_refused(make):
    with pytest.raises(ScenarioError, match="must"):
        make()


def test_the_world_has_its_own_joints_and_stiffness(dual_panda):
    options = SimOptions(restitution=0.75, stiffness_scale=0.8, joints=JointDynamics(0.2, 2.0))
    world = MujocoWorld(dual_panda, BallWorld(gravity=9.81, restitution=0.75), 0.002,
                        options=options)  # fmt: skip
    dofs = world.index.qvel
    np.testing.assert_allclose(world.model.dof_armature[dofs], 0.2)
    np.testing.assert_allclose(world.model.dof_damping[dofs], 2.0)
    np.testing.assert_allclose(world.servo.stiffness[:7], 0.8 * np.array(
        [3000, 3000, 3000, 2500, 2500, 2000, 2000]))  # fmt: skip
    assert world.contact.restitution == pytest.approx(0.75, abs=0.03)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--servo-stiffness-scale", "0"], "stiffness scale"),
        (["--world-restitution", "1.5"], "restitution"),
        (["--camera-drop", "1"], "camera drop"),
        (["--joint-damping", "-1"], "joint damping"),
    ],
    ids=["stiffness", "restitution", "drop", "damping"],
)
def test_bad_world_options_exit_2_with_one_line(argv, needle, capsys):
    base = ["--sim", "mujoco", "--scenario", "random", "--gravity", "9.81", "--set-height", "0.6"]
    with pytest.raises(SystemExit) as exit_info:
        main([*base, *argv])
    assert exit_info.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], lines


def test_a_short_mismatch_episode_runs_end_to_end(tmp_path, capsys):
    path = tmp_path / "s.json"
    argv = [
        "--sim", "mujoco", "--scenario", "random", "--gravity", "9.81", "--restitution", "0.8",
        "--world-restitution", "0.75", "--set-height", "0.6", "--ball-noise", "0.003",
        "--latency", "0.02", "--camera-drop", "0.05", "--servo-stiffness-scale", "0.8",
        "--duration", "4", "--seed", "2", "--json", str(path),
    ]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads(path.read_text())
    world = summary["world_options"]
    assert world["restitution"] == 0.75 and world["stiffness_scale"] == 0.8
    assert world["joints"] == {"armature": 0.1, "damping": 1.0}
    assert world["collision_thresholds"]["joint"] == [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]
    assert summary["rally"]["camera"]["drop"] == 0.05
    assert summary["rally"]["camera"]["latency"] == 0.02
    pictures = summary["camera_pictures"]
    assert pictures["taken"] + pictures["dropped"] == pytest.approx(400, abs=2)
    assert 0 < pictures["dropped"] < 60
    assert summary["restitution_model"] == 0.8
    assert summary["bounces"] >= 3 and summary["consecutive_sets"] >= 3
    # an estimate from every bounce seen on both sides, moving from the model to the world
    estimates = summary["restitution_estimates"]
    assert len(estimates) >= 1 and all(0.7 < e < 0.8 for e in estimates)
    assert summary["reflex"] is None
    assert summary["internal_force"]["p99"] < 10.0
    out = capsys.readouterr().out
    assert "reflex" in out and "internal force p50 / p99" in out
