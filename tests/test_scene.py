"""The setter's meshcat scene: a dying viewer never stops the episode."""

from __future__ import annotations

import logging
import os
import signal

import pytest

from experiments.setter.episode import run_episode
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.record.scene import SetterScene, transform_z_to_direction
from wbc import ViewerError


def test_transform_z_to_direction_is_a_rotation():
    import numpy as np

    for direction in ([0, 0, 1], [1, 0, 0], [0.3, -0.2, 0.9]):
        transform = transform_z_to_direction(np.array([1.0, 2.0, 3.0]), np.array(direction, float))
        rotation = transform[:3, :3]
        np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(rotation), 1.0)
        np.testing.assert_allclose(rotation[:, 2], np.array(direction) / np.linalg.norm(direction))


@pytest.mark.viewer
def test_killed_viewer_server_does_not_stop_the_episode(dual_panda, caplog):
    scene = SetterScene(dual_panda, live=False, record=True, request_timeout=2.0, rate=1000.0)
    killed = False

    def observer(t, setter, ball):
        nonlocal killed
        if t > 0.2 and not killed:
            os.kill(scene.viewer.server_pid, signal.SIGKILL)
            killed = True
        scene(t, setter, ball)

    try:
        with caplog.at_level(logging.WARNING):
            # recording sends nothing until the end: force a request every tick by going live
            scene.live = True  # at 1000 x real time: do not wait
            log = run_episode(dual_panda, make_throw("report"), duration=0.5, observer=observer)
        assert log.ticks == 250
        assert scene.failure is not None
        assert "viewer stopped" in caplog.text
        with pytest.raises(ViewerError, match="no replay written"):
            scene.save_replay("/tmp/never-written.html")
    finally:
        scene.close()
