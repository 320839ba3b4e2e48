"""The ball's contact: short and shallow on drops of 0.2-1.0 m, the calibrated restitution at
every entry phase, the calibration's convergence, and the restitutions it cannot reach."""

from __future__ import annotations

import math

import pytest

from experiments.mujoco.contact import (
    CALIBRATION_TOLERANCE,
    CONTACT_STEP,
    ENTRY_PHASES,
    SOLIMP,
    UnreachableRestitutionError,
    bounce_restitution,
    calibrate_contact,
    contact_stiffness,
    restitution_problem,
    simulate_bounces,
)
from experiments.setter.errors import ScenarioError
from wbc import WbcError

GRAVITY = 9.81
DROPS = (0.2, 0.4, 0.6, 0.8, 1.0)


@pytest.fixture(scope="module", params=[0.8, 0.5, 0.9], ids=lambda e: f"e={e}")
def calibrated(request):
    return request.param, calibrate_contact(request.param, CONTACT_STEP, GRAVITY)


@pytest.mark.parametrize("drop", DROPS, ids=lambda h: f"drop={h}m")
def test_a_drop_is_short_shallow_and_bounces_with_the_restitution(calibrated, drop):
    restitution, contact = calibrated
    bounces = simulate_bounces(contact.solref, CONTACT_STEP, math.sqrt(2 * GRAVITY * drop),
                               GRAVITY)  # fmt: skip
    assert len(bounces) == len(ENTRY_PHASES)
    for bounce in bounces:  # every entry phase, not only their mean
        assert bounce.restitution == pytest.approx(restitution, abs=0.03)
        assert 0.0 < bounce.duration <= 3e-3
        assert 0.0 < bounce.depth <= 3e-3


def test_the_calibration_converges_to_its_tolerance(calibrated):
    restitution, contact = calibrated
    assert abs(contact.restitution - restitution) <= CALIBRATION_TOLERANCE
    again = bounce_restitution(contact.solref, CONTACT_STEP, gravity=GRAVITY)
    assert again == pytest.approx(contact.restitution, abs=1e-12)  # re-simulated


def _unilateral_restitution(zeta: float) -> float:
    """The restitution of a unilateral linear spring-damper of damping ratio ``zeta`` < 0.7:
    the ball leaves when the force ``k x + c v`` falls to zero, at the phase ``theta`` where
    ``tan(theta) = -2 zeta s / (1 - 2 zeta^2)``, ``s = sqrt(1 - zeta^2)``."""
    s = math.sqrt(1.0 - zeta**2)
    theta = math.pi - math.atan2(2.0 * zeta * s, 1.0 - 2.0 * zeta**2)
    return math.exp(-zeta * theta / s) * ((zeta / s) * math.sin(theta) - math.cos(theta))


@pytest.mark.parametrize("restitution", [0.9, 0.8, 0.5, 0.3], ids=lambda e: f"e={e}")
def test_the_damping_is_the_unilateral_spring_dampers(restitution):
    """The contact is a linear spring-damper of stiffness d k and damping d b per unit mass that
    only pushes: the calibrated damping bounces it as the analytic oscillator would, but for the
    time step's entry error."""
    contact = calibrate_contact(restitution, CONTACT_STEP)
    impedance = SOLIMP[1]
    stiffness, damping = -contact.solref[0], -contact.solref[1]
    assert stiffness == pytest.approx(contact_stiffness())
    zeta = impedance * damping / (2.0 * math.sqrt(impedance * stiffness))
    assert _unilateral_restitution(zeta) == pytest.approx(restitution, abs=0.015)


def test_more_damping_bounces_lower():
    stiffness = contact_stiffness()
    softer = bounce_restitution((-stiffness, -200.0), CONTACT_STEP)
    assert bounce_restitution((-stiffness, -800.0), CONTACT_STEP) < softer


def test_a_1_ms_step_cannot_hold_the_contact():
    assert restitution_problem(0.8, 1e-3) is not None
    assert restitution_problem(0.8, CONTACT_STEP) is None


@pytest.mark.parametrize("restitution", [0.0, 0.05])
def test_an_unreachable_restitution_says_what_is_reachable(restitution):
    with pytest.raises(UnreachableRestitutionError, match=r"reaches restitutions from 0\.\d+"):
        calibrate_contact(restitution)
    assert issubclass(UnreachableRestitutionError, WbcError)


def test_a_restitution_outside_0_1_is_refused():
    with pytest.raises(ScenarioError, match="must lie in"):
        calibrate_contact(1.5)
