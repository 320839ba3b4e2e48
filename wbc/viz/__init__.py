"""Visualisation: a loopback-only meshcat viewer, its server, and a real-time pacer.

:class:`MeshcatViewer` shows a Pinocchio robot and primitives live, records one animation and
writes an offline HTML replay; its server (:mod:`wbc.viz.server`, run as ``python -m wbc.viz``)
listens on 127.0.0.1 only. :class:`RealTimePacer` runs a simulation loop at a multiple of real
time. Failures are :class:`wbc.ViewerError`.
"""

from .pacing import RealTimePacer
from .poses import Pose, as_matrix
from .server import ClientStatus, ServerProcess, is_loopback, launch
from .viewer import MeshcatViewer

__all__ = [
    "ClientStatus",
    "MeshcatViewer",
    "Pose",
    "RealTimePacer",
    "ServerProcess",
    "as_matrix",
    "is_loopback",
    "launch",
]
