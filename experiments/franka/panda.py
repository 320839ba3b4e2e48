"""libfranka's numbers for a Panda, in one place: the examples' joint impedance and collision
thresholds, the published torque limits, and the command's low-pass filter.

Sources: libfranka's ``examples_common.cpp`` (``setDefaultBehavior``: ``setJointImpedance`` and
``setCollisionBehavior``), the FCI documentation ("Limits for Panda": tau_max and the torque
rate), libfranka's ``lowpass_filter.h`` (``lowpassFilter``, ``kDefaultCutoffFrequency``).
"""

from __future__ import annotations

import math

#: The examples' joint stiffness (N.m/rad), joints 1-7.
FRANKA_STIFFNESS = (3000.0, 3000.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0)
#: Franka's joint torque limits (N.m), joints 1-7.
TAU_MAX = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
#: Franka's torque rate limit (N.m/s).
TORQUE_RATE = 1000.0
#: libfranka's default low-pass cutoff on a command (Hz).
CUTOFF = 100.0
#: libfranka's ``kMaxCutoffFrequency`` (Hz): a motion started with this cutoff is not filtered
#: (``control_loop.cpp`` filters only below it; libfranka 0.9.2 and 0.21 alike).
MAX_CUTOFF = 1000.0
#: The examples' joint torque collision thresholds (N.m), joints 1-7.
JOINT_THRESHOLDS = (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
#: The examples' Cartesian collision thresholds: force x, y, z (N), torque x, y, z (N.m).
CARTESIAN_THRESHOLDS = (20.0, 20.0, 20.0, 25.0, 25.0, 25.0)
#: A Panda's control period (s): FCI runs at 1 kHz.
CYCLE = 0.001
#: libfranka stops the motion (``communication_constraints_violation``) after this many
#: consecutive lost cycles.
MAX_MISSED_CYCLES = 20


def lowpass_gain(sample_time: float, cutoff: float | None) -> float:
    """The weight of the new sample in libfranka's first-order low-pass filter
    ``y = y_last + gain (x - y_last)`` sampled every ``sample_time`` s with ``cutoff`` Hz
    (None: no filter, gain 1)."""
    if cutoff is None:
        return 1.0
    gain = 2.0 * math.pi * sample_time * cutoff  # = T / (T + 1 / (2 pi fc))
    return gain / (gain + 1.0)
