"""Whether a rally's set goal can be met at all, asked before the rally runs.

A rally meets the ball first where the throw brings it (the planner's closest approach to the
paddle), then where it falls back through that height after each set: straight above the first
impact for ``--set-height``, on the far side of the apex for ``--set-target`` (the ball then
alternates between the two points). :func:`planned_impacts` plans both from the exact throw, as
the setter would with a perfect camera; :func:`set_goal_problem` asks the setter's own reach probe
(:meth:`~experiments.setter.act.setter.BallSetter.check_reachable`: the arms driven to hold the
paddle there, facing the set's normal) whether the arms can hold the paddle at each, and says why
not, with the reachable range and a hint.
"""

from __future__ import annotations

import numpy as np

from experiments.setter.act.setter import BallSetter
from experiments.setter.physics.ball import BallState, BallWorld
from experiments.setter.physics.scenarios import DEFAULT_AIM_CENTER, Throw
from experiments.setter.plan.planner import plan_impact
from experiments.setter.plan.set_plan import MIN_APEX_RISE, SetGoal, SetPlan, plan_set

#: How far the paddle centre reaches from its home centre facing up (m): along x both ways,
#: along y both ways, and up. Measured with :meth:`BallSetter.check_reachable` in 0.1 m steps
#: along each axis from home (Panda limits; the last reachable step; tests/test_set_reach.py
#: checks both sides of each edge). A tilted normal or another height changes it.
REACH_X = 0.6
REACH_Y = 0.4
REACH_UP = 0.2
#: The paddle's home centre (m, world), rounded: where the planner looks for the first impact.
HOME_CENTER = DEFAULT_AIM_CENTER


def reach_range() -> str:
    """The reachable range in words, for messages."""
    x, y, z = HOME_CENTER
    return (
        f"the paddle reaches about +-{REACH_X:g} m in x, +-{REACH_Y:g} m in y and "
        f"{REACH_UP:g} m up from its home centre ({x:g}, {y:g}, {z:g}) m"
    )


def planned_impacts(
    throw: Throw, world: BallWorld, goal: SetGoal, home: np.ndarray | None = None
) -> list[SetPlan] | str:
    """The rally's first two impacts planned from the exact throw, or why there is none.

    ``home`` is the paddle's centre when the throw starts (default :data:`HOME_CENTER`).
    """
    center = np.array(HOME_CENTER if home is None else home, dtype=float)
    ball = BallState(throw.p0, throw.v0)
    found = plan_impact(ball, center, world.gravity)
    if found is None:
        return "the ball never comes down to the paddle: no first impact"
    lowest = float(found.point[2]) + MIN_APEX_RISE
    if float(goal.apex_for(found.point)[2]) < lowest:
        return (
            f"the apex must lie >= {MIN_APEX_RISE:g} m above the first impact, at "
            f"{_point(found.point)} m (z >= {lowest:.2f} m; {reach_range()})"
        )
    first = plan_set(ball, center, world.gravity, goal, world.restitution)
    if first is None:  # not expected: the same impact as found's, with an apex above it
        return "no first set"
    height = min(float(first.point[2]), float(center[2]))  # the rally's impact height
    after = BallState(first.point, first.velocity_after)
    second = plan_set(after, center, world.gravity, goal, world.restitution, height)
    if second is None:
        return f"no second set: the ball set from {_point(first.point)} does not come back down"
    return [first, second]


def set_goal_problem(
    setter: BallSetter, throw: Throw, world: BallWorld, goal: SetGoal, option: str
) -> str | None:
    """Why the rally of ``goal`` (given as ``option``, e.g. ``--set-height 0.6``) cannot be set by
    ``setter``'s arms, or None if both planned impacts can be held."""
    impacts = planned_impacts(throw, world, goal, setter.home_center)
    if isinstance(impacts, str):
        return f"{option}: {impacts}"
    hint = reach_range()
    if throw.name not in ("random", "custom") and world.gravity != 1.0:
        hint += f"; the {throw.name} throw is made for g = 1: at g = {world.gravity:g} try --scenario random"
    for which, plan in zip(("first", "second"), impacts, strict=True):
        reachable, position, normal = setter.check_reachable(plan.point, plan.desired_normal)
        if not reachable:
            return (
                f"{option}: the {which} impact, at {_point(plan.point)} m, is out of the arms' "
                f"reach (the paddle stays {position:.2f} m and {normal:.2f} rad off; {hint})"
            )
    return None


def _point(point: np.ndarray) -> str:
    return "(" + ", ".join(f"{c:.2f}" for c in point) + ")"
