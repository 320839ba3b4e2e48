"""choose_approach: the static probe (hold) runs only after the first rehearsal missed; a
Deliberation runs it a budget at a time to the same answer."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from experiments.setter.errors import ScenarioError
from experiments.setter.plan.probe import (
    MAX_REHEARSAL_TIME,
    Deliberation,
    ProbeResult,
    choose_approach,
    finish,
)

#: Probe ticks of a scripted rehearsal and of a scripted hold.
REHEARSAL_TICKS, HOLD_TICKS = 3, 5


class ScriptedProbe:
    """Answers each rehearsal from a script (reached or not), recording the splines tried."""

    def __init__(self, reached: list[bool]) -> None:
        self.reached = reached
        self.tried: list[Any] = []

    def rehearsal(self, q, velocity, position, normal, time_to_impact, end_velocity=None):
        self.tried.append(position)
        hit = self.reached[len(self.tried) - 1]
        for _ in range(REHEARSAL_TICKS):
            yield
        return ProbeResult(hit, 0.001 * len(self.tried), 0.01 * len(self.tried))


CANDIDATES = [("fast", "n"), ("slower", "n"), ("slowest", "n")]


def run(reached: list[bool], hold_answer: tuple[bool, float, float], time_to_impact: float = 1.0):
    probe, holds = ScriptedProbe(reached), []

    def hold():
        holds.append(True)
        for _ in range(HOLD_TICKS):
            yield
        return hold_answer

    steps = choose_approach(probe, np.zeros(14), None, time_to_impact, CANDIDATES, hold)  # type: ignore[arg-type]
    return finish(steps), probe.tried, len(holds)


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


class CountedSteps:
    """A look-ahead of ``n`` steps that answers ``answer``, counting the steps taken."""

    def __init__(self, n: int, answer: str) -> None:
        self.n, self.answer, self.taken = n, answer, 0

    def __iter__(self):
        for _ in range(self.n):
            self.taken += 1
            yield
        return self.answer


def test_a_deliberation_without_budget_answers_at_once():
    steps = CountedSteps(7, "done")
    deliberation = Deliberation(iter(steps), None)
    assert deliberation.advance() and deliberation.answer == "done" and steps.taken == 7


def test_a_deliberation_on_a_budget_takes_slices_and_reaches_the_same_answer():
    """A budget shorter than a step: one step per advance, the answer after the last."""
    steps = CountedSteps(4, "done")
    deliberation = Deliberation(iter(steps), 1e-12)
    calls = 0
    while not deliberation.advance():
        calls += 1
        assert steps.taken == calls
        with pytest.raises(RuntimeError, match="advance"):
            _ = deliberation.answer
    assert deliberation.answer == "done" and calls == 4
    assert deliberation.advance()  # done stays done


def test_choose_approach_on_a_budget_answers_as_at_once():
    """The missed first approach, the hold and the slower approaches, one step per call."""
    at_once, tried, _ = run([False, False, True], (True, 0.0015, 0.0))
    probe = ScriptedProbe([False, False, True])

    def hold():
        for _ in range(HOLD_TICKS):
            yield
        return (True, 0.0015, 0.0)

    steps = choose_approach(probe, np.zeros(14), None, 1.0, CANDIDATES, hold)  # type: ignore[arg-type]
    deliberation = Deliberation(steps, 1e-12)
    calls = 1
    while not deliberation.advance():
        calls += 1
    assert deliberation.answer == at_once and probe.tried == tried
    assert calls == 3 * REHEARSAL_TICKS + HOLD_TICKS + 1


@pytest.mark.parametrize("budget", [0.0, -1e-3, float("nan")])
def test_a_deliberation_budget_is_positive(budget):
    with pytest.raises(ScenarioError, match="positive"):
        Deliberation(iter(CountedSteps(1, "x")), budget)
