"""Whether a throw is one the table and the arms can meet at all, asked before anything is solved.

The setter's reach probe (:mod:`experiments.setter.plan.probe`) rehearses the approach tick by tick up
to the planned impact, so a throw that takes minutes to come down costs minutes of rehearsal. A
throw is refused at once, without any solve, when

- its speed exceeds :data:`MAX_THROW_SPEED`: the paddle moves at about 1-2 m/s (the Panda's joint
  velocity limits), and every throw the setter has been tried on (the named ones, the random ones
  up to g = 9.81) starts below 6 m/s;
- its apex lies more than :data:`MAX_APEX_ABOVE_TABLE` above the table top: the ball would come
  down too fast and too late to be met as planned (the named throws rise < 1 m above it, the
  random ones < 2 m);
- it starts below the table top or outside the room (:data:`MAX_START_DISTANCE` from the table).

These are the limits of the demo, chosen with a margin over the throws it is made for, not
physical laws: a refusal says which one was passed and what is possible.
"""

from __future__ import annotations

import math

import numpy as np

from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import Throw

#: The fastest throw accepted (m/s, the ball's speed at its start).
MAX_THROW_SPEED = 10.0
#: The highest apex accepted, above the table top (m).
MAX_APEX_ABOVE_TABLE = 4.0
#: The farthest start accepted from the table's top centre (m).
MAX_START_DISTANCE = 5.0


def throw_problem(throw: Throw, world: BallWorld) -> str | None:
    """Why ``throw`` cannot be met in ``world`` (one line: what was passed, what is possible),
    or None if it is plausible. Costs a few arithmetic operations, whatever the throw."""
    p0, v0 = throw.p0, throw.v0
    speed = float(np.linalg.norm(v0))
    possible = (
        f"possible: a speed <= {MAX_THROW_SPEED:g} m/s, a start above the table top "
        f"(z > {world.table_top:g} m) within {MAX_START_DISTANCE:g} m of it, and an apex <= "
        f"{MAX_APEX_ABOVE_TABLE:g} m above it (z <= {world.table_top + MAX_APEX_ABOVE_TABLE:g} m)"
    )
    if not speed <= MAX_THROW_SPEED:
        return f"the throw's speed {speed:.3g} m/s is more than the arms can meet; {possible}"
    top = np.array([world.table_center[0], world.table_center[1], world.table_top])
    distance = float(np.linalg.norm(p0 - top))
    if not (p0[2] > world.table_top and distance <= MAX_START_DISTANCE):
        return f"the throw starts at z = {p0[2]:.3g} m, {distance:.3g} m from the table top; {possible}"
    rise = max(float(v0[2]), 0.0) ** 2 / (2.0 * world.gravity)
    apex = float(p0[2]) + rise
    if not (math.isfinite(apex) and apex <= world.table_top + MAX_APEX_ABOVE_TABLE):
        return (
            f"the throw rises to z = {apex:.3g} m, {apex - world.table_top:.3g} m above the table "
            f"top, too high to be met as planned; {possible}"
        )
    return None
