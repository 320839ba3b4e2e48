"""choose_approach: the static probe (hold) runs only after the first rehearsal missed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from experiments.setter.probe import MAX_REHEARSAL_TIME, ProbeResult, choose_approach


class ScriptedProbe:
    """Answers each rehearsal from a script (reached or not), recording the splines tried."""

    def __init__(self, reached: list[bool]) -> None:
        self.reached = reached
        self.tried: list[Any] = []

    def rehearse(self, q, velocity, position, normal, time_to_impact, end_velocity=None):
        self.tried.append(position)
        hit = self.reached[len(self.tried) - 1]
        return ProbeResult(hit, 0.001 * len(self.tried), 0.01 * len(self.tried))


CANDIDATES = [("fast", "n"), ("slower", "n"), ("slowest", "n")]


def run(reached: list[bool], hold_answer: tuple[bool, float, float], time_to_impact: float = 1.0):
    probe, holds = ScriptedProbe(reached), []

    def hold() -> tuple[bool, float, float]:
        holds.append(True)
        return hold_answer

    choice = choose_approach(probe, np.zeros(14), None, time_to_impact, CANDIDATES, hold)  # type: ignore[arg-type]
    return choice, probe.tried, len(holds)


def test_a_first_approach_in_time_needs_no_hold():
    choice, tried, holds = run([True], (False, 9.0, 9.0))
    assert (tried, holds) == (["fast"], 0)
    assert choice.splines == CANDIDATES[0] and choice.reachable and choice.in_time
    assert (choice.position_error, choice.normal_error) == (0.001, 0.01)


def test_an_unholdable_pose_tries_no_other_approach():
    choice, tried, holds = run([False, True], (False, 0.5, 0.2))
    assert (tried, holds) == (["fast"], 1)
    assert choice.splines == CANDIDATES[0] and not choice.reachable and choice.in_time
    assert (choice.position_error, choice.normal_error) == (0.5, 0.2)


@pytest.mark.parametrize("reached", [[False, True, True], [False, False, False]])
def test_a_holdable_pose_tries_the_slower_approaches(reached):
    choice, tried, holds = run(reached, (True, 0.0015, 0.0))
    met = reached.index(True) if True in reached else len(reached) - 1
    assert holds == 1 and tried == [c[0] for c in CANDIDATES[: met + 1]]
    assert choice.splines == CANDIDATES[met] and choice.reachable
    assert choice.in_time == reached[met]
    assert choice.position_error == max(0.0015, 0.001 * (met + 1))


@pytest.mark.parametrize("held", [True, False])
@pytest.mark.parametrize("time_to_impact", [MAX_REHEARSAL_TIME * 1.01, 2e9])
def test_an_impact_far_ahead_is_not_rehearsed_but_held(held, time_to_impact):
    """The rehearsal's cost is one tick per PROBE_DT: far ahead, the static probe answers."""
    choice, tried, holds = run([], (held, 0.25, 0.125), time_to_impact)
    assert (tried, holds) == ([], 1)
    assert choice.reachable == held and choice.in_time
    assert (choice.position_error, choice.normal_error) == (0.25, 0.125)
