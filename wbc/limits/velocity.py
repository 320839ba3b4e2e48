"""Joint velocity limits: ``|q_dot| <= velocity_limit``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..exceptions import InvalidArgumentError
from .boxes import LimitKind
from .table import TableRow, TabulatedLimit


class VelocityLimit(TabulatedLimit):
    """``-velocity_limit <= q_dot <= velocity_limit``.

    Parameters
    ----------
    model:
        The Pinocchio model; its ``velocityLimit`` is used unless ``velocity_limit`` is given
        (entries <= 0 in a model mean "no limit", as models without limits store zeros).
    velocity_limit:
        Override, shape ``(nv,)``, rad/s or m/s, every entry > 0; ``inf`` disables a limit.
    """

    name = "velocity"

    @checked_arguments
    def __init__(self, model: pin.Model, velocity_limit: ArrayLike | None = None) -> None:
        nv = model.nv
        if velocity_limit is None:
            limit = np.array(model.velocityLimit, dtype=float)
            limit[limit <= 0.0] = np.inf
        else:
            limit = np.array(velocity_limit, dtype=float)
            if limit.shape != (nv,) or np.any(np.isnan(limit)) or np.any(limit <= 0.0):
                raise InvalidArgumentError(
                    f"velocity_limit must have shape ({nv},) with every entry > 0 (inf: no "
                    f"limit), got shape {limit.shape}: {limit}"
                )
        limit.setflags(write=False)
        self._limit = limit

    @property
    def velocity_limit(self) -> NDArray[np.float64]:
        """Velocity limit of every joint (nv,), rad/s or m/s; ``inf`` where none (read-only)."""
        return self._limit

    def table_rows(self) -> tuple[TableRow, ...]:
        """One box row: the constant box ``[-velocity_limit, velocity_limit]`` (nv,)."""
        return (TableRow(LimitKind.BOX, np.concatenate([-self._limit, self._limit])),)
