"""experiments.setter.record.storage: strict JSON, atomic writes that refuse special files."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from experiments.setter.record.storage import json_safe, save_json, write_bytes_atomically
from wbc import OutputPathError


def test_json_is_strict_with_nan_as_null(tmp_path):
    path = save_json(tmp_path / "s.json", {"a": math.nan, "b": [np.float64(1.5), math.inf]})
    assert json.loads(path.read_text()) == {"a": None, "b": [1.5, None]}
    assert json_safe((1.0, -math.inf)) == [1.0, None]


def test_a_fifo_is_refused_and_left_as_it_was(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(OutputPathError, match="FIFO"):
        write_bytes_atomically(fifo, b"x")
    assert fifo.is_fifo()


def test_a_regular_file_is_replaced_whole(tmp_path):
    path = tmp_path / "out.bin"
    path.write_bytes(b"a longer old content")
    write_bytes_atomically(path, b"new")
    assert path.read_bytes() == b"new"
