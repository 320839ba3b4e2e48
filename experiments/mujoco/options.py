"""What the MuJoCo world is, beyond the setter's model of it: plain data, no MuJoCo import.

:class:`SimOptions` gathers what a command line or a study sets for the world: its own
restitution (the setter models ``--restitution``; the world may bounce otherwise), the servo's
stiffness scale and the joints' armature and damping (:class:`JointDynamics`), which the setter
does not know, and the collision reflex's thresholds (:class:`CollisionThresholds`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from experiments.franka.arm_state import ARMS
from experiments.franka.panda import CARTESIAN_THRESHOLDS, JOINT_THRESHOLDS
from experiments.setter.errors import ScenarioError

__all__ = ["ARMS", "AXES", "CARTESIAN_THRESHOLDS", "COMPONENTS", "JOINT_THRESHOLDS",
           "CollisionThresholds", "JointDynamics", "SimOptions"]  # fmt: skip

#: The Cartesian components' names, in order.
AXES = ("fx", "fy", "fz", "tx", "ty", "tz")
#: A reflex's components: the joints' external torques, then the hand's wrench.
COMPONENTS = (*(f"joint{i}" for i in range(1, 8)), *AXES)


@dataclass(frozen=True)
class CollisionThresholds:
    """The reflex thresholds: ``joint`` (7,) N.m and ``cartesian`` (6,) N, N.m, all > 0."""

    joint: tuple[float, ...] = JOINT_THRESHOLDS
    cartesian: tuple[float, ...] = CARTESIAN_THRESHOLDS

    def __post_init__(self) -> None:
        for name, size in (("joint", 7), ("cartesian", 6)):
            values = np.asarray(getattr(self, name), dtype=float)
            if values.shape != (size,) or not np.all(np.isfinite(values)) or np.any(values <= 0):
                raise ScenarioError(
                    f"{name} collision thresholds must be {size} finite numbers > 0, got "
                    f"{getattr(self, name)!r}"
                )
            object.__setattr__(self, name, tuple(float(v) for v in values))

    @classmethod
    def of(cls, values: Sequence[float]) -> CollisionThresholds:
        """From 13 numbers: the 7 joint thresholds (N.m), then the 6 Cartesian ones."""
        if len(values) != 13:
            raise ScenarioError(
                f"collision thresholds are 13 numbers (7 joint N.m, then fx fy fz N, tx ty tz "
                f"N.m), got {len(values)}"
            )
        return cls(tuple(values[:7]), tuple(values[7:]))

    def as_dict(self) -> dict[str, list[float]]:
        """JSON-friendly form."""
        return {"joint": list(self.joint), "cartesian": list(self.cartesian)}


#: MuJoCo Menagerie's Panda (franka_emika_panda/panda.xml): armature 0.1 kg m^2 and damping
#: 1 N.m.s/rad on every arm joint, which the URDF leaves out.
MENAGERIE_ARMATURE = 0.1
MENAGERIE_DAMPING = 1.0


@dataclass(frozen=True)
class JointDynamics:
    """What the world's arm joints have beyond the URDF: ``armature`` (kg m^2, the rotor's
    reflected inertia) and viscous ``damping`` (N.m.s/rad), on every joint, both >= 0.
    Default: MuJoCo Menagerie's Panda."""

    armature: float = MENAGERIE_ARMATURE
    damping: float = MENAGERIE_DAMPING

    def __post_init__(self) -> None:
        for name in ("armature", "damping"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ScenarioError(f"joint {name} must be a finite number >= 0, got {value!r}")

    def as_dict(self) -> dict[str, float]:
        """JSON-friendly form."""
        return {"armature": self.armature, "damping": self.damping}


@dataclass(frozen=True)
class SimOptions:
    """The MuJoCo world's own values: ``restitution`` (None: the setter's model),
    ``stiffness_scale`` (> 0: the servo's joint stiffness times this), ``joints`` and the reflex's
    ``thresholds`` (None: no reflex)."""

    restitution: float | None = None
    stiffness_scale: float = 1.0
    joints: JointDynamics = field(default_factory=JointDynamics)
    thresholds: CollisionThresholds | None = field(default_factory=CollisionThresholds)

    def __post_init__(self) -> None:
        if self.restitution is not None and not 0.0 <= self.restitution <= 1.0:
            raise ScenarioError(
                f"the world's restitution must lie in [0, 1], got {self.restitution}"
            )
        if not (math.isfinite(self.stiffness_scale) and self.stiffness_scale > 0):
            raise ScenarioError(
                f"the servo stiffness scale must be a finite number > 0, got {self.stiffness_scale}"
            )

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        return {
            "restitution": self.restitution,
            "stiffness_scale": self.stiffness_scale,
            "joints": self.joints.as_dict(),
            "collision_thresholds": None if self.thresholds is None else self.thresholds.as_dict(),
        }
