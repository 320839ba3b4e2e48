"""The meshcat server itself, loopback only: what ``python -m wbc.viz`` runs in a subprocess.

meshcat's own ``meshcat.servers.zmqserver`` binds its web server to every interface (0.0.0.0)
whatever URL it prints. This module reuses meshcat's :class:`ZMQWebSocketBridge` (scene tree,
websocket forwarding, ``static_html`` page generation) but binds both the HTTP/websocket socket and
the ZeroMQ REP socket to ``--host`` (127.0.0.1 by default; non-loopback hosts are refused).

It adds one request, :data:`~wbc.viz.server.CLIENTS_REQUEST`, answered at once with the JSON
``{"connected": n, "drawn": m}``: ``n`` browsers have the page's websocket open, ``m`` of them
have drawn the whole scene. A browser gets the scene tree when its websocket opens and handles
messages in order, so the request also asks every connected browser that has not drawn yet for
a ``capture_image`` (it renders and answers): its answer proves the scene before it was drawn.

On start it prints two lines to stdout, ``zmq_url=tcp://127.0.0.1:P`` and
``web_url=http://127.0.0.1:Q/static/``, then sends all further output to stderr. Port 0 (the
default) lets the OS pick a free port. The server exits by itself when its parent process dies.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import deque
from collections.abc import Sequence
from typing import Any

from .server import CLIENTS_REQUEST, is_loopback


def make_bridge(host: str, web_port: int, zmq_port: int) -> Any:
    """Build a meshcat ``ZMQWebSocketBridge`` bound to ``host`` only (ports: 0 = any free)."""
    import tornado.httpserver
    import tornado.ioloop
    import tornado.netutil
    import tornado.web
    import umsgpack
    import zmq
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import (
        VIEWER_HTML,
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        WebSocketHandler,
        ZMQWebSocketBridge,
    )

    capture = umsgpack.packb({"type": "capture_image"})

    class TrackedWebSocket(WebSocketHandler):
        """A browser's websocket that knows whether the browser has drawn the scene."""

        def open(self) -> None:
            self.drawn = False
            self.pending: deque[str] = deque()  # "ping" (ours) or "image" (meshcat's get_image)
            super().open()

        def on_message(self, message: Any) -> None:
            if self.pending and self.pending.popleft() == "ping":
                self.drawn = True  # the answer to our capture request: the scene is drawn
                return
            super().on_message(message)

    class LoopbackBridge(ZMQWebSocketBridge):
        """meshcat's bridge, with every socket bound to ``host`` (parent ``__init__`` skipped)."""

        def __init__(self) -> None:
            self.host = host
            self.websocket_pool: set[Any] = set()
            self.app = self.make_app()
            self.ioloop = tornado.ioloop.IOLoop.current()
            self.context = zmq.Context()
            zmq_host = f"[{host}]" if ":" in host else host
            port = "*" if zmq_port == 0 else str(zmq_port)
            self.zmq_socket, self.zmq_stream, _ = self.setup_zmq(f"tcp://{zmq_host}:{port}")
            self.zmq_url = self.zmq_socket.getsockopt_string(zmq.LAST_ENDPOINT)
            sockets = tornado.netutil.bind_sockets(web_port, address=host)
            self.http_server = tornado.httpserver.HTTPServer(self.app)
            self.http_server.add_sockets(sockets)
            self.fileserver_port = sockets[0].getsockname()[1]
            self.web_url = f"http://{zmq_host}:{self.fileserver_port}/static/"
            self.tree = SceneTree()

        def make_app(self) -> Any:
            static = {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}
            return tornado.web.Application(
                [
                    (r"/static/(.*)", StaticFileHandlerNoCache, static),
                    (r"/", TrackedWebSocket, {"bridge": self}),
                ]
            )

        def handle_zmq(self, frames: list[bytes]) -> None:
            if frames[0] != CLIENTS_REQUEST:
                super().handle_zmq(frames)
                return
            for websocket in self.websocket_pool:
                if not websocket.drawn and "ping" not in websocket.pending:
                    websocket.pending.append("ping")
                    websocket.write_message(capture, binary=True)
            drawn = sum(websocket.drawn for websocket in self.websocket_pool)
            status = {"connected": len(self.websocket_pool), "drawn": drawn}
            self.zmq_socket.send(json.dumps(status).encode())

        def forward_to_websockets(self, frames: list[bytes]) -> None:
            if frames[0] == b"capture_image":  # meshcat's own get_image(): not our ping
                for websocket in self.websocket_pool:
                    websocket.pending.append("image")
            super().forward_to_websockets(frames)

    return LoopbackBridge()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the loopback meshcat server until killed (or until the parent process exits)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1", help="loopback address to bind")
    parser.add_argument("--port", type=int, default=0, help="HTTP/websocket port (0: any free)")
    parser.add_argument("--zmq-port", type=int, default=0, help="ZeroMQ port (0: any free)")
    parser.add_argument("--parent-pid", type=int, default=None, help="exit when this pid is gone")
    args = parser.parse_args(argv)
    if not is_loopback(args.host):
        parser.error(f"--host must be a loopback address, got {args.host!r}")

    import tornado.ioloop

    bridge = make_bridge(args.host, args.port, args.zmq_port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    sys.stdout = sys.stderr  # meshcat prints diagnostics; keep the parent's stdout pipe quiet

    if args.parent_pid is not None:
        parent = args.parent_pid

        def check_parent() -> None:
            if os.getppid() != parent:
                print("wbc.viz: parent process is gone, exiting", file=sys.stderr)
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, 500.0).start()
    bridge.run()
    return 0
