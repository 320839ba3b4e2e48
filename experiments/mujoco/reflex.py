"""The Panda's collision reflex in the MuJoCo world.

A Panda estimates the external joint torques ``tau_ext`` (``RobotState.tau_ext_hat_filtered``)
and the external wrench at its hand ``O_F_ext_hat_K`` and stops with a reflex when one of them
exceeds the collision thresholds set by ``setCollisionBehavior``. In the MuJoCo world, per arm
and per physics step:

- ``tau_ext`` (7,) N.m is ``J^T f`` of the constraint forces of the weld and of every contact
  (MuJoCo's ``efc_force`` rows of those types, through their Jacobian; joint-limit rows left out:
  a Panda has no such force, its position limits are a separate reflex), on that arm's joints;
- the hand's wrench (6,) (force N, torque N.m; world axes, which are both bases' axes, at the
  hand site) is the least-squares solution of ``J_hand^T F = tau_ext``, as the Panda's own
  estimate; the hand Jacobian is taken once per control period.

A Panda's reflex reads filtered estimates (``tau_ext_hat_filtered``): the external torques here
pass a first-order low-pass of time constant :data:`ESTIMATE_FILTER_TIME`, advanced with each
physics step, and the hand wrench is computed from the filtered torques. Franka does not publish
its filter; without one, the ball's 1 ms impact (about 27 N at its peak, an impulse of about
0.02 N.s) would read as a collision on every set, which a real Panda does not do. The first
component whose filtered magnitude reaches its threshold is the reflex (:class:`Reflex`).
Defaults: libfranka's examples (``setDefaultBehavior``): joints {20, 20, 18, 18, 16, 14, 12} N.m,
Cartesian {20, 20, 20, 25, 25, 25} N, N.m.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from experiments.setter.world import Reflex

from .options import ARMS, COMPONENTS, CollisionThresholds
from .scene import SceneIndex

#: The time constant (s) of the external torque estimate's low-pass (module docstring).
ESTIMATE_FILTER_TIME = 0.005


class ReflexMonitor:
    """Watches the external joint torques and hand wrenches of both arms (module docstring)."""

    def __init__(
        self, model: mujoco.MjModel, index: SceneIndex, thresholds: CollisionThresholds
    ) -> None:
        self.model = model
        self.thresholds = thresholds
        self._dofs = np.asarray(index.qvel)
        self._hands = index.hand_sites
        #: Per arm: its 13 thresholds (7 joint N.m, then fx fy fz N, tx ty tz N.m).
        self._limits = np.tile([*thresholds.joint, *thresholds.cartesian], (2, 1))
        self._forces = np.zeros(model.nv)
        self._rows = np.zeros(0)
        #: Per arm, the (6, 7) map from its external joint torques to its hand's wrench.
        self._wrench_maps = np.zeros((2, 6, 7))
        self._jacobian = np.zeros((6, model.nv))
        #: The filtered external joint torques (14,) N.m.
        self.filtered = np.zeros(len(self._dofs))

    def reset(self) -> None:
        """At rest, no external force: the filter restarts from zero."""
        self.filtered[:] = 0.0

    def set_arm_thresholds(self, arm: int, thresholds: CollisionThresholds) -> None:
        """Arm ``arm``'s (0: left, 1: right) thresholds, as libfranka's
        ``setCollisionBehavior`` sets them."""
        self._limits[arm] = [*thresholds.joint, *thresholds.cartesian]

    def update_jacobians(self, data: mujoco.MjData) -> None:
        """The hands' wrench maps ``pinv(J_hand^T)`` at the state of ``data`` (once per period)."""
        for arm, site in enumerate(self._hands):
            mujoco.mj_jacSite(self.model, data, self._jacobian[:3], self._jacobian[3:], site)
            jacobian = self._jacobian[:, self._dofs[7 * arm : 7 * arm + 7]]
            self._wrench_maps[arm] = np.linalg.pinv(jacobian.T)

    def external_torques(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """``J^T f`` of the weld's and the contacts' constraint forces on the 14 arm joints (N.m)."""
        n = data.nefc
        if self._rows.shape[0] != n:
            self._rows = np.zeros(n)
        kinds = data.efc_type[:n]
        keep = (kinds == int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)) | (
            kinds >= int(mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS)
        )
        np.multiply(data.efc_force[:n], keep, out=self._rows)
        mujoco.mj_mulJacTVec(self.model, data, self._forces, self._rows)
        return np.array(self._forces[self._dofs])

    def wrenches(self, torques: NDArray[np.float64]) -> NDArray[np.float64]:
        """The hands' external wrenches (2, 6) from the arms' external joint torques (14,)."""
        return np.einsum("aij,aj->ai", self._wrench_maps, torques.reshape(2, 7))

    def check(
        self,
        data: mujoco.MjData,
        t: float,
        step: float,
        largest: NDArray[np.float64] | None = None,
    ) -> Reflex | None:
        """After a physics step of ``step`` s: advance the filter, then the first threshold the
        filtered estimates reach (left arm first; joints 1-7, then fx ... tz), or None.
        ``largest`` (1,), if given, is raised to the largest |component| / threshold."""
        gain = step / (step + ESTIMATE_FILTER_TIME)
        self.filtered += gain * (self.external_torques(data) - self.filtered)
        torques = self.filtered
        values = np.hstack([torques.reshape(2, 7), self.wrenches(torques)])
        ratios = np.abs(values) / self._limits
        if largest is not None:
            largest[0] = max(largest[0], float(ratios.max()))
        reached = ratios >= 1.0
        if not reached.any():
            return None
        arm, i = np.argwhere(reached)[0]
        limit = float(self._limits[arm, i])
        return Reflex(t, ARMS[arm], COMPONENTS[i], float(values[arm, i]), limit)
