"""bench/collision.py's embodik scene: the same surfaces as wbc's convex collision model."""

import numpy as np
import pytest

from bench.collision import LINKS, PAIRS, Q0, build, embodik_urdf
from wbc.checks import min_pair_distances


def test_embodik_sees_wbc_distances(tmp_path):
    embodik = pytest.importorskip("embodik")
    robot = embodik.RobotModel(embodik_urdf(tmp_path), [f"panda_joint{i}" for i in range(1, 8)])
    model, geometry, _ = build()
    for q in (Q0, np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8])):
        robot.update_configuration(q)
        names, values = robot.get_collision_pair_names(), robot.compute_collision_distances()
        distances = dict(zip(names, values, strict=True))
        theirs = [distances[("obstacle_0", link)] for link in LINKS]
        ours = [pair.distance for pair in min_pair_distances(model, geometry, PAIRS, q[None])]
        np.testing.assert_allclose(theirs, ours, atol=1e-5)


def test_collision_phases_add_up_and_take_turns_with_the_other_method():
    """Each measured tick's phases sum to its total; the other method runs in blocks between
    wbc's, and only its measured ticks are kept."""
    from bench.collision_phases import BLOCK, PHASES, phases

    calls = []

    def beside() -> float:
        calls.append(1)
        return 1e-4

    ticks, warmup = 3 * BLOCK, BLOCK
    times = phases("b_binding", ticks, warmup, beside)
    assert len(calls) == ticks + warmup  # one block before every block of wbc's ticks
    np.testing.assert_array_equal(times["beside"], np.full(ticks, 1e-4))
    np.testing.assert_allclose(times["total"], sum(times[name] for name in PHASES))
    assert all(times[name].shape == (ticks,) and (times[name] >= 0).all() for name in PHASES[:3])
