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
