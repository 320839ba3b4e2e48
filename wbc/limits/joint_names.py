"""Which row of a robot's table of joints each velocity coordinate of a model reads, by joint name."""

from __future__ import annotations

from collections.abc import Sequence

import pinocchio as pin

from ..exceptions import InvalidArgumentError, UnknownNameError


def table_rows(
    model: pin.Model, names: Sequence[str], prefixes: Sequence[str] = (), robot: str = "robot"
) -> list[int]:
    """For every velocity coordinate of ``model`` (nv,): the index in ``names`` of its joint.

    Every joint of ``model`` must have one velocity coordinate and be in ``names``, after the
    ``prefixes`` are removed from its name (each in turn, e.g. ``("left_", "right_")`` for a
    composed two-arm model). ``robot`` names the table in the error for an unknown joint.
    """
    index = {name: k for k, name in enumerate(names)}
    if len(index) != len(names):
        raise InvalidArgumentError(f"the {robot} table names a joint twice")
    rows = [0] * model.nv
    for joint_id in range(1, model.njoints):
        full_name = name = model.names[joint_id]
        for prefix in prefixes:
            name = name.removeprefix(prefix)
        joint = model.joints[joint_id]
        if name not in index or joint.nv != 1:
            raise UnknownNameError(f"{robot} joint", full_name, list(index))
        rows[joint.idx_v] = index[name]
    return rows
