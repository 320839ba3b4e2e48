"""The resumable, checkpointed runner (experiments/setter/studies/sweep.py)."""

from __future__ import annotations

import pytest

from experiments.setter.errors import CheckpointError
from experiments.setter.studies.checkpoint import CheckpointOptions, read_rows, run_checkpointed


def square(job: int) -> dict[str, int]:
    """A job: its row."""
    return {"job": job, "square": job * job}


def _key(row: dict[str, object]) -> int:
    return int(row["job"])  # type: ignore[call-overload]


def test_rows_come_back_in_job_order_and_are_checkpointed(tmp_path):
    csv = tmp_path / "rows.csv"
    rows = run_checkpointed([3, 1, 2], [3, 1, 2], _key, csv, CheckpointOptions(1, progress=False),
                            square)  # fmt: skip
    assert [row["job"] for row in rows] == [3, 1, 2]
    assert sorted(int(row["square"]) for row in read_rows(csv)) == [1, 4, 9]


def test_resume_keeps_the_rows_and_runs_only_the_rest(tmp_path):
    csv = tmp_path / "rows.csv"
    run_checkpointed([1, 2], [1, 2], _key, csv, CheckpointOptions(1, progress=False), square)
    csv.write_text(csv.read_text().replace("4", "40"))  # a marked row: kept, not rerun
    options = CheckpointOptions(1, resume=True, progress=False)
    rows = run_checkpointed([1, 2, 3], [1, 2, 3], _key, csv, options, square)
    assert [int(row["square"]) for row in rows] == [1, 40, 9]


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("job,square\n1,1\n2\n", "rows.csv, line 3: 1 fields for 2 columns"),
        ("job,square\n1,1,7\n", "rows.csv, line 2: 3 fields for 2 columns"),
        ("job,square\nx,1\n", "rows.csv, line 2: not a row of this study (ValueError"),
        ("other,square\n1,1\n", "rows.csv, line 2: not a row of this study (KeyError"),
    ],
)
def test_a_corrupt_rows_file_is_named_with_its_line(tmp_path, text, needle):
    csv = tmp_path / "rows.csv"
    csv.write_text(text)
    with pytest.raises(CheckpointError, match="delete") as error:
        run_checkpointed([1], [1], _key, csv, CheckpointOptions(1, resume=True, progress=False),
                         square)  # fmt: skip
    assert needle in str(error.value)


def test_a_binary_file_is_not_a_rows_file(tmp_path):
    csv = tmp_path / "rows.csv"
    csv.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(CheckpointError, match="is not a rows file"):
        read_rows(csv, _key)


def interrupting(job: int) -> dict[str, int]:
    """A job run in a worker: jobs 2 and 15 send the study SIGINT (2, as Ctrl-C would) or
    SIGTERM (15), then hang."""
    import os
    import time

    if job in (2, 15):
        time.sleep(1.0)  # the study has job 1's row by then
        os.kill(os.getppid(), job)
        time.sleep(600)  # ended by the study, or this test hangs
    return square(job)


@pytest.mark.parametrize(("number", "name"), [(2, "SIGINT"), (15, "SIGTERM")])
def test_an_interrupted_study_keeps_its_rows_and_resumes(tmp_path, capsys, number, name):
    csv = tmp_path / "rows.csv"
    jobs = [1, number, 3]
    with pytest.raises(SystemExit) as exit_info:
        run_checkpointed(jobs, jobs, _key, csv, CheckpointOptions(1, progress=False), interrupting)
    assert exit_info.value.code == 128 + number
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith(f"interrupted by {name}: 1 finished rows kept in") and "other 2" in line
    assert [row["job"] for row in read_rows(csv, _key)] == [1]
    options = CheckpointOptions(1, resume=True, progress=False)
    rows = run_checkpointed(jobs, jobs, _key, csv, options, square)
    assert [row["square"] for row in rows] == [1, number * number, 9]
