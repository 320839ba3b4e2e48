"""Every key of the summaries the project writes has its entry, with a unit, in docs/outputs.md.

Fresh summaries from short runs: the episode (``experiments.set_ball --json``, the `make run`
scenario and a rally episode with a camera, so that ``impacts[]`` carries every key), the rally
study's ``summary.json``, the MuJoCo study's ``summary.json`` and ``report_mujoco.json`` and
the long rally's ``summary.json``. The
keys are walked through nested objects and lists of objects (``impacts[].t``); the names of a
per-level or per-group object are written ``<level>``, ``<group>``, ``<status>`` in the document.
Each summary has one table in docs/outputs.md (after a ``<!-- summary: NAME -->`` line), one row
per key: ``| `key` | unit | meaning |``, or ``| `key` | unit | runs | meaning |`` where the
*runs* column says which kinds of run list the key (``all``, ``rally``, ``camera``, ``mujoco
franka``). The check goes both ways: every key of a summary is listed for its kind of run, and
every key listed for its kind is in it (unless an object above it is null or a list empty).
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
    return {name: {key: unit for key, (unit, _) in rows.items()} for name, rows in _rows().items()}


def listed_runs() -> dict[str, dict[str, set[str]]]:
    """Per summary name, per key, the kinds of run that list it (``{"all"}``: every run)."""
    return {name: {key: runs for key, (_, runs) in rows.items()} for name, rows in _rows().items()}


def _rows() -> dict[str, dict[str, tuple[str, set[str]]]]:
    tables: dict[str, dict[str, tuple[str, set[str]]]] = {}
    current = None
    for line in DOC.read_text(encoding="utf-8").splitlines():
        marker = re.fullmatch(r"<!-- summary: (\S+) -->", line.strip())
        if marker:
            current = tables.setdefault(marker.group(1), {})
            continue
        cells = [cell.strip() for cell in line.strip().strip("|").split(" | ")]
        key = re.fullmatch(r"`([^`]+)`", cells[0]) if len(cells) >= 3 else None
        if key and current is not None:
            runs = set(cells[2].split()) if len(cells) >= 4 else {"all"}
            current[key.group(1)] = (cells[1], runs)
    return tables


def lookup(summary: Any, key: str) -> str:
    """Whether ``key`` (``a.b``, ``a[].b``) is ``present`` in ``summary``, ``missing``, or
    ``excused`` (an object above it is null, or a list above it empty)."""
    values = [summary]
    for part in re.findall(r"[^.\[\]]+|\[\]", key):
        if part == "[]":
            lists = [value for value in values if isinstance(value, list)]
            values = [item for value in lists for item in value]
            if not values:
                return "excused"
            continue
        if any(value is None for value in values):
            return "excused"
        named = [value for value in values if isinstance(value, dict)]
        if part.startswith("<"):  # a per-level object's names: any of them
            values = [item for value in named for item in value.values()]
            if not values:
                return "excused"
            continue
        if len(named) < len(values) or any(part not in value for value in named):
            return "missing"
        values = [value[part] for value in named]
    return "present"


def run(module: str, *arguments: str) -> None:
    result = subprocess.run(
        [sys.executable, "-m", module, *arguments], cwd=ROOT, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr


#: The kinds of run each fresh summary is (the *runs* tags that apply to it; ``all`` always).
KINDS = {
    "report": {"all"},
    "rally episode": {"all", "rally", "camera"},
    "franka rally episode": {"all", "rally", "mujoco", "franka"},
    "MuJoCo report": {"all", "mujoco"},
    "kinematic report": {"all"},
    "rally": {"all"},
    "MuJoCo study": {"all"},
    "long rally": {"all"},
}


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
        run("experiments.set_ball", "--sim", "franka", "--dt", "0.001", "--scenario", "random",
            "--seed", "3", "--gravity", "9.81", "--restitution", "0.8", "--set-height", "0.6",
            "--duration", "1.5", "--json", str(out / "franka.json"))  # fmt: skip
        found["set_ball"] += [
            ("MuJoCo report", out / "mujoco" / "report_mujoco.json"),
            ("kinematic report", out / "mujoco" / "report_kinematic.json"),
            ("franka rally episode", out / "franka.json"),
        ]
        found["mujoco_study"] = [("MuJoCo study", out / "mujoco" / "summary.json")]
        run("experiments.long_rally", "--duration", "1.5", "--checkpoint-every", "0.5",
            "--out", str(out / "long"), "--no-progress")  # fmt: skip
        found["long_rally"] = [("long rally", out / "long" / "summary.json")]
    return {name: [(what, json.loads(path.read_text())) for what, path in runs]
            for name, runs in found.items()}  # fmt: skip


def test_walk_names_nested_keys_and_lists_of_objects():
    value = {"a": {"b": 1, "c": [1, 2]}, "d": [{"e": 1}, {"f": None}], "levels": {"3mm": {"g": 1}}}
    assert walk(value) == {"a.b", "a.c", "d[].e", "d[].f", "levels.<level>.g"}


def _listed_for(name: str, what: str) -> set[str]:
    """The keys docs/outputs.md lists for the run ``what`` of summary ``name``."""
    kinds = KINDS[what]
    return {key for key, runs in listed_runs()[name].items() if runs & kinds}


def test_every_summary_key_is_documented_with_its_unit(summaries):
    tables = documented()
    for name, runs in summaries.items():
        assert name in tables, f"docs/outputs.md has no table for {name}"
        for what, summary in runs:
            keys = walk(summary)
            missing = sorted(keys - set(tables[name]))
            assert not missing, f"{what}: keys without an entry in docs/outputs.md: {missing}"
            unlisted = sorted(keys - _listed_for(name, what))
            assert not unlisted, f"{what}: keys whose runs do not list this kind: {unlisted}"
    unitless = [key for table in tables.values() for key, unit in table.items() if not unit]
    assert not unitless, f"entries without a unit (use '-' for none): {unitless}"


def test_every_key_listed_for_a_kind_of_run_is_in_its_summary(summaries):
    for name, runs in summaries.items():
        for what, summary in runs:
            missing = sorted(
                key for key in _listed_for(name, what) if lookup(summary, key) == "missing"
            )
            assert not missing, (
                f"{what}: docs/outputs.md lists these keys, the summary lacks them: {missing}"
            )


def test_the_episode_summaries_cover_every_world(summaries):
    worlds = {summary["sim"] for _, summary in summaries["set_ball"]}
    assert worlds == {"kinematic", "mujoco", "franka"} or "mujoco" not in worlds


def test_a_kinematic_run_has_every_top_level_key_of_a_mujoco_one(summaries):
    """The issue's KeyError: torque_ratio_max, late_cycles, rally, ... in every episode."""
    episodes = dict(summaries["set_ball"])
    if "MuJoCo report" not in episodes:
        pytest.skip("mujoco is not installed")
    assert set(episodes["report"]) == set(episodes["MuJoCo report"])
    assert set(episodes["report"]) == set(episodes["franka rally episode"])
    assert episodes["report"]["torque_ratio_max"] is None and episodes["report"]["rally"] is None
    assert set(episodes["report"]["world_options"]) == {"restitution"}


def test_lookup_tells_missing_from_excused():
    summary = {"a": None, "b": [], "c": [{"d": 1}], "e": {"f": 1}, "levels": {"x": {"g": 1}}}
    assert lookup(summary, "a.z") == "excused" and lookup(summary, "b[].z") == "excused"
    assert lookup(summary, "c[].d") == "present" and lookup(summary, "c[].z") == "missing"
    assert lookup(summary, "e.f") == "present" and lookup(summary, "e.z") == "missing"
    assert lookup(summary, "levels.<level>.g") == "present" and lookup(summary, "z") == "missing"


def test_the_rally_episode_carries_the_impact_keys(summaries):
    episode = dict(summaries["set_ball"])["rally episode"]
    assert episode["impacts"] and "apex_height_error" in episode["impacts"][0]


def test_level_statuses_count_each_level_once_per_tick(summaries):
    report = dict(summaries["set_ball"])["report"]
    assert len(report["level_statuses"]) == 4
    assert [sum(level.values()) for level in report["level_statuses"]] == [report["ticks"]] * 4
