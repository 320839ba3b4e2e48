"""MkDocs hook: the docstrings' Sphinx roles (``:class:`~wbc.Task```) shown as code.

mkdocstrings renders a role as the text ``:class:`` before the code span; this keeps the code
span only (its last dotted part when the target starts with ``~``, as Sphinx does).
"""

from __future__ import annotations

import re
from typing import Any

ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc|obj):<code>(~?)([^<]+)</code>")


def _code(match: re.Match[str]) -> str:
    target = re.sub(r"\s*&lt;[^&]*&gt;$", "", match.group(2))  # `label <target>`: the label
    if match.group(1):
        target = target.rsplit(".", 1)[-1]
    return f"<code>{target}</code>"


def on_page_content(html: str, **kwargs: Any) -> str:
    """Replace every rendered role by its code span."""
    return ROLE.sub(_code, html)
