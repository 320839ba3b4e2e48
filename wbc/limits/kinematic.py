"""A robot's per-coordinate joint limits: positions, velocity, acceleration and jerk.

:class:`KinematicLimits` is what :class:`~wbc.limits.MotionLimit` bounds online and what
:func:`~wbc.checks.check_commands` checks a logged command stream against offline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_dataclass
from ..exceptions import InvalidArgumentError


@checked_dataclass
@dataclass(frozen=True)
class KinematicLimits:
    """Per-coordinate joint limits, shape ``(n,)`` each (read-only arrays).

    ``q_min``/``q_max`` in rad (``-inf``/``inf``: none), ``velocity`` rad/s, ``acceleration``
    rad/s^2, ``jerk`` rad/s^3 (> 0, ``inf``: none). Build with :meth:`of` to have them checked.
    """

    q_min: NDArray[np.float64]
    q_max: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    jerk: NDArray[np.float64]

    @classmethod
    def of(
        cls,
        q_min: ArrayLike,
        q_max: ArrayLike,
        velocity: ArrayLike,
        acceleration: ArrayLike,
        jerk: ArrayLike,
    ) -> KinematicLimits:
        """Checked limits: equal shapes ``(n,)``, ``q_min <= q_max``, the rates > 0."""
        arrays = {}
        values = {"q_min": q_min, "q_max": q_max, "velocity": velocity}
        values |= {"acceleration": acceleration, "jerk": jerk}
        for name, value in values.items():
            array = np.array(value, dtype=float)
            if array.ndim != 1 or np.any(np.isnan(array)):
                raise InvalidArgumentError(
                    f"{name} must be a 1-D vector without NaN, got {value!r}"
                )
            array.setflags(write=False)
            arrays[name] = array
        shapes = {array.shape for array in arrays.values()}
        if len(shapes) != 1:
            raise InvalidArgumentError(f"the limits must have one shape (n,), got {shapes}")
        for name in ("velocity", "acceleration", "jerk"):
            if np.any(arrays[name] <= 0.0):
                raise InvalidArgumentError(f"{name} limits must be > 0, got {arrays[name]}")
        if np.any(arrays["q_min"] > arrays["q_max"]):
            raise InvalidArgumentError("q_min must be <= q_max for every coordinate")
        return cls(**arrays)

    @property
    def size(self) -> int:
        """Number of coordinates ``n``."""
        return int(self.q_min.shape[0])
