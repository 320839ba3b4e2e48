"""KinematicLimits: a robot's per-coordinate limits, checked at construction."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import InvalidArgumentError, KinematicLimits


def test_the_limits_are_read_only_vectors_of_one_size():
    limits = KinematicLimits.of([-1.0, -2.0], [1.0, 2.0], [2.0, 2.0], [10.0, 20.0], [5e3, 1e4])
    assert limits.size == 2
    assert np.array_equal(limits.q_max, [1.0, 2.0])
    with pytest.raises(ValueError, match="read-only"):
        limits.velocity[0] = 3.0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: KinematicLimits.of([0.0], [1.0], [1.0], [0.0], [1.0]), "acceleration"),
        (lambda: KinematicLimits.of([2.0], [1.0], [1.0], [1.0], [1.0]), "q_min must be"),
        (lambda: KinematicLimits.of([0.0, 0.0], [1.0], [1.0], [1.0], [1.0]), "one shape"),
    ],
    ids=["zero-limit", "q-order", "shapes"],
)
def test_invalid_limits_are_rejected(call, message):
    with pytest.raises(InvalidArgumentError, match=message):
        call()
