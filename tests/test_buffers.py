"""Tests of the solver's buffers (wbc/solver/buffers.py): allocated once per shape, shared
where a level's memory must outlive a change of shape."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from wbc.solver.buffers import Workspace


def test_identities_and_zeros_are_cached_and_read_only():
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


def test_buffers_are_allocated_once_per_shape():
    workspace = Workspace()
    first = workspace.buffers(4, 5, 2)
    assert workspace.buffers(4, 5, 2) is first
    assert first.outputs.kinds.shape == (4,) and first.outputs.kinds.dtype == np.int64
    assert first.outputs.states.shape == (4, 7) and first.outputs.states.dtype == np.int8
    assert first.held.C.shape == (2, 5) and first.kernel_held == tuple(first.held)
    assert first.warm_x.shape == (4, 5) and first.warm.dtype == np.int8
    assert first.kernel_outputs == tuple(first.outputs)
    np.testing.assert_array_equal(first.identity, np.eye(5))
    assert first.identity.flags.writeable  # numba's one array type; never written


def test_warm_starts_outlive_a_change_in_inequality_rows_but_active_sets_do_not():
    workspace = Workspace()
    quiet, live = workspace.buffers(3, 5, 0), workspace.buffers(3, 5, 2)
    assert live.warm_x is quiet.warm_x and live.warm is quiet.warm
    assert live.outputs.states is not quiet.outputs.states  # the rows' places differ
    assert workspace.buffers(3, 5, 0).outputs.states is quiet.outputs.states


def test_banked_buffers_are_views_of_the_banks_and_stay_so_after_a_pickle():
    """Each row count's buffers of a bank (Workspace.banks) are views of its arrays, so what
    the compiled call writes in the banks is what Python's resume reads, after a pickle too."""
    workspace = Workspace()
    before = workspace.buffers(3, 4, 2)  # a shape used before the banks: its memory kept
    before.outputs.states[1, 5] = 1
    workspace.banks(3, 4, 2)
    for space in (workspace, pickle.loads(pickle.dumps(workspace))):
        banks = space.banks(3, 4, 2)
        states, rotations, sizes, held_C, _, _ = banks.kernel
        for k in range(3):
            buffers = space.buffers(3, 4, k)
            assert np.shares_memory(buffers.outputs.states, states[k])
            assert np.shares_memory(buffers.outputs.rotations, rotations[k])
            assert np.shares_memory(buffers.outputs.rotation_sizes, sizes[k])
            assert buffers.held.C.shape == (k, 4) and (
                k == 0 or np.shares_memory(buffers.held.C, held_C)
            )
            assert buffers.outputs.xs is space.buffers(3, 4, 0).outputs.xs
        assert states[2].reshape(3, 6)[1, 5] == 1
        assert space.banks(3, 4, 2) is banks
