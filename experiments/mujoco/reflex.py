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
  estimate (compiled: :mod:`~experiments.mujoco.estimates`); the hand Jacobian is taken once
  per control period.

A Panda's reflex reads filtered estimates (``tau_ext_hat_filtered``): the external torques here
pass a first-order low-pass of time constant :data:`ESTIMATE_FILTER_TIME`, advanced with each
physics step (:meth:`ReflexMonitor.advance`: the ball's contact is resolved in 10 us steps, and
the filter sees each), and the hand wrench is computed from the filtered torques. The
estimates are compared with the thresholds once per servo period, at its end
(:meth:`ReflexMonitor.check`), as a Panda's 1 kHz loop does: a reflex is read up to a servo
period after the step in which the filtered estimate crossed its threshold. Franka does not publish
its filter; without one, the ball's 1 ms impact (about 27 N at its peak, an impulse of about
0.02 N.s) would read as a collision on every set, which a real Panda does not do. The first
component whose filtered magnitude reaches its threshold is the reflex (:class:`Reflex`).
Defaults: libfranka's examples (``setDefaultBehavior``): joints {20, 20, 18, 18, 16, 14, 12} N.m,
Cartesian {20, 20, 20, 25, 25, 25} N, N.m.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.world import Reflex

from .estimates import estimate_components
from .options import ARMS, COMPONENTS, CollisionThresholds
from .scene import SceneIndex

#: The time constant (s) of the external torque estimate's low-pass (module docstring).
ESTIMATE_FILTER_TIME = 0.005


class ReflexMonitor:
    """Watches the external joint torques and hand wrenches of both arms (module docstring):
    :meth:`advance` after every physics step, :meth:`check` once per servo period."""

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
        self._jacobian = np.zeros((6, model.nv))
        #: Its linear and angular rows (views, for ``mj_jacSite``).
        self._jacobian_rows = (self._jacobian[:3], self._jacobian[3:])
        self._arm_dofs = (self._dofs[:7], self._dofs[7:])
        self._hand_jacobians = np.zeros((2, 6, 7))
        self._torques = np.zeros(len(self._dofs))
        #: Per arm, the 13 filtered components and their ratios to the thresholds (scratch).
        self._values = np.zeros((2, 13))
        self._ratios = np.zeros((2, 13))
        #: The filtered external joint torques (14,) N.m.
        self.filtered = np.zeros(len(self._dofs))

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the views on the Jacobian's rows (a view is pickled as a copy that
        ``mj_jacSite`` would then fill in vain): rebuilt on load."""
        state = self.__dict__.copy()
        del state["_jacobian_rows"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The pickled state, with the views on the Jacobian's rows rebuilt."""
        self.__dict__.update(state)
        self._jacobian_rows = (self._jacobian[:3], self._jacobian[3:])

    def reset(self) -> None:
        """At rest, no external force: the filter restarts from zero."""
        self.filtered[:] = 0.0

    def set_arm_thresholds(self, arm: int, thresholds: CollisionThresholds) -> None:
        """Arm ``arm``'s (0: left, 1: right) thresholds, as libfranka's
        ``setCollisionBehavior`` sets them."""
        self._limits[arm] = [*thresholds.joint, *thresholds.cartesian]

    def update_jacobians(self, data: mujoco.MjData) -> None:
        """The hands' Jacobians (2, 6, 7) at the state of ``data`` (once per control period)."""
        linear, angular = self._jacobian_rows
        for arm, site in enumerate(self._hands):
            mujoco.mj_jacSite(self.model, data, linear, angular, site)
            np.take(self._jacobian, self._arm_dofs[arm], 1, self._hand_jacobians[arm])

    def external_torques(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """``J^T f`` of the weld's and the contacts' constraint forces on the 14 arm joints (N.m)
        after a physics step: MuJoCo's ``qfrc_constraint`` (``J^T`` of every ``efc_force`` row)
        less the rows of dof friction and limits (MuJoCo orders the rows equality, friction,
        limit, contact: ``data.nf + data.nl`` rows after the ``data.ne`` equality ones), which
        are seldom active and then taken through their Jacobian. The monitor's buffer (14,),
        valid until the next call."""
        torques = np.take(data.qfrc_constraint, self._dofs, out=self._torques)
        excluded = data.nf + data.nl
        if excluded:
            n, first = data.nefc, data.ne
            if self._rows.shape[0] != n:
                self._rows = np.zeros(n)
            self._rows[:] = 0.0
            self._rows[first : first + excluded] = data.efc_force[first : first + excluded]
            mujoco.mj_mulJacTVec(self.model, data, self._forces, self._rows)
            torques -= self._forces[self._dofs]
        return torques

    def wrenches(self, torques: NDArray[np.float64]) -> NDArray[np.float64]:
        """The hands' external wrenches (2, 6) from the arms' external joint torques (14,)."""
        self._components(torques)
        return np.array(self._values[:, 7:])

    def _components(self, torques: NDArray[np.float64]) -> float:
        """Fill the 13 components of each arm from ``torques`` (14,) and their ratios to the
        thresholds (:func:`~experiments.mujoco.estimates.estimate_components`); the largest."""
        peak = estimate_components(
            torques, self._hand_jacobians, self._limits, self._values, self._ratios
        )
        if peak < 0.0:
            raise ScenarioError("a hand's Jacobian is singular: its external wrench is not defined")
        return float(peak)

    def advance(self, data: mujoco.MjData, step: float) -> None:
        """After a physics step of ``step`` s: the filter takes the step's external torques."""
        gain = step / (step + ESTIMATE_FILTER_TIME)
        torques = self.external_torques(data)
        torques -= self.filtered
        torques *= gain
        self.filtered += torques

    def check(self, t: float, largest: NDArray[np.float64] | None = None) -> Reflex | None:
        """Once per servo period, at its end ``t`` (s): the first threshold the filtered
        estimates reach (left arm first; joints 1-7, then fx ... tz), or None, as a Panda's 1 kHz
        loop reads them. ``largest`` (1,), if given, is raised to the largest
        |component| / threshold."""
        peak = self._components(self.filtered)
        if largest is not None:
            largest[0] = max(largest[0], peak)
        if peak < 1.0:
            return None
        arm, i = np.argwhere(self._ratios >= 1.0)[0]
        limit = float(self._limits[arm, i])
        return Reflex(t, ARMS[arm], COMPONENTS[i], float(self._values[arm, i]), limit)
