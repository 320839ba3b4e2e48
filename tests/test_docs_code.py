"""The code the docs show is the code the tests run: every fenced block in README.md and
docs/*.md that follows a ``<!-- code: PATH -->`` marker equals that file, or its marked part.

``PATH`` is a file of the repository (``examples/ur5_tray.py``), a section of it between the
lines ``# [start:NAME]`` and ``# [end:NAME]`` (``bench/extensions.py#limit``), or a line range
(``examples/user_tasks.py:16:54``, 1-based, inclusive). After editing a shown file, rewrite the
blocks with ``python -m tests.test_docs_code --write``.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"(<!-- code: (?P<spec>\S+) -->\n```python\n)(?P<code>.*?)(^```$)", re.S | re.M)


def shown_source(spec: str) -> str:
    """The text ``spec`` names (module docstring), ending with one newline."""
    path, _, section = spec.partition("#")
    path, *lines = path.split(":")
    text = (ROOT / path).read_text(encoding="utf-8")
    if section:
        match = re.search(rf"^# \[start:{section}\]\n(.*?)^# \[end:{section}\]$", text, re.S | re.M)
        if match is None:
            raise ValueError(f"{path} has no section {section!r}")
        text = match.group(1)
    elif lines:
        first, last = (int(n) for n in lines)
        text = "".join(text.splitlines(keepends=True)[first - 1 : last])
    return text.strip("\n") + "\n"


def shown_blocks() -> list[tuple[Path, str, str]]:
    """(page, spec, shown code) of every marked block."""
    return [(page, m["spec"], m["code"]) for page in PAGES
            for m in BLOCK.finditer(page.read_text(encoding="utf-8"))]  # fmt: skip


def test_no_page_uses_an_include():
    for page in PAGES:
        assert "--8<--" not in page.read_text(encoding="utf-8"), page.name


def test_the_examples_are_shown():
    specs = {spec for _, spec, _ in shown_blocks()}
    for example in ("panda_reach", "panda_avoid", "ur5_circle", "ur5_tray", "talos_balance"):
        assert f"examples/{example}.py" in specs, example
    assert {"bench/extensions.py#limit", "bench/extensions.py#constraint"} <= specs


@pytest.mark.parametrize(
    ("page", "spec", "code"), shown_blocks(), ids=lambda v: v.name if isinstance(v, Path) else ""
)
def test_shown_code_equals_its_file(page, spec, code):
    assert code == shown_source(spec), (
        f"{page.name}: the block of {spec} differs from the file; "
        f"run python -m tests.test_docs_code --write"
    )


def test_a_section_is_cut_at_its_markers():
    limit = shown_source("bench/extensions.py#limit")
    assert limit.startswith("class UserVelocityLimit") and "[end:" not in limit
    with pytest.raises(ValueError, match="no section 'missing'"):
        shown_source("bench/extensions.py#missing")


def main() -> None:
    parser = argparse.ArgumentParser(description="Check or rewrite the docs' shown code.")
    parser.add_argument("--write", action="store_true", help="rewrite the blocks from the files")
    args = parser.parse_args()
    stale = 0
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        new = BLOCK.sub(lambda m: m[1] + shown_source(m["spec"]) + m[4], text)
        if new != text:
            stale += 1
            print(f"{page.relative_to(ROOT)}: {'rewritten' if args.write else 'stale'}")
            if args.write:
                page.write_text(new, encoding="utf-8")
    raise SystemExit(1 if stale and not args.write else 0)


if __name__ == "__main__":
    main()
