"""experiments/camera_impacts.py: bad input is one line and status 2; a short kinematic camera
rally writes its comparison, every world impact of the control ticks found within a millisecond."""

from __future__ import annotations

import json

import pytest

from experiments.camera_impacts import main


@pytest.mark.parametrize(
    "argv",
    [["--duration", "0"], ["--latency", "-0.01"], ["--drop", "1"], ["--world-restitution", "1.5"],
     ["--bounces", "0"], ["--sim", "franka"]],
    ids=lambda argv: argv[0],
)  # fmt: skip
def test_bad_arguments_are_one_line_and_status_2(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_a_short_rally_finds_every_impact_and_writes_its_comparison(tmp_path, capsys):
    assert main(["--duration", "3", "--bounces", "2", "--out", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "camera_impacts.json").read_text())
    assert result["world_impacts"] >= 3 and result["found_impacts"] == result["world_impacts"]
    assert result["unpaired_world"] == 0 and result["late"] == 0
    assert -1.0 < result["offset_ms"]["min"] <= result["offset_ms"]["max"] < 1.0
    assert result["restitution_estimate"] is not None
    assert "found_impacts" in capsys.readouterr().out
