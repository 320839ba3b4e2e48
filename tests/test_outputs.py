"""Every key of the summaries the project writes has its entry, with a unit, in docs/outputs.md.

Fresh summaries from short runs: the episode (``experiments.set_ball --json``, the `make run`
scenario and a rally episode with a camera, so that ``impacts[]`` carries every key), the rally
study's ``summary.json`` and the MuJoCo study's ``summary.json`` and ``report_mujoco.json``. The
keys are walked through nested objects and lists of objects (``impacts[].t``); the names of a
per-level or per-group object are written ``<level>``, ``<group>``, ``<status>`` in the document.
Each summary has one table in docs/outputs.md (after a ``<!-- summary: NAME -->`` line), one row
per key: ``| `key` | unit | meaning |``.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "outputs.md"
#: Objects whose keys are names (of a level, a group, a status), not fields.
NAMED = {"levels": "<level>", "groups": "<group>", "level_statuses[]": "<status>"}


def walk(value: Any, path: str = "") -> set[str]:
    """The dotted keys of ``value``: ``a.b``, ``list[].key``; a scalar or list of scalars ends a
    key."""
    if isinstance(value, dict):
        named = NAMED.get(path.rsplit(".", 1)[-1])
        keys = {path} if path and not value else set()
        for key, item in value.items():
            keys |= walk(item, f"{path}.{named or key}" if path else (named or key))
        return keys
    if isinstance(value, list) and value and all(isinstance(item, dict) for item in value):
        return set().union(*(walk(item, f"{path}[]") for item in value))
    return {path}


def documented() -> dict[str, dict[str, str]]:
    """Per summary name, the documented keys and their units."""
    tables: dict[str, dict[str, str]] = {}
    current = None
    for line in DOC.read_text(encoding="utf-8").splitlines():
        marker = re.fullmatch(r"<!-- summary: (\S+) -->", line.strip())
        if marker:
            current = tables.setdefault(marker.group(1), {})
            continue
        row = re.fullmatch(r"\| `([^`]+)` \| ([^|]*) \|.*\|", line.strip())
        if row and current is not None:
            current[row.group(1)] = row.group(2).strip()
    return tables


def run(module: str, *arguments: str) -> None:
    result = subprocess.run(
        [sys.executable, "-m", module, *arguments], cwd=ROOT, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.fixture(scope="module")
def summaries(tmp_path_factory) -> dict[str, list[tuple[str, Any]]]:
    """Per documented summary, (what, the JSON) of each fresh run."""
    out = tmp_path_factory.mktemp("outputs")
    run("experiments.set_ball", "--scenario", "report", "--duration", "0.5",
        "--json", str(out / "report.json"))  # fmt: skip
    run("experiments.set_ball", "--scenario", "random", "--seed", "1", "--gravity", "9.81",
        "--restitution", "0.8", "--set-height", "0.6", "--ball-noise", "0.003",
        "--duration", "1.5", "--json", str(out / "rally_episode.json"))  # fmt: skip
    run("experiments.rally", "--throws", "1", "--duration", "1", "--noise", "3",
        "--out", str(out / "rally"), "--no-progress")  # fmt: skip
    found = {
        "set_ball": [
            ("report", out / "report.json"),
            ("rally episode", out / "rally_episode.json"),
        ],
        "rally": [("rally", out / "rally" / "summary.json")],
    }
    try:
        import mujoco  # noqa: F401
    except ImportError:
        pass
    else:
        run("experiments.mujoco_study", "--throws", "1", "--duration", "1",
            "--report-duration", "0.5", "--out", str(out / "mujoco"), "--no-progress")  # fmt: skip
        found["set_ball"].append(("MuJoCo report", out / "mujoco" / "report_mujoco.json"))
        found["mujoco_study"] = [("MuJoCo study", out / "mujoco" / "summary.json")]
    return {name: [(what, json.loads(path.read_text())) for what, path in runs]
            for name, runs in found.items()}  # fmt: skip


def test_walk_names_nested_keys_and_lists_of_objects():
    value = {"a": {"b": 1, "c": [1, 2]}, "d": [{"e": 1}, {"f": None}], "levels": {"3mm": {"g": 1}}}
    assert walk(value) == {"a.b", "a.c", "d[].e", "d[].f", "levels.<level>.g"}


def test_every_summary_key_is_documented_with_its_unit(summaries):
    tables = documented()
    for name, runs in summaries.items():
        assert name in tables, f"docs/outputs.md has no table for {name}"
        for what, summary in runs:
            keys = walk(summary)
            missing = sorted(keys - set(tables[name]))
            assert not missing, f"{what}: keys without an entry in docs/outputs.md: {missing}"
    unitless = [key for table in tables.values() for key, unit in table.items() if not unit]
    assert not unitless, f"entries without a unit (use '-' for none): {unitless}"


def test_the_rally_episode_carries_the_impact_keys(summaries):
    episode = dict(summaries["set_ball"])["rally episode"]
    assert episode["impacts"] and "apex_height_error" in episode["impacts"][0]


def test_level_statuses_count_each_level_once_per_tick(summaries):
    report = dict(summaries["set_ball"])["report"]
    assert len(report["level_statuses"]) == 4
    assert [sum(level.values()) for level in report["level_statuses"]] == [report["ticks"]] * 4
