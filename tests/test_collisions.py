"""The setter's collision avoidance (experiments/setter/record/collisions.py and the ``collision``
scenario): distances recomputed from the logged configurations with the project's model."""

from __future__ import annotations

import pytest

from experiments.setter.act.setter import SetterSettings
from experiments.setter.episode import run_episode
from experiments.setter.physics.scenarios import make_throw, pole_collision_model
from experiments.setter.record.collisions import closest_approach

#: The pole is met about 1.9 s into the report throw.
DURATION = 2.3


@pytest.mark.slow
@pytest.mark.parametrize("avoid", [True, False], ids=["avoidance", "no-avoidance"])
def test_the_collision_scenario_needs_the_avoidance(dual_panda, avoid):
    model = pole_collision_model(dual_panda)
    settings = SetterSettings(collision_avoidance=avoid)
    log = run_episode(
        dual_panda, make_throw("collision"), settings, duration=DURATION,
        record_conditions=False, collision_model=model,
    )  # fmt: skip
    closest = closest_approach(dual_panda, log.arrays["q"], model)
    assert "obstacle_pole" in (closest.first, closest.second)
    if avoid:
        assert closest.distance >= 0.005, closest
        assert int((~log.arrays["solved"]).sum()) == 0
    else:
        assert closest.distance < 0.005, closest


def test_the_default_setter_keeps_its_pairs_apart_on_the_report_throw(dual_panda):
    log = run_episode(dual_panda, make_throw("report"), duration=1.0, record_conditions=False)
    assert log.settings.collision_avoidance
    assert closest_approach(dual_panda, log.arrays["q"]).distance >= 0.005


def test_every_nth_sample_reports_its_sample_in_the_log(dual_panda):
    log = run_episode(dual_panda, make_throw("report"), duration=0.2, record_conditions=False)
    every = closest_approach(dual_panda, log.arrays["q"], every=7)
    assert every.sample % 7 == 0
