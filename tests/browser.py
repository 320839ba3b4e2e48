"""Headless Chromium screenshots for the tests marked ``browser``."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest


def find_chromium() -> str | None:
    """Path of Debian's chromium, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot(html: Path, png: Path, tmp_path: Path) -> None:
    """Render ``html`` offline in headless Chromium into ``png`` (skips without chromium)."""
    chromium = find_chromium()
    if chromium is None:
        pytest.skip("chromium is not installed (apt-get install chromium)")
    args = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]
    args += ["--disable-background-networking", "--disable-component-update", "--disable-sync"]
    args += ["--disable-quic", f"--user-data-dir={tmp_path / 'chromium'}"]
    args += ["--window-size=1024,768", "--virtual-time-budget=20000", f"--screenshot={png}"]
    result = subprocess.run([*args, html.resolve().as_uri()], capture_output=True, timeout=180)
    assert png.exists(), result.stderr.decode(errors="replace")[-3000:]


def load_rgb(png: Path) -> np.ndarray:
    """The screenshot as integer RGB (0-255), below meshcat's GUI bar."""
    import matplotlib.image

    return (matplotlib.image.imread(png)[30:, :, :3] * 255).astype(int)


def foreground(png: Path) -> np.ndarray:
    """Mask of the pixels that differ from the (vertical-ramp) background."""
    image = load_rgb(png)
    return np.abs(image - np.median(image, axis=1, keepdims=True)).max(axis=-1) > 40


class LiveBrowser:
    """Headless Chromium showing a live ``url``; :meth:`screenshot` over the DevTools protocol.

    The DevTools port listens on loopback only (Chromium's default). Use as a context manager:
    leaving it ends Chromium.
    """

    def __init__(self, url: str, profile: Path) -> None:
        chromium = find_chromium()
        if chromium is None:
            pytest.skip("chromium is not installed (apt-get install chromium)")
        args = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]
        args += ["--disable-background-networking", "--disable-component-update"]
        args += ["--disable-sync", "--disable-quic", f"--user-data-dir={profile}"]
        args += ["--window-size=1024,768", "--remote-debugging-port=0", url]
        self.profile = profile
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def _page_websocket(self, timeout: float = 30.0) -> str:
        """The DevTools websocket URL of the page (Chromium writes its port into the profile)."""
        import json
        import time
        import urllib.request

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                port = (self.profile / "DevToolsActivePort").read_text().split()[0]
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as f:
                    pages = [t for t in json.load(f) if t["type"] == "page"]
                if pages:
                    return str(pages[0]["webSocketDebuggerUrl"])
            except (OSError, IndexError, ValueError):
                pass
            time.sleep(0.2)
        raise AssertionError(f"no DevTools page within {timeout} s")

    def screenshot(self, png: Path) -> None:
        """Write what the page shows now into ``png``."""
        import asyncio
        import base64
        import json

        from tornado.websocket import websocket_connect

        async def capture() -> bytes:
            connection = await websocket_connect(self._page_websocket(), max_message_size=1 << 28)
            request = {"id": 1, "method": "Page.captureScreenshot", "params": {"format": "png"}}
            await connection.write_message(json.dumps(request))
            while True:
                message = await asyncio.wait_for(connection.read_message(), 60)
                if message is None:
                    raise AssertionError("DevTools closed the connection")
                reply = json.loads(message)
                if reply.get("id") == 1:
                    connection.close()
                    return base64.b64decode(reply["result"]["data"])

        png.write_bytes(asyncio.run(capture()))

    def __enter__(self) -> LiveBrowser:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)
