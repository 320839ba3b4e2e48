"""The setter's meshcat scene: robot, table and paddle (from the model), ball, plan markers.

Used as an episode observer: live streaming at real time, and/or recording one animation for
an offline HTML replay.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from experiments.setter.act.setter import BallSetter
from experiments.setter.physics.ball import BallState
from robots import DualPanda
from wbc import InvalidArgumentError, ViewerError
from wbc.viz import MeshcatViewer, RealTimePacer

logger = logging.getLogger(__name__)

BALL_RADIUS = 0.03  # display only: the ball is a point in the simulation (as in the report)
LIVE_FPS = 30.0
#: Markers of the achieved apexes in a rally (the oldest is reused once all are placed).
APEX_MARKERS = 12
# Both arms, the paddle and the ball's first approach fill most of a landscape page (m, world).
CAMERA_POSITION = (1.15, -0.64, 2.2)
CAMERA_TARGET = (0.05, 0.0, 1.45)


def transform_z_to_direction(origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """4x4 placement whose z axis is the unit ``direction`` and whose origin is ``origin``."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    transform = np.eye(4)
    transform[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    transform[:3, 3] = origin
    return transform


def translation(point: np.ndarray) -> np.ndarray:
    """4x4 pure translation."""
    transform = np.eye(4)
    transform[:3, 3] = point
    return transform


class SetterScene:
    """A viewer observer: ``scene(t, setter, ball)`` after every tick.

    ``live`` streams at ``rate`` times real time (``LIVE_FPS`` frames per simulated second);
    ``record`` keeps one animation at ``fps`` for :meth:`save_replay`. If the viewer's server dies or stops
    answering mid-episode, the scene logs one warning and goes quiet (``failure`` says why): the
    episode goes on without it.
    """

    def __init__(
        self,
        robot: DualPanda,
        live: bool,
        record: bool,
        fps: float = 30.0,
        request_timeout: float = 10.0,
        rate: float = 1.0,
        apexes: bool = False,
    ) -> None:
        self.viewer = MeshcatViewer(
            robot.model, robot.visual_model, request_timeout=request_timeout
        )
        self.live = live
        self.record = record
        self.viewer.add_sphere("ball", BALL_RADIUS, (1.0, 0.55, 0.0, 1.0))
        self.viewer.add_marker("impact", np.zeros(3), radius=0.015, rgba=(0.1, 0.8, 0.2, 0.8))
        self.viewer.add_arrow("desired_normal", 0.25, rgba=(0.1, 0.4, 1.0, 1.0))
        self.apexes = apexes
        self._apex_poses: dict[str, np.ndarray] = {}
        self._last_vz = 0.0
        if apexes:  # the target apex (blue) and the achieved ones (red), parked below the floor
            self.viewer.add_marker("apex_target", (0, 0, -1), radius=0.02, rgba=(0.1, 0.3, 1, 0.6))
            for index in range(APEX_MARKERS):
                self.viewer.add_marker(f"apex_{index}", (0, 0, -1), 0.012, (0.9, 0.1, 0.1, 0.9))
            self._apex_poses = {name: translation(np.array([0.0, 0.0, -1.0]))
                                for name in ["apex_target", *(f"apex_{i}" for i in range(APEX_MARKERS))]}  # fmt: skip
            self._apex_count = 0
        self.viewer.set_camera(position=CAMERA_POSITION, target=CAMERA_TARGET)
        self.viewer.display(robot.q_home)
        self.failure: str | None = None
        self._pacer = RealTimePacer(rate)
        self._next_live = 0.0
        if record:
            self.viewer.start_recording(fps)

    def wait_for_watcher(self, browser_timeout: float | None = None, delay: float = 0.0) -> None:
        """Before the episode: wait for a browser to draw the scene, then ``delay`` more seconds.

        ``browser_timeout`` (s; None: do not wait) bounds the wait; raises
        :class:`~wbc.ViewerError` when no browser has drawn the scene by then.
        """
        if delay < 0 or not np.isfinite(delay):
            raise InvalidArgumentError(f"the start delay must be >= 0 s, got {delay}")
        if browser_timeout is not None:
            start = time.monotonic()
            if not self.viewer.wait_for_client(browser_timeout):
                raise ViewerError(
                    f"no browser opened {self.url} within {browser_timeout:g} s "
                    "(open it, or give --wait-for-browser more seconds)"
                )
            logger.info("a browser drew the scene after %.1f s", time.monotonic() - start)
        time.sleep(delay)

    def keep_open(self) -> int:
        """After the episode: keep the page served until SIGINT/SIGTERM; return the signal."""
        return self.viewer.serve_forever()

    @property
    def url(self) -> str:
        """The page to open in a browser."""
        return self.viewer.url

    def _poses(self, setter: BallSetter, ball: BallState) -> dict[str, np.ndarray]:
        plan = setter.active_plan
        target = setter.position.target_position if plan is None else plan.plan.point
        normal = setter.normal.target_normal
        poses = {
            "ball": translation(ball.position),
            "impact": translation(target),
            "desired_normal": transform_z_to_direction(target, normal),
        }
        if self.apexes:
            poses.update(self._apex_poses)
        return poses

    def _update_apexes(self, setter: BallSetter, ball: BallState) -> None:
        """The target apex of the active plan; a marker where the true ball turned down."""
        apex_target = (
            getattr(setter.active_plan.plan, "apex_target", None) if setter.active_plan else None
        )
        if apex_target is not None:
            self._apex_poses["apex_target"] = translation(apex_target)
        vz = float(ball.velocity[2])
        if self._last_vz > 0.0 >= vz:
            name = f"apex_{self._apex_count % APEX_MARKERS}"
            self._apex_poses[name] = translation(ball.position)
            self._apex_count += 1
        self._last_vz = vz

    def __call__(self, t: float, setter: BallSetter, ball: BallState) -> None:
        if self.failure is not None:
            return
        try:
            self._show(t, setter, ball)
        except ViewerError as error:
            self.failure = str(error)
            logger.warning("viewer stopped, the episode goes on without it: %s", error)

    def _show(self, t: float, setter: BallSetter, ball: BallState) -> None:
        if self.apexes:  # every tick: an apex is where the ball's vz turns down
            self._update_apexes(setter, ball)
        if self.record and self.viewer.frame_due(t):  # ~1 tick in 17 at 500 Hz and 30 fps
            self.viewer.record_frame(t, setter.config.q, self._poses(setter, ball))
        if self.live and t >= self._next_live:
            self.viewer.display(setter.config.q)
            for name, pose in self._poses(setter, ball).items():
                self.viewer.set_transform(name, pose)
            self._next_live = t + 1.0 / LIVE_FPS
            self._pacer.wait(t)

    def save_replay(self, path: str) -> None:
        """Write the recorded animation as one self-contained HTML page.

        Raises :class:`~wbc.ViewerError` when the viewer failed during the episode.
        """
        if self.failure is not None:
            raise ViewerError(
                f"no replay written: the viewer failed during the episode ({self.failure})"
            )
        self.viewer.save_replay_html(path)

    def close(self) -> None:
        """Stop the viewer's server."""
        self.viewer.close()
