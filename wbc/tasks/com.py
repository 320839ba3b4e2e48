"""Centre of mass of the whole robot in the world: 3 rows."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import InvalidArgumentError
from ..validation import as_finite_vector
from .point_target import PointTarget
from .task import BuiltInTask


class ComTask(PointTarget, BuiltInTask):
    """Move the robot's centre of mass ``c`` to a target point (3 rows, world axes).

    ::

        e = c_d - c             (3,)      m
        J = J_com               (3, nv)   d c / dt = J_com q_dot
        feedforward = v_d       (3,)      m/s

    ``J_com = sum_i m_i J_i / M`` is the mass-weighted average of the bodies' Jacobians. It is
    computed from the joint Jacobians that :meth:`Configuration.update
    <wbc.configuration.Configuration.update>` already holds (``pin.jacobianCenterOfMass`` on
    the updated data: one backward sweep over the joints, no second kinematics pass), once per
    configuration update, with ``c`` in the same sweep. To keep only the horizontal position
    (the CoM over the support polygon), put ``TaskRows(com_task, [0, 1])`` in the stack.

    Parameters
    ----------
    config:
        Gives the model (its total mass must be > 0) and the default target (the current CoM).
    target:
        Desired CoM in the world (3,), m; the current CoM if omitted.
    gain:
        Error feedback gain (1/s), >= 0.
    weight:
        The rows' weight in their level: a number or 3 (:attr:`Task.weight
        <wbc.tasks.task.Task.weight>`).
    """

    dimension = 3

    @checked_arguments
    def __init__(
        self,
        config: Configuration,
        target: ArrayLike | None = None,
        gain: float = 20.0,
        name: str = "com",
        weight: ArrayLike = 1.0,
    ) -> None:
        self.allocate_block(3, target=3, velocity=3)
        super().__init__(gain, name, config.model, weight)
        mass = float(sum(inertia.mass for inertia in config.model.inertias))
        if not mass > 0.0:
            raise InvalidArgumentError(
                f"the model {config.model.name!r} has total mass {mass} kg: a centre of mass "
                f"task needs a mass > 0"
            )
        self.mass = mass
        self._cache: tuple[Configuration | None, int, NDArray[np.float64], NDArray[np.float64]]
        self._cache = (None, -1, np.zeros(3), np.zeros((3, config.nv)))
        self._target = self.field("target")
        self._velocity = self.field("velocity")
        self._target[:] = (
            self.compute_com(config) if target is None else as_finite_vector(target, 3, "target")
        )

    def compute_com(self, config: Configuration) -> NDArray[np.float64]:
        """The centre of mass in the world, shape ``(3,)`` (m; a copy)."""
        return self._com(config)[0].copy()

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """``c_d - c``, shape ``(3,)`` (m)."""
        return self._target - self._com(config)[0]

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """``J_com``, shape ``(3, nv)`` (shared until the next update: do not modify)."""
        return self._com(config)[1]

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """``v_d``, shape ``(3,)`` (m/s; a copy)."""
        return self._velocity.copy()

    def _com(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(c, J_com)`` at ``config``, computed once per configuration update."""
        cached_config, revision, com, jacobian = self._cache
        if cached_config is config and revision == config.revision:
            return com, jacobian
        # The overload without q reuses data.oMi and data.J from Configuration.update.
        jacobian = np.array(pin.jacobianCenterOfMass(config.model, config.data, False))
        jacobian.setflags(write=False)
        com = np.array(config.data.com[0])
        self._cache = (config, config.revision, com, jacobian)
        return com, jacobian
