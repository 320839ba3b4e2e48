"""The ball's contact in MuJoCo, its restitution calibrated by simulation.

MuJoCo's contact is a soft constraint: in the direct form ``solref = (-k, -b)`` the penetration
``r`` follows the reference acceleration ``-b v - k r``, blended with the free motion by the
impedance ``d`` of ``solimp``: a spring-damper of stiffness ``d k`` and damping ``d b`` per unit
mass. The stiffness is set so that the contact lasts :data:`CONTACT_DURATION` (a table-tennis
ball's millisecond); the impedance is constant, so the spring is linear and the restitution does
not depend on the impact speed. MuJoCo gives no formula for the restitution (the spring-damper's
``exp(-zeta pi / sqrt(1 - zeta^2))`` ignores the constraint's unilateral release and the time
step), so :func:`calibrate_contact` finds the damping ``b`` by bisection on simulated bounces: the
ball thrown down onto a fixed disk, ``e = -v_z(after) / v_z(before)`` measured from the free
flight just before the contact and just after the release, averaged over where in a physics step
the ball first touches (:data:`ENTRY_PHASES`).

Such a contact needs a physics step far below its duration: :data:`CONTACT_STEP` (the world
steps this finely only around the ball's contacts, :mod:`experiments.mujoco.world`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from experiments.setter.errors import ScenarioError

#: The ball's radius (m) and mass (kg): a table-tennis ball (ITTF: 40 mm, 2.7 g). The setter's
#: ball is a point (the scene keeps its contact rule, :mod:`experiments.mujoco.scene`); a light
#: ball hardly moves the paddle.
BALL_RADIUS = 0.02
BALL_MASS = 0.0027
#: Where in a physics step the calibration's ball first touches (fractions of ``v h``): the
#: restitution is their mean.
ENTRY_PHASES = (0.125, 0.375, 0.625, 0.875)
#: The ball-paddle contact's duration (s): the stiffness per unit mass is ``d k = (pi / T)^2``.
CONTACT_DURATION = 1e-3
#: The physics step (s) the contact is resolved with: 100 steps per contact. The ball first
#: touches up to ``v h`` deep with no force yet, energy it never paid for, so the restitution
#: depends on where in a step the ball enters, in proportion to ``h / T``: from the first to the
#: last entry phase it spans 0.0036 at this step (0.018 at 50 us, 0.036 at 0.1 ms, 0.13 at
#: 0.25 ms; a 1 ms step cannot hold the contact). A set's apex moves by about 1.3 m per unit of
#: restitution, so the span is +-2.5 mm of apex height here.
CONTACT_STEP = 1e-5
#: The physics step (s) while the ball rests or rolls on something: the stiff contact is stable
#: at it (``pi h / T`` = 0.31; at 1 ms, 3.1, a resting ball jumps off), its slow bounces'
#: restitution only roughly the calibrated one.
REST_STEP = 1e-4
#: Constant impedance 0.95 (MuJoCo's default ``dmax``; ``dmin = dmax``, so the width, midpoint
#: and power do not matter): a linear contact.
SOLIMP = (0.95, 0.95, 0.001, 0.5, 2.0)
#: The calibration's impact speed (m/s): a ball falling 0.6 m at g = 9.81.
CALIBRATION_SPEED = 3.4
#: Bisection stops when the restitution is within this of its target.
CALIBRATION_TOLERANCE = 1e-4
#: Restitutions this close outside the reachable range are clipped to its ends (still within
#: the +-0.03 the bounce is checked to).
REACH_SLACK = 0.01


class UnreachableRestitutionError(ScenarioError):
    """The MuJoCo contact cannot bounce the ball with the restitution asked for."""


@dataclass(frozen=True)
class ContactParameters:
    """The ball's contact parameters: ``solref`` (direct form, (-stiffness 1/s^2, -damping
    1/s)), ``solimp`` (5 numbers) and the restitution they give in the calibration bounce."""

    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    restitution: float


@dataclass(frozen=True)
class Bounce:
    """One simulated bounce: the restitution (the ratio of the normal speeds after and before),
    the contact's duration (s: the physics steps that start in contact) and its largest depth
    (m: the ball's penetration at the start of a physics step)."""

    restitution: float
    duration: float
    depth: float


def _bounce_model(
    physics_step: float, solref: tuple[float, float], gravity: float
) -> mujoco.MjModel:
    """The ball above a fixed disk (front face at z = 0), gravity ``gravity`` along -z."""
    spec = mujoco.MjSpec()
    spec.option.timestep = physics_step
    spec.option.gravity = [0.0, 0.0, -gravity]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.15, 0.05, 0.0], pos=[0.0, 0.0, -0.05]
    )
    ball = spec.worldbody.add_body()
    ball.add_freejoint()
    ball.add_geom(
        type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[BALL_RADIUS, 0.0, 0.0], mass=BALL_MASS,
        condim=1, priority=1, solref=list(solref), solimp=list(SOLIMP),
    )  # fmt: skip
    return spec.compile()


def simulate_bounces(
    solref: tuple[float, float],
    physics_step: float,
    speed: float = CALIBRATION_SPEED,
    gravity: float = 0.0,
) -> list[Bounce]:
    """Bounces at ``speed`` (m/s) onto a fixed disk at ``gravity`` (m/s^2), stepped at
    ``physics_step`` (s), the ball first touching at each of :data:`ENTRY_PHASES` of a step."""
    model = _bounce_model(physics_step, solref, gravity)
    data = mujoco.MjData(model)
    bounces = []
    for phase in ENTRY_PHASES:
        mujoco.mj_resetData(model, data)
        data.qpos[2] = BALL_RADIUS + (1.0 - phase) * speed * physics_step
        data.qvel[2] = -speed
        bounces.append(_bounce(model, data))
    return bounces


def bounce_restitution(
    solref: tuple[float, float],
    physics_step: float,
    speed: float = CALIBRATION_SPEED,
    gravity: float = 0.0,
) -> float:
    """The mean restitution of :func:`simulate_bounces`."""
    bounces = simulate_bounces(solref, physics_step, speed, gravity)
    return float(np.mean([bounce.restitution for bounce in bounces]))


def _bounce(model: mujoco.MjModel, data: mujoco.MjData) -> Bounce:
    steps, depth = 0, 0.0
    before = float(data.qvel[2])
    for _ in range(max(100, round(0.1 / model.opt.timestep))):
        if steps == 0:
            before = float(data.qvel[2])
        mujoco.mj_step(model, data)  # its contacts are those of the state it started from
        if data.ncon > 0:
            steps += 1
            depth = max(depth, -float(data.contact.dist[0]))
        elif steps > 0:
            return Bounce(-float(data.qvel[2]) / before, steps * model.opt.timestep, depth)
    return Bounce(0.0, math.inf, depth)  # the ball stayed on the disk


def contact_stiffness(duration: float = CONTACT_DURATION) -> float:
    """The ``solref`` stiffness (1/s^2) of a contact lasting ``duration`` (s): the impedance
    ``d`` of :data:`SOLIMP` scales it to the spring's ``d k = (pi / duration)^2``."""
    return (math.pi / duration) ** 2 / SOLIMP[1]


def _critical_damping(stiffness: float) -> float:
    """The ``solref`` damping (1/s) that damps the spring critically: ``d b = 2 sqrt(d k)``."""
    return 2.0 * math.sqrt(stiffness / SOLIMP[1])


def reachable_restitutions(physics_step: float, gravity: float = 0.0) -> tuple[float, float]:
    """The lowest (critical damping) and highest (no damping) restitution the contact reaches
    at ``physics_step`` (s) and ``gravity`` (m/s^2)."""
    stiffness = contact_stiffness()
    damped = bounce_restitution((-stiffness, -_critical_damping(stiffness)), physics_step,
                                gravity=gravity)  # fmt: skip
    return damped, bounce_restitution((-stiffness, 0.0), physics_step, gravity=gravity)


def restitution_problem(
    restitution: float, physics_step: float = CONTACT_STEP, gravity: float = 0.0
) -> str | None:
    """Why the contact cannot bounce with ``restitution`` (one line), or None if it can (within
    :data:`REACH_SLACK` of :func:`reachable_restitutions`)."""
    if not (math.isfinite(restitution) and 0.0 <= restitution <= 1.0):
        return f"restitution must lie in [0, 1], got {restitution!r}"
    damped, undamped = reachable_restitutions(physics_step, gravity)
    if damped - REACH_SLACK <= restitution <= undamped + REACH_SLACK:
        return None
    return (
        f"the MuJoCo contact reaches restitutions from {damped:.3f} to {undamped:.3f} at a "
        f"physics step of {physics_step:g} s; got a restitution of {restitution:g}"
    )


def calibrate_contact(
    restitution: float, physics_step: float = CONTACT_STEP, gravity: float = 0.0
) -> ContactParameters:
    """Contact parameters whose bounce has the ``restitution`` (in [0, 1]) when resolved at
    ``physics_step`` (s) under ``gravity`` (m/s^2).

    Raises :class:`UnreachableRestitutionError` when ``restitution`` lies outside what the
    contact reaches (:func:`restitution_problem`).
    """
    problem = restitution_problem(restitution, physics_step, gravity)
    if problem is not None:
        raise UnreachableRestitutionError(problem)
    stiffness = contact_stiffness()
    low, high = 0.0, _critical_damping(stiffness)
    damped, undamped = reachable_restitutions(physics_step, gravity)
    if restitution >= undamped:
        return ContactParameters((-stiffness, -low), SOLIMP, undamped)
    if restitution <= damped:
        return ContactParameters((-stiffness, -high), SOLIMP, damped)
    achieved = undamped
    while high - low > 1e-9 * high:
        middle = 0.5 * (low + high)
        achieved = bounce_restitution((-stiffness, -middle), physics_step, gravity=gravity)
        if abs(achieved - restitution) <= CALIBRATION_TOLERANCE:
            return ContactParameters((-stiffness, -middle), SOLIMP, achieved)
        low, high = (middle, high) if achieved > restitution else (low, middle)
    return ContactParameters((-stiffness, -0.5 * (low + high)), SOLIMP, achieved)
