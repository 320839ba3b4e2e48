"""A set to a chosen apex (issue 14): the outgoing velocity, the paddle's normal and speed.

The ball leaves the impact point ``p`` on the parabola whose apex is the goal ``A`` (zero
vertical velocity there): ``v_out_z = sqrt(2 g (A_z - p_z))``, reached after ``T = v_out_z / g``,
and ``v_out_xy = (A_xy - p_xy) / T``. With restitution ``e`` the paddle turns ``v_in`` into
``v_out = v_in - (1 + e) ((v_in - v_p) . n) n`` (see
:func:`~experiments.setter.physics.contact.reflect_velocity`) exactly when ``n ~ v_out - v_in`` and the
paddle's normal speed is ``v_p . n = (v_out . n + e v_in . n) / (1 + e)``.

Which impact: the first one (from the throw) is the planner's closest approach
(:func:`~experiments.setter.plan.planner.plan_impact`); once the rally runs, the ball is met where it
falls through the rally's impact height again (``impact_height``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import (
    ArrayLike,
    BallState,
    as_vector3,
    ballistic_state,
    check_positive,
    check_restitution,
)

from .planner import ImpactPlan, later_height_crossing, plan_impact

#: The apex must lie at least this high above the impact point (m).
MIN_APEX_RISE = 0.01
#: The default share of an impact's sideways offset from the centre that its set takes back.
CENTRING = 0.1
#: The default most a rally's impact height moves from one impact to the next (m).
HEIGHT_STEP = 0.05


@dataclass(frozen=True)
class SetGoal:
    """Where a set sends the ball: ``height`` m above each impact point, or the apex point
    ``target`` (m, world). Exactly one of the two.

    With ``height``, a set given the rally's centre (:meth:`apex_for`: the setter's home paddle
    centre) moves its apex sideways by half of ``centring`` times the impact point's offset
    from the centre, towards it: the ball falls back to the impact height that share nearer the
    centre (the parabola is symmetric). ``centring`` in [0, 1]; 0: straight above. Without it,
    each set's small sideways error (mm) adds to the last and the rally walks away from home
    (docs/squeeze.md, "No lunge past the reflex").

    ``height_step`` (m, > 0) is the most a rally's impact height moves from one impact to the
    next on its way to the rally's height: a first impact met 13 cm above home left an FR3's
    arms 9 cm short of the next one (0.7 s later, the rehearsal's verdict: late).
    """

    height: float | None = None
    target: tuple[float, float, float] | None = None
    centring: float = CENTRING
    height_step: float = HEIGHT_STEP

    def __post_init__(self) -> None:
        if (self.height is None) == (self.target is None):
            raise ScenarioError("a set goal needs exactly one of height and target")
        if self.height is not None:
            height = float(self.height)
            if not (math.isfinite(height) and height >= MIN_APEX_RISE):
                raise ScenarioError(f"set height must be >= {MIN_APEX_RISE} m, got {height!r}")
            object.__setattr__(self, "height", height)
        if self.target is not None:
            target = as_vector3(self.target, "set target")
            object.__setattr__(self, "target", tuple(float(c) for c in target))
        centring = float(self.centring)
        if not 0.0 <= centring <= 1.0:  # NaN fails too
            raise ScenarioError(f"set centring must be in [0, 1], got {self.centring!r}")
        object.__setattr__(self, "centring", centring)
        step = float(self.height_step)
        if not step > 0.0 or not math.isfinite(step):
            raise ScenarioError(
                f"set height step must be a length > 0 (m), got {self.height_step!r}"
            )
        object.__setattr__(self, "height_step", step)

    def apex_for(self, point: np.ndarray, centre: ArrayLike | None = None) -> np.ndarray:
        """The apex (3,) a ball hit at ``point`` (3,) should reach; with a ``height`` goal and
        the rally's ``centre`` (3,) m, moved towards it by ``centring / 2`` of the offset."""
        if self.target is not None:
            return np.array(self.target, dtype=float)
        assert self.height is not None
        apex = np.asarray(point, dtype=float) + np.array([0.0, 0.0, self.height])
        if centre is not None:
            offset = as_vector3(centre, "centre")[:2] - apex[:2]
            apex[:2] += 0.5 * self.centring * offset
        return apex

    def as_dict(self) -> dict[str, object]:
        """JSON-friendly form."""
        target = None if self.target is None else list(self.target)
        return {
            "height": self.height, "target": target, "centring": self.centring,
            "height_step": self.height_step,
        }  # fmt: skip


def outgoing_velocity(point: ArrayLike, apex: ArrayLike, gravity: float) -> np.ndarray:
    """The velocity (3,) that takes a ball from ``point`` to the apex ``apex`` (vz = 0 there)."""
    g = check_positive(gravity, "gravity")
    p, a = as_vector3(point, "impact point"), as_vector3(apex, "apex")
    rise = float(a[2] - p[2])
    if rise < MIN_APEX_RISE:
        raise ScenarioError(f"the apex must lie >= {MIN_APEX_RISE} m above the impact, got {rise}")
    vz = math.sqrt(2.0 * g * rise)
    climb = vz / g
    return np.array([(a[0] - p[0]) / climb, (a[1] - p[1]) / climb, vz])


def paddle_motion(
    velocity_in: ArrayLike, velocity_out: ArrayLike, restitution: float
) -> tuple[np.ndarray, float]:
    """Unit normal ``n ~ v_out - v_in`` and normal speed ``(v_out . n + e v_in . n) / (1 + e)``."""
    v_in, v_out = as_vector3(velocity_in, "v_in"), as_vector3(velocity_out, "v_out")
    e = float(restitution)
    change = v_out - v_in
    norm = float(np.linalg.norm(change))
    if norm == 0.0:
        raise ScenarioError("the ball already leaves with the wanted velocity: no normal")
    normal = change / norm
    return normal, float(v_out @ normal + e * (v_in @ normal)) / (1.0 + e)


def apex_of(point: ArrayLike, velocity: ArrayLike, gravity: float) -> np.ndarray:
    """The apex (3,) of the parabola leaving ``point`` at ``velocity`` (the point itself if the
    ball leaves downwards)."""
    p, v = as_vector3(point, "point"), as_vector3(velocity, "velocity")
    climb = max(0.0, float(v[2])) / check_positive(gravity, "gravity")
    return np.array(ballistic_state(BallState(p, v), climb, gravity).position)


@dataclass(frozen=True, eq=False)
class SetPlan(ImpactPlan):
    """An :class:`ImpactPlan` that also says how the paddle moves at the impact.

    ``velocity_after`` is the wanted outgoing ball velocity, ``paddle_velocity`` the paddle's
    velocity at the impact (``normal_speed`` along ``desired_normal``), ``apex_target`` the apex.
    """

    velocity_after: np.ndarray
    paddle_velocity: np.ndarray
    apex_target: np.ndarray


def plan_set(
    ball: BallState,
    paddle_center: ArrayLike,
    gravity: float,
    goal: SetGoal,
    restitution: float,
    impact_height: float | None = None,
    height_threshold: float = 1.5,
    centre: ArrayLike | None = None,
) -> SetPlan | None:
    """The next impact and the paddle's motion there; None if there is no impact ahead.

    With ``impact_height`` the ball is met where it next falls through that height (when it
    does, in the future); otherwise (or if it does not) at the planner's choice. ``centre``
    (3,) m: the rally's centre the goal's apex leans towards (:meth:`SetGoal.apex_for`).
    """
    g = check_positive(gravity, "gravity")
    e = check_restitution(restitution)
    crossing = None if impact_height is None else later_height_crossing(ball, impact_height, g)
    if crossing is not None:
        impact = ballistic_state(ball, crossing, g)
        base = ImpactPlan(crossing, impact.position, impact.velocity, np.array([0, 0, 1.0]), False)
    else:
        found = plan_impact(ball, paddle_center, g, height_threshold)
        if found is None:
            return None
        base = found
    apex = goal.apex_for(base.point, centre)
    if float(apex[2] - base.point[2]) < MIN_APEX_RISE:
        return None  # the impact would be above the apex target
    v_out = outgoing_velocity(base.point, apex, g)
    normal, speed = paddle_motion(base.velocity_before, v_out, e)
    return SetPlan(
        base.time_to_impact, base.point, base.velocity_before, normal,
        base.used_height_fallback, v_out, speed * normal, apex,
    )  # fmt: skip
