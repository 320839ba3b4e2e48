"""experiments/setter/tick.py: the plan a world impact is logged with (the loop's tick itself, in
both modes, is run by tests/test_loop.py)."""

from __future__ import annotations

import pytest

from experiments.setter.tick import SAME_IMPACT, ImpactPairing

PLAN_A, PLAN_B = object(), object()  # stand-ins: the pairing only hands plans back


def test_a_world_impact_nobody_found_is_logged_with_the_active_plan():
    pairing = ImpactPairing()
    assert pairing.plan_of(1.0, PLAN_A) is PLAN_A


@pytest.mark.parametrize("late", [0.0, 0.6 * SAME_IMPACT, 0.99 * SAME_IMPACT])
def test_an_impact_the_camera_found_first_keeps_the_plan_it_ended(late):
    """The setter found the impact at t = 1 while pursuing A, then moved on to B; the world
    reports the same impact ``late`` s later: it is logged with A, once."""
    pairing = ImpactPairing()
    pairing.found(1.0, PLAN_A)
    assert pairing.plan_of(1.0 + late, PLAN_B) is PLAN_A
    assert pairing.plan_of(1.7, PLAN_B) is PLAN_B  # the next impact: the active plan again


def test_a_world_impact_farther_than_same_impact_is_another_impact():
    pairing = ImpactPairing()
    pairing.found(1.0, PLAN_A)
    assert pairing.plan_of(1.0 + 1.5 * SAME_IMPACT, PLAN_B) is PLAN_B


def test_an_impact_found_after_the_world_reported_it_ends_nothing():
    """Exact sensing: the world reports the impact, then the setter learns of it in the same
    tick; the next world impact is not paired with that plan."""
    pairing = ImpactPairing()
    assert pairing.plan_of(1.0, PLAN_A) is PLAN_A
    pairing.found(1.0, PLAN_A)
    assert pairing.plan_of(1.02, PLAN_B) is PLAN_B
