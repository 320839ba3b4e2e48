"""Shared fixtures: the dual-Panda model is built once per test session."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robots import DualPanda, load_dual_panda


@pytest.fixture(scope="session")
def dual_panda() -> DualPanda:
    """The default robot (paddle radius 0.15 m)."""
    return load_dual_panda()


@pytest.fixture(autouse=True)
def seeded_pinocchio() -> None:
    """Pinocchio's own generator (``pin.SE3.Random``, ``pin.randomConfiguration``) seeded afresh
    for every test, so its draws are the same on every run."""
    pin.seed(20261217)


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, fresh for every test."""
    return np.random.default_rng(20261212)


@pytest.fixture(scope="module")
def simulated_arms(dual_panda):
    """Two simulated Pandas behind libfranka's calls (experiments/franka/sim_arms.py), at a
    Panda's 1 ms cycle, libfranka's default reflex thresholds; one per test module (a test
    resets them)."""
    from experiments.franka.panda import CYCLE
    from experiments.franka.sim_arms import SimulatedPair
    from experiments.mujoco.options import SimOptions
    from experiments.mujoco.servo import ServoSettings
    from experiments.mujoco.world import MujocoWorld
    from experiments.setter.physics.ball import BallWorld

    world = MujocoWorld(
        dual_panda, BallWorld(gravity=9.81, restitution=0.8), CYCLE, ServoSettings(cutoff=None),
        options=SimOptions(),
    )  # fmt: skip
    return SimulatedPair(world)
