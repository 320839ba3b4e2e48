"""closest_pair: the closest approach of a log, against every pair's minimum (no broad phase)."""

from __future__ import annotations

import numpy as np
import pytest

from robots import setter_collision_model
from wbc import InvalidArgumentError
from wbc.checks import closest_pair, min_pair_distances


@pytest.fixture(scope="module")
def setter_model(dual_panda):
    return setter_collision_model(dual_panda)


def random_log(dual_panda, rng, samples: int, spread: float) -> np.ndarray:
    """A random walk about home, ``spread`` rad per joint at most (within the limits)."""
    model = dual_panda.model
    steps = rng.uniform(-spread, spread, (samples, model.nv)) / np.sqrt(samples)
    log = dual_panda.q_home + np.cumsum(steps, axis=0)
    return np.clip(log, model.lowerPositionLimit, model.upperPositionLimit)


@pytest.mark.parametrize("spread", [0.2, 1.5], ids=["near-home", "wide-penetrating"])
def test_matches_the_minimum_over_every_pair_and_sample(dual_panda, setter_model, rng, spread):
    log = random_log(dual_panda, rng, 60, spread)
    minima = min_pair_distances(dual_panda.model, setter_model, None, log)
    expected = min(minima, key=lambda pair: pair.distance)
    found = closest_pair(dual_panda.model, setter_model, None, log)
    # EPA (in penetration) starts from coal's previous guess: equal to round-off
    assert found.distance == pytest.approx(expected.distance, abs=1e-12)
    assert (expected.distance < 0.0) == (spread > 1.0)  # the wide walk penetrates
    assert (found.first, found.second, found.sample) == (
        expected.first, expected.second, expected.sample,
    )  # fmt: skip


def test_rejects_bad_logs(dual_panda, setter_model):
    for log in (np.zeros((0, dual_panda.model.nq)), np.zeros((3, 2)), np.full((1, 14), np.nan)):
        with pytest.raises(InvalidArgumentError, match="q_log"):
            closest_pair(dual_panda.model, setter_model, None, log)
