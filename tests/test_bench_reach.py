"""bench/reach.py: the controller's default settles out of reach, where the exact hierarchy
keeps moving, and reaches a target from a stretched start as soon as the exact hierarchy."""

import numpy as np
import pytest

from bench.reach import out_of_reach, stretched_cases, time_to_reach


def test_out_of_reach_the_default_settles_and_the_exact_hierarchy_does_not():
    default = out_of_reach(exact=False, seconds=4.0)
    exact = out_of_reach(exact=True, seconds=4.0)
    assert default["median |q_dot|"] <= 0.1  # measured 4e-15 at 10 s
    assert default["sign flips (worst joint)"] <= 0.05
    assert exact["median |q_dot|"] > 0.1  # measured 0.47


@pytest.mark.parametrize("case", [0, 1], ids=["ur5-from-neutral", "panda-joint-4-at-its-limit"])
def test_from_a_stretched_start_the_default_is_as_fast_as_the_exact_hierarchy(case):
    _, model, frame, q0, q_target, limits = stretched_cases(1)[case]
    default = time_to_reach(model, frame, q0, q_target, limits, False, 4.0)
    exact = time_to_reach(model, frame, q0, q_target, limits, True, 4.0)
    assert np.isfinite(exact)
    assert default <= 1.2 * exact
