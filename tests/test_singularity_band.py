"""The singularity band (``LexicographicSolver(singularity_band=...)``, level_rules.hand_down):
well-conditioned levels stay exact, the compiled and the Python paths hand down the same rows,
and the solution stays bounded and continuous where a level's singular value goes to zero."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import InvalidArgumentError, LexicographicSolver, solve_lexicographic

N = 8


def _orthogonal(rng):
    return np.linalg.qr(rng.normal(size=(N, N)))[0]


def _levels(rng, singular_values):
    """Three levels whose projected matrices have exactly these singular values at level 0
    (rows of ``Q``) and well-conditioned ones below: level 1 in level 0's null space."""
    q = _orthogonal(rng)
    top = np.diag(singular_values) @ q[:3]
    middle = np.diag(rng.uniform(0.5, 1.0, 3)) @ q[3:6]
    return [
        (top, rng.normal(size=3) * 2.0),
        (middle + 0.3 * rng.normal(size=(3, N)), rng.normal(size=3)),
        (np.eye(N), rng.normal(size=N)),
    ]


@pytest.mark.parametrize("seed", range(10), ids=lambda seed: f"seed-{seed}")
def test_well_conditioned_levels_are_solved_exactly_as_without_the_band(seed):
    rng = np.random.default_rng(seed)
    levels = _levels(rng, rng.uniform(0.3, 1.0, 3))  # every ratio above the band's 0.1
    bound = rng.uniform(0.5, 2.0, N)
    exact = solve_lexicographic(levels, -bound, bound)
    banded = solve_lexicographic(levels, -bound, bound, singularity_band=0.1)
    assert banded.solved and exact.solved
    np.testing.assert_allclose(banded.x, exact.x, atol=1e-12)


@pytest.mark.parametrize("seed", range(6), ids=lambda seed: f"seed-{seed}")
def test_the_compiled_and_the_python_paths_hand_down_the_same_rows(seed):
    rng = np.random.default_rng(100 + seed)
    levels = _levels(rng, np.array([1.0, 0.6, rng.uniform(0.005, 0.08)]))  # one in the band
    bound = rng.uniform(0.5, 2.0, N)
    compiled = solve_lexicographic(levels, -bound, bound, singularity_band=0.1)
    backend = solve_lexicographic(levels, -bound, bound, active_set=False, singularity_band=0.1)
    assert compiled.solved and backend.solved
    assert compiled.levels[0].rank == backend.levels[0].rank == 2
    np.testing.assert_allclose(compiled.x, backend.x, atol=1e-6)
    # no box at all: the least-squares path; a box it never meets: the compiled closed form
    free = solve_lexicographic(levels, singularity_band=0.1)
    boxed = solve_lexicographic(levels, -1e6 * np.ones(N), 1e6 * np.ones(N), singularity_band=0.1)
    np.testing.assert_allclose(free.x, boxed.x, atol=1e-7 * (1.0 + np.abs(boxed.x).max()))


def test_a_vanishing_singular_value_moves_the_solution_continuously_and_boundedly():
    """The top level's third singular value swept from 0.15 through the band's edge (0.1) to 0:
    with the band, consecutive solutions (steps of 5e-4) differ by a bounded amount (no jump at
    the edges, where the rows handed down take over the level's own step) and stay bounded;
    without it the exact solution grows like 1/s and jumps where s reaches the rank rule."""
    rng = np.random.default_rng(7)
    q = _orthogonal(rng)
    b = np.array([0.5, -0.4, 1.0])
    lower_levels = [(q[3:6] + 0.2 * rng.normal(size=(3, N)), rng.normal(size=3)),
                    (np.eye(N), 0.1 * rng.normal(size=N))]  # fmt: skip
    sweep = np.linspace(0.15, 0.0, 301)
    banded, exact = [], []
    for s in sweep:
        levels = [(np.diag([1.0, 0.7, s]) @ q[:3], b), *lower_levels]
        banded.append(solve_lexicographic(levels, singularity_band=0.1).x)
        exact.append(solve_lexicographic(levels).x)
    banded_steps = np.linalg.norm(np.diff(banded, axis=0), axis=1)
    exact_steps = np.linalg.norm(np.diff(exact, axis=0), axis=1)
    assert banded_steps.max() < 0.5  # measured 0.26, just past the band's edges
    assert np.abs(banded).max() < 10.0
    assert np.abs(exact).max() > 100.0 and exact_steps.max() > 10.0


def test_the_band_is_refused_outside_zero_to_one():
    with pytest.raises(InvalidArgumentError, match="singularity_band"):
        LexicographicSolver(singularity_band=1.0)
    with pytest.raises(InvalidArgumentError, match="singularity_band"):
        LexicographicSolver(singularity_band=-0.1)
