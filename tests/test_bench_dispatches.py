"""What one ``compute_velocity`` calls (bench/dispatches.py): numba dispatches and Pinocchio
calls per tick on the setter's dual Panda and the README's Panda with the motion limit, and one
compiled signature per entry after an episode."""

from __future__ import annotations

import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from bench.dispatches import (
    count_calls,
    per_tick,
    reach_loop,
    readme_loop,
    setter_loop,
)
from wbc.validation import finite_vector

TICKS = 10
ROOT = Path(__file__).resolve().parent.parent

#: The whole tick in one compiled call: the tasks' rows from the slot table, the limits' table,
#: the start point, the band gate, every level's descent, the norms and the command's finite
#: check (before it: each task's rows, all_finite, motion_box, start_point, gate_step, descend
#: and finite_vector, a dispatch each).
TAIL = {"wbc.solver.tick.solve_tick"}
#: The setter's stack has a collision constraint: its entry runs the moved-pairs test, the
#: broad phase and the rows, then the tail (stage 4 of the compiled tick).
SETTER = "wbc.constraints.tick.collision_tick"
README = TAIL
REACH = TAIL


def test_the_counter_sees_every_dispatch_from_python_and_none_from_compiled_code():
    vector = np.zeros(3)
    finite_vector(vector)
    _, counts = count_calls(lambda: [finite_vector(vector) for _ in range(3)])
    assert counts.dispatches == Counter({"wbc.validation.finite_vector": 3})
    assert counts.pinocchio == Counter()


def _per_tick(counts: Counter[str]) -> dict[str, float]:
    return {name: count / TICKS for name, count in counts.items()}


@pytest.mark.parametrize(
    ("make", "entries"), [(readme_loop, README), (reach_loop, REACH)], ids=["readme", "panda_reach"]
)
def test_a_single_panda_tick_dispatches_each_entry_once_and_calls_no_pinocchio(make, entries):
    counts = per_tick(make(), warm=5, ticks=TICKS)
    assert _per_tick(counts.dispatches) == dict.fromkeys(sorted(entries), 1.0)
    assert counts.pinocchio == Counter()  # the kinematics are Configuration.update's


def test_a_setter_tick_is_one_call_when_quiet_two_with_pairs_near_and_no_pinocchio():
    loop = setter_loop()
    for _ in range(5):
        loop.step()
    calls: list[float] = []
    for _ in range(3 * TICKS):
        _, counts = count_calls(loop.tick)
        loop.step()
        assert set(counts.dispatches) == {SETTER}, counts.dispatches
        assert counts.pinocchio == Counter(), counts.pinocchio  # coal is called directly
        calls.append(counts.dispatches[SETTER])
    assert set(calls) == {1, 2}  # quiet ticks, and ticks whose candidates coal measured


#: Run in a fresh process: other tests compile other signatures into the same dispatchers.
SIGNATURES = """
from bench.dispatches import dispatchers, reach_loop, readme_loop, setter_loop
for make in (setter_loop, readme_loop, reach_loop):
    loop = make()
    for _ in range(60):
        loop.step()
for name, dispatcher in sorted(dispatchers().items()):
    if len(dispatcher.signatures) > 1:
        print(name, len(dispatcher.signatures))
print("checked", len(dispatchers()))
"""


def test_every_compiled_entry_has_one_signature_after_an_episode():
    done = subprocess.run(
        [sys.executable, "-c", SIGNATURES], cwd=ROOT, capture_output=True, text=True, check=True
    )
    lines = done.stdout.splitlines()
    assert lines[-1].startswith("checked") and lines[:-1] == []
