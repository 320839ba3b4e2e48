"""The episode's world in MuJoCo: two Pandas with their dynamics, the welded paddle, a real bounce.

:class:`MujocoWorld` implements :class:`~experiments.setter.physics.world.World`: each control period
the velocity command goes to the joint servo (:mod:`~experiments.mujoco.servo`), which computes
the joint torques once per servo period (the normal physics step, 1 ms); MuJoCo integrates the
arms, the weld and the ball, whose contacts (:mod:`~experiments.mujoco.contact`) bounce it.

The ball's contact lasts a millisecond, so it is resolved in physics steps of
:data:`~experiments.mujoco.contact.CONTACT_STEP`: a servo period in which the ball may meet
something (:meth:`~experiments.mujoco.ball_contacts.BallContacts.phase`, from the ball's
velocity and its distance to every geom nearby) is integrated in that many finer steps, one in
which it rests or rolls on something in steps of :data:`~experiments.mujoco.contact.REST_STEP`
(the stiff contact is not stable at 1 ms). The servo's torque is held over the finer steps, as
the Panda's 1 kHz controller holds it: the servo stays at its own rate, its filter, setpoint
integration and torque rate limit those of the real 1 kHz loop, and the finer steps only resolve
the contact. The measured joint positions are MuJoCo's.

An :class:`~experiments.setter.physics.world.Impact` is reported when the ball separates from the
paddle: its time, the ball's position and velocity then (where the free flight resumes), the
velocity before the first touch, the paddle's normal and its centre's velocity at that touch, the
contact's duration and its largest depth (the ball's penetration, at physics-step resolution).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from experiments.setter.errors import ScenarioError
from experiments.setter.physics.ball import BallState, BallWorld
from experiments.setter.physics.world import Impact, WorldStep
from robots import DualPanda

from .ball_contacts import BallContacts, ContactPhase, Touches
from .contact import CONTACT_STEP, REST_STEP, ContactParameters, calibrate_contact
from .options import SimOptions
from .reflex import ReflexMonitor
from .scene import PHYSICS_STEP, build_scene
from .servo import JointImpedanceServo, ServoSettings

#: The per-tick signals a step returns (see :meth:`MujocoWorld.step`).
SIGNALS = (
    "joint_torque", "torque_ratio", "torque_demand_ratio", "tracking_error", "weld_force",
    "weld_torque", "paddle_contact", "other_contact", "physics_steps", "extra_physics_steps",
    "coarse_contact", "reflex_ratio",
)  # fmt: skip


@dataclass
class _Touch:
    """The ball on the paddle: its velocity before, the paddle's normal and velocity at the
    first touch, the contact's duration so far (s) and its largest depth (m)."""

    velocity_before: NDArray[np.float64]
    normal: NDArray[np.float64]
    paddle_velocity: NDArray[np.float64]
    duration: float = 0.0
    depth: float = 0.0


class MujocoWorld:
    """The dual Panda and the ball in MuJoCo, advanced one control period ``dt`` (s) at a time
    in servo periods of ``physics_step`` (s; ``dt`` must be a whole number of them), each one
    physics step, or whole steps of ``contact_step`` (s) when the ball may meet something and
    of ``rest_step`` (s) when it rests on something.

    ``ball_world`` gives gravity and the restitution (of the paddle, the table and the floor,
    calibrated at ``contact_step`` at construction:
    :func:`~experiments.mujoco.contact.calibrate_contact`): the world's own, which the setter
    may model otherwise. ``servo``: the joint servo's settings (its stiffness times
    ``options.stiffness_scale``); ``options``: the arms' joint armature and damping, which the
    setter does not know, and the collision reflex's thresholds (:mod:`~experiments.mujoco.reflex`;
    None: no reflex).
    """

    def __init__(
        self,
        robot: DualPanda,
        ball_world: BallWorld,
        dt: float,
        servo: ServoSettings | None = None,
        physics_step: float = PHYSICS_STEP,
        options: SimOptions | None = None,
        contact_step: float = CONTACT_STEP,
        rest_step: float = REST_STEP,
    ) -> None:
        self.substeps = _whole(dt, physics_step, "the control period dt", "physics steps")
        #: The physics step (s) and steps per servo period for each contact phase.
        self.steps = {
            ContactPhase.FREE: (float(physics_step), 1),
            ContactPhase.RESTING: (float(rest_step), _whole(physics_step, rest_step,
                                   "the physics step", "rest steps")),
            ContactPhase.IMPACT: (float(contact_step), _whole(physics_step, contact_step,
                                  "the physics step", "contact steps")),
        }  # fmt: skip
        self.dt = float(dt)
        self.physics_step = float(physics_step)
        self.robot = robot
        self.ball_world = ball_world
        self.options = options = options or SimOptions()
        servo = servo or ServoSettings()
        scaled = tuple(options.stiffness_scale * k for k in servo.stiffness)
        self.servo_settings = dataclasses.replace(servo, stiffness=scaled)
        self.contact: ContactParameters = calibrate_contact(
            ball_world.restitution, contact_step, ball_world.gravity
        )
        self.model, self.index = build_scene(
            robot, ball_world.gravity, self.contact,
            np.asarray(self.servo_settings.tau_max), physics_step, options.joints,
        )  # fmt: skip
        self.data = mujoco.MjData(self.model)
        thresholds = options.thresholds
        self.reflex_monitor = (
            None if thresholds is None else ReflexMonitor(self.model, self.index, thresholds)
        )
        self.tau_max = self.servo_settings.both_arms(self.servo_settings.tau_max)
        self.servo = JointImpedanceServo(
            self.servo_settings, self._inertia(robot.q_home), physics_step
        )
        self.time = 0.0
        self.contacts = BallContacts(self.model, self.index.ball_geom, self.index.paddle_geom,
                                     self.index.ball_qvel)  # fmt: skip
        #: While the ball touches the paddle: the touch so far.
        self._touch: _Touch | None = None
        #: The length of the last physics step (s): how old ``data.contact`` is.
        self._last_step = self.physics_step
        self._weld_rows = slice(0, 6)
        qpos, qvel = self.index.qpos, self.index.qvel
        if not (_contiguous(qpos) and _contiguous(qvel)):
            raise ScenarioError("the arm joints' coordinates must be contiguous in MuJoCo's qpos")
        self._qpos = slice(int(qpos[0]), int(qpos[0]) + len(qpos))
        self._qvel = slice(int(qvel[0]), int(qvel[0]) + len(qvel))
        if not _contiguous(self.index.motors):
            raise ScenarioError("the arms' motors must be contiguous in MuJoCo's actuators")
        self._views = self._buffer_views()
        self.reset(robot.q_home, BallState(np.array([0.0, 0.0, 3.0]), np.zeros(3)))

    def _buffer_views(self) -> tuple[NDArray[np.float64], ...]:
        """Views on MuJoCo's buffers (fixed for the data's life): q, dq, the actuator and the
        gravity-compensation joint forces of the arms, the ball's linear velocity, the arms'
        motor controls."""
        d, ball, motors = self.data, self.index.ball_qvel, self.index.motors
        return (
            d.qpos[self._qpos], d.qvel[self._qvel], d.qfrc_actuator[self._qvel],
            d.qfrc_gravcomp[self._qvel], d.qvel[ball : ball + 3],
            d.ctrl[int(motors[0]) : int(motors[0]) + len(motors)],
        )  # fmt: skip

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the views on MuJoCo's buffers (a view would be pickled as a copy
        that no longer follows the data): rebuilt on load."""
        state = self.__dict__.copy()
        del state["_views"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The pickled state (MuJoCo pickles its model and data), with the views rebuilt."""
        self.__dict__.update(state)
        self._views = self._buffer_views()

    def _inertia(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The joint-space inertia's diagonal at ``q`` (14,) (kg m^2)."""
        self.data.qpos[self.index.qpos] = q
        mujoco.mj_forward(self.model, self.data)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        return np.array(np.diag(full)[self.index.qvel])

    def reset(self, q: NDArray[np.float64], ball: BallState) -> None:
        """Start at rest at ``q`` (14,) rad with the ball ``ball``."""
        mujoco.mj_resetData(self.model, self.data)
        index = self.index
        self.data.qpos[index.qpos] = q
        self.data.qpos[index.ball_qpos : index.ball_qpos + 3] = ball.position
        self.data.qpos[index.ball_qpos + 3 : index.ball_qpos + 7] = (1.0, 0.0, 0.0, 0.0)
        self.data.qvel[index.ball_qvel : index.ball_qvel + 3] = ball.velocity
        mujoco.mj_forward(self.model, self.data)
        self._weld_rows = self._find_weld_rows()
        self.servo.reset(np.asarray(q, dtype=float))
        self.time = 0.0
        self._touch = None
        self._last_step = self.physics_step
        if self.reflex_monitor is not None:
            self.reflex_monitor.reset()

    def joint_positions(self) -> NDArray[np.float64]:
        """The measured joint positions (14,) rad, in the Pinocchio model's order."""
        return np.array(self.data.qpos[self.index.qpos])

    def desired_positions(self) -> NDArray[np.float64]:
        """The servo's joint setpoints ``q_d`` (14,) rad (a Panda's ``RobotState.q_d``)."""
        return np.array(self.servo.setpoint)

    def joint_velocities(self) -> NDArray[np.float64]:
        """The measured joint velocities (14,) rad/s."""
        return np.array(self.data.qvel[self.index.qvel])

    def desired_velocities(self) -> NDArray[np.float64]:
        """The servo's setpoint velocities ``dq_d`` (14,) rad/s (a Panda's ``RobotState.dq_d``)."""
        return np.array(self.servo.velocity)

    def joint_torques(self) -> NDArray[np.float64]:
        """The joints' torques (14,) N.m: the servo's and the gravity compensation, as applied
        (a Panda's ``RobotState.tau_J``)."""
        return np.array(self._views[2])

    def external_estimates(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The filtered external joint torques (14,) N.m and the hands' external wrenches from
        them (2, 6) N, N.m now (a Panda's ``tau_ext_hat_filtered`` and ``O_F_ext_hat_K``; see
        :mod:`~experiments.mujoco.reflex`)."""
        monitor = self.reflex_monitor
        if monitor is None:
            raise ScenarioError("this world has no reflex monitor: build it with thresholds")
        monitor.update_jacobians(self.data)
        torques = monitor.filtered.copy()
        return torques, monitor.wrenches(torques)

    def ball(self) -> BallState:
        """The ball's centre (m) and velocity (m/s) now."""
        i, v = self.index.ball_qpos, self.index.ball_qvel
        return BallState(self.data.qpos[i : i + 3], self.data.qvel[v : v + 3])

    def paddle_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The paddle's centre (m) and unit normal (its frame's x axis) now, (3,) each."""
        site = self.index.paddle_site
        return np.array(self.data.site_xpos[site]), np.array(self.data.site_xmat[site][[0, 3, 6]])

    def _paddle_velocity(self) -> NDArray[np.float64]:
        twist = np.zeros(6)
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.index.paddle_site, twist, 0
        )
        return twist[3:]

    def weld_wrench(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The weld's constraint force (N) and torque (N.m) now (``efc_force`` rows), (3,) each."""
        force = self.data.efc_force[self._weld_rows]
        return np.array(force[:3]), np.array(force[3:6])

    def _find_weld_rows(self) -> slice:
        """The weld's 6 ``efc`` rows: MuJoCo puts the equality constraints first, and the weld
        is the scene's only one."""
        d = self.data
        rows = np.nonzero(
            (d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
            & (d.efc_id[: d.nefc] == self.index.weld)
        )[0]
        if rows.tolist() != list(range(6)):
            raise ScenarioError(f"the weld's constraint rows are {rows.tolist()}, not 0-5")
        return slice(0, 6)

    def step(self, t: float, q_dot: NDArray[np.float64]) -> WorldStep:
        """Send ``q_dot`` (14,) rad/s for ``[t, t + dt)`` and advance one control period.

        Signals (per tick): ``joint_torque`` (14,) N.m at the period's end; ``torque_ratio``
        and ``torque_demand_ratio`` (14,), the period's largest |applied torque| / tau_max and
        |torque before the tau_max clamp| / tau_max (once per servo period); ``tracking_error`` (14,) rad, the servo's
        setpoint minus the measured q; ``weld_force`` (3,) N and ``weld_torque`` (3,) N.m;
        ``paddle_contact`` and ``other_contact`` (1,), the physics steps in which the ball
        touched the paddle, and anything else; ``physics_steps`` (1,), the physics steps taken,
        and ``extra_physics_steps`` (1,), those beyond one per servo period;
        ``coarse_contact`` (1,), those in which the ball touched something after a
        normal-size step or in one (0 unless
        :meth:`~experiments.mujoco.ball_contacts.BallContacts.phase` missed a contact);
        ``reflex_ratio`` (1,), the period's largest filtered external joint torque or hand wrench
        component over its collision threshold, read at the end of each servo period (NaN
        without a reflex). A reflex ends the period at the end of the servo period in which it
        is read (the step's ``reflex``).
        """
        m, d, servo = self.model, self.data, self.servo
        q, dq, actuator, gravity, ball_v, ctrl = self._views
        servo.set_command(q_dot)
        # the period's largest |torque| (N.m), applied and asked for
        applied, asked, scratch = np.zeros(14), np.zeros(14), np.empty(14)
        paddle_steps = other_steps = physics_steps = coarse_steps = 0
        impacts: list[Impact] = []
        monitor, reflex, reflex_ratio = self.reflex_monitor, None, np.zeros(1)
        if monitor is not None:
            monitor.update_jacobians(d)
        for period in range(self.substeps):
            ctrl[:] = servo.step(q, dq)  # held over the period's physics steps
            phase = self.contacts.phase(m, d, self._last_step + self.physics_step)
            h, steps = self.steps[phase]
            previous, m.opt.timestep, self._last_step = self._last_step, h, h
            for step in range(steps):
                before = ball_v.copy()
                mujoco.mj_step(m, d)
                self.time = t + period * self.physics_step + (step + 1) * h
                if step == 0:  # the torques, once per servo period (the same over it)
                    np.maximum(applied, np.abs(actuator, out=scratch), out=applied)
                    np.add(ctrl, gravity, out=scratch)
                    np.maximum(asked, np.abs(scratch, out=scratch), out=asked)
                touches = self.contacts.touches(d)
                on_paddle = touches.paddle_depth is not None
                if on_paddle or touches.elsewhere:
                    paddle_steps += on_paddle
                    other_steps += touches.elsewhere
                    coarse_steps += max(h, previous) >= self.physics_step  # this step or the entry
                previous = h
                impact = self._track_impact(touches, before, h)
                if impact is not None:
                    impacts.append(impact)
                if monitor is not None:
                    monitor.advance(d, h)
            physics_steps += steps
            if monitor is not None:  # once per servo period, as the Panda's 1 kHz loop
                reflex = monitor.check(self.time, reflex_ratio)
                if reflex is not None:
                    break
        applied /= self.tau_max
        asked /= self.tau_max
        force, moment = self.weld_wrench()
        signals = {
            "joint_torque": actuator.copy(),
            "torque_ratio": applied,
            "torque_demand_ratio": asked,
            "tracking_error": servo.tracking_error(q),
            "weld_force": force,
            "weld_torque": moment,
            "paddle_contact": np.array([paddle_steps], dtype=float),
            "other_contact": np.array([other_steps], dtype=float),
            "physics_steps": np.array([physics_steps], dtype=float),
            "extra_physics_steps": np.array([physics_steps - self.substeps], dtype=float),
            "coarse_contact": np.array([coarse_steps], dtype=float),
            "reflex_ratio": reflex_ratio if monitor is not None else np.full(1, np.nan),
        }
        return WorldStep(tuple(impacts), signals, reflex)

    def _track_impact(
        self, touches: Touches, velocity_before: NDArray[np.float64], step: float
    ) -> Impact | None:
        """Follow the ball-paddle contact over a physics step of ``step`` (s) whose start state
        had ``touches``; the impact when the ball has just separated."""
        depth, touch = touches.paddle_depth, self._touch
        if depth is not None:
            if touch is None:
                _, normal = self.paddle_pose()
                touch = self._touch = _Touch(velocity_before, normal, self._paddle_velocity())
            touch.duration += step
            touch.depth = max(touch.depth, depth)
            return None
        if touch is None:
            return None
        self._touch = None
        ball = self.ball()
        center, _ = self.paddle_pose()
        relative = ball.position - center
        normal = touch.normal
        offset = float(np.linalg.norm(relative - (relative @ normal) * normal))
        return Impact(
            self.time, ball.position, normal, touch.paddle_velocity, touch.velocity_before,
            ball.velocity, offset, touch.duration, touch.depth,
        )  # fmt: skip


def _whole(long: float, short: float, what: str, unit: str) -> int:
    """How many ``short`` (s) make ``long`` (s); a ScenarioError unless a whole number >= 1."""
    count = round(long / short)
    if count < 1 or not math.isclose(count * short, long, rel_tol=1e-9):
        raise ScenarioError(f"{what} = {long:g} s must be a whole number of {unit} of {short:g} s")
    return count


def _contiguous(addresses: NDArray[np.intp]) -> bool:
    return bool(np.all(np.diff(addresses) == 1))
