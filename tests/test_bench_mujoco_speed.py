"""bench/mujoco_speed.py: bad input is one line and status 2; the two real-time factors of a
short rally are finite and positive."""

import math

import pytest

from bench.mujoco_speed import main, real_time_factors
from experiments.setter.studies.sweep import setter_models


@pytest.mark.parametrize("argv", [["--duration", "0"], ["--pairs", "0"], ["--seed", "-1"]])
def test_bad_arguments_are_one_line_and_status_2(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_a_short_mujoco_rally_has_a_wall_and_a_cpu_real_time_factor():
    wall, cpu = real_time_factors(1, "mujoco", 0.1, setter_models())
    assert math.isfinite(wall) and wall > 0 and math.isfinite(cpu) and cpu > 0
