"""Writing results atomically: a reader never sees a half-written file, even after an interrupt,
and nothing but a regular file is ever replaced."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from wbc.files import write_atomically

from .episode_log import EpisodeLog


def write_bytes_atomically(path: str | os.PathLike[str], payload: bytes) -> Path:
    """Write ``payload`` to ``path`` through a temporary file beside it and a rename
    (:func:`wbc.files.write_atomically`). A path naming a device, a FIFO, a socket or a folder
    (directly or through a symbolic link) is refused with :class:`wbc.OutputPathError` and left
    as it was; a link to a regular file is written through and stays a link."""
    return write_atomically(path, payload)


def json_safe(data: Any) -> Any:
    """``data`` with NaN and infinities replaced by None (strict JSON has no such numbers)."""
    if isinstance(data, float):
        return data if np.isfinite(data) else None
    if isinstance(data, np.floating):
        return json_safe(float(data))
    if isinstance(data, dict):
        return {key: json_safe(value) for key, value in data.items()}
    if isinstance(data, (list, tuple)):
        return [json_safe(value) for value in data]
    return data


def save_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Strict JSON (indented, keys in insertion order; NaN becomes null), written atomically."""
    text = json.dumps(json_safe(data), indent=2, allow_nan=False)
    return write_bytes_atomically(path, (text + "\n").encode())


def save_log_arrays(path: str | os.PathLike[str], log: EpisodeLog) -> Path:
    """Every time series of ``log`` in one compressed ``.npz``, written atomically."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **log.arrays)  # type: ignore[arg-type]  # numpy's stub: **kwargs
    return write_bytes_atomically(path, buffer.getvalue())
