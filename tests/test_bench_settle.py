"""bench/settle.py: the settling figures of a command log."""

import numpy as np
import pytest

from bench.settle import motion_figures


def test_a_period_two_cycle_flips_on_every_tick_and_a_still_arm_never():
    ticks = 200
    cycle = np.zeros((ticks, 3))
    cycle[:, 0] = 2.0 * (-1.0) ** np.arange(ticks)  # joint 0 flips between +-2 rad/s
    cycle[:, 1] = 0.5  # joint 1 moves steadily
    figures = motion_figures(cycle, 100)
    assert figures["sign flips (worst joint)"] == 1.0
    assert figures["median max|q_dot|"] == 2.0
    assert figures["median |q_dot|"] == 0.5  # of the 300 entries: 100 zeros, 100 0.5, 100 2
    still = np.zeros((ticks, 3))
    assert motion_figures(still, 100)["sign flips (worst joint)"] == 0.0


def test_only_the_last_ticks_count():
    rng = np.random.default_rng(3)
    log = np.vstack([rng.normal(size=(50, 2)) * 3.0, np.full((20, 2), 0.01)])
    figures = motion_figures(log, 20)
    assert figures["median |q_dot|"] == pytest.approx(0.01)
    assert figures["sign flips (worst joint)"] == 0.0


def test_out_of_reach_the_default_hierarchy_settles():
    """The bench's own case, 10 s at 2 ms: issue 39's bars (measured here 0.000 and 0.000)."""
    from bench.settle import DT, wbc_stepper

    step, commands, _ = wbc_stepper()
    for _ in range(round(10.0 / DT)):
        step()
    figures = motion_figures(np.array(commands), round(1.0 / DT))
    assert figures["median |q_dot|"] <= 0.1
    assert figures["sign flips (worst joint)"] <= 0.05


@pytest.mark.parametrize("seed", range(3))
def test_it_settles_from_perturbed_starts_and_other_far_targets(seed, monkeypatch):
    """A flip rate that depends on round-off would show here: the start moved by 1e-3 rad and
    the target drawn 1.3-2.5 m away (seeded)."""
    import bench.bounded_cases as cases

    rng = np.random.default_rng(seed)
    direction = rng.normal(size=3)
    target = np.array([0.0, 0.0, 0.4]) + direction / np.linalg.norm(direction) * rng.uniform(
        1.3, 2.5
    )
    monkeypatch.setattr(cases, "FAR_TARGET", target)
    panda = cases.make_single_panda(0.002)
    panda.q = panda.q + rng.normal(size=panda.q.shape) * 1e-3
    commands = []
    for _ in range(4000):  # 8 s
        panda.config.update(panda.q)
        result = panda.controller.compute_velocity(panda.config, 0.002)
        commands.append(np.array(result.q_dot))
        panda.q = panda.config.integrate(result.q_dot, 0.002)
    figures = motion_figures(np.array(commands), 500)
    assert figures["median |q_dot|"] <= 0.1, (target, figures)
    assert figures["sign flips (worst joint)"] <= 0.05, (target, figures)
