"""bench/against.py: the copy of another commit's packages under ``*_ref`` names."""

import subprocess

import pytest

from bench.against import extract, main, rename_imports


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("from wbc import Task\n", "from wbc_ref import Task\n"),
        ("import wbc\n", "import wbc_ref as wbc\n"),
        ("    import wbc as w\n", "    import wbc_ref as w\n"),
        (
            "from examples.panda_avoid import build\n",
            "from examples_ref.panda_avoid import build\n",
        ),
        ("    from robots.dual_panda import x\n", "    from robots_ref.dual_panda import x\n"),
        ("from bench.scenario import DT\n", "from bench_ref.scenario import DT\n"),
        ("from .tasks import Task\n", "from .tasks import Task\n"),
        ("import wbcx\n", "import wbcx\n"),
        ("x = 'from wbc import y'\n", "x = 'from wbc import y'\n"),
        ('    "C": ("wbc.configuration", "C"),\n', '    "C": ("wbc_ref.configuration", "C"),\n'),
        ("x = 'wbc'\n", "x = 'wbc'\n"),
    ],
    ids=[
        "from",
        "import",
        "import-as",
        "examples",
        "indented",
        "bench",
        "relative",
        "other-name",
        "in-a-string",
        "module-path-string",
        "bare-name-string",
    ],
)
def test_absolute_imports_are_renamed(source, expected):
    assert rename_imports(source) == expected


def test_a_commit_is_extracted_with_renamed_imports():
    folder = extract("HEAD")
    init = (folder / "wbc_ref" / "__init__.py").read_text()
    scenario = (folder / "bench_ref" / "scenario.py").read_text()
    assert "from wbc_ref import" in scenario and "from wbc import" not in scenario
    assert init  # the package came along
    sha = subprocess.run(
        ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert folder.name == sha


def test_an_unknown_ref_exits_with_a_message(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["no-such-ref-anywhere"])
    assert exit_info.value.code == 2
    assert "cannot read 'no-such-ref-anywhere' from git" in capsys.readouterr().err
