"""What differs between the two Franka generations, keyed by
:class:`~experiments.franka.backend.RobotModel`: the libfranka each takes, its Python binding and
its published limits (docs/franka-generations.md has the sources).

The numbers of :mod:`experiments.franka.panda` (joint torque limits 87/12 N.m, torque rate
1000 N.m/s, the examples' stiffness and collision thresholds, the 100 Hz default cutoff, the
1 kHz cycle) are the same for both: the FCI docs publish the same tau_max and torque rate for
the Panda and the FR3 (``control-parameters-joint-panda.csv`` / ``-fr3.csv``), libfranka 0.9.2
and 0.21 have the same ``kMaxTorqueRate`` and ``kDefaultCutoffFrequency``, and their
``examples_common.cpp`` the same ``setDefaultBehavior``. The joint limits differ
(:data:`wbc.limits.PANDA` / :data:`wbc.limits.FR3`, the FR3's with its velocity envelope), and so
do the Cartesian ones (not used here: the setter commands joint velocities).
"""

from __future__ import annotations

from dataclasses import dataclass

from wbc.limits import FR3, PANDA, PublishedTable

from .backend import RobotModel
from .panda import TAU_MAX, TORQUE_RATE


@dataclass(frozen=True)
class Generation:
    """One Franka generation: ``libfranka`` (the versions it takes), the research interface
    ``server_version`` it speaks, the Python ``binding`` (PyPI package, version), its published
    joint ``limits``, ``tau_max`` (7,) N.m and ``torque_rate`` N.m/s."""

    model: RobotModel
    robot_system: str
    libfranka: str
    server_version: int
    binding: str
    limits: PublishedTable
    tau_max: tuple[float, ...]
    torque_rate: float


#: The generations (FCI docs ``compatibility_data/FER.csv`` / ``FR3.csv``, libfranka's
#: ``docs/compatibility_matrix.rst``, panda-py's README).
GENERATIONS: dict[RobotModel, Generation] = {
    RobotModel.PANDA: Generation(
        RobotModel.PANDA, ">= 4.2.1", ">= 0.9.1, < 0.10", 5, "panda-python 1.1.1 (libfranka 0.9.2)",
        PANDA, TAU_MAX, TORQUE_RATE,
    ),
    RobotModel.FR3: Generation(
        RobotModel.FR3, ">= 5.9.0", ">= 0.18", 10, "pylibfranka (libfranka >= 0.18)",
        FR3, TAU_MAX, TORQUE_RATE,
    ),
}  # fmt: skip
