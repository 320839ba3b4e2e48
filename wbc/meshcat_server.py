"""A meshcat server that listens on loopback only, run as ``python -m wbc.meshcat_server``.

Also the plumbing that :mod:`wbc.viewer` builds on: :func:`launch` (start it as a subprocess with a
timeout), :func:`connect` (a client whose requests time out) and :func:`ordered_replay_html`.

meshcat's own ``meshcat.servers.zmqserver`` binds its web server to every interface (0.0.0.0)
whatever URL it prints. This module reuses meshcat's :class:`ZMQWebSocketBridge` (scene tree,
websocket forwarding, ``static_html`` page generation) but binds both the HTTP/websocket socket and
the ZeroMQ REP socket to ``--host`` (127.0.0.1 by default; non-loopback hosts are refused).

On start it prints two lines to stdout, ``zmq_url=tcp://127.0.0.1:P`` and
``web_url=http://127.0.0.1:Q/static/``, then sends all further output to stderr. Port 0 (the
default) lets the OS pick a free port. The server exits by itself when its parent process dies.
"""

from __future__ import annotations

import argparse
import base64
import ipaddress
import json
import logging
import os
import re
import selectors
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import IO, Any

from .exceptions import InvalidArgumentError, ViewerError

logger = logging.getLogger(__name__)

LOOPBACK_NAMES = ("localhost",)


def is_loopback(host: str) -> bool:
    """Return True when ``host`` is a loopback IP address (127.0.0.0/8, ::1) or ``localhost``."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass
class ServerProcess:
    """A running ``wbc.meshcat_server`` subprocess (see :func:`launch`)."""

    proc: subprocess.Popen[bytes]
    zmq_url: str
    web_url: str
    log: IO[bytes] = field(repr=False)

    def exit_code(self) -> int | None:
        """Return the exit code, or None while the process runs."""
        return self.proc.poll()

    def log_tail(self, max_chars: int = 2000) -> str:
        """Return the end of the server's stderr (for error messages)."""
        self.log.seek(0)
        return self.log.read().decode("utf-8", "replace")[-max_chars:].strip()

    def stop(self, timeout: float = 3.0, close_log: bool = True) -> None:
        """Terminate (then kill) the process and wait for it; idempotent."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        if close_log:
            self.log.close()


def _port(port: int | None, name: str) -> int:
    if port is None:
        return 0
    if not 0 <= int(port) <= 65535:
        raise InvalidArgumentError(
            f"{name} must be in [0, 65535] (None: any free port), got {port}"
        )
    return int(port)


def launch(
    host: str = "127.0.0.1",
    port: int | None = None,
    zmq_port: int | None = None,
    timeout: float = 10.0,
) -> ServerProcess:
    """Start the loopback server as a subprocess and wait (at most ``timeout`` s) for its URLs.

    ``port`` (HTTP/websocket) and ``zmq_port``: None (or 0) picks a free port.

    Raises :class:`InvalidArgumentError` when ``host`` is not loopback, and :class:`ViewerError`
    when the server exits or prints nothing within ``timeout`` (the process is killed then; the
    message includes its stderr).
    """
    if not is_loopback(host):
        raise InvalidArgumentError(f"the meshcat server only listens on loopback, not {host!r}")
    package_root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (package_root, env.get("PYTHONPATH")) if p)
    cmd = [sys.executable, "-u", "-m", "wbc.meshcat_server", "--host", host]
    cmd += ["--port", str(_port(port, "port")), "--zmq-port", str(_port(zmq_port, "zmq_port"))]
    cmd += ["--parent-pid", str(os.getpid())]
    log = tempfile.TemporaryFile(prefix="wbc-meshcat-")  # noqa: SIM115 (owned by ServerProcess)
    proc = subprocess.Popen(
        cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=log, env=env,
        start_new_session=True,
    )  # fmt: skip
    server = ServerProcess(proc, "", "", log)
    stdout = proc.stdout
    if stdout is None:  # cannot happen with stdout=PIPE; narrows the type
        raise ViewerError("no stdout pipe to the meshcat server")
    deadline, buf = time.monotonic() + timeout, b""
    with selectors.DefaultSelector() as sel:
        sel.register(stdout, selectors.EVENT_READ)
        while buf.count(b"\n") < 2:
            remaining = deadline - time.monotonic()
            chunk = os.read(stdout.fileno(), 4096) if sel.select(max(remaining, 0)) else None
            if chunk == b"" or remaining <= 0:
                reason = f"did not start within {timeout:g} s" if chunk is None else "exited"
                server.stop(close_log=False)
                tail = server.log_tail()
                server.log.close()
                raise ViewerError(
                    f"the meshcat server {reason} (exit code {proc.returncode}); "
                    f"command: {' '.join(cmd)}; stderr:\n{tail}"
                )
            buf += chunk or b""
    lines = dict(line.split("=", 1) for line in buf.decode().splitlines() if "=" in line)
    if "zmq_url" not in lines or "web_url" not in lines:
        server.stop()
        raise ViewerError(f"unexpected output from the meshcat server: {buf!r}")
    server.zmq_url, server.web_url = lines["zmq_url"], lines["web_url"]
    return server


def connect(server: ServerProcess, timeout: float) -> tuple[Any, Any]:
    """Return ``(meshcat.Visualizer, zmq.Context)`` talking to ``server``.

    Every request fails with ``zmq.Again`` after ``timeout`` s instead of blocking forever. The
    window is built without ``ViewerWindow.__init__``, whose handshake has no timeout (and prints).
    The caller closes ``visualizer.window.zmq_socket`` and terminates the context.
    """
    import meshcat
    import zmq
    from meshcat.visualizer import ViewerWindow

    context = zmq.Context()
    socket = context.socket(zmq.REQ)
    for option in (zmq.RCVTIMEO, zmq.SNDTIMEO):
        socket.setsockopt(option, max(1, int(timeout * 1000)))
    socket.setsockopt(zmq.LINGER, 0)
    socket.connect(server.zmq_url)
    window = ViewerWindow.__new__(ViewerWindow)
    window.server_proc, window.zmq_socket = None, socket
    window.zmq_url, window.web_url = server.zmq_url, server.web_url
    return meshcat.Visualizer(window=window), context


_COMMAND = re.compile(
    r'fetch\("(data:application/octet-binary;base64,[A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)


def ordered_replay_html(html: str) -> str:
    """Fix meshcat's ``static_html()`` page so that its animation binds to the final objects.

    meshcat stores the animation on the scene root, so the page replays ``set_animation`` first,
    before the meshes exist, and each command runs in an unordered ``fetch`` promise: the
    animation then drives placeholder objects. This rewrites the commands into one sequential
    loop with ``set_animation`` last. A page in an unknown format is returned unchanged (with a
    warning).
    """
    commands = list(_COMMAND.finditer(html))
    if not commands:
        logger.warning("unknown meshcat static_html() format: the replay may not animate")
        return html

    def is_animation(url: str) -> bool:
        head = base64.b64decode(url.split(",", 1)[1][:64])  # msgpack {"type": ..., ...} first
        return b"set_animation" in head

    urls = [m.group(1) for m in commands]
    urls.sort(key=is_animation)  # stable: everything else keeps the server's order
    loader = (
        "(async () => { for (const url of " + json.dumps(urls) + ") {"
        " const buffer = await (await fetch(url)).arrayBuffer();"
        " viewer.handle_command_bytearray(new Uint8Array(buffer)); } })();"
    )
    first, last = commands[0].start(), commands[-1].end()
    between = _COMMAND.sub("", html[first:last])
    return html[:first] + loader + between + html[last:]


def write_atomically(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file in the same folder + rename."""
    path = os.path.abspath(path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"  # mode "x": umask-respecting perms
    try:
        with open(tmp, "x", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _make_bridge(host: str, web_port: int, zmq_port: int) -> Any:
    """Build a meshcat ``ZMQWebSocketBridge`` bound to ``host`` only; return it."""
    import tornado.httpserver
    import tornado.ioloop
    import tornado.netutil
    import zmq
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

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

    bridge = _make_bridge(args.host, args.port, args.zmq_port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    sys.stdout = sys.stderr  # meshcat prints diagnostics; keep the parent's stdout pipe quiet

    if args.parent_pid is not None:
        parent = args.parent_pid

        def check_parent() -> None:
            if os.getppid() != parent:
                print("meshcat_server: parent process is gone, exiting", file=sys.stderr)
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, 500.0).start()
    bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
