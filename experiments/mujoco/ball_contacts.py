"""The ball's contacts in the MuJoCo scene as the world reads them after a physics step.

MuJoCo's ``mj_step`` detects the contacts of the state it starts from, so after a step
``data.contact`` describes that state. The scene gives the ball's geom a contact ``gap`` of
:data:`LOOKAHEAD_GAP` (:mod:`experiments.mujoco.scene`): MuJoCo then also reports every geom
closer to the ball than that, as a contact "in gap" (``exclude`` 1) that exerts no force. The
active contacts (``exclude`` 0, penetration ``-dist`` > 0) are the ball's touches; the ones in
gap are what lets the world see a contact coming and step finely before it begins
(:meth:`BallContacts.phase`).

An impact (the ball meeting something faster than :data:`REST_SPEED`, or sunk deeper than
:data:`REST_DEPTH`) needs the contact's fine step; a ball resting or rolling on something (or
closing on it slower than that) needs only a step at which the stiff contact is stable; a ball
in flight, the normal step.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import mujoco
import numpy as np
from numpy.typing import NDArray

#: The distance (m) within which MuJoCo reports the ball's geom pairs (its geom's ``gap``):
#: larger than any distance :meth:`BallContacts.phase` looks for (the ball and the paddle
#: closing at 10 m/s over two 1 ms steps: 21 mm).
LOOKAHEAD_GAP = 0.03
#: Distance (m) added to the look-ahead for what the velocities leave out (the accelerations over
#: a few milliseconds: the ball's 9.81 m/s^2 for 2 ms moves it 0.02 mm, the Panda's hand at its
#: 13 m/s^2 limit 0.03 mm).
LOOKAHEAD_SLACK = 1e-3
#: Below this normal speed (m/s) a contact is a rest, not an impact: a bounce from a 0.5 mm drop.
REST_SPEED = 0.1
#: Deeper than this (m) a contact is an impact, whatever its speed (at its deepest the ball
#: stops; at rest the contact's spring holds the ball about 1 um deep).
REST_DEPTH = 5e-5


class ContactPhase(Enum):
    """What the ball's contacts need of the next physics steps."""

    FREE = "free"  # no contact within the look-ahead
    RESTING = "resting"  # a slow contact: any stable step
    IMPACT = "impact"  # an impact now or coming: the contact's fine step


@dataclass(frozen=True)
class Touches:
    """The ball's active contacts in a physics step's start state: its penetration into the
    paddle (m; None when it does not touch the paddle) and whether it touches anything else."""

    paddle_depth: float | None
    elsewhere: bool


#: No contact at all.
NO_TOUCH = Touches(None, False)


class BallContacts:
    """Reads the ball's contacts out of ``data.contact`` in ``model``, whose every contact is
    one of the ball's: the ball's geom, the paddle's, and the ball's free joint's ``qvel``
    address."""

    def __init__(
        self, model: mujoco.MjModel, ball_geom: int, paddle_geom: int, ball_qvel: int
    ) -> None:
        self.ball_geom = ball_geom
        self.paddle_geom = paddle_geom
        self.ball_qvel = ball_qvel
        #: Whether each geom can move (is on a body other than the world).
        self.moving = np.asarray(model.geom_bodyid) != 0
        self._twist = np.zeros(6)

    def touches(self, data: mujoco.MjData) -> Touches:
        """The active contacts of the last step's start state (read every physics step: plain
        Python over the few contacts, cheaper than NumPy on such short arrays)."""
        if data.ncon == 0:
            return NO_TOUCH
        contact = data.contact  # ``ncon`` long
        exclude = contact.exclude.tolist()
        if 0 not in exclude:
            return NO_TOUCH
        depth, elsewhere = None, False
        for excluded, pair, dist in zip(
            exclude, contact.geom.tolist(), contact.dist.tolist(), strict=True
        ):
            if excluded:
                continue
            if self.paddle_geom in pair:
                depth = -dist if depth is None else max(depth, -dist)
            else:
                elsewhere = True
        return Touches(depth, elsewhere)

    def phase(self, model: mujoco.MjModel, data: mujoco.MjData, horizon: float) -> ContactPhase:
        """What the ball's contacts in the last step's start state need over the next
        ``horizon`` (s): an :attr:`~ContactPhase.IMPACT` when a contact is active and fast or
        deep, or one in gap closes its distance (less :data:`LOOKAHEAD_SLACK`) within the horizon
        faster than :data:`REST_SPEED`; :attr:`~ContactPhase.RESTING` when the contacts that
        are active or closing so are slower; else :attr:`~ContactPhase.FREE`. The speed is
        the ball's relative to the other geom's point of contact, along the contact normal."""
        contact, phase = data.contact, ContactPhase.FREE
        ball = data.qvel[self.ball_qvel : self.ball_qvel + 3]
        for i in range(data.ncon):
            dist = float(contact.dist[i])
            first, second = (int(g) for g in contact.geom[i])
            other = second if first == self.ball_geom else first
            relative = ball - self._point_velocity(model, data, other, contact.pos[i])
            # the normal points from the first geom to the second
            along = float(contact.frame[i, :3] @ relative)
            approach = along if first == self.ball_geom else -along
            if dist <= 0.0:
                if abs(approach) > REST_SPEED or -dist > REST_DEPTH:
                    return ContactPhase.IMPACT
                phase = ContactPhase.RESTING
            elif dist <= max(approach, 0.0) * horizon + LOOKAHEAD_SLACK:
                if approach > REST_SPEED:
                    return ContactPhase.IMPACT
                phase = ContactPhase.RESTING
        return phase

    def _point_velocity(
        self, model: mujoco.MjModel, data: mujoco.MjData, geom: int, point: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The velocity (3,) m/s of ``geom``'s body at the world ``point`` (3,) m."""
        if not self.moving[geom]:
            return np.zeros(3)
        twist = self._twist  # (angular, linear) at the geom's centre, world axes
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, geom, twist, 0)
        (wx, wy, wz), (rx, ry, rz) = twist[:3], point - data.geom_xpos[geom]
        return twist[3:] + np.array((wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx))
