"""Every experiment's command line: a bad flag or an unwritable output exits 2 with one line on
stderr before anything runs; ``--help`` documents every option with its default; the default
outputs are untracked."""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from experiments.setter.act.setter import SETTER_SOLVERS

MODULES = [
    "set_ball",
    "task_ordering",
    "posture",
    "monte_carlo",
    "edge_scan",
    "soak",
    "make_report",
]
STUDIES = ["task_ordering", "posture", "monte_carlo", "edge_scan", "soak"]


@pytest.mark.parametrize("module", MODULES)
def test_bad_flag_exits_2_with_one_line(module):
    result = subprocess.run(
        [sys.executable, "-m", f"experiments.{module}", "--no-such-flag"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert lines == [
        f"python -m experiments.{module}: error: unrecognized arguments: --no-such-flag"
    ]
    assert result.stdout == ""


def _parser(module: str) -> argparse.ArgumentParser:
    return importlib.import_module(f"experiments.{module}").build_parser()


@pytest.mark.parametrize("module", MODULES)
def test_help_has_a_plain_description_and_documents_every_option(module):
    parser = _parser(module)
    assert (
        parser.description
        and "``" not in parser.description
        and ":func:" not in (parser.description)
    )
    for action in parser._actions:
        assert action.help, f"{module}: {action.option_strings} has no help"
    assert issubclass(parser.formatter_class, argparse.ArgumentDefaultsHelpFormatter)


def test_set_ball_help_shows_the_defaults():
    text = " ".join(_parser("set_ball").format_help().split())
    assert "simulated seconds (default: 20.0)" in text
    assert "(default: report)" in text and "(default: qp)" in text


@pytest.mark.parametrize("module", ["soak", "task_ordering", "posture", "monte_carlo"])
def test_every_setter_solver_is_offered(module):
    option = "--solver" if module == "soak" else "--solvers"
    action = next(a for a in _parser(module)._actions if option in a.option_strings)
    assert tuple(action.choices) == tuple(SETTER_SOLVERS)


@pytest.mark.parametrize("module", [*STUDIES, "make_report"])
def test_default_outputs_are_untracked(module):
    option = "--results" if module == "make_report" else "--out"
    action = next(a for a in _parser(module)._actions if option in a.option_strings)
    assert Path(action.default).parts[0] == "out"  # gitignored


def _never(*args: Any, **kwargs: Any) -> Any:
    raise AssertionError("ran before checking its arguments")


@pytest.fixture
def nothing_runs(monkeypatch):
    """Every study's work functions fail the test if called."""
    for module in STUDIES:
        loaded = importlib.import_module(f"experiments.{module}")
        for name in ("run_checkpointed", "run_sweep", "run_study", "scan", "build_jobs"):
            if hasattr(loaded, name):
                monkeypatch.setattr(loaded, name, _never)
    monkeypatch.setattr("experiments.make_report.build", _never)


def _exits_2_with_one_line(main, argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert captured.out == ""
    return lines[0]


@pytest.mark.parametrize("module", [*STUDIES, "make_report"])
@pytest.mark.parametrize("kind", ["parent-is-a-file", "out-is-a-file", "under-proc"])
def test_unwritable_out_exits_2_before_running(module, kind, tmp_path, capsys, nothing_runs):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    out = {"parent-is-a-file": blocker / "sub", "out-is-a-file": blocker}.get(kind)
    out = Path("/proc/nope") if out is None else out  # os.access says yes here to root
    option = "--results" if module == "make_report" else "--out"
    main = importlib.import_module(f"experiments.{module}").main
    line = _exits_2_with_one_line(main, [option, str(out)], capsys)
    assert line.startswith(f"python -m experiments.{module}: error: {option}: ")
    assert str(blocker if kind != "under-proc" else "/proc") in line


#: The issue's commands: each must give one line and exit 2 within seconds, before simulating.
ISSUE_COMMANDS = [
    (["--json", "/proc/nope/s.json", "--duration", "1"], "/proc does not accept new files"),
    (["--json", "/proc/version"], "/proc does not accept new files"),
    (["--html", "/sys/x.html"], "/sys does not accept new files"),
    (["--plots", "/proc/nope"], "/proc does not accept new files"),
]


@pytest.mark.parametrize(("argv", "needle"), ISSUE_COMMANDS, ids=lambda v: "_".join(v)[:40])
def test_the_issue_s_output_paths_exit_2_at_once(argv, needle):
    result = subprocess.run(
        [sys.executable, "-m", "experiments.set_ball", *argv],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m experiments.set_ball: error: --")
    assert needle in lines[0]


def _fifo(tmp_path: Path, request: pytest.FixtureRequest) -> Path:
    os.mkfifo(tmp_path / "fifo")
    return tmp_path / "fifo"


def _stdout_link(tmp_path: Path, request: pytest.FixtureRequest) -> Path:
    """A link to /proc/self/fd/N where N is a pipe's end, as /proc/self/fd/1 is when the
    output goes to a pipe (under pytest, fd 1 is a capture file)."""
    read, write = os.pipe()
    request.addfinalizer(lambda: (os.close(read), os.close(write)))
    (tmp_path / "stdout").symlink_to(f"/proc/self/fd/{write}")
    return tmp_path / "stdout"


@pytest.mark.parametrize(
    "make", [lambda *_: Path("/dev/full"), _fifo, _stdout_link], ids=["dev-full", "fifo", "link"]
)
def test_special_files_given_as_log_are_refused_and_left_as_they_were(
    make, tmp_path, request, capsys, monkeypatch
):
    from experiments import set_ball

    monkeypatch.setattr(set_ball, "_run", _never)  # a regression fails here, before writing
    path = make(tmp_path, request)
    before = os.lstat(path)
    line = _exits_2_with_one_line(set_ball.main, ["--log", str(path)], capsys)
    assert "--log" in line and "not a regular file" in line
    after = os.lstat(path)
    assert (after.st_mode, after.st_ino, after.st_rdev) == (
        before.st_mode, before.st_ino, before.st_rdev
    )  # fmt: skip
    if path.is_symlink():
        assert os.readlink(path).startswith("/proc/self/fd/")


@pytest.mark.parametrize(
    ("module", "argv", "needle"),
    [
        ("monte_carlo", ["--duration", "1e9"], "maximum"),
        ("soak", ["--duration", "1e9"], "maximum"),
        ("task_ordering", ["--duration", "1e9"], "maximum"),
        ("posture", ["--duration", "-1"], "--duration"),
        ("monte_carlo", ["--throws", "0"], "--throws"),
        ("monte_carlo", ["--summary-only", "--out", "no/such/folder"], "rows.csv"),
        (
            "make_report",
            ["--results", "no/such/folder"],
            "--results: no/such/folder does not exist",
        ),
    ],
)
def test_study_bad_values_exit_2_before_running(module, argv, needle, capsys, nothing_runs):
    main = importlib.import_module(f"experiments.{module}").main
    assert needle in _exits_2_with_one_line(main, argv, capsys)


def test_make_report_reads_the_folder_it_is_given(tmp_path, capsys):
    from experiments.make_report import main

    (tmp_path / "task_ordering").mkdir()
    (tmp_path / "task_ordering" / "table.md").write_text("| the table from tmp |\n")
    assert main(["--results", str(tmp_path)]) == 0
    report = (tmp_path / "REPORT.md").read_text()
    assert "| the table from tmp |" in report and "not run" in report  # the rest is missing


def test_make_report_has_the_mujoco_study_and_its_notes(tmp_path):
    from experiments.make_report import mujoco_section

    assert "not run" in "\n".join(mujoco_section(tmp_path))
    (tmp_path / "mujoco").mkdir()
    (tmp_path / "mujoco" / "summary.md").write_text("| mujoco/exact | 20 |\n")
    (tmp_path / "mujoco" / "notes.md").write_text("Why the apex errs.\n")
    section = "\n".join(mujoco_section(tmp_path))
    assert "| mujoco/exact | 20 |" in section and "Why the apex errs." in section


def test_bench_output_is_untracked_and_checked_first(tmp_path, monkeypatch, capsys):
    sys.path.insert(0, str(Path(__file__).parents[1]))
    bench_run = importlib.import_module("bench.run")
    assert bench_run.OUTPUT.parts[0] == "out"
    monkeypatch.setattr(bench_run, "dual_panda_case", _never)
    blocker = tmp_path / "file"
    blocker.write_text("")
    line = _exits_2_with_one_line(bench_run.main, ["--output", str(blocker / "r.md")], capsys)
    assert "--output" in line


#: Each study's count, seed and worker options (every one an ``experiments.cli`` type).
STUDY_NUMBERS = [
    ("rally", "--workers", "0"), ("rally", "--throws", "0"), ("rally", "--seed-offset", "-1"),
    ("monte_carlo", "--workers", "0"), ("monte_carlo", "--max-bounces", "0"),
    ("monte_carlo", "--seed-offset", "-1"), ("soak", "--workers", "0"),
    ("soak", "--throws", "-3"), ("soak", "--seed-offset", "-1"),
    ("mujoco_study", "--workers", "0"), ("mujoco_study", "--min-sets", "0"),
    ("mujoco_study", "--seed-offset", "-1"), ("endurance", "--workers", "0"),
    ("endurance", "--seeds", "-1"), ("endurance", "--seed-offset", "-1"),
    ("task_ordering", "--workers", "0"), ("posture", "--workers", "0"),
    ("set_ball", "--seed", "-1"), ("rally", "--workers", "two"), ("long_rally", "--seed", "-1"),
]  # fmt: skip


@pytest.mark.parametrize(("module", "option", "value"), STUDY_NUMBERS)
def test_every_count_seed_and_worker_option_is_checked(module, option, value, capsys, nothing_runs):
    main = importlib.import_module(f"experiments.{module}").main
    line = _exits_2_with_one_line(main, [option, value], capsys)
    lowest = 0 if "seed" in option else 1
    assert f"argument {option}: must be >= {lowest} (an integer), got" in line, line


#: A rally rows.csv cut short in its second row, and one written by another study.
CORRUPT_ROWS = {
    "cut-short": ("level,seed,duration,sets\nexact,0,30.0,4\nexact,1\n", "line 3: 2 fields for 4"),
    "other-study": ("job,square\n1,1\n", "line 2: not a row of this study (KeyError"),
}


@pytest.mark.parametrize("flag", ["--summary-only", "--resume"])
@pytest.mark.parametrize("kind", CORRUPT_ROWS)
def test_a_corrupt_checkpoint_is_named_with_its_line(flag, kind, tmp_path, capsys, nothing_runs):
    from experiments.rally import main

    text, needle = CORRUPT_ROWS[kind]
    (tmp_path / "rows.csv").write_text(text)
    line = _exits_2_with_one_line(main, [flag, "--out", str(tmp_path)], capsys)
    assert f"{tmp_path / 'rows.csv'}, {needle}" in line, line


def test_the_issue_s_refusals_exit_2_in_one_line_as_commands(tmp_path):
    """The issue's commands, as a user types them (each well under 20 s)."""
    (tmp_path / "rows.csv").write_text(CORRUPT_ROWS["cut-short"][0])
    commands = [
        (["rally", "--summary-only", "--out", str(tmp_path)], "line 3"),
        (["rally", "--workers", "0"], "--workers"),
        (["make_report", "--results", str(tmp_path / "none")], "does not exist"),
    ]
    for argv, needle in commands:
        result = subprocess.run(
            [sys.executable, "-m", f"experiments.{argv[0]}", *argv[1:]],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and len(lines) == 1 and needle in lines[0], result.stderr
        assert not (tmp_path / "none").exists()
