"""The Panda's joint servo: a JointVelocities command tracked through a joint impedance.

libfranka runs a ``JointVelocities`` motion through the robot's internal joint impedance
controller (``ControllerMode::kJointImpedance``, the default). Modelled here, at every physics
step ``h``:

- the command passes libfranka's first-order low-pass filter (``franka::lowpassFilter``, 100 Hz
  cutoff by default; ``cutoff`` None: off);
- the filtered velocity ``dq_d`` is integrated into the setpoint ``q_d += dq_d h``;
- the impedance torque ``K (q_d - q) + D (dq_d - dq)`` changes by at most the torque rate
  limit (1000 N.m/s, libfranka's ``kMaxTorqueRate``) per second;
- the robot adds its gravity compensation (MuJoCo's ``gravcomp`` of the arms and the paddle,
  routed through the joints' actuators) and the total is clamped to tau_max by the joints'
  actuator force range (:mod:`experiments.mujoco.scene`).

Gains: the stiffness is libfranka's examples' ``setJointImpedance`` value (``setDefaultBehavior``
in ``examples_common.cpp``), {3000, 3000, 3000, 2500, 2500, 2000, 2000} N.m/rad. Franka does not
publish the internal controller's damping; it is taken critically damped on each joint's own
inertia at the start configuration, ``D_i = 2 zeta sqrt(K_i M_ii)`` with ``zeta`` 1 (MuJoCo's
joint-space inertia of the arms with the paddle). tau_max {87, 87, 87, 87, 12, 12, 12} N.m and the
1000 N.m/s rate are Franka's published limits (FCI docs, "Limits for Panda").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from experiments.franka.panda import CUTOFF, FRANKA_STIFFNESS, TAU_MAX, TORQUE_RATE, lowpass_gain
from experiments.setter.errors import ScenarioError

__all__ = [
    "CUTOFF",
    "FRANKA_STIFFNESS",
    "TAU_MAX",
    "TORQUE_RATE",
    "JointImpedanceServo",
    "ServoSettings",
]


def _seven(values: tuple[float, ...], name: str) -> tuple[float, ...]:
    array = np.asarray(values, dtype=float)
    if array.shape != (7,) or not np.all(np.isfinite(array)) or np.any(array <= 0):
        raise ScenarioError(f"{name} must be 7 finite numbers > 0 (joints 1-7), got {values!r}")
    return tuple(float(v) for v in array)


@dataclass(frozen=True)
class ServoSettings:
    """Per-arm servo settings (joints 1-7; both arms alike): stiffness (N.m/rad), damping ratio,
    tau_max (N.m), torque rate limit (N.m/s) and the command's low-pass cutoff (Hz; None: off)."""

    stiffness: tuple[float, ...] = FRANKA_STIFFNESS
    damping_ratio: float = 1.0
    tau_max: tuple[float, ...] = TAU_MAX
    torque_rate: float = TORQUE_RATE
    cutoff: float | None = CUTOFF

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", _seven(self.stiffness, "stiffness"))
        object.__setattr__(self, "tau_max", _seven(self.tau_max, "tau_max"))
        for name in ("damping_ratio", "torque_rate"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ScenarioError(f"servo {name} must be a finite number > 0, got {value!r}")
        if self.cutoff is not None and not (math.isfinite(self.cutoff) and self.cutoff > 0):
            raise ScenarioError(f"servo cutoff must be > 0 Hz or None, got {self.cutoff!r}")

    def both_arms(self, values: tuple[float, ...]) -> NDArray[np.float64]:
        """A per-joint value for the 14 joints (left arm, then right)."""
        return np.tile(np.asarray(values, dtype=float), 2)


@dataclass
class JointImpedanceServo:
    """The servo's state for the 14 joints: the setpoint ``q_d``, the filtered command and the
    last impedance torque (all (14,)). ``inertia`` (14,) is the joint-space inertia diagonal
    (kg m^2) that sets the damping."""

    settings: ServoSettings
    inertia: NDArray[np.float64]
    physics_step: float
    setpoint: NDArray[np.float64] = field(init=False)
    velocity: NDArray[np.float64] = field(init=False)
    torque: NDArray[np.float64] = field(init=False)
    command: NDArray[np.float64] = field(init=False)

    def __post_init__(self) -> None:
        s = self.settings
        self.stiffness = s.both_arms(s.stiffness)
        self.damping = 2.0 * s.damping_ratio * np.sqrt(self.stiffness * self.inertia)
        self.tau_max = s.both_arms(s.tau_max)
        self.max_change = s.torque_rate * self.physics_step
        self.alpha = lowpass_gain(self.physics_step, s.cutoff)
        self.reset(np.zeros(self.inertia.shape))

    def set_arm_stiffness(self, arm: int, stiffness: NDArray[np.float64]) -> None:
        """Arm ``arm``'s (0: left, 1: right) joint stiffness (7,) N.m/rad, as libfranka's
        ``setJointImpedance`` sets it; its damping follows (critically damped as at
        construction)."""
        joints = slice(7 * arm, 7 * arm + 7)
        self.stiffness[joints] = stiffness
        ratio = self.settings.damping_ratio
        self.damping[joints] = 2.0 * ratio * np.sqrt(self.stiffness[joints] * self.inertia[joints])

    def reset(self, q: NDArray[np.float64]) -> None:
        """At rest at ``q`` (14,) rad: the setpoint there, no command, no torque."""
        self.setpoint = np.array(q, dtype=float)
        self._scratch = np.zeros((2, *self.setpoint.shape))
        self.velocity = np.zeros_like(self.setpoint)
        self.torque = np.zeros_like(self.setpoint)
        self.command = np.zeros_like(self.setpoint)

    def set_command(self, q_dot: NDArray[np.float64]) -> None:
        """The velocity command (14,) rad/s, held until the next one."""
        self.command = np.array(q_dot, dtype=float)

    def step(self, q: NDArray[np.float64], dq: NDArray[np.float64]) -> NDArray[np.float64]:
        """One physics step at the measured ``q``, ``dq`` (14,): advance the filter and the
        setpoint, return the impedance torque (14,) N.m (gravity compensation not included;
        the servo's own array, updated in place at the next step)."""
        velocity, setpoint, torque, a, b = (
            self.velocity,
            self.setpoint,
            self.torque,
            self._scratch[0],
            self._scratch[1],
        )
        np.subtract(self.command, velocity, out=a)
        a *= self.alpha
        velocity += a  # v += alpha (command - v)
        np.multiply(velocity, self.physics_step, out=a)
        setpoint += a  # q_d += v h
        np.subtract(setpoint, q, out=a)
        a *= self.stiffness
        np.subtract(velocity, dq, out=b)
        b *= self.damping
        a += b  # K (q_d - q) + D (v - dq)
        a -= torque
        np.minimum(np.maximum(a, -self.max_change, out=a), self.max_change, out=a)
        torque += a  # the change within the torque rate limit
        return torque

    def tracking_error(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The setpoint minus the measured ``q`` (14,) rad."""
        return self.setpoint - np.asarray(q, dtype=float)
