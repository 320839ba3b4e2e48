"""The shared memory between the main process and one arm process: the setpoint in, the arm's
state out, and the pair's flags (a stop request, one fault flag per arm).

Each block is a ``multiprocessing`` ``RawArray`` of float64 (no lock: nothing may block an arm's
cycle), written by one side only and read consistently by the other through a sequence counter
(a seqlock): the writer makes the counter odd, writes, makes it even; a reader copies the block
and keeps the copy only if the counter was even and unchanged around the copy, else it keeps its
previous copy (the arm) or reads again (the main process).

A :class:`Setpoint` is a joint velocity ramp in the arm's own clock: from ``t0`` on it asks
``v + a (t - t0)`` (7,) rad/s, until the next one's ``t0``. The main process writes them into a
ring of :data:`RING` slots (:class:`SetpointRing`), so that the arm can play the setter's ramps
a fixed lead behind (arm_cycle) and a setter that runs late still finds the ramp each instant
asks; past the newest one it goes on at constant acceleration, as the robot itself extrapolates
a lost command (docs/real-robot.md, "The setpoint").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

# the ring's and the flags' layout, and the ramp an instant falls in, from the cycle's kernels
from .cycle_kernels import FLAG_STOP as FLAG_STOP
from .cycle_kernels import JOINTS
from .cycle_kernels import ramp_at as ramp_at


def _view(raw: Any) -> NDArray[np.float64]:
    return np.frombuffer(raw, dtype=np.float64)


class SeqBlock:
    """A float64 block with a sequence counter in slot 0 (module docstring); ``size`` payload
    values. ``raw``: the shared ``RawArray`` (``size + 1`` doubles) from :meth:`allocate`."""

    def __init__(self, raw: Any, size: int) -> None:
        self.raw = raw
        self.size = size
        self._all = _view(raw)
        if self._all.shape != (size + 1,):
            raise ValueError(f"a block of {size} values needs {size + 1} doubles")

    @staticmethod
    def allocate(context: Any, size: int) -> Any:
        """A zeroed ``RawArray`` for a block of ``size`` values (``context``: a multiprocessing
        context)."""
        return context.RawArray("d", size + 1)

    def write(self, values: NDArray[np.float64]) -> None:
        """Publish ``values`` (size,) (one writer only)."""
        block = self._all
        sequence = block[0]
        block[0] = sequence + 1.0  # odd: being written
        block[1:] = values
        block[0] = sequence + 2.0

    def read(self) -> tuple[float, NDArray[np.float64]] | None:
        """``(sequence, copy)`` when consistent, else None (a write was under way)."""
        block = self._all
        before = block[0]
        copy = block[1:].copy()
        if before != block[0] or int(before) % 2:
            return None
        return float(before), copy

    def read_into(self, out: NDArray[np.float64], known: float) -> float | None:
        """Copy the payload into ``out`` (size,) and return its sequence when it is consistent
        and newer than ``known`` (the sequence already held); None otherwise, ``out`` then
        possibly torn (the arm's cycle: no allocation)."""
        block = self._all
        before = block[0]
        if before == known or int(before) % 2:
            return None
        out[:] = block[1:]
        return None if block[0] != before else float(before)

    def read_waiting(self, tries: int = 1000) -> tuple[float, NDArray[np.float64]]:
        """:meth:`read` until consistent (the main process; the writer's copy is microseconds)."""
        for _ in range(tries):
            got = self.read()
            if got is not None:
                return got
        raise RuntimeError("a shared block stayed inconsistent (its writer died mid-write?)")


@dataclass(frozen=True)
class Setpoint:
    """The velocity ramp ``v + a (t - t0)`` for ``duration`` s: ``t0`` (s, the arm's clock),
    ``v`` (7,) rad/s, ``a`` (7,) rad/s^2; ``duration`` (s): the setter's period (the next
    ramp's stamp, on time; inf: until the arm's horizon). What the arm asks past its end:
    :func:`~experiments.franka.arm_cycle.ramp_velocity`."""

    t0: float
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    duration: float = math.inf

    SIZE = 2 + 2 * JOINTS

    def pack(self) -> NDArray[np.float64]:
        """The block's values."""
        return np.concatenate([[self.t0], self.v, self.a, [self.duration]])

    @classmethod
    def unpack(cls, values: NDArray[np.float64]) -> Setpoint:
        """From a block's values."""
        return cls(float(values[0]), values[1:8], values[8:15], float(values[15]))


#: Setpoints kept in the ring: 16 setter ticks (32 ms at the setter's 2 ms).
RING = 16


class SetpointRing:
    """The main process's side of the setpoint ring: writes each new setpoint into the next
    slot and publishes the ring (``block``: a :class:`SeqBlock` of ``RING * Setpoint.SIZE``)."""

    SIZE = RING * Setpoint.SIZE

    def __init__(self, block: SeqBlock) -> None:
        self.block = block
        self.slots = np.full((RING, Setpoint.SIZE), np.nan)  # t0 NaN: an empty slot
        self.next = 0
        self.clear()  # a fresh block holds zeros, which would read as a setpoint at t0 = 0

    def write(self, setpoint: Setpoint) -> None:
        """Publish ``setpoint`` (the oldest one is dropped)."""
        self.slots[self.next] = setpoint.pack()
        self.next = (self.next + 1) % RING
        self.block.write(self.slots.reshape(-1))

    def clear(self) -> None:
        """Empty every slot (before a motion)."""
        self.slots[:] = np.nan
        self.block.write(self.slots.reshape(-1))


#: The published state's layout: name -> (offset, length).
STATE_FIELDS: dict[str, tuple[int, int]] = {}
_offset = 0
for _name, _length in (
    ("time", 1), ("duration", 1), ("success_rate", 1), ("compute", 1), ("phase", 1),
    ("q", 7), ("dq", 7), ("q_d", 7), ("dq_d", 7), ("tau_J", 7), ("tau_ext", 7),
    ("wrench_ext", 6), ("command", 7),
):  # fmt: skip
    STATE_FIELDS[_name] = (_offset, _length)
    _offset += _length
#: Values in a published state.
STATE_SIZE = _offset


class Phase:
    """What an arm process is doing (the ``phase`` field; floats in shared memory)."""

    STARTING = 0.0
    IDLE = 1.0
    MOVING = 2.0
    BRAKING = 3.0
    ENDED = 4.0


def state_field(values: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    """Field ``name`` of a published state's values (a view)."""
    offset, length = STATE_FIELDS[name]
    return values[offset : offset + length]


#: The pair's flags: slot :data:`FLAG_STOP` the main process's stop request, 1 + i arm i's
#: fault.
FLAG_SIZE = 3


@dataclass
class ArmChannels:
    """What one arm process shares with the main process (``RawArray`` objects, passed to the
    spawned process): its setpoint block, its state block and the pair's flags."""

    setpoint: Any
    state: Any
    flags: Any

    @classmethod
    def allocate(cls, context: Any, flags: Any) -> ArmChannels:
        """Fresh blocks for one arm, sharing the pair's ``flags``."""
        return cls(
            SeqBlock.allocate(context, SetpointRing.SIZE),
            SeqBlock.allocate(context, STATE_SIZE),
            flags,
        )

    def setpoint_block(self) -> SeqBlock:
        """The setpoint block."""
        return SeqBlock(self.setpoint, SetpointRing.SIZE)

    def state_block(self) -> SeqBlock:
        """The state block."""
        return SeqBlock(self.state, STATE_SIZE)

    def flag_view(self) -> NDArray[np.float64]:
        """The pair's flags (FLAG_SIZE,), shared."""
        return _view(self.flags)
