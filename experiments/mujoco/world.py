"""The episode's world in MuJoCo: two Pandas with their dynamics, the welded paddle, a real bounce.

:class:`MujocoWorld` implements :class:`~experiments.setter.world.World`: each control period
the velocity command goes to the joint servo (:mod:`~experiments.mujoco.servo`), which computes
the joint torques at every physics step; MuJoCo integrates the arms, the weld and the ball, whose
contacts (:mod:`~experiments.mujoco.contact`) bounce it. The measured joint positions are
MuJoCo's. An :class:`~experiments.setter.world.Impact` is reported when the ball separates from
the paddle: its time, the ball's position and velocity then (where the free flight resumes),
the velocity before the first touch, the paddle's normal and its centre's velocity at that touch.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from experiments.setter.ball import BallState, BallWorld
from experiments.setter.errors import ScenarioError
from experiments.setter.world import Impact, WorldStep
from robots import DualPanda

from .contact import ContactParameters, calibrate_contact
from .options import SimOptions
from .reflex import ReflexMonitor
from .scene import PHYSICS_STEP, build_scene
from .servo import JointImpedanceServo, ServoSettings

#: The per-tick signals a step returns (see :meth:`MujocoWorld.step`).
SIGNALS = (
    "joint_torque", "torque_ratio", "torque_demand_ratio", "tracking_error", "weld_force",
    "weld_torque", "paddle_contact", "other_contact", "reflex_ratio",
)  # fmt: skip


class MujocoWorld:
    """The dual Panda and the ball in MuJoCo, advanced one control period ``dt`` (s) at a time
    in physics steps of ``physics_step`` (s; ``dt`` must be a whole number of them).

    ``ball_world`` gives gravity and the restitution (of the paddle, the table and the floor,
    calibrated at construction: :func:`~experiments.mujoco.contact.calibrate_contact`): the
    world's own, which the setter may model otherwise. ``servo``: the joint servo's settings
    (its stiffness times ``options.stiffness_scale``); ``options``: the arms' joint armature
    and damping, which the setter does not know, and the collision reflex's thresholds
    (:mod:`~experiments.mujoco.reflex`; None: no reflex).
    """

    def __init__(
        self,
        robot: DualPanda,
        ball_world: BallWorld,
        dt: float,
        servo: ServoSettings | None = None,
        physics_step: float = PHYSICS_STEP,
        options: SimOptions | None = None,
    ) -> None:
        substeps = round(dt / physics_step)
        if substeps < 1 or not math.isclose(substeps * physics_step, dt, rel_tol=1e-9):
            raise ScenarioError(
                f"the control period dt = {dt:g} s must be a whole number of physics steps of "
                f"{physics_step:g} s"
            )
        self.dt = float(dt)
        self.physics_step = float(physics_step)
        self.substeps = substeps
        self.robot = robot
        self.ball_world = ball_world
        self.options = options = options or SimOptions()
        servo = servo or ServoSettings()
        scaled = tuple(options.stiffness_scale * k for k in servo.stiffness)
        self.servo_settings = dataclasses.replace(servo, stiffness=scaled)
        self.contact: ContactParameters = calibrate_contact(
            ball_world.restitution, physics_step, ball_world.gravity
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
        #: While the ball touches the paddle: its velocity before, the normal, the paddle's.
        self._touch_state: tuple[NDArray[np.float64], ...] | None = None
        self._weld_rows = slice(0, 6)
        qpos, qvel = self.index.qpos, self.index.qvel
        if not (_contiguous(qpos) and _contiguous(qvel)):
            raise ScenarioError("the arm joints' coordinates must be contiguous in MuJoCo's qpos")
        self._qpos = slice(int(qpos[0]), int(qpos[0]) + len(qpos))
        self._qvel = slice(int(qvel[0]), int(qvel[0]) + len(qvel))
        d, ball = self.data, self.index.ball_qvel
        #: Views on MuJoCo's buffers (fixed for the data's life): q, dq, the actuator and the
        #: gravity-compensation joint forces of the arms, the ball's linear velocity, the arms'
        #: motor controls.
        motors = self.index.motors
        if not _contiguous(motors):
            raise ScenarioError("the arms' motors must be contiguous in MuJoCo's actuators")
        self._views = (
            d.qpos[self._qpos], d.qvel[self._qvel], d.qfrc_actuator[self._qvel],
            d.qfrc_gravcomp[self._qvel], d.qvel[ball : ball + 3],
            d.ctrl[int(motors[0]) : int(motors[0]) + len(motors)],
        )  # fmt: skip
        self.reset(robot.q_home, BallState(np.array([0.0, 0.0, 3.0]), np.zeros(3)))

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
        self._touch_state = None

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
        """The external joint torques (14,) N.m and the hands' external wrenches (2, 6) N, N.m
        now (a Panda's ``tau_ext_hat_filtered`` and ``O_F_ext_hat_K``; see
        :mod:`~experiments.mujoco.reflex`)."""
        monitor = self.reflex_monitor
        if monitor is None:
            raise ScenarioError("this world has no reflex monitor: build it with thresholds")
        monitor.update_jacobians(self.data)
        torques = monitor.external_torques(self.data)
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

    def _ball_contacts(self) -> tuple[bool, bool]:
        """Whether the ball touches the paddle, and anything else, now."""
        n = self.data.ncon
        if n == 0:
            return False, False
        geoms = self.data.contact.geom[:n]
        ball = np.any(geoms == self.index.ball_geom, axis=1)
        paddle = np.any(geoms == self.index.paddle_geom, axis=1)
        return bool(np.any(ball & paddle)), bool(np.any(ball & ~paddle))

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
        |torque before the tau_max clamp| / tau_max; ``tracking_error`` (14,) rad, the servo's
        setpoint minus the measured q; ``weld_force`` (3,) N and ``weld_torque`` (3,) N.m;
        ``paddle_contact`` and ``other_contact`` (1,), the physics steps in which the ball
        touched the paddle, and anything else; ``reflex_ratio`` (1,), the period's largest
        |external joint torque or hand wrench component| / its collision threshold (NaN
        without a reflex). A reflex ends the period at once (the step's ``reflex``).
        """
        m, d, servo = self.model, self.data, self.servo
        q, dq, actuator, gravity, ball_v, ctrl = self._views
        servo.set_command(q_dot)
        applied = np.zeros(14)  # the period's largest |torque| (N.m), applied and asked for
        asked = np.zeros(14)
        scratch = np.empty(14)
        touches = np.zeros(2)
        impacts: list[Impact] = []
        monitor, reflex, reflex_ratio = self.reflex_monitor, None, np.zeros(1)
        if monitor is not None:
            monitor.update_jacobians(d)
        for step in range(self.substeps):
            torque = servo.step(q, dq)
            ctrl[:] = torque
            before = ball_v.copy()
            mujoco.mj_step(m, d)
            self.time = t + (step + 1) * self.physics_step
            np.maximum(applied, np.abs(actuator, out=scratch), out=applied)
            np.add(torque, gravity, out=scratch)
            np.maximum(asked, np.abs(scratch, out=scratch), out=asked)
            on_paddle, elsewhere = (False, False) if d.ncon == 0 else self._ball_contacts()
            touches += (on_paddle, elsewhere)
            impact = self._track_impact(on_paddle, before)
            if impact is not None:
                impacts.append(impact)
            if monitor is not None:
                reflex = monitor.check(d, self.time, reflex_ratio)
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
            "paddle_contact": touches[:1],
            "other_contact": touches[1:],
            "reflex_ratio": reflex_ratio if monitor is not None else np.full(1, np.nan),
        }
        return WorldStep(tuple(impacts), signals, reflex)

    def _track_impact(self, on_paddle: bool, velocity_before: NDArray[np.float64]) -> Impact | None:
        """Follow the ball-paddle contact; the impact when the ball has just separated."""
        if on_paddle and self._touch_state is None:
            _, normal = self.paddle_pose()
            self._touch_state = (velocity_before, normal, self._paddle_velocity())
            return None
        if on_paddle or self._touch_state is None:
            return None
        velocity_before, normal, paddle_velocity = self._touch_state
        self._touch_state = None
        ball = self.ball()
        center, _ = self.paddle_pose()
        relative = ball.position - center
        offset = float(np.linalg.norm(relative - (relative @ normal) * normal))
        return Impact(
            self.time, ball.position, normal, paddle_velocity, velocity_before, ball.velocity,
            offset,
        )  # fmt: skip


def _contiguous(addresses: NDArray[np.intp]) -> bool:
    return bool(np.all(np.diff(addresses) == 1))
