"""Tests of the solver's per-shape caches (wbc/solver/_workspace.py)."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.solver._workspace import Workspace


def test_identities_and_zeros_are_cached_and_the_shared_ones_read_only():
    workspace = Workspace()
    identity = workspace.identity(4)
    assert identity is workspace.identity(4)
    np.testing.assert_array_equal(identity, np.eye(4))
    with pytest.raises(ValueError):
        identity[0, 0] = 2.0
    zeros = workspace.zeros(3)
    assert zeros is workspace.zeros(3) and not zeros.any()
    with pytest.raises(ValueError):
        zeros[0] = 1.0
    kernel_identity = workspace.kernel_identity(4)
    assert kernel_identity is workspace.kernel_identity(4) and kernel_identity.flags.writeable
    assert kernel_identity is not identity


def test_descent_outputs_reuse_counts_and_give_fresh_solutions():
    workspace = Workspace()
    first = workspace.outputs((6, 2, 0, 14), 5)
    again = workspace.outputs((6, 2, 0, 14), 5)
    for output in (first.ranks, first.frees, first.kinds, first.norms):
        assert output.shape == (4,)
    assert first.ranks is again.ranks and first.kinds.dtype == np.int64
    assert first.xs.shape == (4, 5) and first.xs is not again.xs
