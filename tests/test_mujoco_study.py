"""The study's command line: its jobs and its refusals (the episodes are tested elsewhere)."""

from __future__ import annotations

import pytest

from experiments import mujoco_study


def test_the_jobs_run_seed_major_in_both_worlds_and_levels():
    args = mujoco_study.build_parser().parse_args(["--throws", "2", "--seed-offset", "5"])
    jobs = mujoco_study.build_jobs(args)
    assert [(job.seed, job.level, job.sim) for job in jobs[:4]] == [
        (5, "exact", "kinematic"), (5, "exact", "mujoco"),
        (5, "3mm", "kinematic"), (5, "3mm", "mujoco"),
    ]  # fmt: skip
    assert len(jobs) == 8 and {job.duration for job in jobs} == {30.0}


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--throws", "0"], "must be >= 1"),
        (["--restitution", "0.01"], "reaches restitutions from"),
        (["--summary-only"], "--summary-only needs"),
    ],
)
def test_bad_input_is_one_line_and_status_2(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        mujoco_study.main([*argv, "--out", str(tmp_path / "study")])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1


def test_an_interrupted_report_throw_ends_the_study_with_its_status(tmp_path, monkeypatch, capsys):
    from experiments import mujoco_study, set_ball

    def interrupted(argv):
        print("interrupted by SIGINT at t = 1.000 s: braked to rest in 3 ticks; wrote x.json")
        return 130

    monkeypatch.setattr(set_ball, "main", interrupted)
    with pytest.raises(SystemExit) as exit_info:
        mujoco_study.run_report_throw("mujoco", 1.0, tmp_path / "report_mujoco.json")
    assert exit_info.value.code == 130
    line = capsys.readouterr().err.strip()
    assert line.startswith("interrupted by SIGINT") and "the report throw in mujoco" in line
